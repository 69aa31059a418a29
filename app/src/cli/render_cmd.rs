//! `forcelab render SCENARIO --time T --out FILE.png`: simulates to T and writes the frame the
//! offscreen renderer draws, with a legend; `--bench-frames N` times N frames instead.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use sim_core::sim::Simulation;

use crate::args::parse_size;
use crate::export::{save_png, stats_ms};
use crate::render::camera::OrbitCamera;
use crate::render::offscreen::{Offscreen, draw_legend};
use crate::render::{SceneView, default_camera};
use crate::scenarios::build;
use crate::tip_path::TipPath;

/// Arguments of `forcelab render`.
#[derive(Debug, clap::Args)]
pub struct RenderCommand {
    /// Scenario TOML file, or builtin:NAME.
    scenario: PathBuf,
    /// Simulated time of the frame, s.
    #[arg(long, default_value_t = 0.0)]
    time: f64,
    /// Output PNG.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Image size, WIDTHxHEIGHT pixels.
    #[arg(long, default_value = "1280x720", value_parser = parse_size)]
    size: (u32, u32),
    /// Camera: yaw=DEG,pitch=DEG,distance=M,fov=DEG,target=X;Y;Z (any subset; the default frames
    /// the arm and the surface).
    #[arg(long)]
    camera: Option<String>,
    /// A second scenario run in lockstep and drawn as a translucent ghost arm.
    #[arg(long)]
    ghost: Option<PathBuf>,
    /// Seconds of tip path to draw.
    #[arg(long, default_value_t = sim_core::scene::TIP_PATH_SECONDS)]
    path_seconds: f64,
    /// Leave the legend out.
    #[arg(long)]
    no_legend: bool,
    /// Time N frames (render + GPU wait) at --size and print their statistics.
    #[arg(long, value_name = "N")]
    bench_frames: Option<u32>,
}

/// Steps `sim` until `time_s`, sampling the tip path; a diverging simulation is an error that
/// says when.
pub fn advance(sim: &mut Simulation, time_s: f64, path: &mut TipPath) -> anyhow::Result<()> {
    path.push(&sim.scene_frame());
    let bar = crate::cli::run_cmd::progress_bar(sim, time_s);
    let interrupted = crate::cli::run_cmd::interrupt_flag();
    while sim.data.state.time_s + 0.5 * sim.model.controller.dt_secs < time_s && !sim.finished() {
        if interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            anyhow::bail!(
                "interrupted (Ctrl-C) at t = {:.4} s, before the frame",
                sim.data.state.time_s
            );
        }
        sim.step()
            .with_context(|| format!("scenario {}", sim.model.loaded.source_name))?;
        if sim.control_steps_done().is_multiple_of(1000) {
            bar.set_position(sim.control_steps_done());
        }
        if path.due(sim.data.state.time_s) {
            path.push(&sim.scene_frame());
        }
    }
    bar.finish_and_clear();
    Ok(())
}

fn check_time(sim: &Simulation, time_s: f64) -> anyhow::Result<()> {
    let duration = sim.model.loaded.scenario.duration_s;
    if !(time_s.is_finite() && (0.0..=duration + 1e-9).contains(&time_s)) {
        bail!(
            "--time {time_s}: expected 0..{duration} s (the duration of {})",
            sim.model.loaded.source_name
        );
    }
    Ok(())
}

/// Runs the command.
pub fn run(cmd: RenderCommand, out: &mut impl Write) -> anyhow::Result<()> {
    let mut sim = build(&cmd.scenario, &[])?;
    check_time(&sim, cmd.time)?;
    let mut ghost = cmd.ghost.as_deref().map(|g| build(g, &[])).transpose()?;
    if cmd.out.is_none() && cmd.bench_frames.is_none() {
        bail!("nothing to do: give --out FILE.png, --bench-frames N, or both");
    }
    if let Some(p) = &cmd.out {
        crate::export::check_writable(p)?;
    }
    let mut path = TipPath::new(cmd.path_seconds, sim_core::scene::VISUAL_RATE_HZ);
    advance(&mut sim, cmd.time, &mut path)?;
    let mut ghost_path = TipPath::new(0.0, sim_core::scene::VISUAL_RATE_HZ);
    let ghost_frame = match ghost.as_mut() {
        Some(g) => {
            advance(g, cmd.time, &mut ghost_path)?;
            Some(g.scene_frame())
        }
        None => None,
    };
    let frame = sim.scene_frame();
    let scene = sim.scene_static();
    let mut camera = default_camera(&scene, &frame);
    if let Some(spec) = &cmd.camera {
        camera.apply_spec(spec).map_err(|e| anyhow::anyhow!("--camera: {e}"))?;
    }
    let mut offscreen = Offscreen::new()?;
    offscreen.renderer.set_scene(&scene, &frame);
    let (w, h) = cmd.size;
    let points = path.points().to_vec();
    // On a path over a part the trail shows the force (as the GUI does).
    let forces = if scene.planned_path_world.is_empty() {
        Vec::new()
    } else {
        path.forces().to_vec()
    };
    let view = SceneView {
        frame: &frame,
        tip_path_world_m: &points,
        tip_path_force_n: &forces,
        ghost_world_from_body: ghost_frame.as_ref().map(|g| g.world_from_body.as_slice()),
    };
    if let Some(png) = &cmd.out {
        let mut image = offscreen.capture(&view, &camera, w, h)?;
        if !cmd.no_legend {
            draw_legend(
                &mut image,
                &sim.model.loaded.scenario.name,
                frame.time_s,
                offscreen.renderer.options.arrow_m_per_n,
            )?;
        }
        save_png(&image, png)?;
        writeln!(
            out,
            "wrote {} ({w}x{h}, t = {:.4} s, {})",
            png.display(),
            frame.time_s,
            offscreen.gpu.describe()
        )?;
    }
    if let Some(n) = cmd.bench_frames {
        bench(&mut offscreen, &view, camera, (w, h), n, out)?;
    }
    Ok(())
}

fn bench(
    offscreen: &mut Offscreen,
    view: &SceneView<'_>,
    mut camera: OrbitCamera,
    (w, h): (u32, u32),
    n: u32,
    out: &mut impl Write,
) -> anyhow::Result<()> {
    if n == 0 {
        bail!("--bench-frames: expected at least 1 frame");
    }
    // One frame to build the targets and warm the pipelines, not counted.
    offscreen.draw(view, &camera, w, h)?;
    let mut frames_ms = Vec::with_capacity(n as usize);
    for _ in 0..n {
        camera.orbit(0.01, 0.0);
        let t = Instant::now();
        offscreen.draw(view, &camera, w, h)?;
        frames_ms.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let (mean, median, p95, max) = stats_ms(frames_ms);
    writeln!(
        out,
        "bench: {n} frames at {w}x{h}, {}x MSAA on {}: mean {mean:.2} ms, median {median:.2} ms, p95 {p95:.2} ms, max {max:.2} ms per frame (render + GPU wait, no read-back)",
        offscreen.renderer.sample_count(),
        offscreen.gpu.describe()
    )?;
    Ok(())
}
