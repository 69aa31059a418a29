//! The line pipeline (shaders/line.wgsl): a line list with a colour per vertex, depth-tested,
//! alpha-blended: the floor grid and the tip's path.

use super::geometry::LineVertex;
use super::scene_pipeline::{Program, Spec};

/// The shader source: the frame uniform, then shaders/line.wgsl.
pub const SHADER: &str = concat!(
    include_str!("../../shaders/frame.wgsl"),
    include_str!("../../shaders/line.wgsl")
);

/// Builds the pipeline for the frame bind group layout and sample count.
pub fn line_pipeline(
    device: &wgpu::Device,
    frame_layout: &wgpu::BindGroupLayout,
    sample_count: u32,
) -> wgpu::RenderPipeline {
    let program = Program::new(device, "line.wgsl", SHADER, frame_layout, sample_count);
    program.pipeline(
        device,
        &Spec {
            label: "line",
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<LineVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x4],
            })],
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::LineList,
                ..Default::default()
            },
            depth_write: false,
            depth_compare: wgpu::CompareFunction::LessEqual,
            blend: Some(wgpu::BlendState::ALPHA_BLENDING),
        },
    )
}
