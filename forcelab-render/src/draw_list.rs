//! The per-frame draw list, built on the CPU from the scene's layout and a frame's poses: which
//! meshes to draw with which transform, colour and layer, the force-arrow meshes and the line
//! vertices. The renderer uploads it; the tests check it without a GPU.

use glam::{Mat4, Vec3};
use sim_core::spatial::Iso;

use super::geometry::{LineVertex, MeshData};
use super::mesh_pipeline::MeshInstance;
use super::{CONTACT_RGBA, DESIRED_RGBA, DrawOptions, MEASURED_RGBA, PATH_RGB, SURFACE_RGBA, SceneView, mat4};

#[derive(Clone, Copy, Debug)]
pub(crate) struct MeshRange {
    pub(crate) first_index: u32,
    pub(crate) index_count: u32,
    pub(crate) base_vertex: i32,
}

/// The static meshes of one scene, where they lie in its buffers (CPU side: the draw list is
/// built from this without a GPU).
pub(crate) struct SceneLayout {
    /// Per visual: its body, `body_from_visual`, colour and mesh.
    visuals: Vec<(Option<usize>, Mat4, [f32; 4], MeshRange)>,
    surface: MeshRange,
    unit_sphere: MeshRange,
    grid: Vec<LineVertex>,
    planned_path: Vec<LineVertex>,
    tool_radius_m: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Source {
    Static,
    Dynamic,
}

/// Which pass a draw belongs to, in drawing order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Layer {
    Opaque,
    Translucent,
    Overlay,
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Draw {
    pub(crate) source: Source,
    pub(crate) range: MeshRange,
    pub(crate) layer: Layer,
}

/// One frame's draws and the data they reference; kept between frames to reuse allocations.
#[derive(Default)]
pub(crate) struct DrawList {
    pub(crate) draws: Vec<Draw>,
    pub(crate) instance_data: Vec<MeshInstance>,
    pub(crate) dynamic_mesh: MeshData,
    pub(crate) line_data: Vec<LineVertex>,
}

impl SceneLayout {
    /// Lays out the scene's static meshes in one vertex and index buffer: the layout and the
    /// mesh to upload.
    pub(crate) fn new(stat: &sim_core::scene::SceneStatic, frame: &sim_core::scene::SceneFrame) -> (Self, MeshData) {
        let mut all = MeshData::default();
        let mut push = |m: &MeshData| {
            let range = MeshRange {
                first_index: all.indices.len() as u32,
                index_count: m.indices.len() as u32,
                base_vertex: all.vertices.len() as i32,
            };
            all.vertices.extend_from_slice(&m.vertices);
            all.indices.extend_from_slice(&m.indices);
            range
        };
        let mut visuals = Vec::with_capacity(stat.visuals.len());
        for v in &stat.visuals {
            for (mesh, rgba) in super::visual_parts(&v.shape, v.rgba, v.rgba_from_urdf) {
                visuals.push((v.body, mat4(&v.body_from_visual), rgba, push(&mesh)));
            }
        }
        let surface_mesh = MeshData {
            vertices: stat
                .surface
                .positions
                .iter()
                .zip(&stat.surface.normals)
                .map(|(p, n)| super::geometry::MeshVertex {
                    position: p.as_vec3().to_array(),
                    normal: n.as_vec3().to_array(),
                })
                .collect(),
            indices: stat.surface.triangles.iter().flatten().copied().collect(),
        };
        let surface = push(&surface_mesh);
        let unit_sphere = push(&MeshData::sphere(1.0, 12, 24));
        let (lo, hi) = super::scene_bounds(stat, frame);
        let centre = 0.5 * (lo + hi);
        let half = (0.5 * (hi - lo).truncate().max_element() + 0.5).ceil().max(1.0);
        let layout = Self {
            visuals,
            surface,
            unit_sphere,
            grid: super::geometry::floor_grid(centre.x.round(), centre.y.round(), lo.z - 1e-3, half, 0.1),
            planned_path: stat
                .planned_path_world
                .windows(2)
                .flatten()
                .map(|p| LineVertex {
                    position: p.as_vec3().to_array(),
                    colour: super::PLANNED_PATH_RGBA,
                })
                .collect(),
            tool_radius_m: stat.tool_radius_m as f32,
        };
        (layout, all)
    }
}

impl DrawList {
    /// Builds the draw list, instances, arrow meshes and lines of a frame for `scene`.
    pub(crate) fn build(&mut self, scene: &SceneLayout, view: &SceneView<'_>, options: &DrawOptions) {
        self.draws.clear();
        self.instance_data.clear();
        self.dynamic_mesh.vertices.clear();
        self.dynamic_mesh.indices.clear();
        self.line_data.clear();
        let body_pose =
            |poses: &[Iso], body: Option<usize>| body.and_then(|b| poses.get(b)).map(mat4).unwrap_or(Mat4::IDENTITY);
        for &(body, body_from_visual, rgba, range) in &scene.visuals {
            let m = body_pose(&view.frame.world_from_body, body) * body_from_visual;
            self.push_draw(Source::Static, range, m, rgba, Layer::Opaque);
        }
        self.push_draw(
            Source::Static,
            scene.surface,
            Mat4::IDENTITY,
            SURFACE_RGBA,
            Layer::Opaque,
        );
        let tip = view.frame.tip_world_m.as_vec3();
        let ball = Mat4::from_translation(tip) * Mat4::from_scale(Vec3::splat(scene.tool_radius_m));
        self.push_draw(
            Source::Static,
            scene.unit_sphere,
            ball,
            [0.12, 0.12, 0.14, 1.0],
            Layer::Opaque,
        );
        if let Some(c) = &view.frame.contact {
            let p = c.point_world_m.as_vec3();
            let dot =
                Mat4::from_translation(p) * Mat4::from_scale(Vec3::splat(sim_core::scene::CONTACT_DOT_RADIUS_M as f32));
            self.push_draw(Source::Static, scene.unit_sphere, dot, CONTACT_RGBA, Layer::Overlay);
            let scale = options.arrow_m_per_n;
            // The desired arrow is thinner, so that equal forces stay distinguishable.
            for (force, colour, radius) in [
                (c.force_measured_world_n, MEASURED_RGBA, 0.005),
                (c.force_desired_world_n, DESIRED_RGBA, 0.0025),
            ] {
                let arrow = MeshData::arrow(p, force.as_vec3() * scale, radius);
                let range = MeshRange {
                    first_index: self.dynamic_mesh.indices.len() as u32,
                    index_count: arrow.indices.len() as u32,
                    base_vertex: 0,
                };
                self.dynamic_mesh.append(&arrow);
                self.push_draw(Source::Dynamic, range, Mat4::IDENTITY, colour, Layer::Overlay);
            }
        }
        if let Some(ghost) = view.ghost_world_from_body {
            for &(body, body_from_visual, rgba, range) in &scene.visuals {
                let m = body_pose(ghost, body) * body_from_visual;
                let colour = [
                    0.5 * rgba[0] + 0.3,
                    0.5 * rgba[1] + 0.3,
                    0.5 * rgba[2] + 0.45,
                    options.ghost_alpha,
                ];
                self.push_draw(Source::Static, range, m, colour, Layer::Translucent);
            }
        }
        self.build_lines(scene, view, options);
    }

    /// Adds one draw of `range` from `source` at `world_from_mesh` with its instance data.
    fn push_draw(&mut self, source: Source, range: MeshRange, world_from_mesh: Mat4, colour: [f32; 4], layer: Layer) {
        self.draws.push(Draw { source, range, layer });
        self.instance_data.push(MeshInstance {
            world_from_mesh: world_from_mesh.to_cols_array_2d(),
            colour,
        });
    }

    /// The frame's lines: the grid, the planned path, and the tip's path (in contact in the
    /// force's colour, elsewhere fading with age).
    fn build_lines(&mut self, scene: &SceneLayout, view: &SceneView<'_>, options: &DrawOptions) {
        if options.grid {
            self.line_data.extend_from_slice(&scene.grid);
        }
        if options.path {
            self.line_data.extend_from_slice(&scene.planned_path);
        }
        if options.path && view.tip_path_world_m.len() >= 2 {
            let n = view.tip_path_world_m.len();
            let forces = (view.tip_path_force_n.len() == n).then_some(view.tip_path_force_n);
            for (k, w) in view.tip_path_world_m.windows(2).enumerate() {
                let colour = match forces {
                    // In contact: the force's colour (as the force-over-part figures).
                    Some(f) if f[k + 1] > 0.0 => {
                        let [r, g, b] = super::force_rgb(f[k + 1], view.frame.force_desired_n);
                        [r, g, b, 1.0]
                    }
                    // Older segments fade out.
                    _ => {
                        let alpha = 0.25 + 0.75 * (k + 1) as f32 / (n - 1) as f32;
                        [PATH_RGB[0], PATH_RGB[1], PATH_RGB[2], alpha]
                    }
                };
                for p in w {
                    self.line_data.push(LineVertex {
                        position: p.as_vec3().to_array(),
                        colour,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::sim::Simulation;

    /// The crack scene at 1 s (in contact): every visual, the surface and the ball opaque; the
    /// contact dot and both arrows as overlays; a ghost adds one translucent draw per visual;
    /// the tip path gives two line vertices per segment; every instance has its draw.
    #[test]
    fn the_draw_list_has_every_primitive_in_its_layer() {
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenarios/paper-crack-integral.toml");
        let loaded = sim_core::scenario::load_file(&path).unwrap();
        let mut sim = Simulation::new(loaded).unwrap();
        while sim.time_s() < 1.0 {
            sim.step().unwrap();
        }
        let (stat, frame) = (sim.scene_static(), sim.scene_frame());
        let (layout, mesh) = SceneLayout::new(&stat, &frame);
        assert!(mesh.indices.len() as u32 >= layout.surface.first_index + layout.surface.index_count);
        let path = [
            frame.tip_world_m,
            frame.tip_world_m + glam::DVec3::X * 0.01,
            frame.tip_world_m,
        ];
        let view = SceneView {
            frame: &frame,
            tip_path_world_m: &path,
            tip_path_force_n: &[],
            ghost_world_from_body: Some(&frame.world_from_body),
        };
        let mut list = DrawList::default();
        let options = DrawOptions::default();
        list.build(&layout, &view, &options);
        let count = |layer: Layer| list.draws.iter().filter(|d| d.layer == layer).count();
        let visuals = stat.visuals.len();
        assert!(frame.contact.is_some(), "in contact at 1 s");
        assert_eq!(count(Layer::Opaque), visuals + 2);
        assert_eq!(count(Layer::Overlay), 3);
        assert_eq!(count(Layer::Translucent), visuals);
        assert_eq!(list.instance_data.len(), list.draws.len());
        let dynamic: u32 = list
            .draws
            .iter()
            .filter(|d| d.source == Source::Dynamic)
            .map(|d| d.range.index_count)
            .sum();
        assert_eq!(dynamic as usize, list.dynamic_mesh.indices.len(), "the arrows' meshes");
        let grid = if options.grid { layout.grid.len() } else { 0 };
        let path_vertices = if options.path { 4 } else { 0 };
        assert_eq!(list.line_data.len(), grid + path_vertices);
        // Built again for another frame, nothing is left over from the first.
        let free = SceneView {
            frame: &sim_core::scene::SceneFrame {
                contact: None,
                ..frame.clone()
            },
            tip_path_world_m: &[],
            tip_path_force_n: &[],
            ghost_world_from_body: None,
        };
        list.build(&layout, &free, &options);
        assert_eq!(list.draws.len(), visuals + 2);
        assert!(list.dynamic_mesh.indices.is_empty());
    }
}
