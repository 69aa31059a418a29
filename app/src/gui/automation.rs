//! Running the window without a user, for scripts, tests and benchmarks: play at once, exit
//! after a while with a screenshot, time frames, stress the window (resize, minimise). The
//! [`Automator`] is its own struct: the window hands it the session and the frame count each
//! tick, and it knows nothing of the window's panels.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::session::Session;

/// Where `--bench-frames` is: the floor (an empty eframe frame in the same window), the full
/// window (in `--bench-rounds` alternating blocks of each), then two seconds paused with
/// nothing asking for a repaint.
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

/// What `--bench-frames` has measured so far. The floor and the full window alternate in
/// blocks (`--bench-rounds`), so that a machine whose speed drifts (a shared host) slows both
/// alike: each round's ratio compares a full block with the floor block just before it.
#[derive(Clone, Debug, Default)]
pub struct Bench {
    /// The phase now.
    pub phase: BenchPhase,
    /// Frames seen in the current block (the first ones warm up and are not timed).
    warmup: u64,
    /// The round now (0-based).
    round: u32,
    /// The current block's frame times, ms.
    block_ms: Vec<f64>,
    /// Every timed floor and full frame, ms.
    floor_ms: Vec<f64>,
    full_ms: Vec<f64>,
    /// The last floor block's mean, ms.
    floor_block_mean_ms: f64,
    /// Full block mean / the floor block mean before it, one per round.
    round_ratios: Vec<f64>,
    /// CPU time summed over the floor's and the full window's blocks, and the current block's
    /// start.
    cpu: [CpuSum; 2],
    block_cpu_start_s: (f64, f64),
    /// The simulated time and the physics' achieved speed at the end of the last full block.
    full_end: (f64, f64),
}

/// CPU seconds (the UI thread's, the whole process's) over some frames.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct CpuSum {
    ui_s: f64,
    process_s: f64,
    frames: usize,
}

impl CpuSum {
    /// (the UI thread's, every thread's) CPU per frame, ms.
    fn per_frame_ms(self) -> (f64, f64) {
        let f = self.frames.max(1) as f64;
        (1e3 * self.ui_s / f, 1e3 * self.process_s / f)
    }
}

/// Frames of round `round` in a phase of `n` frames split into `rounds` blocks (the remainder
/// goes to the last).
fn block_len(n: usize, rounds: usize, round: usize) -> usize {
    let rounds = rounds.clamp(1, n.max(1));
    n / rounds + if round + 1 == rounds { n % rounds } else { 0 }
}

/// The median of a list, as `export::stats_ms` takes it (the upper of the two middle values
/// for an even count; 0 for an empty list).
fn median(values: &[f64]) -> f64 {
    crate::export::stats_ms(values.to_vec()).1
}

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
    /// In this many alternating blocks of floor and full-window frames (1: all the floor's
    /// frames, then all the full window's).
    pub bench_rounds: u32,
    /// Resize the window to a few pixels and back, then minimise and restore it (window test).
    pub stress_window: bool,
    /// The window's size, pixels (what the stress test restores).
    pub window_size: (u32, u32),
}

/// The automation's state: what it was asked ([`Automation`]) and how far it has got.
#[derive(Debug)]
pub struct Automator {
    /// What to do.
    pub config: Automation,
    started: Instant,
    screenshot_requested: bool,
    screenshot_done: Arc<AtomicBool>,
    /// `--bench-frames`: where it is and what it measured.
    bench: Bench,
    stress_step: u64,
    /// Frame-time statistics printed by `--bench-frames` (mean, median, p95, max ms).
    pub bench_result: Arc<std::sync::Mutex<Option<String>>>,
}

impl Automator {
    /// Starts the clock of `config` now.
    pub fn new(config: Automation) -> Self {
        Self {
            config,
            started: Instant::now(),
            screenshot_requested: false,
            screenshot_done: Arc::new(AtomicBool::new(false)),
            bench: Bench::default(),
            stress_step: 0,
            bench_result: Arc::new(std::sync::Mutex::new(None)),
        }
    }

    /// Whether the window must keep drawing for the automation (a timed exit or a benchmark).
    pub fn wants_frames(&self) -> bool {
        self.config.exit_after.is_some() || (self.config.bench_frames.is_some() && self.timing_frames())
    }

    /// Whether `--bench-frames` is timing the floor now (the window draws an empty frame).
    pub fn timing_floor(&self) -> bool {
        self.config.bench_frames.is_some() && self.bench.phase == BenchPhase::Floor
    }

    fn timing_frames(&self) -> bool {
        matches!(self.bench.phase, BenchPhase::Floor | BenchPhase::Full)
    }

    /// One frame: `frame_ms` since the last, `frames` drawn so far; `before_screenshot` runs
    /// once before the closing screenshot (the window finishes its stability analysis there).
    pub fn tick(
        &mut self,
        ctx: &egui::Context,
        frame_ms: f64,
        frames: u64,
        session: &mut Session,
        before_screenshot: impl FnOnce(),
    ) {
        let a = self.config.clone();
        if let Some(n) = a.bench_frames {
            self.bench(
                ctx,
                frame_ms,
                frames,
                n as usize,
                a.bench_rounds.max(1) as usize,
                session,
            );
        }
        if a.stress_window {
            let t = self.started.elapsed().as_secs_f64();
            let size = |w, h| egui::ViewportCommand::InnerSize(egui::vec2(w, h));
            // One stage every half second, in order and one per frame: a frame slower than half
            // a second (a busy machine) delays a stage but never skips one, so the window is
            // always given its size back after the shrink.
            let due = (t / 0.5) as u64;
            if due > self.stress_step {
                let stage = self.stress_step + 1;
                match stage {
                    2 => ctx.send_viewport_cmd(size(8.0, 8.0)),
                    3 => {
                        let (w, h) = a.window_size;
                        ctx.send_viewport_cmd(size(w as f32, h as f32));
                    }
                    4 => ctx.send_viewport_cmd(egui::ViewportCommand::Minimized(true)),
                    5 => ctx.send_viewport_cmd(egui::ViewportCommand::Minimized(false)),
                    _ => {}
                }
                self.stress_step = stage;
            }
        }
        if let Some(after) = a.exit_after
            && self.started.elapsed() >= after
        {
            match &a.screenshot {
                Some(path) if !self.screenshot_requested => {
                    before_screenshot();
                    request_screenshot(ctx, path.clone(), Some(Arc::clone(&self.screenshot_done)));
                    self.screenshot_requested = true;
                }
                Some(_) if !self.screenshot_done.load(Ordering::SeqCst) => {}
                _ => ctx.send_viewport_cmd(egui::ViewportCommand::Close),
            }
        }
    }

    fn bench(
        &mut self,
        ctx: &egui::Context,
        frame_ms: f64,
        frames_now: u64,
        n: usize,
        rounds: usize,
        session: &mut Session,
    ) {
        let rounds = rounds.clamp(1, n.max(1));
        let b = &mut self.bench;
        match b.phase {
            BenchPhase::Floor | BenchPhase::Full => {
                // The first frames of each block build pipelines, fonts and plot caches, or
                // switch the window's content.
                b.warmup += 1;
                if b.warmup == 5 {
                    b.block_cpu_start_s = (thread_cpu_s(), process_cpu_s());
                }
                if b.warmup > 5 {
                    b.block_ms.push(frame_ms);
                }
                if b.block_ms.len() < block_len(n, rounds, b.round as usize) {
                    return;
                }
                let phase = usize::from(b.phase == BenchPhase::Full);
                let cpu = &mut b.cpu[phase];
                cpu.ui_s += thread_cpu_s() - b.block_cpu_start_s.0;
                cpu.process_s += process_cpu_s() - b.block_cpu_start_s.1;
                cpu.frames += b.block_ms.len();
                let block = std::mem::take(&mut b.block_ms);
                let mean = block.iter().sum::<f64>() / block.len().max(1) as f64;
                b.warmup = 0;
                if b.phase == BenchPhase::Floor {
                    b.floor_block_mean_ms = mean;
                    b.floor_ms.extend(block);
                    b.phase = BenchPhase::Full;
                    session.playing = true;
                    return;
                }
                b.full_ms.extend(block);
                b.round_ratios.push(mean / b.floor_block_mean_ms.max(1e-9));
                b.full_end = (session.main.sim.time_s(), session.achieved_speed);
                session.playing = false;
                b.round += 1;
                if (b.round as usize) < rounds {
                    b.phase = BenchPhase::Floor;
                    return;
                }
                b.phase = BenchPhase::Idle {
                    since: std::time::Instant::now(),
                    frames: frames_now,
                    cpu_s: process_cpu_s(),
                };
                ctx.request_repaint_after(std::time::Duration::from_secs(2));
            }
            BenchPhase::Idle { since, frames, cpu_s } => {
                if since.elapsed() < std::time::Duration::from_secs(2) {
                    ctx.request_repaint_after(std::time::Duration::from_secs(2).saturating_sub(since.elapsed()));
                    return;
                }
                let idle = (frames_now - frames, 1e3 * (process_cpu_s() - cpu_s));
                let text = b.report(n, rounds, session.main.sim.data.trace.rows.len(), idle);
                if let Ok(mut slot) = self.bench_result.lock() {
                    *slot = Some(text);
                }
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }
}

impl Bench {
    /// What `--bench-frames` prints: `idle` is (frames drawn, CPU ms) while paused.
    fn report(&self, n: usize, rounds: usize, rows: usize, idle: (u64, f64)) -> String {
        let floor = crate::export::stats_ms(self.floor_ms.clone());
        let full = crate::export::stats_ms(self.full_ms.clone());
        let (history_s, speed) = self.full_end;
        let (floor_ui, floor_all) = self.cpu[0].per_frame_ms();
        let (full_ui, full_all) = self.cpu[1].per_frame_ms();
        let mut text = format!(
            "gui bench: {n} frames each, in {rounds} round(s)\n  floor (an empty eframe frame, same window and backend): mean {:.2} ms, median {:.2} ms, p95 {:.2} ms\n  full window, {history_s:.1} s of history ({rows} rows) plotted, playing (physics at {speed:.2}x): mean {:.2} ms ({:.0} fps), median {:.2} ms, p95 {:.2} ms, max {:.2} ms\n  ratio full / floor: {:.2} (mean), {:.2} (median)",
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
        );
        if rounds > 1 {
            let each: Vec<String> = self.round_ratios.iter().map(|r| format!("{r:.2}")).collect();
            text.push_str(&format!(
                "\n  ratio by round (a full block's mean / the floor block's before it): {}; median {:.2}",
                each.join(", "),
                median(&self.round_ratios)
            ));
        }
        text.push_str(&format!(
            "\n  paused: {} frame(s) drawn and {:.0} ms of CPU (every thread) in 2 s\n  CPU per frame, the UI thread / every thread: floor {floor_ui:.2} / {floor_all:.2} ms, full window {full_ui:.2} / {full_all:.2} ms",
            idle.0, idle.1
        ));
        text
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_frames_once() {
        for (n, rounds) in [(200, 1), (200, 5), (203, 5), (3, 5), (1, 1)] {
            let total: usize = (0..rounds.min(n)).map(|r| block_len(n, rounds, r)).sum();
            assert_eq!(total, n, "n {n}, rounds {rounds}");
        }
        assert_eq!(block_len(203, 5, 4), 43);
    }

    #[test]
    fn the_report_gives_each_rounds_ratio_and_their_median() {
        let bench = Bench {
            floor_ms: vec![10.0, 20.0],
            full_ms: vec![15.0, 26.0],
            round_ratios: vec![1.5, 1.3, 1.4],
            full_end: (72.0, 1.0),
            ..Bench::default()
        };
        let text = bench.report(2, 3, 1000, (3, 300.0));
        assert!(text.contains("in 3 round(s)"), "{text}");
        assert!(text.contains("ratio full / floor: 1.37 (mean)"), "{text}");
        assert!(text.contains("1.50, 1.30, 1.40; median 1.40"), "{text}");
        let one = bench.report(2, 1, 1000, (3, 300.0));
        assert!(!one.contains("by round"), "{one}");
    }
}
