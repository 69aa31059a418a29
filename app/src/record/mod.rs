//! Rerun recordings of a run (`forcelab run --rrd FILE`): the arm from its URDF visuals with
//! per-link transforms at a visual rate, the surface mesh, the tip's path, the contact point,
//! measured and desired force arrows, and the trace as time series on the `sim_time` timeline,
//! with a blueprint laying out the 3-D view and the plots. The scenario text, seed and
//! controller are stored in the recording.
//!
//! Everything Rerun does happens on one recording thread of ours (plus Rerun's own batcher and
//! encoder threads): opening the stream, the blueprint and the static scene while the simulation
//! starts, the series in a few blocks while it runs (see [`block_schedule`]), the per-frame data
//! with the last block before the end. The simulation's thread only copies rows and poses. What
//! is left after the run is a remainder of rows and frames and the file's footer, which the
//! recording thread writes while the runner writes the CSV and the plot ([`Recorder::close`]);
//! BENCHMARKS.md, "Rerun recording overhead", has what this costs.
//!
//! The file is closed properly whatever happens: [`Recorder::finish`] (or `close` and
//! [`Closing::wait`]) writes everything and the footer; dropping a recorder or a `Closing`
//! instead (a panic unwinding, an early return on an error) still flushes what was sent and
//! closes the file. The runner closes the recording after a simulation error or Ctrl-C too (see
//! `run_cmd`).

pub mod as_log;
pub mod comparison;
mod content;
mod rrd_file;

use self::content::{blueprint, log_static_scene, send_frames, send_gains, send_rows};

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;
use sim_core::sim::{SimModel, Simulation};
use sim_core::spatial::Iso;
use sim_core::trace::TraceRow;

pub use self::rrd_file::{RrdCompression, RrdFile};

/// Entity of the offscreen-rendered frames.
pub const RENDER_ENTITY: &str = "render/frame";

/// Force arrows: metres of arrow per newton (the renderer's scale).
pub const ARROW_M_PER_N: f64 = crate::render::ARROW_M_PER_N as f64;

/// Entity path of a body.
fn body_path(sim: &Simulation, body: Option<usize>) -> String {
    match body {
        Some(b) => format!("world/arm/{}", sim.model.plant.model.body_names[b]),
        None => "world/arm/base".to_string(),
    }
}

/// What the recording thread needs to log the static scene and the blueprint (owned: it is
/// moved to that thread).
struct Setup {
    scenario_text: String,
    run_info: String,
    /// The model: the recording thread takes its plain scene ([`SimModel::scene_static`]: the
    /// visuals and the surface mesh) there, off the simulation's thread.
    model: Arc<SimModel>,
    /// Entity path of the fixed base.
    base_path: String,
    /// Entity path per moving body.
    body_paths: Vec<String>,
    dof: usize,
    tde: bool,
    frames: bool,
    gain_names: Vec<String>,
}

impl Setup {
    fn of(sim: &Simulation, frames: bool) -> Self {
        let s = &sim.model.loaded.scenario;
        Self {
            scenario_text: sim.model.loaded.text.clone(),
            run_info: format!(
                "scenario: {}\nfile: {}\nseed: {}\ncontroller: {}\n",
                s.name,
                sim.model.loaded.source_name,
                s.seed,
                serde_json::to_string(&s.controller).unwrap_or_default()
            ),
            model: Arc::clone(&sim.model),
            base_path: body_path(sim, None),
            body_paths: (0..sim.model.plant.model.body_count())
                .map(|b| body_path(sim, Some(b)))
                .collect(),
            dof: sim.data.trace.dof,
            tde: matches!(
                sim.params.control.inner_loop,
                sim_core::control::InnerLoop::Tde { .. } | sim_core::control::InnerLoop::NominalTde
            ),
            frames,
            gain_names: gains(sim).into_iter().map(|(name, _)| name).collect(),
        }
    }
}

/// The controller's gains as they are now, named.
fn gains(sim: &Simulation) -> Vec<(String, f64)> {
    let g = &sim.params.control.gains;
    let mut gains = Vec::new();
    for (axis, gains_of_axis) in [("force", &g.force), ("lateral", &g.lateral), ("path", &g.path)] {
        for (name, v) in [("m", gains_of_axis.m), ("b", gains_of_axis.b), ("k", gains_of_axis.k)] {
            gains.push((format!("{axis}_{name}"), v));
        }
    }
    gains
}

fn f32s(v: glam::DVec3) -> [f32; 3] {
    // Display data: f32 is what the viewer takes.
    v.as_vec3().to_array()
}

fn colour(rgba: [f32; 4]) -> rerun::Color {
    let c = rgba.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8);
    rerun::Color::from_unmultiplied_rgba(c[0], c[1], c[2], c[3])
}

/// The contact point and the measured and desired force arrows of one frame, world frame.
type ContactFrame = ([f32; 3], [f32; 3], [f32; 3]);

/// At most this many trace rows per block handed over while the run goes on: each block is
/// encoded by Rerun's threads while the simulation computes. Each block costs a chunk per plot,
/// and the cost is mostly per chunk, not per row (BENCHMARKS.md).
pub const SERIES_BLOCK_ROWS_MAX: usize = 2000;

/// Rows left for the end of a run: the last block before it is handed over this many rows early,
/// with the frames so far, so that its encoding is done by the time the run ends and only a small
/// remainder (and the file's footer) is left to write after it.
pub const SERIES_FINAL_ROWS: usize = 500;

/// When the blocks of a run expected to record `expected_rows` trace rows are handed over: blocks
/// of `.0` rows, the last one when `.1` rows are there. `None`: everything at the end (a short run).
pub fn block_schedule(expected_rows: usize) -> Option<(usize, usize)> {
    if expected_rows <= 2 * SERIES_FINAL_ROWS {
        return None;
    }
    let last = expected_rows - SERIES_FINAL_ROWS;
    let blocks = last.div_ceil(SERIES_BLOCK_ROWS_MAX);
    Some((last.div_ceil(blocks), last))
}

/// The trace rows `sim` will have when it finishes: those there now and one per step left.
fn expected_rows(sim: &Simulation) -> usize {
    let steps_left = sim.control_steps_total().saturating_sub(sim.control_steps_done());
    sim.data.trace.rows.len() + usize::try_from(steps_left).unwrap_or(usize::MAX)
}

/// The per-frame data kept during a run, sent with the last block and at the end.
#[derive(Default)]
struct FrameLog {
    times: Vec<f64>,
    /// Per body: world_from_body per frame.
    body_poses: Vec<Vec<Iso>>,
    tip_path: Vec<[f32; 3]>,
    /// Per frame: the contact, when touching.
    contacts: Vec<Option<ContactFrame>>,
}

impl FrameLog {
    /// An empty log for an arm of `bodies` moving bodies.
    fn for_bodies(bodies: usize) -> Self {
        Self {
            body_poses: vec![Vec::new(); bodies],
            ..Self::default()
        }
    }
}

/// The end of a run: the frames not sent yet, the gains and the trace's first and last times.
struct Final {
    frames: FrameLog,
    gains: Vec<f64>,
    ends_s: [f64; 2],
}

/// Work for the recording thread.
enum Job {
    /// Rows and their joint values (`4 dof` per row, as [`sim_core::trace::Trace`] keeps them).
    Rows(Vec<TraceRow>, Vec<f64>),
    Frames(FrameLog),
    Image {
        time_s: f64,
        png: Vec<u8>,
    },
    Finish(Box<Final>),
}

/// A recording in progress. The simulation's thread keeps per-frame data in memory and hands
/// trace rows over in blocks; the recording thread does the rest.
pub struct Recorder {
    visual_period_s: f64,
    next_visual_s: f64,
    frames: FrameLog,
    /// Trace rows already handed over.
    rows_sent: usize,
    /// See [`block_schedule`]: the block size and when the last block goes.
    schedule: Option<(usize, usize)>,
    /// Hand the rows over once there are this many (`usize::MAX`: at the end).
    next_block_at: usize,
    /// The recording thread; dropping the recorder (a panic unwinding, an early return) waits
    /// for it to close the file with what was sent.
    thread: Closing,
}

struct Worker {
    jobs: std::sync::mpsc::Sender<Job>,
    /// The thread's result, sent as soon as the file is closed.
    done: std::sync::mpsc::Receiver<anyhow::Result<()>>,
    handle: std::thread::JoinHandle<()>,
}

impl Worker {
    /// Waits until every job sent is done and the file is closed; returns the thread's result.
    /// The thread may still be shutting Rerun's stream down (its threads joined; nothing left to
    /// write), which nobody needs to wait for.
    fn finish(self) -> anyhow::Result<()> {
        drop(self.jobs);
        match self.done.recv() {
            Ok(result) => result,
            // It ended without a result: it panicked.
            Err(_) => match self.handle.join() {
                Err(_) => Err(anyhow::anyhow!("the recording thread panicked")),
                Ok(()) => Err(anyhow::anyhow!("the recording thread stopped without a result")),
            },
        }
    }
}

impl Recorder {
    /// Creates `path` (an error now if it cannot be written) and starts the recording thread,
    /// which logs the layout, the scenario, the arm's visuals and the surface while the run
    /// starts. With `frames`, the layout also shows the offscreen-rendered frames (see
    /// [`Self::log_image`]).
    pub fn create(
        path: &Path,
        compression: RrdCompression,
        sim: &Simulation,
        visual_rate_hz: f64,
        frames: bool,
    ) -> anyhow::Result<Self> {
        // Fail now if the file cannot be written. The recording thread truncates and writes it:
        // truncating a recording left by an earlier run takes about a millisecond, which the
        // simulation need not wait for.
        std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .with_context(|| format!("cannot create the recording {}", path.display()))?;
        let setup = Setup::of(sim, frames);
        let schedule = block_schedule(expected_rows(sim));
        let (jobs, received) = std::sync::mpsc::channel::<Job>();
        let (report, done) = std::sync::mpsc::channel();
        let path = path.to_path_buf();
        let handle = std::thread::Builder::new()
            .name("forcelab-recording".into())
            .spawn(move || {
                let (result, stream) = match record(&setup, &path, compression, &received) {
                    Ok(stream) => (Ok(()), Some(stream)),
                    Err(e) => (Err(e), None),
                };
                // The recorder waits for this (in `finish` or its drop); a failed send means it is gone.
                let _ = report.send(result);
                drop(stream);
            })
            .context("cannot start the recording thread")?;
        Ok(Self {
            visual_period_s: 1.0 / visual_rate_hz,
            next_visual_s: 0.0,
            frames: FrameLog::for_bodies(sim.model.plant.model.body_count()),
            rows_sent: 0,
            schedule,
            next_block_at: schedule.map_or(usize::MAX, |(block, last)| block.min(last)),
            thread: Closing {
                worker: Some(Worker { jobs, done, handle }),
            },
        })
    }

    /// Hands a job to the recording thread; if that thread has stopped, returns its error, once:
    /// later calls (e.g. `finish` after the run loop stopped on that error) do nothing, so the
    /// error is reported by whoever got it first.
    fn send(&mut self, job: Job) -> anyhow::Result<()> {
        let Some(worker) = self.thread.worker.as_ref() else {
            return Ok(());
        };
        if worker.jobs.send(job).is_ok() {
            return Ok(());
        }
        match self.thread.worker.take().map(Worker::finish) {
            Some(Err(e)) => Err(e),
            _ => Err(anyhow::anyhow!("the recording thread stopped")),
        }
    }

    /// Keeps the arm's pose, the tip and the contact if a visual frame is due at the current
    /// time (cheap: no logging happens here).
    pub fn frame(&mut self, sim: &Simulation) {
        let t = sim.data.state.time_s;
        if t + 1e-12 < self.next_visual_s {
            return;
        }
        self.next_visual_s += self.visual_period_s;
        self.push_frame(&sim.scene_frame());
    }

    /// Keeps one frame (the GUI's export feeds its history through this).
    pub fn push_frame(&mut self, f: &sim_core::scene::SceneFrame) {
        let log = &mut self.frames;
        log.times.push(f.time_s);
        for (poses, pose) in log.body_poses.iter_mut().zip(&f.world_from_body) {
            poses.push(*pose);
        }
        log.tip_path.push(f32s(f.tip_world_m));
        log.contacts.push(f.contact.map(|c| {
            (
                f32s(c.point_world_m),
                f32s(c.force_measured_world_n * ARROW_M_PER_N),
                f32s(c.force_desired_world_n * ARROW_M_PER_N),
            )
        }));
    }

    /// Hands the trace rows over if a block is due (cheap otherwise); the frames so far go with
    /// the last block before the end (see [`block_schedule`]).
    pub fn stream_series(&mut self, sim: &Simulation) -> anyhow::Result<()> {
        let rows = &sim.data.trace.rows;
        if rows.len() < self.next_block_at {
            return Ok(());
        }
        self.queue_rows(&sim.data.trace)?;
        self.next_block_at = match self.schedule {
            Some((block, last)) if rows.len() < last => (rows.len() + block).min(last),
            _ => {
                let empty = FrameLog::for_bodies(self.frames.body_poses.len());
                let frames = std::mem::replace(&mut self.frames, empty);
                self.send(Job::Frames(frames))?;
                usize::MAX
            }
        };
        Ok(())
    }

    /// Hands the rows not sent yet to the recording thread.
    fn queue_rows(&mut self, trace: &sim_core::trace::Trace) -> anyhow::Result<()> {
        let rows = &trace.rows;
        let block = rows.get(self.rows_sent..).unwrap_or_default();
        if block.is_empty() {
            return Ok(());
        }
        let per_row = 4 * trace.dof;
        let joints = trace.joint_values.get(per_row * self.rows_sent..).unwrap_or_default();
        self.send(Job::Rows(block.to_vec(), joints.to_vec()))?;
        self.rows_sent = rows.len();
        Ok(())
    }

    /// Logs one offscreen-rendered frame (PNG bytes) at sim time `time_s`.
    pub fn log_image(&mut self, time_s: f64, png: Vec<u8>) -> anyhow::Result<()> {
        self.send(Job::Image { time_s, png })
    }

    /// Sends the rest of the trace and the frames, and waits until the file is complete and
    /// closed.
    pub fn finish(self, sim: &Simulation) -> anyhow::Result<()> {
        self.close(sim)?.wait()
    }

    /// Sends the rest of the trace and the frames and lets the recording thread write them and
    /// close the file while the caller does something else (the CSV, the plot); the returned
    /// [`Closing`] waits for it.
    pub fn close(mut self, sim: &Simulation) -> anyhow::Result<Closing> {
        let rows = &sim.data.trace.rows;
        self.queue_rows(&sim.data.trace)?;
        // The gains as they are now (a headless run keeps them constant; the GUI's export
        // writes the values at export time).
        let gains = gains(sim).into_iter().map(|(_, v)| v).collect();
        let ends_s = [
            rows.first().map_or(0.0, |r| r.time_s),
            rows.last().map_or(0.0, |r| r.time_s),
        ];
        let frames = std::mem::take(&mut self.frames);
        self.send(Job::Finish(Box::new(Final { frames, gains, ends_s })))?;
        Ok(Closing {
            worker: self.thread.worker.take(),
        })
    }
}

/// The recording thread, being given the rest of the recording (see [`Recorder::close`]).
/// Dropping it waits for the file to be closed, as [`Self::wait`] does.
pub struct Closing {
    /// `None` once waited for, handed on, or if the thread had stopped (its error already
    /// reported).
    worker: Option<Worker>,
}

impl Closing {
    /// Waits until the file is complete and closed; returns the recording thread's result.
    pub fn wait(mut self) -> anyhow::Result<()> {
        self.worker.take().map_or(Ok(()), Worker::finish)
    }
}

impl Drop for Closing {
    fn drop(&mut self) {
        // Not waited for (a panic unwinding, an early return on an error, e.g. writing the CSV):
        // the thread writes what it was sent and closes the file before this returns. Its errors
        // cannot be reported any more.
        if let Some(worker) = self.worker.take() {
            let _ = worker.finish();
        }
    }
}

/// The recording thread: creates the file, opens the stream, logs the static scene, then does
/// the jobs. Without a `Finish` job (the recorder was dropped) it still flushes and closes the
/// file. Returns the stream, to be dropped once the result is reported.
fn record(
    setup: &Setup,
    path: &Path,
    compression: RrdCompression,
    jobs: &std::sync::mpsc::Receiver<Job>,
) -> anyhow::Result<rerun::RecordingStream> {
    lower_priority();
    let file = RrdFile::create(path, compression)?;
    let rec = rerun::RecordingStreamBuilder::new("forcelab")
        .with_blueprint(blueprint(setup))
        .set_sinks(vec![file.sink()])
        .with_context(|| format!("cannot start the Rerun stream for {}", path.display()))?;
    log_static_scene(&rec, setup)?;
    // Let Rerun's threads encode the static scene now, not at the end.
    rec.flush_async()
        .with_context(|| format!("cannot write the recording {}", path.display()))?;
    // The tip's whole path, logged at the end as one line.
    let mut tip_path = Vec::new();
    for job in jobs {
        match job {
            Job::Rows(rows, joints) => send_rows(&rec, &rows, &joints, setup.dof)?,
            Job::Frames(frames) => send_frames(&rec, setup, &frames, &mut tip_path)?,
            Job::Image { time_s, png } => {
                rec.set_duration_secs("sim_time", time_s);
                rec.log(
                    RENDER_ENTITY,
                    &rerun::EncodedImage::from_file_contents(png).with_media_type(rerun::MediaType::PNG),
                )?;
                rec.reset_time();
            }
            Job::Finish(end) => {
                send_frames(&rec, setup, &end.frames, &mut tip_path)?;
                send_gains(&rec, &end.gains, end.ends_s)?;
                break;
            }
        }
    }
    if !tip_path.is_empty() {
        rec.log_static(
            "world/tip_path",
            &rerun::LineStrips3D::new([tip_path]).with_colors([rerun::Color::from_rgb(31, 119, 180)]),
        )?;
    }
    rec.flush_blocking()
        .with_context(|| format!("cannot write the recording {}", path.display()))?;
    // Every message is in the file now; the footer and the end-of-stream marker go last.
    file.close()?;
    Ok(rec)
}

/// Gives the calling thread, and the threads it starts from now on (Rerun's batcher and
/// encoder), the lowest-but-one scheduling priority: the recording then runs on the CPU time the
/// simulation leaves, instead of taking turns with it when the cores are busy. Linux only (its
/// nice value is per thread and inherited by new threads); best effort.
fn lower_priority() {
    #[cfg(target_os = "linux")]
    {
        // `None`: the calling thread. Failing leaves the normal priority, which only costs time.
        let _ = rustix::process::setpriority_process(None, 10);
    }
}

#[cfg(test)]
mod tests;
