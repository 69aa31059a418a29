//! The stability panel: the bounds for the current gains (the continuous bound
//! gamma < lambda b / m; the small-signal bound of the whole loop linearised standing in contact
//! along the path; the bouncing boundary of the scenario's own approach; the TDE's alpha bound)
//! and a small gamma-vs-k_e map of the small-signal bound marking the current point. The
//! verdict names which boundary decides. Computed off the UI thread whenever the tuned
//! parameters change.

use super::panel::{Panel, PanelContext};
use sim_core::tuning::Tunable;
use std::sync::{Arc, mpsc};

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, Polygon};
use rayon::prelude::*;
use sim_core::sim::small_signal::BoundCache;
use sim_core::sim::{BouncingBound, Params, SimModel, StabilitySummary, small_signal, stability_summary_cached};
use sim_core::stability::GammaBound;

/// The analysis of one parameter set.
pub struct Analysis {
    /// The model it was computed for.
    pub model: Arc<SimModel>,
    /// The parameters it was computed for.
    pub params: Params,
    /// The scenario's summary.
    pub summary: StabilitySummary,
    /// (k_e N/m, small-signal gamma bound; 0 where no gamma is stable) over a range of
    /// stiffnesses (those where the loop could be settled).
    pub map: Vec<(f64, f64)>,
    /// Whether the map is in (the summary comes first: on an arm whose bound is probed by
    /// simulation, the map's nine stiffnesses take several times the summary's time).
    pub complete: bool,
}

/// Stiffnesses of the map, N/m (log-spaced, 5e3..3e5).
pub fn map_stiffnesses() -> Vec<f64> {
    (0..9).map(|i| 5e3 * (60.0f64).powf(f64::from(i) / 8.0)).collect()
}

/// The small-signal bound at one constant stiffness (None where the loop cannot be settled),
/// from `cache` where it was found before with these parameters but for gamma.
pub fn small_signal_bound_at(model: &SimModel, params: &Params, k_e: f64, cache: Option<&BoundCache>) -> Option<f64> {
    small_signal::gamma_bound_at_stiffness(model, params, k_e, cache).map(|b| b.limit())
}

/// The summary, handed to `send` at once, then with the map (the whole loop settled at each map
/// stiffness, in parallel), both through `cache` (a gamma that changes alone, or the scenario's
/// stiffness, finds the settled cases and their bounds there).
fn analyse(model: Arc<SimModel>, params: Params, cache: &BoundCache, send: impl Fn(Analysis)) {
    let summary = stability_summary_cached(&model, &params, Some(cache));
    send(Analysis {
        model: model.clone(),
        params: params.clone(),
        summary: summary.clone(),
        map: Vec::new(),
        complete: false,
    });
    let map = map_stiffnesses()
        .into_par_iter()
        .filter_map(|k| Some((k, small_signal_bound_at(&model, &params, k, Some(cache))?)))
        .collect();
    send(Analysis {
        model,
        params,
        summary,
        map,
        complete: true,
    });
}

/// The verdict on `gamma`: (stable, the line to show). Stable only below both the small-signal
/// bound and the bouncing boundary; the line names the boundary that decides.
pub fn verdict(gamma: f64, s: &StabilitySummary) -> (bool, String) {
    let small = s.gamma_bound.map(|b| b.limit());
    let bounce = s.bouncing.map(|b| b.gamma_max.unwrap_or(0.0));
    let (limit, which) = match (small, bounce) {
        (Some(a), Some(b)) if b < a => (b, "bouncing boundary"),
        (Some(a), _) => (a, "small-signal bound"),
        (None, Some(b)) => (b, "bouncing boundary"),
        (None, None) => return (false, format!("gamma = {gamma:.3}: no bound could be found")),
    };
    if gamma < limit {
        // On an arm whose friction differs by direction the bound is the simulated probe's
        // (the linearisation read 23-37 % high there): the line says which it is.
        let caveat = if which == "small-signal bound" && s.friction_direction_dependent {
            " (by simulated probes: this arm's friction differs by direction)"
        } else {
            ""
        };
        (
            true,
            format!(
                "gamma = {gamma:.3}: stable, margin {:.0} % to the {which} {limit:.3}{caveat}",
                100.0 * (1.0 - gamma / limit)
            ),
        )
    } else {
        (
            false,
            format!("WARNING: gamma = {gamma:.3} is beyond the {which} ({limit:.3})"),
        )
    }
}

/// The panel's state: the latest analysis, the one being computed, and the cache of the
/// analysis's costly parts for the current model (a new model starts a new one).
#[derive(Default)]
pub struct StabilityPanel {
    /// The latest finished analysis.
    pub latest: Option<Analysis>,
    pending: Option<(Arc<SimModel>, Params, mpsc::Receiver<Analysis>)>,
    /// The model the cache serves, and the cache.
    cache: Option<(Arc<SimModel>, Arc<BoundCache>)>,
}

impl StabilityPanel {
    /// Starts an analysis when the model or the parameters differ from the latest one, and
    /// picks up a finished one. The thread asks `ctx` for a repaint when it is done, so that the
    /// result shows without user input.
    pub fn update(&mut self, ctx: &egui::Context, model: &Arc<SimModel>, params: &Params) {
        if let Some((_, _, rx)) = &self.pending {
            while let Ok(a) = rx.try_recv() {
                let complete = a.complete;
                self.latest = Some(a);
                if complete {
                    self.pending = None;
                    break;
                }
            }
        }
        let current = self
            .pending
            .as_ref()
            .map(|(m, p, _)| (m, p))
            .or(self.latest.as_ref().map(|a| (&a.model, &a.params)));
        if current.is_some_and(|(m, p)| Arc::ptr_eq(m, model) && p == params) {
            return;
        }
        if self.pending.is_some() {
            return; // one at a time; the next update starts the newest parameters
        }
        let (tx, rx) = mpsc::channel();
        let (m, p) = (model.clone(), params.clone());
        let cache = self.cache_for(model);
        let ctx = ctx.clone();
        std::thread::spawn(move || {
            analyse(m, p, &cache, |a| {
                // The receiver may be gone (the panel moved on); nothing to do then.
                let _ = tx.send(a);
                ctx.request_repaint();
            });
        });
        self.pending = Some((model.clone(), params.clone(), rx));
    }

    /// The cache of `model`'s analyses (a new one when the model changed).
    fn cache_for(&mut self, model: &Arc<SimModel>) -> Arc<BoundCache> {
        match &self.cache {
            Some((m, c)) if Arc::ptr_eq(m, model) => c.clone(),
            _ => {
                let c = Arc::new(BoundCache::default());
                self.cache = Some((model.clone(), c.clone()));
                c
            }
        }
    }

    /// Waits for the analysis in progress to complete, map included (tests and screenshots).
    pub fn wait(&mut self) {
        if let Some((_, _, rx)) = self.pending.take() {
            while let Ok(a) = rx.recv() {
                let complete = a.complete;
                self.latest = Some(a);
                if complete {
                    break;
                }
            }
        }
    }
}

impl Panel for StabilityPanel {
    /// The panel. `gamma` and `stiffness` are the current values (None where not applicable).
    fn ui(&mut self, ui: &mut egui::Ui, cx: &mut PanelContext<'_>) {
        // The current values (None where not applicable).
        let gamma = Tunable::Gamma.value(&cx.session.main.sim);
        let stiffness = Tunable::Stiffness.value(&cx.session.main.sim).unwrap_or(1e4);
        ui.heading("Stability");
        let Some(a) = &self.latest else {
            ui.label("computing...");
            return;
        };
        if self.pending.is_some() {
            ui.weak("updating...");
        }
        let s = &a.summary;
        bounds_ui(ui, s);
        if let Some(g) = gamma {
            let line = verdict(g, s);
            ui.colored_label(if line.0 { Color32::DARK_GREEN } else { Color32::RED }, line.1);
        }
        if !a.complete {
            ui.weak("the gamma-stiffness map: computing...");
            return;
        }
        if a.map.is_empty() {
            return;
        }
        map_ui(ui, &a.map, gamma, stiffness);
    }
}

/// The bounds of the summary: continuous, small-signal, bouncing, and alpha's.
fn bounds_ui(ui: &mut egui::Ui, s: &StabilitySummary) {
    ui.label(format!(
        "continuous: gamma < lambda b / m = {:.4}",
        s.gamma_bound_continuous
    ));
    match s.gamma_bound {
        Some(GammaBound::Bounded { gamma_max, .. }) => {
            ui.label(format!(
                "small-signal (whole loop, standing in contact): gamma < {gamma_max:.4}"
            ));
        }
        Some(GammaBound::UnstableWithoutIntegral { stiffness_n_per_m }) => {
            ui.colored_label(
                Color32::RED,
                format!("small-signal: unstable for every gamma at k_e = {stiffness_n_per_m:.0} N/m"),
            );
        }
        None => {
            if let Some(e) = &s.small_signal_error {
                ui.weak(format!("small-signal bound: none ({e})"));
            }
        }
    }
    match s.bouncing {
        Some(BouncingBound { gamma_max: Some(g), .. }) if g.is_finite() => {
            ui.label(format!("bouncing (the approach, simulated): gamma < {g:.4}"));
        }
        Some(BouncingBound { gamma_max: None, .. }) => {
            ui.colored_label(Color32::RED, "bouncing: the approach loses contact for every gamma");
        }
        _ => {}
    }
    if let Some(alpha) = s.alpha {
        ui.label(format!(
            "alpha = {alpha:.3}, bound {:.3} at the start",
            s.alpha_bound_at_start
        ));
        if alpha >= s.alpha_bound_at_start {
            ui.colored_label(Color32::RED, "WARNING: alpha is beyond the TDE's stability bound");
        }
        match s.alpha_range_small_signal {
            Some((lo, hi)) => {
                ui.label(format!("whole loop in contact: stable for {lo:.3} < alpha < {hi:.3}"));
            }
            // Only where the loop could be analysed at all (not the conventional law, and settled).
            None if s.gamma_bound.is_some() => {
                ui.colored_label(Color32::RED, "whole loop in contact: unstable at this alpha");
            }
            None => {}
        }
    }
}

/// The small-signal bound over the stiffness (`map`: stiffness in N/m, gamma bound), the region
/// above it shaded, and the current point.
fn map_ui(ui: &mut egui::Ui, map: &[(f64, f64)], gamma: Option<f64>, stiffness: f64) {
    let top = map.iter().map(|p| p.1).fold(0.0, f64::max).max(gamma.unwrap_or(0.0)) * 1.3 + 1e-3;
    let boundary: Vec<[f64; 2]> = map.iter().map(|&(k, g)| [k.log10(), g]).collect();
    Plot::new("stability map")
        .height(160.0)
        .legend(Legend::default())
        .x_axis_label("log10 k_e (N/m)")
        .y_axis_label("gamma")
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .show(ui, |p| {
            // The region above the bound, one convex quad per segment (egui fills convex
            // polygons only).
            for w in boundary.windows(2) {
                p.polygon(
                    Polygon::new(
                        "unstable",
                        PlotPoints::new(vec![w[0], w[1], [w[1][0], top], [w[0][0], top]]),
                    )
                    .fill_color(Color32::from_rgba_unmultiplied(214, 39, 40, 50))
                    .stroke(egui::Stroke::NONE),
                );
            }
            p.line(Line::new("small-signal bound", PlotPoints::new(boundary)).color(Color32::from_rgb(214, 39, 40)));
            if let Some(g) = gamma {
                p.points(
                    Points::new("current", vec![[stiffness.log10(), g]])
                        .radius(4.0)
                        .color(Color32::from_rgb(31, 119, 180)),
                );
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::sim::Simulation;
    use sim_core::tuning::Tunable;

    /// The map's small-signal bound at one of its stiffnesses equals the summary of a run
    /// rebuilt with that constant stiffness; the summary covers the scenario's own schedule.
    #[test]
    fn the_map_agrees_with_a_rebuilt_scenario_at_its_own_stiffness() {
        let base = crate::scenarios::load(std::path::Path::new("builtin:sweep-flat-wall")).unwrap();
        let sim = Simulation::new(base.clone()).unwrap();
        // The summary comes first, then the map (on a probed arm the map takes the longer).
        let sent = std::sync::Mutex::new(Vec::new());
        let cache = BoundCache::default();
        analyse(sim.model.clone(), sim.params.clone(), &cache, |a| {
            sent.lock().unwrap().push(a)
        });
        let mut sent = sent.into_inner().unwrap();
        // A gamma moved alone: the cache serves every settled case (the summary's and the
        // map's) and the bouncing boundary, and the bounds are the same.
        let mut moved = sim.params.clone();
        moved.control.law = sim_core::control::ForceLaw::Proposed { gamma: 0.31 };
        let again = std::sync::Mutex::new(Vec::new());
        analyse(sim.model.clone(), moved, &cache, |a| again.lock().unwrap().push(a));
        let again = again.into_inner().unwrap();
        assert_eq!(cache.hits(), 1 + 1 + map_stiffnesses().len());
        assert_eq!(again[1].summary.gamma_bound, sent[1].summary.gamma_bound);
        assert_eq!(again[1].summary.bouncing, sent[1].summary.bouncing);
        assert_eq!(again[1].map, sent[1].map);
        assert_eq!(sent.len(), 2);
        assert!(!sent[0].complete && sent[0].map.is_empty());
        assert!(sent[1].complete && sent[0].summary == sent[1].summary);
        let a = sent.pop().unwrap();
        assert_eq!(a.map.len(), map_stiffnesses().len());
        let k3 = map_stiffnesses()[3];
        let rebuilt = sim_core::tuning::run_with_overrides(&base, &[(Tunable::Stiffness.path().into(), k3)]).unwrap();
        assert!(!Arc::ptr_eq(&rebuilt.model, &sim.model));
        let s = rebuilt.stability();
        let bound = s.gamma_bound.unwrap().limit();
        let (k, on_map) = a.map[3];
        assert_eq!(k, k3);
        assert!((on_map - bound).abs() < 1e-12, "{on_map} vs {bound}");
        assert!(s.small_signal.len() >= 2, "{:?}", s.small_signal);
    }

    /// The verdict is stable only below both boundaries and names the one that decides.
    #[test]
    fn the_verdict_names_the_deciding_boundary() {
        let base = crate::scenarios::load(std::path::Path::new("builtin:sweep-flat-wall")).unwrap();
        let mut s = Simulation::new(base).unwrap().stability();
        let small = s.gamma_bound.unwrap().limit();
        s.bouncing = Some(BouncingBound {
            gamma_max: Some(0.5 * small),
            window_s: 1.0,
        });
        let (ok, line) = verdict(0.6 * small, &s);
        assert!(!ok && line.contains("bouncing boundary"), "{line}");
        let (ok, line) = verdict(0.4 * small, &s);
        assert!(ok && line.contains("margin 20 % to the bouncing boundary"), "{line}");
        s.bouncing = None;
        let (ok, line) = verdict(0.9 * small, &s);
        assert!(
            ok && line.contains("small-signal bound") && !line.contains("differs by direction"),
            "{line}"
        );
        assert!(!verdict(1.01 * small, &s).0);
    }

    /// On the PUMA experiments (the toolbox's motor friction differs by direction) the bound is
    /// the simulated probe's, and a stable verdict on it says so; the sweep arm's symmetric
    /// friction gets the linearised bound and no such note (above). The probe's bound there,
    /// 0.0950, is within 3 % of the loop's own by 12-s runs (0.0973), where the linearised one
    /// read 0.1230.
    #[test]
    fn the_verdict_on_direction_dependent_friction_uses_the_probed_bound() {
        use sim_core::sim::small_signal::BoundMethod;
        let base = crate::scenarios::load(std::path::Path::new("builtin:puma-flat-surface")).unwrap();
        let s = Simulation::new(base).unwrap().stability();
        assert!(s.friction_direction_dependent);
        assert!(s.small_signal.iter().all(|c| c.method == BoundMethod::SimulatedProbe));
        let bound = s.gamma_bound.unwrap().limit();
        assert!((bound - 0.095).abs() < 0.005, "{bound}");
        let (ok, line) = verdict(s.gamma, &s);
        assert!(
            ok && line.contains("by simulated probes: this arm's friction differs by direction"),
            "{line}"
        );
    }
}
