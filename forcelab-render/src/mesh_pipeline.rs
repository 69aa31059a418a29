//! The lit-mesh pipelines (shaders/mesh.wgsl): opaque with depth writes; translucent
//! (alpha-blended, depth-tested but not written) for the ghost arm; and overlay (no depth test)
//! for the contact point and the force arrows, which lie along the arm's own links when it
//! pushes straight into a wall and would otherwise be hidden inside them. Vertex buffer 0 holds
//! [`MeshVertex`]es, buffer 1 one [`MeshInstance`] per draw.

use bytemuck::{Pod, Zeroable};

use super::geometry::MeshVertex;
use super::scene_pipeline::{Program, Spec};

/// The shader source: the frame uniform, then shaders/mesh.wgsl.
pub const SHADER: &str = concat!(
    include_str!("../../shaders/frame.wgsl"),
    include_str!("../../shaders/mesh.wgsl")
);

/// Per-draw data: where the mesh is and its colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct MeshInstance {
    /// `world_from_mesh`, column-major.
    pub world_from_mesh: [[f32; 4]; 4],
    /// Linear RGBA.
    pub colour: [f32; 4],
}

/// The three variants of the pipeline.
pub struct MeshPipeline {
    /// Opaque surfaces.
    pub opaque: wgpu::RenderPipeline,
    /// Translucent surfaces, drawn after the opaque ones.
    pub translucent: wgpu::RenderPipeline,
    /// Always on top, drawn last.
    pub overlay: wgpu::RenderPipeline,
}

impl MeshPipeline {
    /// Builds the three variants for the frame bind group layout and sample count.
    pub fn new(device: &wgpu::Device, frame_layout: &wgpu::BindGroupLayout, sample_count: u32) -> Self {
        let program = Program::new(device, "mesh.wgsl", SHADER, frame_layout, sample_count);
        let buffers = [
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
            }),
            Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<MeshInstance>() as u64,
                step_mode: wgpu::VertexStepMode::Instance,
                attributes: &wgpu::vertex_attr_array![
                    2 => Float32x4, 3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4
                ],
            }),
        ];
        let build = |label: &str,
                     blend: Option<wgpu::BlendState>,
                     depth_write: bool,
                     depth_compare: wgpu::CompareFunction,
                     cull_mode: Option<wgpu::Face>| {
            program.pipeline(
                device,
                &Spec {
                    label,
                    buffers: &buffers,
                    primitive: wgpu::PrimitiveState {
                        topology: wgpu::PrimitiveTopology::TriangleList,
                        front_face: wgpu::FrontFace::Ccw,
                        cull_mode,
                        ..Default::default()
                    },
                    depth_write,
                    depth_compare,
                    blend,
                },
            )
        };
        Self {
            // No culling: URDF shapes are closed, but the surface slab is seen from inside when the
            // camera dips below it, and two-sided lighting handles back faces.
            opaque: build("mesh opaque", None, true, wgpu::CompareFunction::Less, None),
            translucent: build(
                "mesh translucent",
                Some(wgpu::BlendState::ALPHA_BLENDING),
                false,
                wgpu::CompareFunction::Less,
                Some(wgpu::Face::Back),
            ),
            overlay: build(
                "mesh overlay",
                None,
                false,
                wgpu::CompareFunction::Always,
                Some(wgpu::Face::Back),
            ),
        }
    }
}
