//! The ForceLab window: a 3-D viewport of the arm tracing the surface, the playback controls and
//! time scrubber, the gain sliders, live plots, the metrics and stability panels, comparison
//! and branch runs, and export. UI state lives in plain structs with `*_ui(&mut self, ui)`
//! methods; every change goes through the session's queue and reaches the simulation at the
//! next control step.

use std::sync::Arc;
use std::time::{Duration, Instant};

use egui::{Color32, Key};
use egui_plot::LineStyle;
use sim_core::metrics::Metrics;
use sim_core::scene::SceneStatic;
use sim_core::tuning::{Axis, Gain, Tunable};

pub use super::automation::Automation;
pub use super::export_panel::ExportState;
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
    /// Time cursor while scrubbing (None: live).
    pub cursor_s: Option<f64>,
    /// Stability panel.
    pub stability: StabilityPanel,
    /// Export panel.
    pub export: ExportState,
    /// Path typed into "open scenario".
    pub open_path: String,
    /// Force arrow scale, m per N.
    pub arrow_m_per_n: f32,
    scene: Arc<SceneStatic>,
    /// The session generation `scene` was read at (the renderer re-uploads on a change).
    scene_generation: u64,
    /// The scenario `camera` was framed for.
    scene_name: String,
    metrics: Option<(Metrics, Instant)>,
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
            cursor_s: None,
            stability: StabilityPanel::default(),
            export: ExportState {
                rrd: format!("{name}.rrd"),
                csv: format!("{name}.csv"),
                png: format!("{name}.png"),
            },
            open_path: String::new(),
            arrow_m_per_n: crate::render::ARROW_M_PER_N,
            scene_name: session.base.scenario.name.clone(),
            scene,
            scene_generation: session.generation,
            metrics: None,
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
            self.cursor_s = None;
        }
    }

    /// The playback bar: scenario picker, controller, play/pause/step/reset, speed, scrubber.
    pub fn playback_ui(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let current = self.session.base.scenario.name.clone();
            egui::ComboBox::from_label("scenario")
                .selected_text(&current)
                .show_ui(ui, |ui| {
                    for (name, _) in crate::scenarios::BUILTIN {
                        if ui.selectable_label(*name == current, *name).clicked() {
                            self.load(&format!("builtin:{name}"));
                        }
                    }
                });
            let label = ui.label("file");
            ui.add(
                egui::TextEdit::singleline(&mut self.open_path)
                    .hint_text("scenario.toml")
                    .desired_width(140.0),
            )
            .labelled_by(label.id);
            if ui.button("open").clicked() && !self.open_path.trim().is_empty() {
                let path = self.open_path.trim().to_string();
                self.load(&path);
            }
            ui.separator();
            let law = self.session.law;
            egui::ComboBox::from_label("controller")
                .selected_text(law.label())
                .show_ui(ui, |ui| {
                    for choice in Law::CHOICES {
                        if ui.selectable_label(choice == law, choice.label()).clicked() && choice != law {
                            self.session.queue(Action::SetLaw(choice));
                        }
                    }
                })
                .response
                .on_hover_text("the force law; switching starts the run again from t = 0 and keeps the tuned values");
            ui.separator();
            let play_label = if self.session.playing { "pause" } else { "play" };
            if ui.button(play_label).clicked() {
                self.toggle_play();
            }
            if ui.button("step").clicked() {
                self.session.playing = false;
                self.session.queue(Action::Step);
            }
            if ui.button("reset").clicked() {
                self.session.queue(Action::Reset);
            }
            ui.add(
                egui::Slider::new(&mut self.session.speed, 0.1..=10.0)
                    .logarithmic(true)
                    .text("speed (x real time)"),
            );
            if self.session.playing && self.session.achieved_speed + 1e-3 < 0.9 * self.session.speed {
                ui.colored_label(
                    Color32::from_rgb(200, 120, 0),
                    format!(
                        "running at {:.2}x (the physics cannot keep up)",
                        self.session.achieved_speed
                    ),
                );
            }
        });
        ui.horizontal(|ui| {
            let now = self.session.main.sim.data.state.time_s;
            let mut t = self.cursor_s.unwrap_or(now);
            let width = (ui.available_width() - 260.0).max(100.0);
            ui.spacing_mut().slider_width = width;
            let r = ui.add(
                egui::Slider::new(&mut t, 0.0..=now.max(1e-3))
                    .text("time (s)")
                    .fixed_decimals(3),
            );
            if r.changed() {
                self.session.playing = false;
                self.cursor_s = Some(t.min(now));
            }
            if self.cursor_s.is_some() && ui.button("live").clicked() {
                self.cursor_s = None;
            }
            ui.label(format!(
                "of {:.1} s",
                self.session.main.sim.model.loaded.scenario.duration_s
            ));
        });
        if let Some(e) = &self.session.main.error {
            ui.colored_label(Color32::RED, format!("simulation stopped: {e}"));
        }
    }

    fn toggle_play(&mut self) {
        if self.session.main.done() {
            self.session.queue(Action::Reset);
            self.session.playing = true;
        } else {
            self.session.playing = !self.session.playing;
        }
        self.cursor_s = None;
    }

    fn load(&mut self, source: &str) {
        match crate::scenarios::load(std::path::Path::new(source)) {
            Ok(loaded) => self.session.queue(Action::Load(Box::new(loaded))),
            Err(e) => self.session.messages.push(format!("{e:#}")),
        }
    }

    fn slider(&mut self, ui: &mut egui::Ui, t: Tunable, text: &str, logarithmic: bool) {
        let Some(mut v) = self.session.shown_value(t) else {
            return;
        };
        let (lo, hi) = t.range();
        let response = ui.add(
            egui::Slider::new(&mut v, lo..=hi)
                .logarithmic(logarithmic)
                .text(format!("{text} ({})", t.unit())),
        );
        let tip = self.tooltip(t);
        let response = response.on_hover_text(tip);
        if response.changed() {
            self.session.queue(Action::Set(t, v));
        }
    }

    fn tooltip(&self, t: Tunable) -> String {
        let (lo, hi) = t.range();
        let mut s = format!("{}: {lo}..{hi} {}", t.path(), t.unit());
        let summary = self.stability.latest.as_ref().map(|a| &a.summary);
        match (t, summary) {
            (Tunable::Gamma, Some(st)) => {
                let discrete = st.gamma_bound.map_or(f64::NAN, |b| b.limit());
                s += &format!(
                    "\nstable for gamma < {discrete:.4} (discrete, TDE + friction)\ncontinuous bound lambda b/m = {:.4}",
                    st.gamma_bound_continuous
                );
            }
            (Tunable::Alpha, Some(st)) => {
                s += &format!(
                    "\nTDE stable for alpha < {:.3} at the start pose",
                    st.alpha_bound_at_start
                );
            }
            (Tunable::Gain(Axis::Force, Gain::B | Gain::M), Some(st)) => {
                s += &format!(
                    "\nsets the gamma bound lambda b/m = {:.4} (now)",
                    st.gamma_bound_continuous
                );
            }
            (Tunable::ControlRate, _) => s += "\nchanging it restarts the run from t = 0",
            _ => {}
        }
        s
    }

    /// Gain and parameter sliders.
    pub fn gains_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Gains");
        for (axis, name) in [(Axis::Force, "force"), (Axis::Lateral, "lateral"), (Axis::Path, "path")] {
            egui::CollapsingHeader::new(format!("{name} axis"))
                .default_open(axis == Axis::Force)
                .show(ui, |ui| {
                    self.slider(ui, Tunable::Gain(axis, Gain::M), &format!("{name} m"), true);
                    self.slider(ui, Tunable::Gain(axis, Gain::B), &format!("{name} b"), false);
                    self.slider(ui, Tunable::Gain(axis, Gain::K), &format!("{name} k"), false);
                });
        }
        ui.separator();
        self.slider(ui, Tunable::Gamma, "gamma", false);
        self.slider(ui, Tunable::Alpha, "alpha", true);
        self.slider(ui, Tunable::ForceDesired, "f_d", false);
        self.slider(ui, Tunable::Stiffness, "k_e", true);
        self.slider(ui, Tunable::SensorNoise, "sensor noise", false);
        self.slider(ui, Tunable::PathSpeed, "path speed", false);
        // The control rate must divide the physics rate: offer the divisors.
        let physics_hz = self.session.main.sim.model.loaded.scenario.simulation.physics_rate_hz;
        let current = Tunable::ControlRate.value(&self.session.main.sim).unwrap_or(1000.0);
        egui::ComboBox::from_label("control rate (Hz)")
            .selected_text(format!("{current:.0}"))
            .show_ui(ui, |ui| {
                for hz in [250.0, 500.0, 1000.0, 2000.0, 2500.0, 5000.0] {
                    let ratio = physics_hz / hz;
                    if (ratio - ratio.round()).abs() < 1e-9
                        && ratio >= 1.0
                        && ui.selectable_label(hz == current, format!("{hz:.0}")).clicked()
                    {
                        self.session.queue(Action::Set(Tunable::ControlRate, hz));
                    }
                }
            })
            .response
            .on_hover_text(self.tooltip(Tunable::ControlRate));
        ui.add(
            egui::Slider::new(&mut self.arrow_m_per_n, 0.0005..=0.05)
                .logarithmic(true)
                .text("arrow scale (m/N)"),
        );
    }

    /// Compare and branch.
    pub fn compare_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Compare");
        let current = self.session.compare.as_ref().map(|(k, _)| *k);
        egui::ComboBox::from_label("second controller")
            .selected_text(current.map_or("none", Law::label))
            .show_ui(ui, |ui| {
                if ui.selectable_label(current.is_none(), "none").clicked() {
                    self.session.queue(Action::Compare(None));
                }
                for k in Law::ALL {
                    if ui.selectable_label(current == Some(k), k.label()).clicked() {
                        self.session.queue(Action::Compare(Some(k)));
                    }
                }
            });
        ui.horizontal(|ui| {
            if ui
                .button("branch here")
                .on_hover_text("copy the run now; it carries on with the current gains while you change them")
                .clicked()
            {
                self.session.queue(Action::Branch);
            }
            if self.session.branch.is_some() {
                ui.label(format!("branched at {:.3} s", self.session.branch_time_s));
                if ui.button("clear").clicked() {
                    self.session.queue(Action::ClearBranch);
                }
            }
        });
    }

    /// Metrics of the main run (and the comparison), refreshed four times a second.
    pub fn metrics_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("Metrics");
        let stale = self
            .metrics
            .as_ref()
            .is_none_or(|(_, at)| at.elapsed() > Duration::from_millis(250));
        if stale {
            self.metrics = Some((self.session.main.sim.metrics(), Instant::now()));
        }
        let Some((m, _)) = &self.metrics else {
            return;
        };
        let opt = |v: Option<f64>, unit: &str| v.map_or("-".to_string(), |x| format!("{x:.3} {unit}"));
        egui::Grid::new("metrics").num_columns(2).show(ui, |ui| {
            for (k, v) in [
                ("first contact", opt(m.first_contact_time_s, "s")),
                ("impact peak", opt(m.impact_peak_n, "N")),
                ("overshoot", opt(m.overshoot_percent, "%")),
                ("settling (5 %)", opt(m.settling_time_s, "s")),
                ("RMS error moving", opt(m.rms_error_moving_n, "N")),
                ("max |error| moving", opt(m.max_abs_error_moving_n, "N")),
                ("contact losses", m.contact_losses.to_string()),
            ] {
                ui.label(k);
                ui.label(v);
                ui.end_row();
            }
        });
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
            self.toggle_play();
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
        let frame = match self.cursor_s {
            Some(t) => run.frame_at(t).cloned().unwrap_or(live),
            None => live,
        };
        let until = frame.time_s;
        let tip_path_world_m = run
            .history
            .iter()
            .filter(|f| f.time_s <= until + 1e-9 && f.time_s >= until - 2.0)
            .map(|f| f.tip_world_m)
            .collect();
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
            ghost,
            camera: self.camera,
            arrow_m_per_n: self.arrow_m_per_n,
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
                plots_ui(ui, &runs, self.cursor_s);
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
