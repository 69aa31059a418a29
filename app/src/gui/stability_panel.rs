//! The stability panel: the analytic bounds for the current gains (the continuous bound
//! gamma < lambda b / m, the discrete analysis with TDE and friction at the most critical pose
//! along the path, and the TDE's alpha bound) and a small gamma-vs-k_e map marking the current
//! point. Computed off the UI thread whenever the tuned parameters change.

use std::sync::{Arc, mpsc};

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, Polygon};
use sim_core::sim::{Params, PathAnalysis, SimModel, StabilitySummary};
use sim_core::stability::GammaBound;

/// The analysis of one parameter set.
pub struct Analysis {
    /// The model it was computed for.
    pub model: Arc<SimModel>,
    /// The parameters it was computed for.
    pub params: Params,
    /// The scenario's summary.
    pub summary: StabilitySummary,
    /// (k_e N/m, discrete gamma bound; 0 where no gamma is stable) over a range of stiffnesses.
    pub map: Vec<(f64, f64)>,
}

/// Stiffnesses of the map, N/m (log-spaced, 5e3..3e5).
pub fn map_stiffnesses() -> Vec<f64> {
    (0..9).map(|i| 5e3 * (60.0f64).powf(f64::from(i) / 8.0)).collect()
}

/// The summary and the map: the arm is linearised along the path once, then only the force-loop
/// model is evaluated per stiffness (no run is built).
fn analyse(model: Arc<SimModel>, params: Params) -> Analysis {
    let path = PathAnalysis::new(&model, &params);
    let summary = path.summary(&model, &params);
    let map = map_stiffnesses()
        .into_iter()
        .map(|k| (k, path.gamma_bound(&model, &params, &[k]).map_or(0.0, |b| b.limit())))
        .collect();
    Analysis {
        model,
        params,
        summary,
        map,
    }
}

/// The panel's state: the latest analysis and the one being computed.
#[derive(Default)]
pub struct StabilityPanel {
    /// The latest finished analysis.
    pub latest: Option<Analysis>,
    pending: Option<(Arc<SimModel>, Params, mpsc::Receiver<Analysis>)>,
}

impl StabilityPanel {
    /// Starts an analysis when the model or the parameters differ from the latest one, and
    /// picks up a finished one. The thread asks `ctx` for a repaint when it is done, so that the
    /// result shows without user input.
    pub fn update(&mut self, ctx: &egui::Context, model: &Arc<SimModel>, params: &Params) {
        if let Some((_, _, rx)) = &self.pending
            && let Ok(done) = rx.try_recv()
        {
            self.latest = Some(done);
            self.pending = None;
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
        let ctx = ctx.clone();
        std::thread::spawn(move || {
            // The receiver may be gone (the panel moved on); nothing to do then.
            let _ = tx.send(analyse(m, p));
            ctx.request_repaint();
        });
        self.pending = Some((model.clone(), params.clone(), rx));
    }

    /// Waits for the analysis in progress (tests and screenshots).
    pub fn wait(&mut self) {
        if let Some((_, _, rx)) = self.pending.take()
            && let Ok(done) = rx.recv()
        {
            self.latest = Some(done);
        }
    }

    /// The panel. `gamma` and `stiffness` are the current values (None where not applicable).
    pub fn stability_ui(&mut self, ui: &mut egui::Ui, gamma: Option<f64>, stiffness: f64) {
        ui.heading("Stability");
        let Some(a) = &self.latest else {
            ui.label("computing...");
            return;
        };
        if self.pending.is_some() {
            ui.weak("updating...");
        }
        let s = &a.summary;
        ui.label(format!(
            "continuous: gamma < lambda b / m = {:.4}",
            s.gamma_bound_continuous
        ));
        match s.gamma_bound {
            Some(GammaBound::Bounded { gamma_max, .. }) => {
                ui.label(format!("discrete (TDE, friction, worst pose): gamma < {gamma_max:.4}"));
            }
            Some(GammaBound::UnstableWithoutIntegral { stiffness_n_per_m }) => {
                ui.colored_label(
                    Color32::RED,
                    format!("discrete: unstable for every gamma at k_e = {stiffness_n_per_m:.0} N/m"),
                );
            }
            None => {}
        }
        if let Some(alpha) = s.alpha {
            ui.label(format!(
                "alpha = {alpha:.3}, bound {:.3} at the start",
                s.alpha_bound_at_start
            ));
            if alpha >= s.alpha_bound_at_start {
                ui.colored_label(Color32::RED, "WARNING: alpha is beyond the TDE's stability bound");
            }
        }
        if let (Some(g), Some(bound)) = (gamma, s.gamma_bound) {
            if bound.allows(g) {
                ui.colored_label(
                    Color32::DARK_GREEN,
                    format!(
                        "gamma = {g:.3}: stable, margin {:.0} %",
                        100.0 * (1.0 - g / bound.limit())
                    ),
                );
            } else {
                ui.colored_label(
                    Color32::RED,
                    format!(
                        "WARNING: gamma = {g:.3} is outside the stable region (< {:.3})",
                        bound.limit()
                    ),
                );
            }
        }
        if a.map.is_empty() {
            return;
        }
        let top = a.map.iter().map(|p| p.1).fold(0.0, f64::max).max(gamma.unwrap_or(0.0)) * 1.3 + 1e-3;
        let boundary: Vec<[f64; 2]> = a.map.iter().map(|&(k, g)| [k.log10(), g]).collect();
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
                p.line(Line::new("bound", PlotPoints::new(boundary)).color(Color32::from_rgb(214, 39, 40)));
                if let Some(g) = gamma {
                    p.points(
                        Points::new("current", vec![[stiffness.log10(), g]])
                            .radius(4.0)
                            .color(Color32::from_rgb(31, 119, 180)),
                    );
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim_core::sim::Simulation;
    use sim_core::tuning::Tunable;

    /// The map varies k_e inside the force-loop model; at a stiffness of the map, a run
    /// built with that constant stiffness (the route the panel used to take, ten times per
    /// slider move) has the same bound.
    #[test]
    fn the_map_agrees_with_a_rebuilt_scenario_at_its_own_stiffness() {
        let base = crate::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap();
        let sim = Simulation::new(base.clone()).unwrap();
        let a = analyse(sim.model.clone(), sim.params.clone());
        assert_eq!(a.map.len(), map_stiffnesses().len());
        let k3 = map_stiffnesses()[3];
        let rebuilt = Simulation::with_overrides(&base, &[(Tunable::Stiffness.path().into(), k3)]).unwrap();
        assert!(!Arc::ptr_eq(&rebuilt.model, &sim.model));
        let s = rebuilt.stability();
        assert_eq!(s.per_stiffness.len(), 1);
        let bound = s.gamma_bound.unwrap().limit();
        let (k, on_map) = a.map[3];
        assert_eq!(k, k3);
        assert!((on_map - bound).abs() < 1e-12, "{on_map} vs {bound}");
        // The summary covers the scenario's own schedule (40 and 80 kN/m).
        assert_eq!(a.summary.per_stiffness.len(), 2);
    }
}
