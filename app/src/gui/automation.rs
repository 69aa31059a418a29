//! Running the window without a user, for scripts, tests and benchmarks: play at once, exit
//! after a while with a screenshot, time frames, stress the window (resize, minimise).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use super::app::ForceLabApp;

/// What to do without a user: exit after a while, take a screenshot, time frames.
#[derive(Clone, Debug, Default)]
pub struct Automation {
    /// Start playing at once.
    pub play: bool,
    /// Close the window after this long (wall time).
    pub exit_after: Option<Duration>,
    /// Save a screenshot of the window to this file just before closing.
    pub screenshot: Option<PathBuf>,
    /// Time this many frames, print the statistics, close.
    pub bench_frames: Option<u32>,
    /// Resize the window to a few pixels and back, then minimise and restore it (window test).
    pub stress_window: bool,
    /// The window's size, pixels (what the stress test restores).
    pub window_size: (u32, u32),
}

impl ForceLabApp {
    pub(super) fn automate(&mut self, ctx: &egui::Context, frame_ms: f64) {
        let a = self.automation.clone();
        if let Some(n) = a.bench_frames {
            // The first frames build pipelines and fonts: not counted.
            if self.frames > 5 {
                self.frame_times_ms.push(frame_ms);
            }
            if self.frame_times_ms.len() >= n as usize {
                let (mean, median, p95, max) = crate::export::stats_ms(std::mem::take(&mut self.frame_times_ms));
                let rows = self.session.main.sim.data.trace.rows.len();
                let text = format!(
                    "gui bench: {n} frames, {:.1} s of history ({rows} rows) plotted: mean {mean:.2} ms ({:.0} fps), median {median:.2} ms, p95 {p95:.2} ms, max {max:.2} ms per frame",
                    self.session.main.sim.data.state.time_s,
                    1000.0 / mean.max(1e-9)
                );
                if let Ok(mut slot) = self.bench_result.lock() {
                    *slot = Some(text);
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
        if a.stress_window {
            let t = self.started.elapsed().as_secs_f64();
            let size = |w, h| egui::ViewportCommand::InnerSize(egui::vec2(w, h));
            let step = (t / 0.5) as u32;
            if u64::from(step) != self.stress_step {
                match step {
                    2 => ctx.send_viewport_cmd(size(8.0, 8.0)),
                    3 => {
                        let (w, h) = a.window_size;
                        ctx.send_viewport_cmd(size(w as f32, h as f32));
                    }
                    4 => ctx.send_viewport_cmd(egui::ViewportCommand::Minimized(true)),
                    5 => ctx.send_viewport_cmd(egui::ViewportCommand::Minimized(false)),
                    _ => {}
                }
                self.stress_step = u64::from(step);
            }
        }
        if let Some(after) = a.exit_after
            && self.started.elapsed() >= after
        {
            match &a.screenshot {
                Some(path) if !self.screenshot_requested => {
                    self.stability.wait();
                    request_screenshot(ctx, path.clone(), Some(Arc::clone(&self.screenshot_done)));
                    self.screenshot_requested = true;
                }
                Some(_) if !self.screenshot_done.load(std::sync::atomic::Ordering::SeqCst) => {}
                _ => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            }
        }
    }
}

/// Asks for a screenshot of the window; the callback writes the PNG and sets `done`.
pub(super) fn request_screenshot(ctx: &egui::Context, path: PathBuf, done: Option<Arc<std::sync::atomic::AtomicBool>>) {
    ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(
        move |image: Arc<egui::ColorImage>| {
            let [w, h] = image.size;
            let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
            let saved = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
                .ok_or_else(|| anyhow::anyhow!("screenshot has the wrong size"))
                .and_then(|img| crate::export::save_png(&img, &path));
            match saved {
                Ok(()) => eprintln!("screenshot: wrote {} ({w}x{h})", path.display()),
                Err(e) => eprintln!("error: screenshot: {e:#}"),
            }
            if let Some(d) = done {
                d.store(true, std::sync::atomic::Ordering::SeqCst);
            }
        },
    )));
}
