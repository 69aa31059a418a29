//! What the scene pipelines (lines, meshes) share: their shader is shaders/frame.wgsl (the
//! per-frame uniform at group 0) followed by their own file, their layout is that one bind group,
//! and their descriptor differs only in the vertex buffers, the primitive, the depth test and
//! the blending.

use super::{COLOUR_FORMAT, DEPTH_FORMAT};

/// What one scene pipeline sets.
pub struct Spec<'a> {
    /// Debug label.
    pub label: &'a str,
    /// The vertex buffers' layouts, by slot.
    pub buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    /// Topology, winding and culling.
    pub primitive: wgpu::PrimitiveState,
    /// Whether the pipeline writes depth.
    pub depth_write: bool,
    /// The depth test.
    pub depth_compare: wgpu::CompareFunction,
    /// Blending of the colour target (`None`: replace).
    pub blend: Option<wgpu::BlendState>,
}

/// A scene shader module and its pipeline layout (the frame bind group only).
pub struct Program {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    sample_count: u32,
}

impl Program {
    /// Compiles `source` (a complete shader: shaders/frame.wgsl and the pipeline's own file) for
    /// the frame bind group layout and sample count.
    pub fn new(
        device: &wgpu::Device,
        label: &str,
        source: &'static str,
        frame_layout: &wgpu::BindGroupLayout,
        sample_count: u32,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(label),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(label),
            bind_group_layouts: &[Some(frame_layout)],
            immediate_size: 0,
        });
        Self {
            module,
            layout,
            sample_count,
        }
    }

    /// A pipeline of this program: entry points `vs_main` and `fs_main`, one colour target.
    pub fn pipeline(&self, device: &wgpu::Device, spec: &Spec<'_>) -> wgpu::RenderPipeline {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(spec.label),
            layout: Some(&self.layout),
            vertex: wgpu::VertexState {
                module: &self.module,
                entry_point: Some("vs_main"),
                buffers: spec.buffers,
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            },
            primitive: spec.primitive,
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(spec.depth_write),
                depth_compare: Some(spec.depth_compare),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState {
                count: self.sample_count,
                mask: !0,
                alpha_to_coverage_enabled: false,
            },
            fragment: Some(wgpu::FragmentState {
                module: &self.module,
                entry_point: Some("fs_main"),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOUR_FORMAT,
                    blend: spec.blend,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
                compilation_options: wgpu::PipelineCompilationOptions::default(),
            }),
            multiview_mask: None,
            cache: None,
        })
    }
}
