//! The ForceLab window: a 3-D viewport of the arm tracing the surface, the playback controls and
//! time scrubber, the gain sliders, live plots, the metrics and stability panels, comparison
//! and branch runs, and export. UI state lives in plain structs with `*_ui(&mut self, ui)`
//! methods; every change goes through the session's queue and reaches the simulation at the
//! next control step.

use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::Key;
use sim_core::scene::SceneStatic;

pub use super::automation::{Automation, Automator};
pub use super::export_panel::ExportState;
use super::panels::{ComparePanel, GainsPanel, MetricsPanel, Panel, PanelContext, PlaybackPanel};
use super::physics::{PhysicsThread, SharedSession, lock};
use super::plots::PlotsPanel;
use super::session::{Action, Session};
use super::stability_panel::StabilityPanel;
use super::viewport::{ViewportFrame, viewport_ui};
use super::workflow_panel::{Request, WorkflowPanel};
use crate::render::camera::OrbitCamera;

/// The 3-D viewport's usual width / height (the window's middle column over the plots): the
/// camera frames the arm and the part for it on load and on F.
const VIEWPORT_ASPECT: f32 = 1.6;

/// Wall time the simulation may take per frame.
pub const SIM_BUDGET: Duration = Duration::from_millis(8);

/// The application.
pub struct ForceLabApp {
    /// The simulations, shared with the physics thread (see [`Self::session`]).
    pub shared: SharedSession,
    /// The thread that advances the session in wall-clock time (None: the frame does, within
    /// [`SIM_BUDGET`]; the kittest harness runs so, for results that do not depend on timing).
    physics: Option<PhysicsThread>,
    /// Camera of the viewport.
    pub camera: OrbitCamera,
    /// The menu bar (File > Open scenario..., Open log..., Close log).
    pub menu: super::menu::MenuBar,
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
    /// The plots.
    pub plots: PlotsPanel,
    /// Changes, undo, the session's files, the help overlay.
    pub workflow: WorkflowPanel,
    scene: Arc<SceneStatic>,
    /// The session generation `scene` was read at (the renderer re-uploads on a change).
    scene_generation: u64,
    /// The scenario `camera` was framed for.
    scene_name: String,
    last_frame: Instant,
    /// Frames drawn.
    frames: u64,
    /// What runs without a user (exit after, screenshot, frame benchmarks, window stress).
    pub automator: Automator,
    ticked: bool,
    has_gpu: bool,
}

impl ForceLabApp {
    /// A paused app on `session`; `has_gpu` says whether the wgpu viewport was installed.
    pub fn new(session: Session, automation: Automation, has_gpu: bool) -> Self {
        let scene = Arc::new(session.main.sim.scene_static());
        let name = session.base.scenario.name.clone();
        let app = Self {
            camera: crate::render::framing_camera(&scene, &session.main.sim.scene_frame(), VIEWPORT_ASPECT),
            menu: super::menu::MenuBar::default(),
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
            plots: PlotsPanel::default(),
            workflow: WorkflowPanel::new(&name),
            scene_name: session.base.scenario.name.clone(),
            scene,
            scene_generation: session.generation,
            last_frame: Instant::now(),
            frames: 0,
            ticked: false,
            has_gpu,
            shared: Arc::new(std::sync::Mutex::new(session)),
            physics: None,
            automator: Automator::new(automation),
        };
        app.session().playing = app.automator.config.play;
        app
    }

    /// The session, locked (the physics thread waits meanwhile: hold it briefly).
    pub fn session(&self) -> std::sync::MutexGuard<'_, Session> {
        lock(&self.shared)
    }

    /// Moves the simulation onto its own thread (the window does this; see [`super::physics`]).
    pub fn start_physics_thread(&mut self, ctx: &egui::Context) -> std::io::Result<()> {
        let ctx = ctx.clone();
        self.physics = Some(PhysicsThread::spawn(Arc::clone(&self.shared), move || {
            ctx.request_repaint()
        })?);
        Ok(())
    }

    fn refresh_scene(&mut self, s: &Session) {
        if s.generation != self.scene_generation {
            self.scene = Arc::new(s.main.sim.scene_static());
            self.scene_generation = s.generation;
            if s.base.scenario.name != self.scene_name {
                self.camera = crate::render::framing_camera(&self.scene, &s.main.sim.scene_frame(), VIEWPORT_ASPECT);
                self.scene_name = s.base.scenario.name.clone();
            }
            self.playback.cursor_s = None;
        }
    }

    /// Gain and parameter sliders.
    pub fn gains_ui(&mut self, ui: &mut egui::Ui) {
        let shared = Arc::clone(&self.shared);
        self.gains_ui_with(ui, &mut lock(&shared));
    }

    fn gains_ui_with(&mut self, ui: &mut egui::Ui, s: &mut Session) {
        let mut cx = PanelContext {
            session: s,
            stability: self.stability.latest.as_ref().map(|a| &a.summary),
            cursor_s: None,
        };
        self.gains.ui(ui, &mut cx);
    }

    fn keyboard(&mut self, ctx: &egui::Context, s: &mut Session) {
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let (space, right, r, f) = ctx.input(|i| {
            (
                i.key_pressed(Key::Space),
                i.key_pressed(Key::ArrowRight),
                i.key_pressed(Key::R),
                i.key_pressed(Key::F),
            )
        });
        if f {
            self.camera = crate::render::framing_camera(&self.scene, &s.main.sim.scene_frame(), VIEWPORT_ASPECT);
        }
        if space {
            self.playback.toggle_play(s);
        }
        if right {
            s.playing = false;
            s.queue(Action::Step);
        }
        if r {
            s.queue(Action::Reset);
        }
        if !self.workflow.help_open && ctx.input(|i| i.key_pressed(Key::Escape)) {
            self.plots.layout.enlarged = None;
        }
    }

    fn viewport_frame(&self, s: &Session) -> ViewportFrame {
        let run = &s.main;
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
        // The ghost: the measured arm of a log beside the runs, else the comparison or branch.
        let ghost_run = s.compare.as_ref().map(|(_, r)| r).or(s.branch.as_ref());
        let ghost = match &s.measured {
            Some(m) => m.world_from_body_at(until),
            None => ghost_run
                .and_then(|r| r.frame_at(until))
                .map(|f| f.world_from_body.clone()),
        };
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
        let shared = Arc::clone(&self.shared);
        let mut s = lock(&shared);
        self.keyboard(ctx, &mut s);
        if let Some(r) = self.workflow.shortcuts(ctx, &mut s) {
            self.handle(r, &mut s);
        }
        if self.physics.is_none() {
            s.advance(dt, SIM_BUDGET);
        }
        self.refresh_scene(&s);
        self.stability.update(ctx, &s.model, &s.main.sim.params);
        let stability = &mut self.stability;
        self.automator
            .tick(ctx, dt * 1e3, self.frames, &mut s, || stability.wait());
        if s.playing || self.automator.wants_frames() {
            ctx.request_repaint();
        }
        self.ticked = true;
    }

    /// Saves or opens a session (the outcome is a message).
    pub fn handle(&mut self, request: Request, s: &mut Session) {
        let message = match request {
            Request::Save(path) => super::workflow_panel::save_session(s, &self.plots.layout, &path)
                .map(|()| format!("saved the session to {}", path.display())),
            Request::Open(path) => super::workflow_panel::open_session(&path).map(|(session, layout)| {
                *s = session;
                self.plots.layout = layout;
                // Re-read the scene and frame the camera, whatever the generations say.
                self.scene_generation = u64::MAX;
                self.scene_name.clear();
                self.refresh_scene(s);
                format!("opened the session {}", path.display())
            }),
        };
        s.messages.push(message.unwrap_or_else(|e| format!("{e:#}")));
    }

    /// The whole window.
    pub fn window_ui(&mut self, ui: &mut egui::Ui) {
        let ctx = ui.ctx().clone();
        if !self.ticked {
            self.tick(&ctx);
        }
        self.ticked = false;
        if self.automator.timing_floor() {
            // The floor of --bench-frames: what an empty eframe frame costs in this window.
            egui::CentralPanel::default().show(ui, |_| {});
            return;
        }
        let shared = Arc::clone(&self.shared);
        let mut guard = lock(&shared);
        let s: &mut Session = &mut guard;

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
            self.playback.open(&ctx, s, &source);
        }
        egui::Panel::top("menu").show(ui, |ui| self.menu.menu_ui(ui, &mut self.playback, s));
        egui::Panel::top("playback").show(ui, |ui| {
            let mut cx = PanelContext {
                session: &mut *s,
                stability: None,
                cursor_s: None,
            };
            self.playback.ui(ui, &mut cx);
        });
        // The plots first: they span the window's width, under the side panels.
        let plots_height = (ui.available_height() * 0.42).max(220.0);
        egui::Panel::bottom("plots")
            .resizable(true)
            .min_size(180.0)
            .default_size(plots_height)
            .show(ui, |ui| {
                // Fill the panel: its size is the content's, and the plots take what is left.
                ui.set_min_height(ui.available_height());
                let mut cx = PanelContext {
                    session: &mut *s,
                    stability: None,
                    cursor_s: self.playback.cursor_s,
                };
                self.plots.ui(ui, &mut cx);
            });
        self.side_panels_ui(ui, s);
        self.central_ui(ui, s);
        self.workflow.help_ui(&ctx);
    }

    /// The left panel (gains, tuning, compare, workflow, export) and the right one (metrics,
    /// stability). Minimum sizes bring them back after the window was shrunk to a few pixels.
    fn side_panels_ui(&mut self, ui: &mut egui::Ui, s: &mut Session) {
        egui::Panel::left("controls")
            .resizable(true)
            .min_size(250.0)
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let mut cx = PanelContext {
                        session: &mut *s,
                        stability: self.stability.latest.as_ref().map(|a| &a.summary),
                        cursor_s: None,
                    };
                    self.gains.ui(ui, &mut cx);
                    ui.separator();
                    self.gains.tune.ui(ui, &mut cx);
                    ui.separator();
                    self.compare.ui(ui, &mut cx);
                    ui.separator();
                    self.workflow.ui(ui, &mut cx);
                    ui.separator();
                    self.export.ui(ui, &mut cx);
                });
                if let Some(r) = self.workflow.take_request() {
                    self.handle(r, s);
                }
            });
        egui::Panel::right("analysis")
            .resizable(true)
            .min_size(230.0)
            .default_size(280.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    let mut cx = PanelContext {
                        session: &mut *s,
                        stability: None,
                        cursor_s: None,
                    };
                    self.metrics.ui(ui, &mut cx);
                    ui.separator();
                    self.stability.ui(ui, &mut cx);
                });
            });
    }

    /// The 3-D view in the central panel, or a note where there is no GPU renderer.
    fn central_ui(&mut self, ui: &mut egui::Ui, s: &mut Session) {
        // The viewport covers the central panel: no fill under it (on a software rasterizer
        // every covered pixel costs).
        let central = if self.has_gpu {
            egui::CentralPanel::default().frame(egui::Frame::NONE)
        } else {
            egui::CentralPanel::default()
        };
        central.show(ui, |ui| {
            if self.has_gpu {
                let frame = self.viewport_frame(s);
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
