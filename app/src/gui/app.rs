//! The ForceLab window: a 3-D viewport of the arm tracing the surface, the playback controls and
//! time scrubber, the gain sliders, live plots, the metrics and stability panels, comparison
//! and branch runs, and export. UI state lives in plain structs with `*_ui(&mut self, ui)`
//! methods; every change goes through the session's queue and reaches the simulation at the
//! next control step.

use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::Key;
use egui_plot::LineStyle;
use sim_core::scene::SceneStatic;
use sim_core::tuning::Tunable;

pub use super::automation::Automation;
pub use super::export_panel::ExportState;
use super::panels::{ComparePanel, GainsPanel, MetricsPanel, PlaybackPanel};
use super::plots::{Series, plots_ui};
use super::session::{Action, Law, Session};
use super::stability_panel::StabilityPanel;
use super::viewport::{ViewportFrame, viewport_ui};
use crate::render::camera::OrbitCamera;

/// Wall time the simulation may take per frame.
pub const SIM_BUDGET: Duration = Duration::from_millis(8);

/// The application.
pub struct ForceLabApp {
    /// The simulations.
    pub session: Session,
    /// Camera of the viewport.
    pub camera: OrbitCamera,
    /// The playback bar (and the time cursor).
    pub playback: PlaybackPanel,
    /// The gain sliders.
    pub gains: GainsPanel,
    /// Compare and branch.
    pub compare: ComparePanel,
    /// Metrics.
    pub metrics: MetricsPanel,
    /// Stability panel.
    pub stability: StabilityPanel,
    /// Export panel.
    pub export: ExportState,
    scene: Arc<SceneStatic>,
    /// The session generation `scene` was read at (the renderer re-uploads on a change).
    scene_generation: u64,
    /// The scenario `camera` was framed for.
    scene_name: String,
    last_frame: Instant,
    // Read by the automation (automation.rs).
    pub(super) started: Instant,
    pub(super) automation: Automation,
    pub(super) screenshot_requested: bool,
    pub(super) screenshot_done: Arc<std::sync::atomic::AtomicBool>,
    pub(super) frame_times_ms: Vec<f64>,
    pub(super) frames: u64,
    pub(super) stress_step: u64,
    ticked: bool,
    has_gpu: bool,
    /// Frame-time statistics printed by `--bench-frames` (mean, median, p95, max ms).
    pub bench_result: Arc<std::sync::Mutex<Option<String>>>,
}

impl ForceLabApp {
    /// A paused app on `session`; `has_gpu` says whether the wgpu viewport was installed.
    pub fn new(session: Session, automation: Automation, has_gpu: bool) -> Self {
        let scene = Arc::new(session.main.sim.scene_static());
        let name = session.base.scenario.name.clone();
        let mut app = Self {
            camera: crate::render::default_camera(&scene, &session.main.sim.scene_frame()),
            playback: PlaybackPanel::default(),
            gains: GainsPanel::default(),
            compare: ComparePanel,
            metrics: MetricsPanel::default(),
            stability: StabilityPanel::default(),
            export: ExportState {
                rrd: format!("{name}.rrd"),
                csv: format!("{name}.csv"),
                png: format!("{name}.png"),
            },
            scene_name: session.base.scenario.name.clone(),
            scene,
            scene_generation: session.generation,
            last_frame: Instant::now(),
            started: Instant::now(),
            screenshot_requested: false,
            screenshot_done: Arc::new(std::sync::atomic::AtomicBool::new(false)),
            frame_times_ms: Vec::new(),
            frames: 0,
            stress_step: 0,
            ticked: false,
            has_gpu,
            bench_result: Arc::new(std::sync::Mutex::new(None)),
            session,
            automation,
        };
        app.session.playing = app.automation.play;
        app
    }

    fn refresh_scene(&mut self) {
        if self.session.generation != self.scene_generation {
            self.scene = Arc::new(self.session.main.sim.scene_static());
            self.scene_generation = self.session.generation;
            if self.session.base.scenario.name != self.scene_name {
                self.camera = crate::render::default_camera(&self.scene, &self.session.main.sim.scene_frame());
                self.scene_name = self.session.base.scenario.name.clone();
            }
            self.playback.cursor_s = None;
        }
    }

    /// The playback bar.
    pub fn playback_ui(&mut self, ui: &mut egui::Ui) {
        self.playback.playback_ui(ui, &mut self.session);
    }

    /// Gain and parameter sliders.
    pub fn gains_ui(&mut self, ui: &mut egui::Ui) {
        let summary = self.stability.latest.as_ref().map(|a| &a.summary);
        self.gains.gains_ui(ui, &mut self.session, summary);
    }

    /// Compare and branch.
    pub fn compare_ui(&mut self, ui: &mut egui::Ui) {
        self.compare.compare_ui(ui, &mut self.session);
    }

    /// Metrics of the main run.
    pub fn metrics_ui(&mut self, ui: &mut egui::Ui) {
        self.metrics.metrics_ui(ui, &self.session);
    }

    fn keyboard(&mut self, ctx: &egui::Context) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let (space, right, r) = ctx.input(|i| {
            (
                i.key_pressed(Key::Space),
                i.key_pressed(Key::ArrowRight),
                i.key_pressed(Key::R),
            )
        });
        if space {
            self.playback.toggle_play(&mut self.session);
        }
        if right {
            self.session.playing = false;
            self.session.queue(Action::Step);
        }
        if r {
            self.session.queue(Action::Reset);
        }
    }

    fn viewport_frame(&self) -> ViewportFrame {
        let run = &self.session.main;
        let live = run.sim.scene_frame();
        let frame = match self.playback.cursor_s {
            Some(t) => run.frame_at(t).cloned().unwrap_or(live),
            None => live,
        };
        let until = frame.time_s;
        // On a path over a part the whole trail stays, coloured by the force (the force over
        // the part); otherwise the last two seconds fade out behind the tool.
        let whole_trail = !self.scene.planned_path_world.is_empty();
        let trail: Vec<&sim_core::scene::SceneFrame> = run
            .history
            .iter()
            .filter(|f| f.time_s <= until + 1e-9 && (whole_trail || f.time_s >= until - 2.0))
            .collect();
        let tip_path_world_m = trail.iter().map(|f| f.tip_world_m).collect();
        let tip_path_force_n = if whole_trail {
            trail.iter().map(|f| f.force_n).collect()
        } else {
            Vec::new()
        };
        let ghost_run = self
            .session
            .compare
            .as_ref()
            .map(|(_, r)| r)
            .or(self.session.branch.as_ref());
        let ghost = ghost_run
            .and_then(|r| r.frame_at(until))
            .map(|f| f.world_from_body.clone());
        ViewportFrame {
            scene: Arc::clone(&self.scene),
            scene_generation: self.scene_generation,
            frame,
            tip_path_world_m,
            tip_path_force_n,
            ghost,
            camera: self.camera,
            arrow_m_per_n: self.gains.arrow_m_per_n,
            size_px: (1, 1),
        }
    }

    /// One frame of work without drawing: input, the queued actions and the simulation (within
    /// its budget), the stability analysis, automation. eframe calls it through
    /// [`eframe::App::logic`], also while the window is minimised; [`Self::window_ui`] calls it
    /// when nothing else did (the kittest harness).
    pub fn tick(&mut self, ctx: &egui::Context) {
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f64();
        self.last_frame = now;
        self.frames += 1;
        self.keyboard(ctx);
        self.session.advance(dt, SIM_BUDGET);
        self.refresh_scene();
        self.stability
            .update(ctx, &self.session.model, &self.session.main.sim.params);
        self.automate(ctx, dt * 1e3);
        if self.session.playing || self.automation.exit_after.is_some() || self.automation.bench_frames.is_some() {
            ctx.request_repaint();
        }
        self.ticked = true;
    }

    /// The whole window.
    pub fn window_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if !self.ticked {
            self.tick(&ctx);
        }
        self.ticked = false;

        // Files dropped on the window: a scenario TOML or a URDF (the last one wins).
        let dropped = ctx.input(|i| {
            i.raw
                .dropped_files
                .last()
                .map(|f| f.path().to_path_buf())
                .filter(|p| !p.as_os_str().is_empty())
        });
        if let Some(path) = dropped {
            let source = path.display().to_string();
            self.playback.open_path = source.clone();
            self.playback.open(&ctx, &mut self.session, &source);
        }
        egui::Panel::top("playback").show(ui, |ui| self.playback_ui(ui));
        // Minimum sizes bring the panels back after the window was shrunk to a few pixels.
        egui::Panel::left("controls")
            .resizable(true)
            .min_size(250.0)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.gains_ui(ui);
                    ui.separator();
                    self.gains.tune.tune_ui(ui, &mut self.session);
                    ui.separator();
                    self.compare_ui(ui);
                    ui.separator();
                    self.export.export_ui(ui, &mut self.session);
                });
            });
        egui::Panel::right("analysis")
            .resizable(true)
            .min_size(230.0)
            .default_size(280.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    self.metrics_ui(ui);
                    ui.separator();
                    let gamma = Tunable::Gamma.value(&self.session.main.sim);
                    let k = Tunable::Stiffness.value(&self.session.main.sim).unwrap_or(1e4);
                    self.stability.stability_ui(ui, gamma, k);
                });
            });
        egui::Panel::bottom("plots")
            .resizable(true)
            .min_size(180.0)
            .default_size(230.0)
            .show(ui, |ui| {
                let mut runs = vec![Series {
                    rows: &self.session.main.sim.data.trace.rows,
                    suffix: "",
                    style: LineStyle::Solid,
                    dim: false,
                }];
                if let Some((kind, run)) = &self.session.compare {
                    runs.push(Series {
                        rows: &run.sim.data.trace.rows,
                        suffix: match kind {
                            Law::Conventional => " (conventional)",
                            Law::NoIntegral => " (no integral)",
                            Law::Integral => " (integral)",
                        },
                        style: LineStyle::dashed_dense(),
                        dim: true,
                    });
                }
                if let Some(run) = &self.session.branch {
                    runs.push(Series {
                        rows: &run.sim.data.trace.rows,
                        suffix: " (branch)",
                        style: LineStyle::dotted_dense(),
                        dim: true,
                    });
                }
                plots_ui(ui, &runs, self.playback.cursor_s);
            });
        egui::CentralPanel::default().show(ui, |ui| {
            if self.has_gpu {
                let frame = self.viewport_frame();
                let mut camera = self.camera;
                viewport_ui(ui, &mut camera, frame);
                self.camera = camera;
            } else {
                ui.centered_and_justified(|ui| ui.label("no wgpu renderer: the 3-D view is unavailable"));
            }
        });
    }
}

impl eframe::App for ForceLabApp {
    fn logic(&mut self, ctx: &egui::Context, _frame: &mut eframe::Frame) {
        self.tick(ctx);
    }

    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.window_ui(ui);
    }
}
