//! `forcelab run SCENARIO` and `forcelab stability SCENARIO`: headless runs and their analysis.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;
use sim_core::metrics::Metrics;
use sim_core::scene::{TIP_PATH_SECONDS, VISUAL_RATE_HZ};
use sim_core::sim::Simulation;

use crate::export::write_csv;
use crate::scenarios::build;

#[derive(Serialize)]
struct RunReport<'a> {
    scenario: &'a str,
    seed: u64,
    simulated_s: f64,
    control_steps: u64,
    physics_steps: u64,
    wall_s: f64,
    real_time_factor: f64,
    ns_per_physics_step: f64,
    /// With --rrd: how long the run waited, after the loop and the CSV and plot, for the recording
    /// to be written to its end and closed, s.
    recording_finish_s: Option<f64>,
    /// Frames rendered into the recording (with --frames), and the time they took, s (not
    /// counted in wall_s).
    frames_logged: Option<usize>,
    frames_s: Option<f64>,
    metrics: &'a Metrics,
    /// Whether the standing end's oscillation does not ring down (None: the run does not end
    /// standing in contact; `metrics.standing_oscillation` has the numbers).
    standing_oscillation_sustained: Option<bool>,
    /// TDE's alpha where the scenario left it out (derived from the arm at its start pose by
    /// `sim_core::control::alpha_rule`), kg m^2.
    #[serde(skip_serializing_if = "Option::is_none")]
    derived_alpha_kg_m2: Option<f64>,
    error: Option<String>,
}

/// Where a run's outputs go.
pub struct Outputs<'a> {
    /// The trace as CSV.
    pub csv: Option<&'a PathBuf>,
    /// Force and position plot.
    pub plot: Option<&'a PathBuf>,
    /// Rerun recording.
    pub rrd: Option<&'a PathBuf>,
    /// How the recording is compressed.
    pub rrd_compression: crate::record::RrdCompression,
    /// Offscreen frames logged into the recording: how many, and their size in pixels.
    pub frames: Option<(u32, (u32, u32))>,
}

/// Renders frames at evenly spaced sim times during a run and logs them into the recording.
struct FrameLogger {
    offscreen: crate::render::offscreen::Offscreen,
    camera: crate::render::camera::OrbitCamera,
    size: (u32, u32),
    times_s: Vec<f64>,
    next: usize,
    path: crate::tip_path::TipPath,
    force_trail: bool,
    spent_s: f64,
}

impl FrameLogger {
    fn new(sim: &Simulation, count: u32, size: (u32, u32)) -> anyhow::Result<Self> {
        if count == 0 {
            anyhow::bail!("--frames: expected at least 1 frame");
        }
        let mut offscreen =
            crate::render::offscreen::Offscreen::new().context("--frames needs the offscreen renderer")?;
        let frame = sim.scene_frame();
        let scene = sim.scene_static();
        offscreen.renderer.set_scene(&scene, &frame);
        let duration = sim.model.loaded.scenario.duration_s;
        Ok(Self {
            offscreen,
            camera: crate::render::default_camera(&scene, &frame),
            size,
            times_s: (1..=count)
                .map(|k| duration * f64::from(k) / f64::from(count))
                .collect(),
            next: 0,
            // On a path over a part the whole trail stays, coloured by the force (as the GUI).
            path: crate::tip_path::TipPath::new(
                if scene.planned_path_world.is_empty() {
                    TIP_PATH_SECONDS
                } else {
                    duration
                },
                VISUAL_RATE_HZ,
            ),
            force_trail: !scene.planned_path_world.is_empty(),
            spent_s: 0.0,
        })
    }

    /// Samples the tip path, and renders and logs a frame if one is due (or if the run ends).
    fn frame(&mut self, sim: &Simulation, recorder: &mut crate::record::Recorder, last: bool) -> anyhow::Result<()> {
        // Called every control step: the scene (forward kinematics) only when something is due.
        let t = sim.data.state.time_s;
        let half_step = 0.5 * sim.model.controller.dt_secs;
        let due = self.times_s.get(self.next).is_some_and(|at| t + half_step >= *at);
        let render = due || last && self.next < self.times_s.len();
        if !render && !self.path.due(t) {
            return Ok(());
        }
        let frame = sim.scene_frame();
        self.path.push(&frame);
        if !render {
            return Ok(());
        }
        let t0 = Instant::now();
        let (w, h) = self.size;
        let points = self.path.points().to_vec();
        let forces = if self.force_trail {
            self.path.forces().to_vec()
        } else {
            Vec::new()
        };
        let view = crate::render::SceneView {
            frame: &frame,
            tip_path_world_m: &points,
            tip_path_force_n: &forces,
            ghost_world_from_body: None,
        };
        let mut image = self.offscreen.capture(&view, &self.camera, w, h)?;
        crate::render::offscreen::draw_legend(
            &mut image,
            &sim.model.loaded.scenario.name,
            frame.time_s,
            self.offscreen.renderer.options.arrow_m_per_n,
        )?;
        let mut png = Vec::new();
        image
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .context("encoding a frame as PNG")?;
        recorder.log_image(frame.time_s, png)?;
        self.next += 1;
        self.spent_s += t0.elapsed().as_secs_f64();
        Ok(())
    }
}

/// A progress bar over the control steps up to `until_s`, shown on stderr when that much
/// simulation is expected to take more than about 2 s (at 1 us a physics step); indicatif draws
/// only to a terminal, and `--json` output on stdout is untouched.
pub(crate) fn progress_bar(sim: &Simulation, until_s: f64) -> indicatif::ProgressBar {
    let m = &sim.model;
    let total_steps = ((until_s * m.control_rate_hz()).round() as u64).min(m.control_steps_total);
    let expected_s = (total_steps * u64::from(m.substeps)) as f64 * 1e-6;
    if expected_s <= 2.0 {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(total_steps);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {percent:>3}% simulated, {elapsed} elapsed, about {eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// Set by Ctrl-C; the run loop stops at the next control step and every output is still
/// written and closed.
pub(crate) fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = Arc::clone(&flag);
        // Without a handler Ctrl-C kills the process, which is what we fall back to.
        if ctrlc::set_handler(move || f.store(true, Ordering::SeqCst)).is_err() {
            eprintln!("warning: cannot install a Ctrl-C handler; Ctrl-C will not close the outputs");
        }
        flag
    })
    .clone()
}

/// Runs a scenario; writes the CSV, plot and recording (also when the run stops early) and
/// prints the report.
pub fn run(
    path: &Path,
    set: &[(String, f64)],
    json: bool,
    outputs: Outputs<'_>,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    let mut sim = build(path, set)?;
    // Outputs that cannot be created fail before the run, not after it.
    for p in [outputs.csv, outputs.plot].into_iter().flatten() {
        crate::export::check_writable(p)?;
    }
    let mut recorder = outputs
        .rrd
        .map(|p| {
            crate::record::Recorder::create(
                p,
                outputs.rrd_compression,
                &sim,
                VISUAL_RATE_HZ,
                outputs.frames.is_some(),
            )
        })
        .transpose()?;
    let mut frames = match (outputs.frames, recorder.as_ref()) {
        (Some((n, size)), Some(_)) => Some(FrameLogger::new(&sim, n, size)?),
        _ => None,
    };
    let t0 = Instant::now();
    let result = step_to_the_end(&mut sim, recorder.as_mut(), frames.as_mut());
    let frames_s = frames.as_ref().map(|f| f.spent_s);
    let frames_logged = frames.as_ref().map(|f| f.next);
    let wall_s = t0.elapsed().as_secs_f64() - frames_s.unwrap_or(0.0);
    // The recording thread writes the rest and closes the file while the CSV and the plot are
    // written (a `Closing` dropped on an error still completes the file).
    let closing = recorder.map(|r| r.close(&sim));
    if let Some(csv_path) = outputs.csv {
        write_csv(&sim, csv_path)?;
    }
    if let Some(png) = outputs.plot {
        crate::plot::run_plot(&sim.data.trace.rows, &sim.model.loaded.scenario.name, png)?;
    }
    let recording_finish_s = match closing {
        Some(c) => {
            let t = Instant::now();
            c?.wait()?;
            Some(t.elapsed().as_secs_f64())
        }
        None => None,
    };
    let metrics = sim.metrics();
    let timing = Timing {
        wall_s,
        recording_finish_s,
        frames_logged,
        frames_s,
    };
    let report = report_of(&sim, &metrics, timing, result.as_ref().err());
    if json {
        serde_json::to_writer_pretty(&mut *out, &report)?;
        writeln!(out)?;
    } else {
        print_report(&report, out)?;
    }
    // The error is reported once, by main, after the data is safe on disk.
    result.with_context(|| format!("scenario {}", path.display()))
}

/// Steps the run to its end, feeding the recording and the frames each control step; stops
/// at the first error or Ctrl-C (what was simulated stays in the trace).
fn step_to_the_end(
    sim: &mut Simulation,
    mut recorder: Option<&mut crate::record::Recorder>,
    mut frames: Option<&mut FrameLogger>,
) -> anyhow::Result<()> {
    let interrupted = interrupt_flag();
    let bar = progress_bar(sim, sim.model.loaded.scenario.duration_s);
    let result: anyhow::Result<()> = loop {
        if sim.control_steps_done().is_multiple_of(1000) {
            bar.set_position(sim.control_steps_done());
        }
        if let Some(r) = recorder.as_deref_mut() {
            r.frame(sim);
            if let Err(e) = r.stream_series(sim) {
                break Err(e);
            }
            if let Some(f) = frames.as_deref_mut()
                && let Err(e) = f.frame(sim, r, sim.finished())
            {
                break Err(e);
            }
        }
        if sim.finished() {
            break Ok(());
        }
        if interrupted.load(Ordering::SeqCst) {
            break Err(anyhow::anyhow!(
                "interrupted (Ctrl-C) at t = {:.4} s; the outputs hold the run up to there",
                sim.data.state.time_s
            ));
        }
        if let Err(e) = sim.step() {
            break Err(e.into());
        }
    };
    bar.finish_and_clear();
    result
}

/// The times of a run besides the simulation's: its loop, the recording's end, the frames.
struct Timing {
    wall_s: f64,
    recording_finish_s: Option<f64>,
    frames_logged: Option<usize>,
    frames_s: Option<f64>,
}

/// The run's report from the simulation as it ended.
fn report_of<'a>(
    sim: &'a Simulation,
    metrics: &'a Metrics,
    timing: Timing,
    error: Option<&anyhow::Error>,
) -> RunReport<'a> {
    let Timing {
        wall_s,
        recording_finish_s,
        frames_logged,
        frames_s,
    } = timing;
    let control_steps = sim.control_steps_done();
    let physics_steps = control_steps * u64::from(sim.model.substeps);
    let simulated_s = sim.data.state.time_s;
    RunReport {
        scenario: &sim.model.loaded.scenario.name,
        seed: sim.model.loaded.scenario.seed,
        simulated_s,
        control_steps,
        physics_steps,
        wall_s,
        real_time_factor: simulated_s / wall_s.max(1e-12),
        ns_per_physics_step: wall_s * 1e9 / (physics_steps.max(1) as f64),
        recording_finish_s,
        frames_logged,
        frames_s,
        metrics,
        standing_oscillation_sustained: metrics
            .standing_oscillation
            .map(|_| sim.sustained_oscillation(metrics).is_some()),
        derived_alpha_kg_m2: matches!(
            sim.model.loaded.scenario.controller.inner_loop,
            sim_core::control::InnerLoopSpec::Tde { alpha: None }
        )
        .then(|| sim.model.inner_loop)
        .and_then(|inner| match inner {
            sim_core::control::InnerLoop::Tde { alpha } => Some(alpha),
            _ => None,
        }),
        error: error.map(|e| format!("{e:#}")),
    }
}

fn opt(v: Option<f64>, unit: &str) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.4} {unit}"))
}

fn print_report(r: &RunReport<'_>, out: &mut impl Write) -> anyhow::Result<()> {
    let m = r.metrics;
    writeln!(out, "scenario {} (seed {})", r.scenario, r.seed)?;
    writeln!(
        out,
        "simulated {:.3} s: {} control steps, {} physics steps",
        r.simulated_s, r.control_steps, r.physics_steps
    )?;
    writeln!(
        out,
        "wall time {:.4} s, real-time factor {:.1}, {:.0} ns per physics step",
        r.wall_s, r.real_time_factor, r.ns_per_physics_step
    )?;
    if let Some(f) = r.recording_finish_s {
        writeln!(
            out,
            "recording: written to its end and closed; waited {f:.4} s for it after the run and its other outputs"
        )?;
    }
    if let (Some(n), Some(s)) = (r.frames_logged, r.frames_s) {
        writeln!(out, "frames: {n} rendered offscreen and logged in {s:.3} s")?;
    }
    if let Some(alpha) = r.derived_alpha_kg_m2 {
        writeln!(
            out,
            "TDE alpha {alpha:.5} kg m^2: left out of the scenario, so m_eff / |J# u|^2 (at most lambda_min(M)) at the start pose"
        )?;
    }
    writeln!(out, "desired force          {:.3} N", m.force_desired_n)?;
    writeln!(out, "first contact          {}", opt(m.first_contact_time_s, "s"))?;
    writeln!(out, "impact peak            {}", opt(m.impact_peak_n, "N"))?;
    writeln!(out, "overshoot              {}", opt(m.overshoot_percent, "%"))?;
    writeln!(out, "settling (5 %)         {}", opt(m.settling_time_s, "s"))?;
    writeln!(out, "steady-state error     {:.4} N", m.steady_state_error_n)?;
    writeln!(out, "RMS error moving       {}", opt(m.rms_error_moving_n, "N"))?;
    writeln!(
        out,
        "max |error| moving     {} ({})",
        opt(m.max_abs_error_moving_n, "N"),
        opt(m.max_abs_error_moving_percent, "%")
    )?;
    writeln!(out, "contact losses         {}", m.contact_losses)?;
    writeln!(
        out,
        "separations            {} (the tool leaving the surface)",
        m.separations
    )?;
    if let (Some(o), Some(sustained)) = (m.standing_oscillation, r.standing_oscillation_sustained) {
        let half = 0.5 * o.length_s;
        writeln!(
            out,
            "standing oscillation   {:.4} N RMS over the last {half:.2} s standing ({:.4} N the {half:.2} s before): {}",
            o.late_rms_n,
            o.early_rms_n,
            if sustained {
                "does NOT ring down: a limit cycle or a growing oscillation"
            } else {
                "rings down"
            }
        )?;
    }
    writeln!(
        out,
        "min manipulability     {}",
        m.min_manipulability_m3
            .map_or("-".to_string(), |w| format!("{w:.4} m^3"))
    )?;
    Ok(())
}
