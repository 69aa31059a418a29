//! The wgpu renderer shared by the GUI and headless rendering. It turns sim-core's plain scene
//! snapshots ([`sim_core::scene`]) into GPU data and draws the PUMA's links (meshes generated
//! from their URDF visuals), the surface, a floor grid, the tip's recent path, the contact
//! point, the measured and desired force arrows, and optionally a translucent ghost arm.
//!
//! Long-lived state (pipelines, the static meshes of one scene, render targets) is kept apart
//! from per-frame data (instances, arrow meshes, lines), whose buffers are reused. One file per
//! primitive, each with its shader in `shaders/`: [`mesh_pipeline`], [`line_pipeline`],
//! [`blit_pipeline`] (the GUI's paint callback). Frames are drawn with 4x MSAA where the adapter
//! supports it into an sRGB texture, then read back ([`offscreen`]) or blitted into egui.

pub mod blit_pipeline;
pub mod buffer;
pub mod camera;
mod draw_list;
pub mod framing;
pub mod geometry;
pub mod line_pipeline;
pub mod mesh_pipeline;
pub mod offscreen;
pub mod scene_pipeline;

pub use framing::{default_camera, framing_camera, scene_bounds, scene_points};

use glam::{DVec3, Mat4, Vec3};
use sim_core::description::Shape;
use sim_core::scene::{SceneFrame, SceneStatic};
use sim_core::spatial::Iso;

use buffer::GrowBuffer;
use camera::OrbitCamera;
use draw_list::{DrawList, Layer, SceneLayout, Source};
use geometry::MeshData;
use mesh_pipeline::MeshPipeline;

/// Colour format of the frame (stored sRGB, written linear).
pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// Depth format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Background colour, linear RGB.
pub const BACKGROUND_LINEAR: [f64; 3] = [0.80, 0.83, 0.87];
/// Surface colour, linear RGBA.
pub const SURFACE_RGBA: [f32; 4] = [0.42, 0.48, 0.56, 1.0];
/// Measured force arrow colour, linear RGBA (blue).
pub const MEASURED_RGBA: [f32; 4] = [0.02, 0.20, 0.75, 1.0];
/// Desired force arrow colour, linear RGBA (red).
pub const DESIRED_RGBA: [f32; 4] = [0.80, 0.03, 0.03, 1.0];
/// Contact point colour, linear RGBA (yellow).
pub const CONTACT_RGBA: [f32; 4] = [1.0, 0.65, 0.0, 1.0];
/// Tip path colour, linear RGB.
pub const PATH_RGB: [f32; 3] = [0.0, 0.35, 0.9];
/// Colour of the intended path on the part (linear RGBA).
pub const PLANNED_PATH_RGBA: [f32; 4] = [0.95, 0.95, 0.95, 0.9];
/// The force colour map spans f_d times (1 -+ this).
pub const FORCE_COLOUR_SPAN: f64 = 0.25;

/// Linear RGB of a contact force on the trail: the viridis ramp from 25 % below f_d (dark
/// blue) through f_d (teal) to 25 % above (yellow), as the force-over-part figures.
pub fn force_rgb(force_n: f64, force_desired_n: f64) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.231, 0.322, 0.545],
        [0.129, 0.569, 0.549],
        [0.369, 0.788, 0.384],
        [0.992, 0.906, 0.145],
    ];
    let span = 2.0 * FORCE_COLOUR_SPAN * force_desired_n.abs().max(1e-9);
    let t = ((force_n - force_desired_n * (1.0 - FORCE_COLOUR_SPAN)) / span).clamp(0.0, 1.0) as f32 * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    // sRGB stops to linear (the renderer works in linear light).
    let lin = |c: f32| c.powf(2.2);
    [0, 1, 2].map(|k| lin(STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f))
}

/// Default force-arrow scale, metres of arrow per newton (20 N draws 20 cm).
pub const ARROW_M_PER_N: f32 = 0.01;

/// One linear colour channel (0..1) as an 8-bit sRGB value (legends drawn outside the GPU).
pub fn srgb8_from_linear(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// The largest MSAA sample count (4 or 1) the adapter supports for both targets.
pub fn supported_sample_count(adapter: &wgpu::Adapter) -> u32 {
    let ok = |f| adapter.get_texture_format_features(f).flags.sample_count_supported(4);
    if ok(COLOUR_FORMAT) && ok(DEPTH_FORMAT) { 4 } else { 1 }
}

/// What to draw besides the scene itself.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawOptions {
    /// Force arrows: metres of arrow per newton.
    pub arrow_m_per_n: f32,
    /// Draw the floor grid.
    pub grid: bool,
    /// Draw the tip's path.
    pub path: bool,
    /// Opacity of the ghost arm, 0..1.
    pub ghost_alpha: f32,
}

impl Default for DrawOptions {
    fn default() -> Self {
        Self {
            arrow_m_per_n: ARROW_M_PER_N,
            grid: true,
            path: true,
            ghost_alpha: 0.35,
        }
    }
}

/// One frame to draw.
#[derive(Clone, Copy, Debug)]
pub struct SceneView<'a> {
    /// Poses, tip and contact.
    pub frame: &'a SceneFrame,
    /// The tip's recent positions, oldest first, world frame, m.
    pub tip_path_world_m: &'a [DVec3],
    /// The contact force at each of those positions, N (empty: the path fades instead of
    /// showing the force).
    pub tip_path_force_n: &'a [f64],
    /// Body poses of a second arm drawn translucent (a comparison run).
    pub ghost_world_from_body: Option<&'a [Iso]>,
}

/// Per-frame uniform block (matches `Frame` in shaders/frame.wgsl).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    clip_from_world: [[f32; 4]; 4],
    eye_world: [f32; 4],
    light_dir_world: [f32; 4],
    light_levels: [f32; 4],
}

/// The uploaded static meshes of one scene.
struct StaticGeometry {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    layout: SceneLayout,
}

/// The textures a frame is drawn into.
struct Targets {
    width: u32,
    height: u32,
    msaa_view: Option<wgpu::TextureView>,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

/// A renderer bound to one device.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    sample_count: u32,
    frame_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    meshes: MeshPipeline,
    lines: wgpu::RenderPipeline,
    scene: Option<StaticGeometry>,
    instances: GrowBuffer,
    dynamic_vertices: GrowBuffer,
    dynamic_indices: GrowBuffer,
    line_vertices: GrowBuffer,
    targets: Option<Targets>,
    /// What to draw besides the scene.
    pub options: DrawOptions,
    /// Per-frame draws, kept to reuse their allocations.
    frame: DrawList,
}

/// `Iso` (f64) as a 4x4 matrix (f32, what the GPU and the Rerun viewer take).
pub fn mat4(x: &Iso) -> Mat4 {
    let r = x.rotation.as_mat3();
    Mat4::from_cols(
        r.x_axis.extend(0.0),
        r.y_axis.extend(0.0),
        r.z_axis.extend(0.0),
        x.translation.as_vec3().extend(1.0),
    )
}

/// A visual tessellated in its own frame, as parts with their colours (also the Rerun
/// recording's arm meshes): a primitive is one part in the visual's colour; a mesh file gives
/// one part per file part, scaled, in the part's own colour unless the URDF gave one.
pub fn visual_parts(shape: &Shape, rgba: [f32; 4], rgba_from_urdf: bool) -> Vec<(MeshData, [f32; 4])> {
    let mesh = match shape {
        Shape::Box { size_m } => MeshData::cuboid(Vec3::from(size_m.map(|s| s as f32))),
        Shape::Cylinder { radius_m, length_m } => MeshData::cylinder(*radius_m as f32, *length_m as f32),
        Shape::Sphere { radius_m } => MeshData::sphere(*radius_m as f32, 16, 32),
        Shape::Mesh { scale, mesh, .. } => {
            let scale = Vec3::from(scale.map(|s| s as f32));
            // A negative scale mirrors the mesh: flip the winding so that it stays outward.
            let mirrored = scale.x * scale.y * scale.z < 0.0;
            return mesh
                .parts
                .iter()
                .map(|part| {
                    let data = geometry::MeshData::from_part(part, scale, mirrored);
                    let colour = if rgba_from_urdf {
                        rgba
                    } else {
                        part.rgba.unwrap_or(rgba)
                    };
                    (data, colour)
                })
                .collect();
        }
    };
    vec![(mesh, rgba)]
}

impl Renderer {
    /// Pipelines and buffers on `device`; `sample_count` is 1 or 4 (see [`supported_sample_count`]).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, sample_count: u32) -> Self {
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        let vertex = wgpu::BufferUsages::VERTEX;
        Self {
            device: device.clone(),
            queue: queue.clone(),
            sample_count,
            meshes: MeshPipeline::new(device, &frame_layout, sample_count),
            lines: line_pipeline::line_pipeline(device, &frame_layout, sample_count),
            frame_buffer,
            frame_bind_group,
            scene: None,
            instances: GrowBuffer::new(device, "instances", vertex, 64 * 1024),
            dynamic_vertices: GrowBuffer::new(device, "arrow vertices", vertex, 64 * 1024),
            dynamic_indices: GrowBuffer::new(device, "arrow indices", wgpu::BufferUsages::INDEX, 64 * 1024),
            line_vertices: GrowBuffer::new(device, "lines", vertex, 256 * 1024),
            targets: None,
            options: DrawOptions::default(),
            frame: DrawList::default(),
        }
    }

    /// MSAA sample count of the frame.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Uploads the static part of a scene (replacing any previous one). `frame` places the floor
    /// grid under the lowest point of the arm and the surface.
    pub fn set_scene(&mut self, stat: &SceneStatic, frame: &SceneFrame) {
        let (layout, all) = SceneLayout::new(stat, frame);
        use wgpu::util::DeviceExt;
        let vertices = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("static vertices"),
            contents: bytemuck::cast_slice(&all.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = self.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("static indices"),
            contents: bytemuck::cast_slice(&all.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        self.scene = Some(StaticGeometry {
            vertices,
            indices,
            layout,
        });
    }

    fn ensure_targets(&mut self, width: u32, height: u32) {
        if self
            .targets
            .as_ref()
            .is_some_and(|t| t.width == width && t.height == height)
        {
            return;
        }
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let texture = |label, format, samples, usage| {
            self.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let resolve = texture(
            "frame colour",
            COLOUR_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let msaa_view = (self.sample_count > 1).then(|| {
            texture(
                "frame colour msaa",
                COLOUR_FORMAT,
                self.sample_count,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .create_view(&Default::default())
        });
        let depth_view = texture(
            "frame depth",
            DEPTH_FORMAT,
            self.sample_count,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .create_view(&Default::default());
        let resolve_view = resolve.create_view(&Default::default());
        self.targets = Some(Targets {
            width,
            height,
            msaa_view,
            resolve,
            resolve_view,
            depth_view,
        });
    }

    /// The resolved frame texture (after [`Self::render`]), sRGB, `TEXTURE_BINDING | COPY_SRC`.
    pub fn frame_view(&self) -> Option<&wgpu::TextureView> {
        self.targets.as_ref().map(|t| &t.resolve_view)
    }

    /// The resolved frame texture.
    pub fn frame_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().map(|t| &t.resolve)
    }

    /// Fills the per-frame buffers for `view` and records the frame into `encoder` at
    /// `width` x `height` pixels. Nothing is drawn before [`Self::set_scene`].
    pub fn render(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        view: &SceneView<'_>,
        camera: &OrbitCamera,
        width: u32,
        height: u32,
    ) {
        let (width, height) = (width.max(1), height.max(1));
        self.ensure_targets(width, height);
        match self.scene.as_ref() {
            Some(scene) => self.frame.build(&scene.layout, view, &self.options),
            None => self.frame = DrawList::default(),
        }
        self.upload_frame(camera, width, height);

        // ensure_targets ran above; the early return only guards the invariant.
        let Some(targets) = self.targets.as_ref() else {
            return;
        };
        let (colour_view, resolve_target) = match &targets.msaa_view {
            Some(msaa) => (msaa, Some(&targets.resolve_view)),
            None => (&targets.resolve_view, None),
        };
        let [r, g, b] = BACKGROUND_LINEAR;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: colour_view,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
                depth_slice: None,
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        let Some(scene) = self.scene.as_ref() else {
            return;
        };
        self.draw_layers(&mut pass, scene);
    }

    /// Writes the frame's uniform (camera, key light) and its instance, dynamic-mesh and line
    /// data into their GPU buffers.
    fn upload_frame(&mut self, camera: &OrbitCamera, width: u32, height: u32) {
        let eye = camera.eye_world_m();
        let to_eye = (eye - camera.target_world_m).normalize_or_zero();
        // The key light follows the camera: from above, 40° to the right of the eye.
        let side = glam::Quat::from_rotation_z(40f32.to_radians()) * Vec3::new(to_eye.x, to_eye.y, 0.0);
        let light = (side.normalize_or_zero() + Vec3::new(0.0, 0.0, 1.3)).normalize();
        let uniform = FrameUniform {
            clip_from_world: camera.clip_from_world(width, height).to_cols_array_2d(),
            eye_world: eye.extend(1.0).to_array(),
            light_dir_world: light.extend(0.0).to_array(),
            light_levels: [0.28, 0.72, 0.22, 0.25],
        };
        self.queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&uniform));
        self.instances.write(
            &self.device,
            &self.queue,
            bytemuck::cast_slice(&self.frame.instance_data),
        );
        self.dynamic_vertices.write(
            &self.device,
            &self.queue,
            bytemuck::cast_slice(&self.frame.dynamic_mesh.vertices),
        );
        self.dynamic_indices.write(
            &self.device,
            &self.queue,
            bytemuck::cast_slice(&self.frame.dynamic_mesh.indices),
        );
        self.line_vertices
            .write(&self.device, &self.queue, bytemuck::cast_slice(&self.frame.line_data));
    }

    /// Records the frame's draws into `pass`: opaque, translucent, then overlay, each draw from
    /// the static or the dynamic buffers; the lines after the opaque layer.
    fn draw_layers(&self, pass: &mut wgpu::RenderPass<'_>, scene: &StaticGeometry) {
        pass.set_bind_group(0, &self.frame_bind_group, &[]);
        pass.set_vertex_buffer(1, self.instances.slice());
        for layer in [Layer::Opaque, Layer::Translucent, Layer::Overlay] {
            pass.set_pipeline(match layer {
                Layer::Opaque => &self.meshes.opaque,
                Layer::Translucent => &self.meshes.translucent,
                Layer::Overlay => &self.meshes.overlay,
            });
            let mut bound = None;
            for (i, draw) in self.frame.draws.iter().enumerate() {
                if draw.layer != layer || draw.range.index_count == 0 {
                    continue;
                }
                if bound != Some(draw.source) {
                    match draw.source {
                        Source::Static => {
                            pass.set_vertex_buffer(0, scene.vertices.slice(..));
                            pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
                        }
                        Source::Dynamic => {
                            pass.set_vertex_buffer(0, self.dynamic_vertices.slice());
                            pass.set_index_buffer(self.dynamic_indices.slice(), wgpu::IndexFormat::Uint32);
                        }
                    }
                    bound = Some(draw.source);
                }
                let r = draw.range;
                let i = i as u32;
                pass.draw_indexed(r.first_index..r.first_index + r.index_count, r.base_vertex, i..i + 1);
            }
            if layer == Layer::Opaque && !self.frame.line_data.is_empty() {
                pass.set_pipeline(&self.lines);
                pass.set_vertex_buffer(0, self.line_vertices.slice());
                pass.draw(0..self.frame.line_data.len() as u32, 0..1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    fn validate(name: &str, source: &str) {
        let module =
            naga::front::wgsl::parse_str(source).unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {e:?}"));
    }

    /// Every WGSL file in `shaders/` is part of a pipeline's source, and every pipeline's source
    /// (as wgpu gets it: the scene shaders with frame.wgsl in front) parses and validates with
    /// naga, the same front end wgpu uses.
    #[test]
    fn every_shader_validates_with_naga() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("wgsl"))
            .map(|p| p.file_name().unwrap().to_string_lossy().to_string())
            .collect();
        files.sort();
        assert_eq!(files, ["blit.wgsl", "frame.wgsl", "line.wgsl", "mesh.wgsl"]);
        let read = |file: &str| std::fs::read_to_string(dir.join(file)).unwrap();
        // The frame uniform alone is a valid module too (declarations only).
        validate("frame.wgsl", &read("frame.wgsl"));
        for (embedded, parts) in [
            (super::mesh_pipeline::SHADER, &["frame.wgsl", "mesh.wgsl"][..]),
            (super::line_pipeline::SHADER, &["frame.wgsl", "line.wgsl"][..]),
            (super::blit_pipeline::SHADER, &["blit.wgsl"][..]),
        ] {
            assert_eq!(embedded, parts.iter().map(|f| read(f)).collect::<String>(), "{parts:?}");
            validate(&parts.join(" + "), embedded);
        }
    }

    /// A scene shader without the frame uniform in front does not compile: the test above
    /// would catch a pipeline that forgot it.
    #[test]
    fn a_scene_shader_alone_lacks_the_frame_uniform() {
        let source = include_str!("../../shaders/line.wgsl");
        assert!(naga::front::wgsl::parse_str(source).is_err());
    }
}
