//! The window's side panels, each a plain struct with its UI state and a
//! `*_ui(&mut self, ui, session)` method: every change goes through the session's queue and
//! reaches the simulation at the next control step.

use std::time::{Duration, Instant};

use egui::Color32;
use sim_core::metrics::Metrics;
use sim_core::sim::StabilitySummary;
use sim_core::tuning::{Axis, Gain, Tunable};

use super::measured::MeasuredOverlay;
pub use super::panel::{Panel, PanelContext};
use super::session::{Action, Law, Session};

/// A scenario read and its model built, off the UI thread.
pub type Loaded = (sim_core::scenario::LoadedScenario, sim_core::sim::SimModel);

/// The playback bar: scenario picker and file, controller, play/pause/step/reset, speed, the
/// time scrubber.
#[derive(Default)]
pub struct PlaybackPanel {
    /// Path typed into "open scenario".
    pub open_path: String,
    /// Time cursor while scrubbing (None: live).
    pub cursor_s: Option<f64>,
    /// A scenario being loaded on a thread (its model built, or for a URDF the scenario
    /// generated first): what it is, and where the result comes.
    pub pending: Option<(String, std::sync::mpsc::Receiver<Result<Loaded, String>>)>,
    /// A log being read on a thread (for the scenario's model): its file, and where it comes.
    pub pending_log: Option<(String, std::sync::mpsc::Receiver<Result<MeasuredOverlay, String>>)>,
}

impl PlaybackPanel {
    /// The scenario picker, the file field and its button, and the loading spinner.
    fn files_ui(&mut self, ui: &mut egui::Ui, session: &mut Session) {
        let current = session.base.scenario.name.clone();
        egui::ComboBox::from_label("scenario")
            .selected_text(&current)
            .show_ui(ui, |ui| {
                for (name, _) in crate::scenarios::BUILTIN {
                    if ui.selectable_label(*name == current, *name).clicked() {
                        self.open(ui.ctx(), session, &format!("builtin:{name}"));
                    }
                }
            });
        let label = ui.label("file");
        ui.add(
            egui::TextEdit::singleline(&mut self.open_path)
                .hint_text("scenario.toml")
                .desired_width(110.0),
        )
        .labelled_by(label.id);
        if ui
        .button("open")
        .on_hover_text("a scenario TOML, a robot's URDF (a crack scenario is generated for it: forcelab scenario new), or a log of the robot (.csv, a ROS 2 bag .mcap, or a ForceLab recording .rrd, as forcelab fit reads it) to draw beside the runs; files can also be dropped on the window")
        .clicked()
        && !self.open_path.trim().is_empty()
    {
        let path = self.open_path.trim().to_string();
        self.open(ui.ctx(), session, &path);
    }
        self.poll_pending(session);
        let loading = (self.pending.as_ref().map(|(w, _)| w)).or(self.pending_log.as_ref().map(|(w, _)| w));
        if let Some(what) = loading {
            ui.spinner();
            ui.label(format!("loading {what}"));
        }
    }

    /// The controller picker, play / step / reset, the speed and what the run achieves.
    fn run_controls_ui(&mut self, ui: &mut egui::Ui, session: &mut Session) {
        ui.separator();
        let law = session.law;
        egui::ComboBox::from_label("controller")
            .selected_text(law.label())
            .show_ui(ui, |ui| {
                for choice in Law::CHOICES {
                    if ui.selectable_label(choice == law, choice.label()).clicked() && choice != law {
                        session.queue(Action::SetLaw(choice));
                    }
                }
            })
            .response
            .on_hover_text("the force law; switching starts the run again from t = 0 and keeps the tuned values");
        ui.separator();
        let play_label = if session.playing { "pause" } else { "play" };
        if ui.button(play_label).clicked() {
            self.toggle_play(session);
        }
        if ui.button("step").clicked() {
            session.playing = false;
            session.queue(Action::Step);
        }
        if ui.button("reset").clicked() {
            session.queue(Action::Reset);
        }
        ui.add(
            egui::Slider::new(&mut session.speed, 0.1..=10.0)
                .logarithmic(true)
                .suffix("x")
                .text("speed"),
        )
        .on_hover_text("simulated seconds per wall second (x real time)");
        ui.checkbox(&mut session.max_speed, "max")
            .on_hover_text("as fast as possible: simulate as fast as the physics thread can, ignoring the speed");
        if session.playing && session.max_speed {
            ui.label(format!("running at {:.1}x", session.achieved_speed));
        } else if session.playing && session.achieved_speed + 1e-3 < 0.9 * session.speed {
            ui.colored_label(
                Color32::from_rgb(200, 120, 0),
                format!("running at {:.2}x (the physics cannot keep up)", session.achieved_speed),
            );
        }
    }

    /// Play or pause (a finished run starts again); back to live.
    pub fn toggle_play(&mut self, session: &mut Session) {
        if session.main.done() {
            session.queue(Action::Reset);
            session.playing = true;
        } else {
            session.playing = !session.playing;
        }
        self.cursor_s = None;
    }

    /// Opens a scenario (a file or builtin:NAME), or a URDF or xacro file: then the paper's crack task is
    /// generated for that arm (the placement search and the check run take seconds). Either way
    /// the scenario is read and its model built on a thread, and swapped in when done, so the
    /// window and the physics thread never wait for it; a spinner shows meanwhile.
    pub fn open(&mut self, ctx: &egui::Context, session: &mut Session, source: &str) {
        if super::measured::is_log(source) {
            self.open_log(ctx, session, source);
            return;
        }
        if let Some((what, _)) = &self.pending {
            session
                .messages
                .push(format!("still loading {what}: try again when it is done"));
            return;
        }
        let is_urdf = std::path::Path::new(source)
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
            || sim_core::urdf::is_xacro(std::path::Path::new(source));
        let (tx, rx) = std::sync::mpsc::channel();
        let ctx = ctx.clone();
        let path = std::path::PathBuf::from(source);
        std::thread::spawn(move || {
            let loaded = if is_urdf {
                generate_for(&path)
            } else {
                crate::scenarios::load(&path).map_err(|e| format!("{e:#}"))
            };
            let result = loaded.and_then(|l| {
                let model =
                    sim_core::sim::SimModel::new(l.clone()).map_err(|e| format!("building {}: {e}", l.source_name))?;
                Ok((l, model))
            });
            // The window may have closed meanwhile; nothing waits for the result then.
            let _ = tx.send(result);
            ctx.request_repaint();
        });
        self.pending = Some((source.to_string(), rx));
    }

    /// Reads a log on a thread for the scenario's model; [`Self::poll_pending`] puts it beside
    /// the runs.
    pub fn open_log(&mut self, ctx: &egui::Context, session: &mut Session, source: &str) {
        let options = match session.log_options.options() {
            Ok(o) => o,
            Err(e) => {
                session.messages.push(format!("{source}: not opened: {e}"));
                return;
            }
        };
        let (tx, rx) = std::sync::mpsc::channel();
        let ctx = ctx.clone();
        let path = std::path::PathBuf::from(source);
        let model = std::sync::Arc::clone(&session.model);
        std::thread::spawn(move || {
            // The window may have closed meanwhile; nothing waits for the result then.
            let _ = tx.send(MeasuredOverlay::open(&path, model, &options));
            ctx.request_repaint();
        });
        self.pending_log = Some((source.to_string(), rx));
    }

    /// Takes a finished log, if any: beside the runs, aligned with the main run by the
    /// contact onsets where it has touched.
    fn poll_log(&mut self, session: &mut Session) {
        let Some((_, rx)) = &self.pending_log else { return };
        let result = match rx.try_recv() {
            Err(std::sync::mpsc::TryRecvError::Empty) => return,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                Err("the log reading thread stopped without a result".to_string())
            }
            Ok(result) => result,
        };
        self.pending_log = None;
        match result {
            Ok(mut overlay) if overlay.is_for(&session.model) => {
                // Not yet touched: the log stays at t = 0 (the Compare panel aligns later).
                let _ = overlay.align_with(&session.main.sim.data.trace);
                for note in &overlay.log.notes {
                    session.messages.push(format!("{}: {note}", overlay.source));
                }
                session.measured = Some(overlay);
            }
            Ok(overlay) => session.messages.push(format!(
                "{}: the scenario changed while it was read; open it again",
                overlay.source
            )),
            Err(e) => session.messages.push(e),
        }
    }

    /// Takes a finished scenario and its model, if any.
    fn poll_pending(&mut self, session: &mut Session) {
        self.poll_log(session);
        let Some((_, rx)) = &self.pending else { return };
        match rx.try_recv() {
            Ok(Ok(loaded)) => {
                let (loaded, model) = loaded;
                session.queue(Action::LoadBuilt(
                    Box::new(loaded),
                    super::session::BuiltModel(std::sync::Arc::new(model)),
                ));
                self.pending = None;
            }
            Ok(Err(e)) => {
                session.messages.push(e);
                self.pending = None;
            }
            Err(std::sync::mpsc::TryRecvError::Empty) => {}
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                session
                    .messages
                    .push("the scenario loading thread stopped without a result".to_string());
                self.pending = None;
            }
        }
    }
}

impl Panel for PlaybackPanel {
    /// The playback bar: scenario picker, controller, play/pause/step/reset, speed, scrubber.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let session = &mut *cx.session;
        ui.horizontal_wrapped(|ui| {
            self.files_ui(ui, session);
            self.run_controls_ui(ui, session);
        });
        ui.horizontal(|ui| {
            let now = session.main.sim.data.state.time_s;
            let mut t = self.cursor_s.unwrap_or(now);
            let width = (ui.available_width() - 260.0).max(100.0);
            ui.spacing_mut().slider_width = width;
            let r = ui.add(
                egui::Slider::new(&mut t, 0.0..=now.max(1e-3))
                    .text("time (s)")
                    .fixed_decimals(3),
            );
            if r.changed() {
                session.playing = false;
                self.cursor_s = Some(t.min(now));
            }
            if self.cursor_s.is_some() && ui.button("live").clicked() {
                self.cursor_s = None;
            }
            ui.label(format!("of {:.1} s", session.main.sim.model.loaded.scenario.duration_s));
        });
        if let Some(e) = &session.main.error {
            ui.colored_label(Color32::RED, format!("simulation stopped: {e}"));
        }
    }
}

/// A crack scenario for the URDF at `urdf` (the rules of `forcelab scenario new`), loaded.
fn generate_for(urdf: &std::path::Path) -> Result<sim_core::scenario::LoadedScenario, String> {
    use sim_core::generate::{NewScenarioOptions, NewTask, new_scenario};
    let absolute = urdf
        .canonicalize()
        .map_err(|e| format!("{}: cannot open: {e}", urdf.display()))?;
    let options = NewScenarioOptions {
        task: NewTask::Crack,
        tool_link: None,
        force_desired_n: 20.0,
        package_paths: Vec::new(),
        xacro_args: Vec::new(),
        workpiece: None,
        strict_inertia: false,
    };
    let generated = new_scenario(&absolute, &absolute.display().to_string(), &options)
        .map_err(|e| format!("{}: cannot generate a scenario: {}", urdf.display(), e.message))?;
    let name = format!("{} (generated)", urdf.display());
    sim_core::scenario::load_str(&generated.toml, &name, std::path::Path::new(".")).map_err(|e| format!("{name}: {e}"))
}

/// The gain and parameter sliders (with the stability bounds in their tooltips).
pub struct GainsPanel {
    /// Force arrow scale, m per N.
    pub arrow_m_per_n: f32,
    /// The Tune panel (its checkboxes sit beside the sliders).
    pub tune: super::tune_panel::TunePanel,
}

impl Default for GainsPanel {
    fn default() -> Self {
        Self {
            arrow_m_per_n: crate::render::ARROW_M_PER_N,
            tune: Default::default(),
        }
    }
}

impl GainsPanel {
    fn slider(
        &mut self,
        ui: &mut egui::Ui,
        session: &mut Session,
        st: Option<&StabilitySummary>,
        t: Tunable,
        text: &str,
        logarithmic: bool,
    ) {
        let Some(mut v) = session.shown_value(t) else {
            return;
        };
        // The slider's range widened to the value the scenario gives: egui clamps a value
        // outside the range, which would quietly change the run (the PUMA experiments' m = 50
        // and k = 11844 lie above the default ranges).
        let (lo, hi) = t.range();
        let (lo, hi) = (lo.min(v), hi.max(v));
        let response = ui
            .horizontal(|ui| {
                self.tune.checkbox(ui, t);
                ui.add(
                    egui::Slider::new(&mut v, lo..=hi)
                        .logarithmic(logarithmic)
                        .text(format!("{text} ({})", t.unit())),
                )
            })
            .inner;
        let tip = Self::tooltip(t, st);
        let response = response.on_hover_text(tip);
        if response.changed() {
            session.queue(Action::Set(t, v));
        }
    }

    fn tooltip(t: Tunable, summary: Option<&StabilitySummary>) -> String {
        let (lo, hi) = t.range();
        let mut s = format!("{}: {lo}..{hi} {}", t.path(), t.unit());
        match (t, summary) {
            (Tunable::Gamma, Some(st)) => {
                let small = st.gamma_bound.map_or(f64::NAN, |b| b.limit());
                let bounce = st.bouncing.and_then(|b| b.gamma_max).unwrap_or(f64::NAN);
                s += &format!(
                    "\nsmall-signal bound gamma < {small:.4} (whole loop, standing in contact)\nbouncing boundary gamma < {bounce:.4} (the approach, simulated)\ncontinuous bound lambda b/m = {:.4}",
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
}

impl Panel for GainsPanel {
    /// Gain and parameter sliders.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let session = &mut *cx.session;
        let st = cx.stability;
        ui.heading("Gains");
        for (axis, name) in [(Axis::Force, "force"), (Axis::Lateral, "lateral"), (Axis::Path, "path")] {
            egui::CollapsingHeader::new(format!("{name} axis"))
                .default_open(axis == Axis::Force)
                .show(ui, |ui| {
                    self.slider(
                        ui,
                        session,
                        st,
                        Tunable::Gain(axis, Gain::M),
                        &format!("{name} m"),
                        true,
                    );
                    self.slider(
                        ui,
                        session,
                        st,
                        Tunable::Gain(axis, Gain::B),
                        &format!("{name} b"),
                        false,
                    );
                    self.slider(
                        ui,
                        session,
                        st,
                        Tunable::Gain(axis, Gain::K),
                        &format!("{name} k"),
                        false,
                    );
                });
        }
        ui.separator();
        self.slider(ui, session, st, Tunable::Gamma, "gamma", false);
        self.slider(ui, session, st, Tunable::Alpha, "alpha", true);
        self.slider(ui, session, st, Tunable::ForceDesired, "f_d", false);
        self.slider(ui, session, st, Tunable::Stiffness, "k_e", true);
        self.slider(ui, session, st, Tunable::SensorNoise, "sensor noise", false);
        self.slider(ui, session, st, Tunable::PathSpeed, "path speed", false);
        // The control rate must divide the physics rate: offer the divisors.
        let physics_hz = session.main.sim.model.loaded.scenario.simulation.physics_rate_hz;
        let current = Tunable::ControlRate.value(&session.main.sim).unwrap_or(1000.0);
        egui::ComboBox::from_label("control rate (Hz)")
            .selected_text(format!("{current:.0}"))
            .show_ui(ui, |ui| {
                for hz in [250.0, 500.0, 1000.0, 2000.0, 2500.0, 5000.0] {
                    let ratio = physics_hz / hz;
                    if (ratio - ratio.round()).abs() < 1e-9
                        && ratio >= 1.0
                        && ui.selectable_label(hz == current, format!("{hz:.0}")).clicked()
                    {
                        session.queue(Action::Set(Tunable::ControlRate, hz));
                    }
                }
            })
            .response
            .on_hover_text(Self::tooltip(Tunable::ControlRate, st));
        ui.add(
            egui::Slider::new(&mut self.arrow_m_per_n, 0.0005..=0.05)
                .logarithmic(true)
                .text("arrow scale (m/N)"),
        );
    }
}

/// The comparison run and the branch.
#[derive(Default)]
pub struct ComparePanel;

impl Panel for ComparePanel {
    /// Compare and branch.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let session = &mut *cx.session;
        ui.heading("Compare");
        let current = session.compare.as_ref().map(|(k, _)| *k);
        egui::ComboBox::from_label("second controller")
            .selected_text(current.map_or("none", Law::label))
            .show_ui(ui, |ui| {
                if ui.selectable_label(current.is_none(), "none").clicked() {
                    session.queue(Action::Compare(None));
                }
                for k in Law::ALL {
                    if ui.selectable_label(current == Some(k), k.label()).clicked() {
                        session.queue(Action::Compare(Some(k)));
                    }
                }
            });
        log_ui(ui, session);
        ui.horizontal(|ui| {
            if ui
                .button("branch here")
                .on_hover_text("copy the run now; it carries on with the current gains while you change them")
                .clicked()
            {
                session.queue(Action::Branch);
            }
            if session.branch.is_some() {
                ui.label(format!("branched at {:.3} s", session.branch_time_s));
                if ui.button("clear").clicked() {
                    session.queue(Action::ClearBranch);
                }
            }
        });
    }
}

/// A log beside the runs: its file, its lag (set by hand or by the contact onsets), close.
fn log_ui(ui: &mut egui::Ui, session: &mut Session) {
    session.log_options.options_ui(ui);
    let Some(m) = session.measured.as_mut() else {
        ui.weak("a log of the robot (.csv, .mcap, .rrd): open it as a scenario is opened, or drop it");
        return;
    };
    let name = std::path::Path::new(&m.source)
        .file_name()
        .map_or(m.source.clone(), |n| n.to_string_lossy().into_owned());
    ui.label(format!("log: {name} ({} samples)", m.log.len()))
        .on_hover_text(&m.source);
    let mut lag = m.lag_s;
    let mut close = false;
    ui.horizontal(|ui| {
        let r = ui
            .add(egui::DragValue::new(&mut lag).speed(0.001).suffix(" s").prefix("lag "))
            .on_hover_text("the log's time minus the lag is the run's");
        if r.changed() && lag.is_finite() {
            m.set_lag(lag);
        }
        if ui
            .button("align")
            .on_hover_text("by the contact onsets and the force's cross-correlation, as forcelab compare aligns")
            .clicked()
            && let Err(e) = m.align_with(&session.main.sim.data.trace)
        {
            session.messages.push(e);
        }
        close = ui.button("close log").clicked();
    });
    if close {
        session.measured = None;
    }
}

/// The main run's metrics, recomputed four times a second.
#[derive(Default)]
pub struct MetricsPanel {
    latest: Option<(Metrics, Instant)>,
}

impl Panel for MetricsPanel {
    /// Metrics of the main run (and the comparison), refreshed four times a second.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let session = &*cx.session;
        ui.heading("Metrics");
        let stale = self
            .latest
            .as_ref()
            .is_none_or(|(_, at)| at.elapsed() > Duration::from_millis(250));
        if stale {
            self.latest = Some((session.main.sim.metrics(), Instant::now()));
        }
        let Some((m, _)) = &self.latest else {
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
                ("separations", m.separations.to_string()),
                ("min manipulability", opt(m.min_manipulability_m3, "m^3")),
            ] {
                ui.label(k);
                ui.label(v);
                ui.end_row();
            }
        });
    }
}
