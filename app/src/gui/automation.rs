//! Running the window without a user, for scripts, tests and benchmarks: play at once, exit
//! after a while with a screenshot, time frames, stress the window (resize, minimise).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use super::app::ForceLabApp;
use super::session::Session;

/// Where `--bench-frames` is: the floor (an empty eframe frame in the same window), the full
/// window, then two seconds paused with nothing asking for a repaint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum BenchPhase {
    /// Timing empty frames.
    #[default]
    Floor,
    /// Timing the full window.
    Full,
    /// Paused: counting the frames and the CPU time that nothing should cost.
    Idle {
        /// When the idle time began.
        since: std::time::Instant,
        /// The frame count then.
        frames: u64,
        /// The process's CPU seconds then.
        cpu_s: f64,
    },
}

/// Frame-time statistics (mean, median, p95, max ms), as `export::stats_ms` gives them.
pub type FrameStats = (f64, f64, f64, f64);

/// This process's CPU time (user + system, every thread), s; 0 where /proc is not there.
fn process_cpu_s() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // The fields after the command name (in parentheses, which may hold spaces).
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime are fields 14 and 15 of the line (11 and 12 after the name), in clock
    // ticks of 100 Hz on Linux.
    (ticks(11) + ticks(12)) / 100.0
}

/// This thread's CPU time, s (/proc/thread-self/schedstat: nanoseconds on a CPU); 0 where
/// /proc is not there.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(0.0, |ns| ns * 1e-9)
}

/// CPU time over a phase of `--bench-frames`: (the UI thread's, the whole process's) at its
/// start, then per frame, ms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseCpu {
    start_s: (f64, f64),
    /// The UI thread's CPU per frame (input, layout, tessellation, the draw calls), ms.
    pub ui_ms_per_frame: f64,
    /// Every thread's (the software rasterizer's threads and the physics included), ms.
    pub process_ms_per_frame: f64,
}

impl PhaseCpu {
    fn start() -> Self {
        Self {
            start_s: (thread_cpu_s(), process_cpu_s()),
            ..Self::default()
        }
    }

    fn finish(self, frames: usize) -> Self {
        let per_frame = |now: f64, then: f64| 1e3 * (now - then) / frames.max(1) as f64;
        Self {
            ui_ms_per_frame: per_frame(thread_cpu_s(), self.start_s.0),
            process_ms_per_frame: per_frame(process_cpu_s(), self.start_s.1),
            ..self
        }
    }
}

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
    pub(super) fn automate(&mut self, ctx: &egui::Context, frame_ms: f64, session: &mut Session) {
        let a = self.automation.clone();
        if let Some(n) = a.bench_frames {
            self.bench(ctx, frame_ms, n, session);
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

impl ForceLabApp {
    fn bench(&mut self, ctx: &egui::Context, frame_ms: f64, n: u32, session: &mut Session) {
        let n = n as usize;
        match self.bench_phase {
            BenchPhase::Floor | BenchPhase::Full => {
                // The first frames of each phase build pipelines, fonts and plot caches.
                self.bench_warmup += 1;
                if self.bench_warmup == 5 {
                    self.bench_cpu.push(PhaseCpu::start());
                }
                if self.bench_warmup > 5 {
                    self.frame_times_ms.push(frame_ms);
                }
                if self.frame_times_ms.len() < n {
                    return;
                }
                if let Some(cpu) = self.bench_cpu.last_mut() {
                    *cpu = cpu.finish(n);
                }
                let stats = crate::export::stats_ms(std::mem::take(&mut self.frame_times_ms));
                self.bench_warmup = 0;
                if self.bench_phase == BenchPhase::Floor {
                    self.bench_floor = Some(stats);
                    self.bench_phase = BenchPhase::Full;
                    session.playing = true;
                } else {
                    self.bench_full = Some((stats, session.main.sim.time_s(), session.achieved_speed));
                    session.playing = false;
                    self.bench_phase = BenchPhase::Idle {
                        since: std::time::Instant::now(),
                        frames: self.frames,
                        cpu_s: process_cpu_s(),
                    };
                    ctx.request_repaint_after(std::time::Duration::from_secs(2));
                }
            }
            BenchPhase::Idle { since, frames, cpu_s } => {
                if since.elapsed() < std::time::Duration::from_secs(2) {
                    ctx.request_repaint_after(std::time::Duration::from_secs(2).saturating_sub(since.elapsed()));
                    return;
                }
                let idle_frames = self.frames - frames;
                let idle_cpu_ms = 1e3 * (process_cpu_s() - cpu_s);
                let (Some(floor), Some((full, history_s, speed))) = (self.bench_floor, self.bench_full) else {
                    return;
                };
                let rows = session.main.sim.data.trace.rows.len();
                let cpu = |i: usize| self.bench_cpu.get(i).copied().unwrap_or_default();
                let (cpu_floor, cpu_full) = (cpu(0), cpu(1));
                let text = format!(
                    "gui bench: {n} frames each\n  floor (an empty eframe frame, same window and backend): mean {:.2} ms, median {:.2} ms, p95 {:.2} ms\n  full window, {history_s:.1} s of history ({rows} rows) plotted, playing (physics at {speed:.2}x): mean {:.2} ms ({:.0} fps), median {:.2} ms, p95 {:.2} ms, max {:.2} ms\n  ratio full / floor: {:.2} (mean), {:.2} (median)\n  paused: {idle_frames} frame(s) drawn and {idle_cpu_ms:.0} ms of CPU (every thread) in 2 s\n  CPU per frame, the UI thread / every thread: floor {:.2} / {:.2} ms, full window {:.2} / {:.2} ms",
                    floor.0,
                    floor.1,
                    floor.2,
                    full.0,
                    1000.0 / full.0.max(1e-9),
                    full.1,
                    full.2,
                    full.3,
                    full.0 / floor.0.max(1e-9),
                    full.1 / floor.1.max(1e-9),
                    cpu_floor.ui_ms_per_frame,
                    cpu_floor.process_ms_per_frame,
                    cpu_full.ui_ms_per_frame,
                    cpu_full.process_ms_per_frame,
                );
                if let Ok(mut slot) = self.bench_result.lock() {
                    *slot = Some(text);
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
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
