//! Headless rendering: a device without a window (any adapter wgpu finds, software ones such
//! as lavapipe or llvmpipe included), frames read back into images, and the legend drawn over
//! them. Used by `forcelab render`, by `forcelab run --frames`, and by the golden-image tests.

use anyhow::{Context, anyhow};
use image::RgbaImage;
use plotters::prelude::*;

use super::camera::OrbitCamera;
use super::{DESIRED_RGBA, MEASURED_RGBA, Renderer, SceneView, supported_sample_count};

/// A device and queue with no window.
pub struct Gpu {
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

fn backend_names(backends: wgpu::Backends) -> String {
    let names: Vec<&str> = backends.iter_names().map(|(name, _)| name).collect();
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(", ")
    }
}

impl Gpu {
    /// The first adapter wgpu offers (`WGPU_BACKEND=vulkan|gl|...` narrows the backends,
    /// `WGPU_ADAPTER_NAME` picks one by name). A clear error names the backends tried.
    pub fn headless() -> anyhow::Result<Self> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| {
            anyhow!(
                "no GPU adapter found (backends tried: {}; {e}). A software adapter works: install \
                 Mesa's lavapipe (Debian: mesa-vulkan-drivers libvulkan1) or llvmpipe (libegl1-mesa), \
                 or choose a backend with WGPU_BACKEND=vulkan|gl",
                backend_names(backends)
            )
        })?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("forcelab offscreen"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .with_context(|| format!("cannot open a device on the adapter {}", adapter.get_info().name))?;
        Ok(Self { adapter, device, queue })
    }

    /// "name (backend)" of the adapter.
    pub fn describe(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?})", info.name, info.backend)
    }
}

/// A renderer on a headless device.
pub struct Offscreen {
    /// The device.
    pub gpu: Gpu,
    /// The renderer.
    pub renderer: Renderer,
}

impl Offscreen {
    /// Opens a headless device and builds the renderer on it.
    pub fn new() -> anyhow::Result<Self> {
        let gpu = Gpu::headless()?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue, supported_sample_count(&gpu.adapter));
        Ok(Self { gpu, renderer })
    }

    /// Draws one frame and waits until the GPU has finished it (no read-back).
    pub fn draw(&mut self, view: &SceneView<'_>, camera: &OrbitCamera, width: u32, height: u32) -> anyhow::Result<()> {
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        self.renderer.render(&mut encoder, view, camera, width, height);
        let index = self.gpu.queue.submit([encoder.finish()]);
        self.gpu
            .device
            .poll(wgpu::PollType::Wait {
                submission_index: Some(index),
                timeout: None,
            })
            .context("waiting for the GPU to finish the frame")?;
        Ok(())
    }

    /// Draws one frame and reads it back (sRGB RGBA8).
    pub fn capture(
        &mut self,
        view: &SceneView<'_>,
        camera: &OrbitCamera,
        width: u32,
        height: u32,
    ) -> anyhow::Result<RgbaImage> {
        let (width, height) = (width.max(1), height.max(1));
        let device = &self.gpu.device;
        let mut encoder = device.create_command_encoder(&Default::default());
        self.renderer.render(&mut encoder, view, camera, width, height);
        let texture = self
            .renderer
            .frame_texture()
            .context("the renderer has no frame texture after rendering")?;
        let unpadded = 4 * width;
        let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let padded = unpadded.div_ceil(align) * align;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("read-back"),
            size: u64::from(padded) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
        );
        self.gpu.queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            // The receiver waits below; a send error only means it is gone.
            let _ = tx.send(result);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .context("waiting for the GPU to finish the frame")?;
        rx.recv()
            .context("the read-back was dropped")?
            .context("cannot map the read-back buffer")?;
        let mut pixels = Vec::with_capacity((unpadded * height) as usize);
        {
            let data = slice
                .get_mapped_range()
                .context("cannot read the mapped read-back buffer")?;
            for row in data.chunks(padded as usize).take(height as usize) {
                pixels.extend_from_slice(&row[..unpadded as usize]);
            }
        }
        buffer.unmap();
        RgbaImage::from_raw(width, height, pixels).context("read-back has the wrong size")
    }
}

fn srgb8(linear: [f32; 4]) -> RGBColor {
    let e = super::srgb8_from_linear;
    RGBColor(e(linear[0]), e(linear[1]), e(linear[2]))
}

/// Draws the legend in the top-left corner: the time, the arrow colours, and the arrow scale.
pub fn draw_legend(image: &mut RgbaImage, title: &str, time_s: f64, arrow_m_per_n: f32) -> anyhow::Result<()> {
    let (w, h) = image.dimensions();
    let mut rgb: Vec<u8> = image.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        let size = (h / 34).clamp(11, 22) as i32;
        let font = ("sans-serif", size).into_font();
        let line = size + size / 3;
        let x = size / 2;
        let mut y = size / 2;
        let text = |root: &DrawingArea<BitMapBackend<'_>, _>, s: &str, x: i32, y: i32| {
            root.draw(&Text::new(s.to_string(), (x, y), font.clone().color(&BLACK)))
        };
        text(&root, &format!("{title}   t = {time_s:.3} s"), x, y).context("drawing the legend")?;
        y += line;
        for (label, colour) in [("measured force", MEASURED_RGBA), ("desired force", DESIRED_RGBA)] {
            root.draw(&Rectangle::new(
                [(x, y + size / 2 - 2), (x + 2 * size, y + size / 2 + 2)],
                srgb8(colour).filled(),
            ))
            .context("drawing the legend")?;
            text(&root, label, x + 2 * size + size / 2, y).context("drawing the legend")?;
            y += line;
        }
        let mm_per_n = 1000.0 * arrow_m_per_n;
        text(&root, &format!("arrows: {mm_per_n:.1} mm per N"), x, y).context("drawing the legend")?;
        root.present().context("drawing the legend")?;
    }
    for (p, c) in image.pixels_mut().zip(rgb.chunks_exact(3)) {
        p[0] = c[0];
        p[1] = c[1];
        p[2] = c[2];
    }
    Ok(())
}
