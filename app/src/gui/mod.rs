//! The desktop tuning GUI (`forcelab gui`, also `forcelab` alone): eframe on wgpu (winit
//! underneath), the shared renderer in the central viewport through an egui_wgpu paint
//! callback, the simulation advanced on its own thread in wall-clock time.
//!
//! - [`session`]: the runs and the queue of pending actions (no UI types);
//! - [`app`]: the window, its layout and frame loop; [`panels`]: the side panels, each a
//!   struct with `*_ui(&mut self, ui, session)` (the export panel in `export_panel.rs`);
//!   running without a user in `automation.rs`;
//! - [`physics`]: the physics thread and its real-time clock;
//! - [`viewport`], [`plots`], [`stability_panel`]: the 3-D view, the plots, the bounds.

pub mod app;
mod automation;
mod decimation;
mod export_panel;
pub mod log_options;
pub mod measured;
pub mod menu;
pub mod panel;
pub mod panels;
pub mod physics;
pub mod plots;
pub mod session;
pub mod session_file;
pub mod session_log;
pub mod signals;
pub mod stability_panel;
pub mod tune_panel;
pub mod viewport;
pub mod workflow_panel;

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::bail;

/// Arguments of `forcelab gui`.
#[derive(Debug, Default, clap::Args)]
pub struct GuiCommand {
    /// Scenario TOML file, or builtin:NAME (default: the crack with integral control).
    pub scenario: Option<PathBuf>,
    /// Set a scenario parameter before starting, NAME=VALUE (as `sweep --grid` names them).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = crate::args::parse_name_value)]
    pub set: Vec<(String, f64)>,
    /// Start playing at once.
    #[arg(long)]
    pub play: bool,
    /// Simulate this many seconds before the window opens (a long history to look at).
    #[arg(long, value_name = "SECONDS")]
    pub prefill: Option<f64>,
    /// Close the window after this many seconds (wall time); with it, playing starts at once.
    #[arg(long, value_name = "SECONDS")]
    pub exit_after: Option<f64>,
    /// Save a screenshot of the window to this PNG just before closing (needs --exit-after).
    #[arg(long, requires = "exit_after")]
    pub screenshot: Option<PathBuf>,
    /// Time N frames, print the statistics, and close.
    #[arg(long, value_name = "N")]
    pub bench_frames: Option<u32>,
    /// With --bench-frames: alternate the floor and the full window in R blocks each (the
    /// ratio of every round is printed; a shared machine's drift then slows both alike).
    #[arg(long, value_name = "R", default_value_t = 1, requires = "bench_frames")]
    pub bench_rounds: u32,
    /// Window test: resize to a few pixels and back, minimise and restore (with --exit-after).
    #[arg(long, requires = "exit_after")]
    pub stress_window: bool,
    /// Playback speed, simulated seconds per wall second (0.1..10); 0: as fast as possible.
    #[arg(long, value_name = "X")]
    pub speed: Option<f64>,
    /// Open a saved tuning session (instead of a scenario): its runs, values and layout.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["scenario", "set", "prefill"])]
    pub session: Option<PathBuf>,
    /// Window size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = crate::args::parse_size)]
    pub size: (u32, u32),
}

/// The message shown when there is no display.
pub const NO_DISPLAY: &str = "no display: the GUI needs an X11 or Wayland session (DISPLAY and WAYLAND_DISPLAY \
are unset). Without a window, use the headless commands: `forcelab run SCENARIO [--csv F] [--plot F.png] \
[--rrd F.rrd --frames N]`, `forcelab render SCENARIO --time T --out F.png`, `forcelab figures`, \
`forcelab sweep`; `forcelab --help` lists them all";

fn display_available() -> bool {
    if !cfg!(target_os = "linux") {
        return true;
    }
    ["DISPLAY", "WAYLAND_DISPLAY"]
        .iter()
        .any(|v| std::env::var_os(v).is_some_and(|s| !s.is_empty()))
}

/// Builds the session the window opens on.
pub fn initial_session(cmd: &GuiCommand) -> anyhow::Result<session::Session> {
    let path = cmd
        .scenario
        .clone()
        .unwrap_or_else(|| PathBuf::from("builtin:paper-crack-integral"));
    let loaded = crate::scenarios::load(&path)?;
    let mut session = session::Session::new(loaded)?;
    // The same names as `run --set` and `sweep --grid`: run parameters become tuned values
    // (the sliders show them), model fields rebuild the scenario.
    session.set_overrides(&cmd.set)?;
    if let Some(secs) = cmd.prefill {
        if !(secs.is_finite() && secs >= 0.0) {
            bail!("--prefill {secs}: expected seconds >= 0");
        }
        session.playing = true;
        // Simulated at 10x, then back to the speed the window plays at.
        let speed = std::mem::replace(&mut session.speed, 10.0);
        while session.main.sim.data.state.time_s + 1e-9 < secs && !session.main.done() {
            session.advance(0.1, Duration::from_secs(3600));
        }
        session.speed = speed;
        session.playing = false;
        if let Some(e) = &session.main.error {
            bail!("--prefill: {e}");
        }
    }
    Ok(session)
}

/// Refuses options out of range (before a window opens) and a machine without a display.
fn check_options(cmd: &GuiCommand) -> anyhow::Result<()> {
    if let Some(n) = cmd.bench_frames
        && !(1..=n.max(1)).contains(&cmd.bench_rounds)
    {
        bail!(
            "--bench-rounds {}: expected 1 to {n} (the frames of --bench-frames are split into that many blocks)",
            cmd.bench_rounds
        );
    }
    if !display_available() {
        bail!(NO_DISPLAY);
    }
    if let Some(s) = cmd.exit_after
        && !(s.is_finite() && s >= 0.0)
    {
        bail!("--exit-after {s}: expected seconds >= 0");
    }
    Ok(())
}

/// The window: its title and size, the wgpu renderer (without vsync for --bench-frames).
fn native_options(cmd: &GuiCommand) -> eframe::NativeOptions {
    let mut wgpu_options = egui_wgpu::WgpuConfiguration::default();
    if cmd.bench_frames.is_some() {
        // Frame times, not the display's refresh rate.
        wgpu_options.surface.present_mode = wgpu::PresentMode::AutoNoVsync;
    }
    let (w, h) = cmd.size;
    eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("ForceLab")
            .with_inner_size([w as f32, h as f32]),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options,
        ..Default::default()
    }
}

/// Opens the window.
pub fn run(cmd: GuiCommand, out: &mut impl Write) -> anyhow::Result<()> {
    check_options(&cmd)?;
    let (mut session, layout) = match &cmd.session {
        Some(path) => {
            let (s, layout) = workflow_panel::open_session(path)?;
            (s, Some(layout))
        }
        None => (initial_session(&cmd)?, None),
    };
    match cmd.speed {
        None => {}
        Some(0.0) => session.max_speed = true,
        Some(x) if (0.1..=10.0).contains(&x) => session.speed = x,
        Some(x) => bail!("--speed {x}: expected 0.1 to 10 (x real time), or 0 for as fast as possible"),
    }
    let automation = app::Automation {
        // --bench-frames starts playing after its floor frames (automation.rs).
        play: cmd.play || cmd.exit_after.is_some(),
        exit_after: cmd.exit_after.map(Duration::from_secs_f64),
        screenshot: cmd.screenshot.clone(),
        bench_frames: cmd.bench_frames,
        bench_rounds: cmd.bench_rounds,
        stress_window: cmd.stress_window,
        window_size: cmd.size,
    };
    if let Some(p) = &cmd.screenshot {
        crate::export::check_writable(p)?;
    }
    let options = native_options(&cmd);
    let bench_result = std::sync::Arc::new(std::sync::Mutex::new(None));
    let bench_slot = std::sync::Arc::clone(&bench_result);
    eframe::run_native(
        "ForceLab",
        options,
        Box::new(move |cc| {
            let has_gpu = match cc.wgpu_render_state.as_ref() {
                Some(rs) => {
                    viewport::ViewportResources::install(rs, 1);
                    true
                }
                None => false,
            };
            let mut app = app::ForceLabApp::new(session, automation, has_gpu);
            app.automator.bench_result = bench_slot;
            if let Some(layout) = layout {
                app.plots.layout = layout;
            }
            app.start_physics_thread(&cc.egui_ctx)
                .map_err(|e| format!("cannot start the physics thread: {e}"))?;
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))?;
    if let Ok(slot) = bench_result.lock()
        && let Some(text) = slot.as_ref()
    {
        writeln!(out, "{text}")?;
    }
    Ok(())
}
