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

mod rrd_file;

use std::path::Path;

use anyhow::Context;
use rerun::blueprint::{Blueprint, ContainerLike, Horizontal, Spatial3DView, TimeSeriesView, Vertical};
use sim_core::description::Shape;
use sim_core::sim::Simulation;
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
    /// Per visual: the body it moves with, its pose in that body, shape, RGBA.
    visuals: Vec<(Option<usize>, Iso, Shape, [f32; 4])>,
    /// Entity path of the fixed base.
    base_path: String,
    surface: sim_core::contact::Surface,
    /// Entity path per moving body.
    body_paths: Vec<String>,
    dof: usize,
    tde: bool,
    frames: bool,
    tool_radius_m: f64,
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
            visuals: sim
                .model
                .plant
                .model
                .visuals
                .iter()
                .map(|v| (v.body, v.body_from_visual, v.visual.shape.clone(), v.visual.rgba))
                .collect(),
            base_path: body_path(sim, None),
            surface: sim.model.environment.surface.clone(),
            body_paths: (0..sim.model.plant.model.dof())
                .map(|b| body_path(sim, Some(b)))
                .collect(),
            dof: sim.data.trace.dof,
            tde: matches!(sim.params.control.inner_loop, sim_core::control::InnerLoop::Tde { .. }),
            frames,
            tool_radius_m: sim.model.environment.tool_radius_m,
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

/// One plot's time series: its entity, the names of its scalars (given the arm's DOF), and how a
/// trace row fills them.
struct Series {
    path: &'static str,
    names: fn(usize) -> Vec<String>,
    fill: fn(&TraceRow, usize, &mut Vec<f64>),
}

fn names(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// One entity per plot with one scalar per signal in each row: one time column per plot instead
/// of one per signal (the encoding cost is per chunk and per column).
const SERIES: [Series; 6] = [
    Series {
        path: "plots/force",
        names: |_| names(&["desired", "measured", "true"]),
        fill: |r, _, v| v.extend([r.force_desired_n, r.force_n, r.force_true_n]),
    },
    Series {
        path: "plots/force_error",
        names: |_| names(&["error", "integral_term"]),
        fill: |r, _, v| v.extend([r.force_desired_n - r.force_n, r.integral_n]),
    },
    Series {
        path: "plots/position",
        names: |_| names(&["tip", "real_wall", "estimated_wall"]),
        fill: |r, _, v| v.extend([r.tip_force_axis_m, r.wall_depth_m, r.wall_estimate_m]),
    },
    Series {
        path: "plots/contact",
        names: |_| names(&["in_contact", "stiffness_n_per_m"]),
        fill: |r, _, v| v.extend([f64::from(u8::from(r.in_contact)), r.stiffness_n_per_m]),
    },
    Series {
        path: "plots/torque",
        names: |dof| (0..dof).map(|j| format!("joint{j}")).collect(),
        fill: |r, dof, v| v.extend_from_slice(&r.tau_n_m[..dof]),
    },
    Series {
        path: "plots/tde",
        names: |dof| {
            (0..dof)
                .map(|j| format!("w_hat_{j}"))
                .chain((0..dof).map(|j| format!("w_true_{j}")))
                .collect()
        },
        fill: |r, dof, v| {
            v.extend_from_slice(&r.w_hat_n_m[..dof]);
            v.extend_from_slice(&r.w_true_n_m[..dof]);
        },
    },
];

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
    Rows(Vec<TraceRow>),
    Frames(FrameLog),
    Image { time_s: f64, png: Vec<u8> },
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
            frames: FrameLog::for_bodies(sim.model.plant.model.dof()),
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
        self.queue_rows(rows)?;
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
    fn queue_rows(&mut self, rows: &[TraceRow]) -> anyhow::Result<()> {
        let block = rows.get(self.rows_sent..).unwrap_or_default();
        if block.is_empty() {
            return Ok(());
        }
        self.send(Job::Rows(block.to_vec()))?;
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
        self.queue_rows(rows)?;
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
            Job::Rows(rows) => send_rows(&rec, &rows, setup.dof)?,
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

/// The layout: the 3-D view (and the rendered frames) on the left, one plot per series group on
/// the right.
fn blueprint(setup: &Setup) -> Blueprint {
    let mut plots: Vec<ContainerLike> = vec![
        TimeSeriesView::new("contact force (N)")
            .with_origin("plots/force")
            .into(),
        TimeSeriesView::new("force error f_d - f (N)")
            .with_origin("plots/force_error")
            .into(),
        TimeSeriesView::new("along the force axis (m)")
            .with_origin("plots/position")
            .into(),
        TimeSeriesView::new("joint torques (N m)")
            .with_origin("plots/torque")
            .into(),
    ];
    if setup.tde {
        plots.push(
            TimeSeriesView::new("TDE estimate vs true w (N m)")
                .with_origin("plots/tde")
                .into(),
        );
    }
    // The side panels start collapsed: the 3-D view fills the left half, the plots the right.
    let collapsed = rerun::blueprint::components::PanelState::Collapsed;
    let scene_views: ContainerLike = if setup.frames {
        Vertical::new([
            Spatial3DView::new("arm and surface").with_origin("world").into(),
            rerun::blueprint::Spatial2DView::new("rendered frames")
                .with_origin(RENDER_ENTITY)
                .into(),
        ])
        .into()
    } else {
        Spatial3DView::new("arm and surface").with_origin("world").into()
    };
    Blueprint::new(Horizontal::new([scene_views, Vertical::new(plots).into()]))
        .with_blueprint_panel(rerun::blueprint::BlueprintPanel::from_state(collapsed))
        .with_selection_panel(rerun::blueprint::SelectionPanel::from_state(collapsed))
        .with_time_panel(
            rerun::blueprint::TimePanel::new()
                .with_state(collapsed)
                .with_timeline("sim_time"),
        )
}

/// Scenario text, run info, axes, the arm's visuals, the series' names, the surface.
fn log_static_scene(rec: &rerun::RecordingStream, setup: &Setup) -> anyhow::Result<()> {
    rec.log_static("info/scenario", &rerun::TextDocument::new(setup.scenario_text.as_str()))?;
    rec.log_static("info/run", &rerun::TextDocument::new(setup.run_info.as_str()))?;
    rec.log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    // The arm: per body, its visuals tessellated into one mesh in the body's frame, logged on
    // the body's own entity (which carries its per-frame transform). One entity and one chunk per
    // body rather than per visual primitive: writing a recording costs mostly per chunk and per
    // entity and component (the footer's index), not per byte.
    // Index 0: the fixed base; b + 1: moving body b.
    let mut meshes = vec![(crate::render::geometry::MeshData::default(), Vec::new()); setup.body_paths.len() + 1];
    for (body, body_from_visual, shape, rgba) in &setup.visuals {
        let body_from_mesh = crate::render::mat4(body_from_visual);
        let mut part = crate::render::shape_mesh(shape);
        for v in &mut part.vertices {
            v.position = body_from_mesh.transform_point3(v.position.into()).to_array();
            v.normal = body_from_mesh.transform_vector3(v.normal.into()).to_array();
        }
        let (mesh, colors) = &mut meshes[body.map_or(0, |b| b + 1)];
        mesh.append(&part);
        colors.resize(mesh.vertices.len(), colour(*rgba));
    }
    let paths = std::iter::once(&setup.base_path).chain(&setup.body_paths);
    for (path, (mesh, colors)) in paths.zip(meshes) {
        if mesh.vertices.is_empty() {
            continue;
        }
        rec.log_static(
            path.as_str(),
            &rerun::Mesh3D::new(mesh.vertices.iter().map(|v| v.position))
                .with_vertex_normals(mesh.vertices.iter().map(|v| v.normal))
                .with_vertex_colors(colors)
                .with_triangle_indices(
                    mesh.indices
                        .chunks_exact(3)
                        .map(|t| rerun::datatypes::UVec3D::from([t[0], t[1], t[2]])),
                ),
        )?;
    }
    for series in &SERIES {
        rec.log_static(
            series.path,
            &rerun::SeriesLines::new().with_names((series.names)(setup.dof)),
        )?;
    }
    rec.log_static(
        "plots/gains",
        &rerun::SeriesLines::new().with_names(setup.gain_names.iter().map(String::as_str)),
    )?;
    rec.log_static(
        "world/contact/point",
        &rerun::Points3D::update_fields()
            .with_radii([sim_core::scene::CONTACT_DOT_RADIUS_M as f32])
            .with_colors([rerun::Color::from_unmultiplied_rgba(
                (crate::render::CONTACT_RGBA[0] * 255.0).round() as u8,
                (crate::render::CONTACT_RGBA[1] * 255.0).round() as u8,
                (crate::render::CONTACT_RGBA[2] * 255.0).round() as u8,
                255,
            )]),
    )?;
    // Both force arrows in one entity (one chunk a frame block): measured first, desired second.
    rec.log_static(
        "world/contact/forces",
        &rerun::Arrows3D::update_fields()
            .with_colors([
                rerun::Color::from_rgb(31, 119, 180),
                rerun::Color::from_rgb(214, 39, 40),
            ])
            .with_labels(["measured", "desired"])
            .with_show_labels(false),
    )?;
    let mesh = setup.surface.mesh(sim_core::scene::SURFACE_SAMPLES_PER_M);
    rec.log_static(
        "world/surface",
        &rerun::Mesh3D::new(mesh.positions.iter().map(|p| f32s(*p)))
            .with_vertex_normals(mesh.normals.iter().map(|n| f32s(*n)))
            .with_triangle_indices(mesh.triangles.iter().map(|t| rerun::datatypes::UVec3D::from(*t)))
            .with_albedo_factor(rerun::datatypes::Rgba32::from_unmultiplied_rgba(150, 170, 190, 255)),
    )?;
    Ok(())
}

/// Sends `rows` as one chunk per plot.
fn send_rows(rec: &rerun::RecordingStream, rows: &[TraceRow], dof: usize) -> anyhow::Result<()> {
    let times: Vec<f64> = rows.iter().map(|r| r.time_s).collect();
    let mut values = Vec::new();
    for series in &SERIES {
        values.clear();
        for r in rows {
            (series.fill)(r, dof, &mut values);
        }
        let k = values.len() / rows.len().max(1);
        rec.send_columns(
            series.path,
            [rerun::TimeColumn::new_duration_secs("sim_time", times.iter().copied())],
            rerun::Scalars::update_fields()
                .with_scalars(values.iter().copied())
                .columns(std::iter::repeat_n(k, rows.len()))?,
        )?;
    }
    Ok(())
}

/// The gains, one entity with a scalar per gain (named in the static scene), at the trace's
/// first and last times.
fn send_gains(rec: &rerun::RecordingStream, gains: &[f64], ends_s: [f64; 2]) -> anyhow::Result<()> {
    let k = gains.len();
    rec.send_columns(
        "plots/gains",
        [rerun::TimeColumn::new_duration_secs("sim_time", ends_s)],
        rerun::Scalars::update_fields()
            .with_scalars(gains.iter().chain(gains).copied())
            .columns([k, k])?,
    )?;
    Ok(())
}

/// The per-frame poses, the tip, the contact point and the force arrows, in columns; the tip's
/// positions are added to `tip_path`.
fn send_frames(
    rec: &rerun::RecordingStream,
    setup: &Setup,
    log: &FrameLog,
    tip_path: &mut Vec<[f32; 3]>,
) -> anyhow::Result<()> {
    if log.times.is_empty() {
        return Ok(());
    }
    tip_path.extend_from_slice(&log.tip_path);
    let frames = || {
        [rerun::TimeColumn::new_duration_secs(
            "sim_time",
            log.times.iter().copied(),
        )]
    };
    for (path, poses) in setup.body_paths.iter().zip(&log.body_poses) {
        let translations: Vec<[f32; 3]> = poses.iter().map(|x| f32s(x.translation)).collect();
        let mats: Vec<[[f32; 3]; 3]> = poses
            .iter()
            .map(|x| {
                let r = x.rotation.as_mat3();
                [r.x_axis.to_array(), r.y_axis.to_array(), r.z_axis.to_array()]
            })
            .collect();
        rec.send_columns(
            path.as_str(),
            frames(),
            rerun::Transform3D::update_fields()
                .with_many_translation(translations)
                .with_many_mat3x3(mats)
                .columns_of_unit_batches()?,
        )?;
    }
    let n = log.times.len();
    rec.send_columns(
        "world/tip",
        frames(),
        rerun::Points3D::update_fields()
            .with_positions(log.tip_path.iter().copied())
            .with_radii(vec![setup.tool_radius_m as f32; n])
            .columns_of_unit_batches()?,
    )?;
    // Contact point and arrows: one instance on frames in contact, none otherwise.
    let lengths: Vec<usize> = log.contacts.iter().map(|c| usize::from(c.is_some())).collect();
    let touching: Vec<&ContactFrame> = log.contacts.iter().flatten().collect();
    rec.send_columns(
        "world/contact/point",
        frames(),
        rerun::Points3D::update_fields()
            .with_positions(touching.iter().map(|c| c.0))
            .columns(lengths.iter().copied())?,
    )?;
    rec.send_columns(
        "world/contact/forces",
        frames(),
        rerun::Arrows3D::update_fields()
            .with_vectors(touching.iter().flat_map(|c| [c.1, c.2]))
            .with_origins(touching.iter().flat_map(|c| [c.0, c.0]))
            .columns(lengths.iter().map(|n| 2 * n))?,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;
    use sim_core::scene::VISUAL_RATE_HZ;

    /// Temporal rows of `entity` in the file, and whether its footer is there (closed properly).
    fn read_back(path: &Path, entity: &str) -> (usize, bool) {
        let (rows, _, closed) = read_back_all(path, entity);
        (rows, closed)
    }

    /// Temporal rows and static chunks of `entity` in the file, and whether its footer is there.
    fn read_back_all(path: &Path, entity: &str) -> (usize, usize, bool) {
        let bytes = std::fs::read(path).unwrap();
        let mut decoder = re_log_encoding::Decoder::<rerun::log::LogMsg>::decode_eager(bytes.as_slice()).unwrap();
        let (mut rows, mut statics) = (0, 0);
        for msg in decoder.by_ref() {
            if let rerun::log::LogMsg::ArrowMsg(_, arrow) = msg.unwrap() {
                let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
                if chunk.entity_path().to_string() == entity {
                    if chunk.is_static() {
                        statics += 1;
                    } else {
                        rows += chunk.num_rows();
                    }
                }
            }
        }
        (rows, statics, !decoder.rrd_manifests().unwrap().is_empty())
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("forcelab-record-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn run_for(sim: &mut Simulation, rec: &mut Recorder, steps: usize) {
        for _ in 0..steps {
            rec.frame(sim);
            rec.stream_series(sim).unwrap();
            sim.step().unwrap();
        }
    }

    #[test]
    fn blocks_are_at_most_the_maximum_and_leave_the_final_rows_for_the_end() {
        // The 6-s paper runs: 6000 control steps, a trace row each.
        assert_eq!(block_schedule(6000), Some((1834, 5500)));
        for rows in [1001, 2500, 6001, 30_001, 123_457] {
            let (block, last) = block_schedule(rows).unwrap();
            assert!(block <= SERIES_BLOCK_ROWS_MAX && block <= last, "{rows}: {block}");
            assert_eq!(rows - last, SERIES_FINAL_ROWS);
            // As few blocks as the maximum allows, of equal size but for a shorter last one.
            let blocks = last.div_ceil(block);
            assert_eq!(blocks, last.div_ceil(SERIES_BLOCK_ROWS_MAX), "{rows}");
            assert!(last - (blocks - 1) * block > block / 2, "{rows}: a tiny last block");
        }
        assert_eq!(block_schedule(1000), None, "short runs: everything at the end");
    }

    #[test]
    fn a_dropped_recorder_still_closes_its_file_with_the_blocks_sent() {
        let path = scratch("dropped.rrd");
        let mut sim = crate::cli::run_cmd::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
        let (block, _) = block_schedule(expected_rows(&sim)).unwrap();
        let mut rec = Recorder::create(&path, RrdCompression::Off, &sim, VISUAL_RATE_HZ, false).unwrap();
        run_for(&mut sim, &mut rec, 2 * block + 10);
        // As when a panic unwinds: no `finish`.
        drop(rec);
        let (rows, closed) = read_back(&path, "/plots/force");
        assert!(closed, "no footer");
        assert_eq!(rows, 2 * block, "the two whole blocks handed over");
        let (frames, meshes, _) = read_back_all(&path, "/world/arm/link1");
        assert_eq!(
            (frames, meshes),
            (0, 1),
            "frames go with the last block only; the mesh is static"
        );
    }

    #[test]
    fn the_frames_so_far_go_with_the_last_block() {
        let path = scratch("last-block.rrd");
        let mut sim = crate::cli::run_cmd::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
        let (_, last) = block_schedule(expected_rows(&sim)).unwrap();
        let mut rec = Recorder::create(&path, RrdCompression::Off, &sim, VISUAL_RATE_HZ, false).unwrap();
        run_for(&mut sim, &mut rec, last + 40);
        let frames_kept = rec.frames.times.len();
        drop(rec);
        let (rows, closed) = read_back(&path, "/plots/force");
        assert!(closed);
        assert_eq!(rows, last);
        let (frames, _) = read_back(&path, "/world/arm/link1");
        // Frames at t = k/60 s, kept before the rows are looked at each step: the last block goes
        // when the 5500th row is there (t = 5.5 s), with the frames k = 0 ... 330.
        assert_eq!(frames, 331);
        // k = 331 and 332 (t = 5.517 and 5.533 s) kept since, not sent: no `finish`.
        assert_eq!(frames_kept, 2);
        let (_, tip_path, _) = read_back_all(&path, "/world/tip_path");
        assert_eq!(tip_path, 1, "the tip's path up to there, logged as the thread ends");
    }

    #[test]
    fn finish_writes_every_row_and_frame() {
        let path = scratch("finished.rrd");
        let mut sim = crate::cli::run_cmd::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
        let mut rec = Recorder::create(&path, RrdCompression::Lz4, &sim, VISUAL_RATE_HZ, false).unwrap();
        run_for(&mut sim, &mut rec, 1500);
        rec.finish(&sim).unwrap();
        let (rows, closed) = read_back(&path, "/plots/force");
        assert!(closed);
        assert_eq!(rows, sim.data.trace.rows.len());
        let (frames, _) = read_back(&path, "/world/arm/link1");
        // Frames at t = k/60 s before each of the 1500 steps (t = 0 ... 1.499 s): k = 0 ... 89.
        assert_eq!(frames, 90);
    }

    #[test]
    fn an_unwritable_recording_fails_before_the_run() {
        let sim = crate::cli::run_cmd::build(Path::new("builtin:paper-crack-integral"), &[]).unwrap();
        let e = Recorder::create(
            Path::new("/nonexistent-dir/r.rrd"),
            RrdCompression::Off,
            &sim,
            VISUAL_RATE_HZ,
            false,
        )
        .err()
        .expect("an error");
        assert!(
            format!("{e:#}").contains("cannot create the recording /nonexistent-dir/r.rrd"),
            "{e:#}"
        );
    }
}
