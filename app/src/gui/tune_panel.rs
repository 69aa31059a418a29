//! The Tune panel: the parameters ticked beside their sliders, an objective and a margin; Tune
//! runs [`crate::tune`]'s Nelder-Mead on a thread (the window stays live) with its progress and
//! a small convergence plot; when it finishes (or on "apply best so far") the sliders move to the
//! best point and the untuned run stays as the branch overlay, so the two are drawn together.

use super::panel::{Panel, PanelContext};
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};
use std::sync::{Arc, Mutex};

use egui_plot::{Line, Plot, PlotPoints};
use sim_core::tuning::Tunable;

use super::session::{Action, Session};
use crate::tune::search::{self, Budget, Method};
use crate::tune::{Aggregate, Metric, Objective, Problem, TuneSpec, Vary};

/// What a finished search found.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneResult {
    /// The best point's values.
    pub values: Vec<(Tunable, f64)>,
    /// Its objective.
    pub objective: f64,
    /// The objective at the values the search started from (None: not acceptable there).
    pub start_objective: Option<f64>,
    /// Points evaluated.
    pub points: usize,
    /// Why the search ended (converged, the budget, stopped).
    pub ending: String,
}

/// A search's progress, shared with its thread.
#[derive(Clone, Debug, Default)]
struct Progress {
    points: usize,
    best: Option<(Vec<f64>, f64)>,
    curve: Vec<[f64; 2]>,
}

struct Job {
    tunables: Vec<Tunable>,
    stop: Arc<AtomicBool>,
    progress: Arc<Mutex<Progress>>,
    done: Receiver<Result<TuneResult, String>>,
}

/// The panel's state.
pub struct TunePanel {
    /// The parameters to tune (the checkboxes beside the sliders).
    pub selected: BTreeSet<Tunable>,
    /// Minimised.
    pub objective: Metric,
    /// gamma and alpha at most this fraction of their bounds.
    pub margin: f64,
    /// Points the search may evaluate.
    pub max_points: usize,
    job: Option<Job>,
    /// The last finished search.
    pub result: Option<TuneResult>,
    /// The last failure.
    pub error: Option<String>,
    /// "apply best so far" was pressed while the search ran (the end does not apply again).
    applied_during_run: bool,
}

impl Default for TunePanel {
    fn default() -> Self {
        Self {
            selected: BTreeSet::new(),
            objective: Metric::Rms,
            margin: 0.9,
            max_points: 60,
            job: None,
            result: None,
            error: None,
            applied_during_run: false,
        }
    }
}

/// The box searched around a parameter's current value: a factor of 3 either way on a log
/// scale (a zero value: the slider's range).
/// The search on its thread: Nelder-Mead from the sliders' values (the first candidate),
/// reporting into `progress`; the best acceptable point.
fn search_thread(
    base: &sim_core::scenario::LoadedScenario,
    spec: TuneSpec,
    start: &[f64],
    max_points: usize,
    stop: &AtomicBool,
    progress: &Mutex<Progress>,
    chosen: &[Tunable],
) -> anyhow::Result<TuneResult> {
    let problem = Problem::new(base, spec)?;
    let start_eval = problem.evaluate(start);
    let budget = Budget {
        max_points,
        particles: 6,
        seed: 1,
        tolerance: 1e-3,
        patience: 0,
    };
    let outcome = search::run(
        &problem,
        Method::NelderMead,
        budget,
        Some(&start_eval),
        stop,
        |points, best| {
            // A poisoned lock only means a panicking reader; the values are still valid.
            let mut p = progress.lock().unwrap_or_else(|e| e.into_inner());
            p.points = points;
            if let Some(b) = best.and_then(|b| b.objective.map(|o| (b.values.clone(), o))) {
                p.curve.push([points as f64, b.1]);
                p.best = Some(b);
            }
        },
    )?;
    let best = outcome.best.map(|i| &outcome.records[i].2).ok_or_else(|| {
        anyhow::anyhow!(
            "no point within the {:.0} % margin was found",
            100.0 * problem.spec.margin.unwrap_or(1.0)
        )
    })?;
    Ok(TuneResult {
        values: chosen.iter().copied().zip(best.values.iter().copied()).collect(),
        objective: best.objective.unwrap_or(f64::NAN),
        start_objective: start_eval.acceptable().then_some(start_eval.objective).flatten(),
        points: outcome.records.len(),
        ending: outcome.ending.describe(max_points),
    })
}

fn box_around(t: Tunable, value: f64) -> Vary {
    let (lo, hi) = if value > 0.0 {
        (value / 3.0, value * 3.0)
    } else {
        t.range()
    };
    Vary {
        name: t.path().to_string(),
        lo,
        hi,
        log: value > 0.0,
    }
}

impl TunePanel {
    /// Whether a search runs.
    pub fn running(&self) -> bool {
        self.job.is_some()
    }

    /// The checkbox drawn beside a slider.
    pub fn checkbox(&mut self, ui: &mut egui::Ui, t: Tunable) {
        let mut on = self.selected.contains(&t);
        let r = ui.checkbox(&mut on, "").on_hover_text(format!("tune {}", t.path()));
        // The accessible name the tests (and screen readers) find it by.
        r.widget_info(|| egui::WidgetInfo::selected(egui::Role::CheckBox, true, on, format!("tune {}", t.path())));
        if r.changed() {
            if on {
                self.selected.insert(t);
            } else {
                self.selected.remove(&t);
            }
        }
    }

    fn start(&mut self, session: &Session) {
        let tunables: Vec<Tunable> = self.selected.iter().copied().collect();
        let mut vary = Vec::new();
        for &t in &tunables {
            let Some(v) = session.shown_value(t) else { continue };
            vary.push(box_around(t, v));
        }
        // Everything else as the sliders have it now.
        let fixed: Vec<(String, f64)> = session
            .overrides
            .iter()
            .filter(|(t, _)| !self.selected.contains(t) && **t != Tunable::ControlRate)
            .map(|(t, v)| (t.path().to_string(), *v))
            .collect();
        let start: Vec<f64> = tunables.iter().filter_map(|t| session.shown_value(*t)).collect();
        let spec = TuneSpec {
            vary,
            objective: Objective(vec![(1.0, self.objective)]),
            require: Vec::new(),
            margin: Some(self.margin),
            stiffness_range: None,
            robust: Vec::new(),
            robust_samples: 1,
            aggregate: Aggregate::Worst,
            fixed,
        };
        let base = session.base.clone();
        let stop = Arc::new(AtomicBool::new(false));
        let progress = Arc::new(Mutex::new(Progress::default()));
        let (tx, done) = std::sync::mpsc::channel();
        let (stop_t, progress_t, chosen) = (stop.clone(), progress.clone(), tunables.clone());
        let max_points = self.max_points;
        std::thread::spawn(move || {
            let result = search_thread(&base, spec, &start, max_points, &stop_t, &progress_t, &chosen);
            // The window may have closed: nobody to tell.
            let _ = tx.send(result.map_err(|e| format!("{e:#}")));
        });
        self.error = None;
        self.applied_during_run = false;
        self.job = Some(Job {
            tunables,
            stop,
            progress,
            done,
        });
    }

    fn apply(values: &[(Tunable, f64)], session: &mut Session) {
        // The untuned run goes on as the branch overlay; the main run takes the tuned values.
        session.queue(Action::Branch);
        for (t, v) in values {
            session.queue(Action::Set(*t, *v));
        }
    }

    /// Collects a finished search; its best point goes onto the sliders at once.
    fn poll(&mut self, session: &mut Session) {
        let Some(job) = &self.job else { return };
        match job.done.try_recv() {
            Ok(Ok(r)) => {
                if !self.applied_during_run {
                    Self::apply(&r.values, session);
                }
                self.result = Some(r);
                self.job = None;
            }
            Ok(Err(e)) => {
                self.error = Some(e);
                self.job = None;
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => {
                self.error = Some("the tuning thread ended without a result".into());
                self.job = None;
            }
        }
    }

    /// Tune, stop, and apply the best point so far.
    fn buttons_ui(&mut self, ui: &mut egui::Ui, session: &mut Session) {
        ui.horizontal(|ui| {
            let can_start = !self.running() && !self.selected.is_empty();
            if ui.add_enabled(can_start, egui::Button::new("Tune")).clicked() {
                self.start(session);
            }
            if self.running() {
                if ui.button("stop").clicked()
                    && let Some(job) = &self.job
                {
                    job.stop.store(true, Ordering::SeqCst);
                }
                let best = self.job.as_ref().and_then(|j| {
                    let p = j.progress.lock().unwrap_or_else(|e| e.into_inner());
                    p.best
                        .clone()
                        .map(|(v, _)| j.tunables.iter().copied().zip(v).collect::<Vec<_>>())
                });
                if ui
                    .add_enabled(best.is_some(), egui::Button::new("apply best so far"))
                    .clicked()
                    && let Some(values) = best
                {
                    Self::apply(&values, session);
                    self.applied_during_run = true;
                }
            }
        });
    }

    /// A running search's points, best value and convergence curve.
    fn progress_ui(&self, ui: &mut egui::Ui) {
        if let Some(job) = &self.job {
            let p = job.progress.lock().unwrap_or_else(|e| e.into_inner()).clone();
            ui.label(format!(
                "{} points, best {}",
                p.points,
                p.best
                    .as_ref()
                    .map_or("none yet".to_string(), |b| format!("{:.4}", b.1))
            ));
            Plot::new("tune convergence")
                .height(80.0)
                .show_axes([false, true])
                .allow_drag(false)
                .allow_zoom(false)
                .allow_scroll(false)
                .show(ui, |plot| {
                    plot.line(Line::new("best", PlotPoints::from(p.curve.clone())))
                });
            ui.ctx().request_repaint();
        }
    }
}

impl Panel for TunePanel {
    /// The panel.
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        let session = &mut *cx.session;
        self.poll(session);
        ui.heading("Tune");
        if self.selected.is_empty() {
            ui.label("tick the parameters to tune beside their sliders");
        } else {
            let names: Vec<&str> = self.selected.iter().map(|t| t.path()).collect();
            ui.label(format!("tuning {} (x1/3 .. x3 of now)", names.join(", ")));
        }
        egui::ComboBox::from_label("objective")
            .selected_text(self.objective.name())
            .show_ui(ui, |ui| {
                for (name, m) in Metric::NAMES {
                    ui.selectable_value(&mut self.objective, m, name);
                }
            });
        ui.add(egui::Slider::new(&mut self.margin, 0.3..=1.0).text("margin (of the bounds)"));
        ui.add(egui::Slider::new(&mut self.max_points, 10..=300).text("most points"));
        self.buttons_ui(ui, session);
        self.progress_ui(ui);
        if let Some(r) = self.result.clone() {
            let better = r.start_objective.map_or(String::new(), |s| {
                format!(" ({:+.1} % vs now)", 100.0 * (r.objective / s - 1.0))
            });
            ui.label(format!(
                "best {}: {:.4}{better} in {} points, {}",
                self.objective.name(),
                r.objective,
                r.points,
                r.ending
            ));
            for (t, v) in &r.values {
                ui.label(format!(
                    "  {} = {v:.5} (on the slider; the old run is the branch)",
                    t.path()
                ));
            }
            if ui.button("apply again").clicked() {
                Self::apply(&r.values, session);
            }
        }
        if let Some(e) = &self.error {
            ui.colored_label(egui::Color32::from_rgb(220, 80, 60), e);
        }
    }
}
