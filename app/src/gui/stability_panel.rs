//! The stability panel: the analytic bounds for the current gains (the continuous bound
//! gamma < lambda b / m, the discrete analysis with TDE and friction at the most critical pose
//! along the path, and the TDE's alpha bound) and a small gamma-vs-k_e map marking the current
//! point. Computed off the UI thread whenever the tuned parameters change.

use std::collections::BTreeMap;
use std::sync::mpsc;

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points, Polygon};
use sim_core::scenario::{LoadedScenario, with_overrides};
use sim_core::sim::{Simulation, StabilitySummary};
use sim_core::tuning::Tunable;

/// The analysis of one parameter set.
pub struct Analysis {
    /// The tuned parameters it was computed for.
    pub key: BTreeMap<Tunable, f64>,
    /// The scenario's summary.
    pub summary: Result<StabilitySummary, String>,
    /// (k_e N/m, discrete gamma bound; 0 where no gamma is stable) over a range of stiffnesses.
    pub map: Vec<(f64, f64)>,
}

/// The smallest discrete gamma bound over the scenario's stiffnesses that have one (infinite
/// when none has).
pub fn discrete_gamma_bound(s: &StabilitySummary) -> f64 {
    s.per_stiffness
        .iter()
        .filter_map(|c| c.gamma_bound_discrete)
        .fold(f64::INFINITY, f64::min)
}

/// Stiffnesses of the map, N/m (log-spaced, 5e3..3e5).
pub fn map_stiffnesses() -> Vec<f64> {
    (0..9).map(|i| 5e3 * (60.0f64).powf(f64::from(i) / 8.0)).collect()
}

fn analyse(base: &LoadedScenario, key: BTreeMap<Tunable, f64>) -> Analysis {
    let build = |extra: Option<f64>| -> Result<Simulation, String> {
        let mut list: Vec<(String, f64)> = key.iter().map(|(t, v)| (t.path().to_string(), *v)).collect();
        if let Some(k) = extra {
            list.retain(|(p, _)| p != Tunable::Stiffness.path());
            list.push((Tunable::Stiffness.path().to_string(), k));
        }
        let loaded = with_overrides(base, &list).map_err(|e| e.to_string())?;
        Simulation::new(loaded).map_err(|e| e.to_string())
    };
    let summary = build(None).map(|s| s.stability());
    let map = map_stiffnesses()
        .into_iter()
        .filter_map(|k| {
            let st = build(Some(k)).ok()?.stability();
            // No bound: unstable for every gamma at this stiffness.
            let bound = st.per_stiffness.first()?.gamma_bound_discrete.unwrap_or(0.0);
            Some((k, bound))
        })
        .collect();
    Analysis { key, summary, map }
}

/// The panel's state: the latest analysis and the one being computed.
#[derive(Default)]
pub struct StabilityPanel {
    /// The latest finished analysis.
    pub latest: Option<Analysis>,
    pending: Option<(BTreeMap<Tunable, f64>, mpsc::Receiver<Analysis>)>,
    source: String,
}

impl StabilityPanel {
    /// Starts an analysis when the parameters differ from the latest one (or the scenario
    /// changed), and picks up a finished one.
    pub fn update(&mut self, base: &LoadedScenario, key: &BTreeMap<Tunable, f64>) {
        if let Some((_, rx)) = &self.pending
            && let Ok(done) = rx.try_recv()
        {
            self.latest = Some(done);
            self.pending = None;
        }
        let wanted_source = &base.source_name;
        let current = self
            .pending
            .as_ref()
            .map(|(k, _)| k)
            .or(self.latest.as_ref().map(|a| &a.key));
        if current == Some(key) && &self.source == wanted_source {
            return;
        }
        if self.pending.is_some() {
            return; // one at a time; the next update starts the newest parameters
        }
        self.source = wanted_source.clone();
        let (tx, rx) = mpsc::channel();
        let base = base.clone();
        let k = key.clone();
        std::thread::spawn(move || {
            // The receiver may be gone (the panel moved on); nothing to do then.
            let _ = tx.send(analyse(&base, k));
        });
        self.pending = Some((key.clone(), rx));
    }

    /// Waits for the analysis in progress (tests and screenshots).
    pub fn wait(&mut self) {
        if let Some((_, rx)) = self.pending.take()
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
        match &a.summary {
            Err(e) => {
                ui.colored_label(Color32::RED, e);
            }
            Ok(s) => {
                ui.label(format!(
                    "continuous: gamma < lambda b / m = {:.4}",
                    s.gamma_bound_continuous
                ));
                let discrete = discrete_gamma_bound(s);
                if discrete.is_finite() {
                    ui.label(format!("discrete (TDE, friction, worst pose): gamma < {discrete:.4}"));
                } else {
                    ui.label("discrete: unstable for every gamma at some stiffness");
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
                if let Some(g) = gamma {
                    // A NaN bound counts as outside.
                    if g.partial_cmp(&discrete) != Some(std::cmp::Ordering::Less) {
                        ui.colored_label(
                            Color32::RED,
                            format!("WARNING: gamma = {g:.3} is outside the stable region (< {discrete:.3})"),
                        );
                    } else {
                        ui.colored_label(
                            Color32::DARK_GREEN,
                            format!("gamma = {g:.3}: stable, margin {:.0} %", 100.0 * (1.0 - g / discrete)),
                        );
                    }
                }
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

    #[test]
    fn the_map_agrees_with_the_scenario_analysis_at_its_own_stiffness() {
        let base = crate::scenarios::load(std::path::Path::new("builtin:paper-crack-integral")).unwrap();
        // A constant stiffness inside the map's range: the map's point there is the summary's.
        let key = BTreeMap::from([(Tunable::Stiffness, map_stiffnesses()[3])]);
        let a = analyse(&base, key);
        let s = a.summary.unwrap();
        assert_eq!(s.per_stiffness.len(), 1);
        let bound = s.per_stiffness[0].gamma_bound_discrete.unwrap();
        let (k, on_map) = a.map[3];
        assert_eq!(k, map_stiffnesses()[3]);
        assert!((on_map - bound).abs() < 1e-9, "{on_map} vs {bound}");
        assert_eq!(a.map.len(), map_stiffnesses().len());
    }
}
