//! The 3-D viewport: the shared renderer drawn through an egui_wgpu paint callback. `prepare`
//! renders the scene into the renderer's own MSAA target (on egui's command encoder), `paint`
//! blits the resolved frame into egui's pass. The orbit camera follows mouse drags (left:
//! orbit, right or middle: pan) and the wheel (zoom).

use std::sync::Arc;

use glam::DVec3;
use sim_core::scene::{SceneFrame, SceneStatic};
use sim_core::spatial::Iso;

use crate::render::blit_pipeline::BlitPipeline;
use crate::render::camera::OrbitCamera;
use crate::render::{Renderer, SceneView};

/// What lives in egui_wgpu's callback resources.
pub struct ViewportResources {
    renderer: Renderer,
    blit: BlitPipeline,
    bind_group: Option<(wgpu::TextureView, wgpu::BindGroup)>,
    scene_generation: u64,
}

impl ViewportResources {
    /// Registers the renderer with egui's wgpu state. On a software adapter (lavapipe,
    /// llvmpipe, WARP) the viewport renders without MSAA: a CPU rasterizer pays for every sample,
    /// and 4x cost the window about 10 ms a frame at 1280x720 (BENCHMARKS.md, issue 19); a GPU
    /// gets 4x. The offscreen renders (`forcelab render`, figures) keep 4x everywhere.
    pub fn install(render_state: &egui_wgpu::RenderState, msaa_samples: u32) {
        let software = render_state.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        let samples = if software {
            1
        } else {
            crate::render::supported_sample_count(&render_state.adapter)
        };
        let renderer = Renderer::new(&render_state.device, &render_state.queue, samples);
        let blit = BlitPipeline::new(&render_state.device, render_state.target_format, msaa_samples);
        render_state.renderer.write().callback_resources.insert(Self {
            renderer,
            blit,
            bind_group: None,
            scene_generation: u64::MAX,
        });
    }
}

/// The data of one viewport frame (owned: the callback outlives the UI pass).
pub struct ViewportFrame {
    /// Static scene and its generation (a new generation re-uploads it).
    pub scene: Arc<SceneStatic>,
    /// Generation of `scene`.
    pub scene_generation: u64,
    /// The frame shown.
    pub frame: SceneFrame,
    /// Tip path.
    pub tip_path_world_m: Vec<DVec3>,
    /// The contact force along it, N.
    pub tip_path_force_n: Vec<f64>,
    /// Ghost arm poses.
    pub ghost: Option<Vec<Iso>>,
    /// Camera.
    pub camera: OrbitCamera,
    /// Force arrow scale, m per N.
    pub arrow_m_per_n: f32,
    /// Size in physical pixels (set by [`viewport_ui`]).
    pub size_px: (u32, u32),
}

impl egui_wgpu::CallbackTrait for ViewportFrame {
    fn prepare(
        &self,
        device: &wgpu::Device,
        _queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<ViewportResources>() else {
            return Vec::new();
        };
        if res.scene_generation != self.scene_generation {
            res.renderer.set_scene(&self.scene, &self.frame);
            res.scene_generation = self.scene_generation;
        }
        res.renderer.options.arrow_m_per_n = self.arrow_m_per_n;
        let _ = screen;
        let view = SceneView {
            frame: &self.frame,
            tip_path_world_m: &self.tip_path_world_m,
            tip_path_force_n: &self.tip_path_force_n,
            ghost_world_from_body: self.ghost.as_deref(),
        };
        let (w, h) = self.size_px;
        res.renderer.render(encoder, &view, &self.camera, w, h);
        if let Some(frame_view) = res.renderer.frame_view() {
            let stale = res.bind_group.as_ref().is_none_or(|(v, _)| v != frame_view);
            if stale {
                let bind = res.blit.bind(device, frame_view);
                res.bind_group = Some((frame_view.clone(), bind));
            }
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        if let Some(res) = resources.get::<ViewportResources>()
            && let Some((_, bind)) = &res.bind_group
        {
            res.blit.draw(render_pass, bind);
        }
    }
}

/// Shows the viewport filling `ui`'s available space and handles the camera input.
pub fn viewport_ui(ui: &mut egui::Ui, camera: &mut OrbitCamera, mut frame: ViewportFrame) -> egui::Response {
    let size = ui.available_size().max(egui::vec2(64.0, 64.0));
    let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
    let ppp = ui.ctx().pixels_per_point();
    let pixels = (
        ((rect.width() * ppp).round() as u32).max(1),
        ((rect.height() * ppp).round() as u32).max(1),
    );
    frame.size_px = pixels;
    if response.dragged_by(egui::PointerButton::Primary) {
        let d = response.drag_delta();
        camera.orbit(-d.x * 0.008, d.y * 0.008);
    }
    if response.dragged_by(egui::PointerButton::Secondary) || response.dragged_by(egui::PointerButton::Middle) {
        let d = response.drag_delta();
        camera.pan(d.x / rect.height(), d.y / rect.height());
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            camera.zoom((-scroll * 0.002).exp());
        }
    }
    frame.camera = *camera;
    let mm_per_n = 1000.0 * frame.arrow_m_per_n;
    let time_s = frame.frame.time_s;
    let painter = ui.painter_at(rect);
    painter.add(egui_wgpu::Callback::new_paint_callback(rect, frame));
    legend(&painter, rect, time_s, mm_per_n);
    response
}

/// The arrows' colours and scale, and the time shown, over the viewport's top-left corner.
fn legend(painter: &egui::Painter, rect: egui::Rect, time_s: f64, mm_per_n: f32) {
    let font = egui::FontId::proportional(13.0);
    let ink = egui::Color32::from_gray(20);
    let srgb = |c: [f32; 4]| {
        let e = crate::render::srgb8_from_linear;
        egui::Color32::from_rgb(e(c[0]), e(c[1]), e(c[2]))
    };
    let x = rect.left() + 10.0;
    let mut y = rect.top() + 8.0;
    painter.text(
        egui::pos2(x, y),
        egui::Align2::LEFT_TOP,
        format!("t = {time_s:.3} s"),
        font.clone(),
        ink,
    );
    y += 18.0;
    for (label, colour) in [
        ("measured force", crate::render::MEASURED_RGBA),
        ("desired force", crate::render::DESIRED_RGBA),
    ] {
        let swatch = egui::Rect::from_min_size(egui::pos2(x, y + 6.0), egui::vec2(22.0, 4.0));
        painter.rect_filled(swatch, 0.0, srgb(colour));
        painter.text(
            egui::pos2(x + 28.0, y),
            egui::Align2::LEFT_TOP,
            label,
            font.clone(),
            ink,
        );
        y += 18.0;
    }
    let scale = format!("arrows: {mm_per_n:.1} mm per N");
    painter.text(egui::pos2(x, y), egui::Align2::LEFT_TOP, scale, font, ink);
}
