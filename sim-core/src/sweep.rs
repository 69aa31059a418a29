//! One point of a parameter sweep: a grid of scenario variants, each run and judged the same way
//! (`forcelab sweep` runs the points in parallel on the CLI, the Python package's
//! `forcelab.sweep` from Python). The grid is row-major over its axes (the first varies
//! slowest); a point's outcome depends on nothing but the scenario and its index, so any split
//! of the grid over threads, processes or machines gives the same rows.

use std::sync::Arc;
use std::time::Instant;

use crate::scenario::{LoadedScenario, ScenarioError};
use crate::sim::{SimModel, Simulation};
use crate::tuning::{Resolved, apply_overrides, resolve, run_with_overrides};

/// One swept parameter: a `--set` name and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepAxis {
    /// The parameter's name (`controller.gamma`, ...).
    pub name: String,
    /// Its values, in grid order.
    pub values: Vec<f64>,
}

/// The metric columns of a row, in order.
pub const METRICS: [&str; 11] = [
    "first_contact_time_s",
    "impact_peak_n",
    "overshoot_percent",
    "settling_time_s",
    "steady_state_error_n",
    "rms_error_moving_n",
    "max_abs_error_moving_n",
    "contact_losses",
    "separations",
    "standing_oscillation_n",
    "wall_s",
];

/// What became of one grid point.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The point's index in the grid.
    pub index: usize,
    /// Its value on each axis.
    pub params: Vec<f64>,
    /// `stable`, `oscillating` (in contact throughout, but the force's oscillation does not
    /// ring down over the run's standing end: a limit cycle or a growing small-signal
    /// instability), `bouncing` (the tool left the wall), `diverged` (the run stopped) or
    /// `invalid` (a value was refused before the run).
    pub status: &'static str,
    /// [`METRICS`] in order (None where the run gave none).
    pub metrics: [Option<f64>; METRICS.len()],
    /// Why the run stopped or was refused (empty otherwise).
    pub message: String,
}

/// How the grid's runs are built: on one shared model when every axis is a run parameter (a
/// [`crate::sim::Params`] field), else each from its own rebuilt scenario.
#[derive(Debug)]
pub struct SweepPlan {
    /// Run parameters set on every point before its own (a script's `Scenario.set`).
    fixed: Vec<(String, f64)>,
    build: Build,
}

#[derive(Debug)]
enum Build {
    /// The model, built once (each point starts from its scenario parameters).
    Shared(Arc<SimModel>),
    /// A model per point (an axis is a model field: the control rate, a payload, ...).
    Rebuild(Box<LoadedScenario>),
}

impl SweepPlan {
    /// The plan for `axes` over `base`, every point with the run parameters `fixed` set first;
    /// checks every name and the grid's first point before any work starts.
    pub fn new(base: &LoadedScenario, fixed: &[(String, f64)], axes: &[SweepAxis]) -> Result<Self, ScenarioError> {
        if let Some((name, _)) = fixed.iter().find(|(n, _)| !matches!(resolve(n), Resolved::Param(_))) {
            return Err(ScenarioError::Parameter {
                file: base.source_name.clone(),
                field: name.clone(),
                message: "is part of the model, not a run parameter: rebuild the scenario with it".into(),
            });
        }
        let first: Vec<(String, f64)> = fixed
            .iter()
            .cloned()
            .chain(
                axes.iter()
                    .filter_map(|a| a.values.first().map(|v| (a.name.clone(), *v))),
            )
            .collect();
        run_with_overrides(base, &first)?;
        let build = if axes.iter().all(|a| matches!(resolve(&a.name), Resolved::Param(_))) {
            Build::Shared(Arc::new(SimModel::new(base.clone())?))
        } else {
            Build::Rebuild(Box::new(base.clone()))
        };
        Ok(Self {
            fixed: fixed.to_vec(),
            build,
        })
    }

    /// Whether every point shares one model (every axis is a run parameter).
    pub fn shares_one_model(&self) -> bool {
        matches!(self.build, Build::Shared(_))
    }

    fn build(&self, point: &[(String, f64)]) -> Result<Simulation, String> {
        let overrides: Vec<(String, f64)> = self.fixed.iter().cloned().chain(point.iter().cloned()).collect();
        match &self.build {
            Build::Shared(model) => {
                let mut params = model.scenario_params();
                apply_overrides(&mut params, &overrides, &model.loaded.source_name).map_err(|e| e.to_string())?;
                Ok(Simulation::with_params(model.clone(), params))
            }
            Build::Rebuild(base) => run_with_overrides(base, &overrides).map_err(|e| e.to_string()),
        }
    }
}

/// The number of points of the grid.
pub fn grid_size(axes: &[SweepAxis]) -> usize {
    axes.iter().map(|a| a.values.len()).product()
}

/// Grid point `index` in row-major order (the first axis varies slowest).
pub fn grid_point(axes: &[SweepAxis], mut index: usize) -> Vec<f64> {
    let mut out = vec![0.0; axes.len()];
    for (k, a) in axes.iter().enumerate().rev() {
        out[k] = a.values[index % a.values.len()];
        index /= a.values.len();
    }
    out
}

/// Runs grid point `index` and judges it.
pub fn run_point(plan: &SweepPlan, axes: &[SweepAxis], index: usize) -> SweepRow {
    let params = grid_point(axes, index);
    let overrides: Vec<(String, f64)> = axes.iter().zip(&params).map(|(a, v)| (a.name.clone(), *v)).collect();
    let mut row = SweepRow {
        index,
        params,
        status: "stable",
        metrics: [None; METRICS.len()],
        message: String::new(),
    };
    let t0 = Instant::now();
    let mut sim = match plan.build(&overrides) {
        Ok(sim) => sim,
        Err(e) => {
            row.status = "invalid";
            row.message = e;
            return row;
        }
    };
    if let Err(e) = sim.run() {
        row.status = "diverged";
        row.message = e.to_string();
    }
    let m = sim.metrics();
    // The tool leaving the wall counts whether or not the controller's detector (on the
    // filtered force) noticed: at the map's edge 11 runs bounced with overshoots over 100 %
    // and no detector loss (docs/integral-gain.md).
    if row.status == "stable" && (m.contact_losses > 0 || m.separations > 0) {
        row.status = "bouncing";
    }
    if row.status == "stable"
        && let Some(o) = sim.sustained_oscillation(&m)
    {
        row.status = "oscillating";
        row.message = format!(
            "the force oscillates {:.3} N RMS over the last {:.2} s standing ({:.3} N over the {:.2} s before): it does not ring down",
            o.late_rms_n,
            0.5 * o.length_s,
            o.early_rms_n,
            0.5 * o.length_s
        );
    }
    row.metrics = [
        m.first_contact_time_s,
        m.impact_peak_n,
        m.overshoot_percent,
        m.settling_time_s,
        Some(m.steady_state_error_n),
        m.rms_error_moving_n,
        m.max_abs_error_moving_n,
        Some(m.contact_losses as f64),
        Some(m.separations as f64),
        m.standing_oscillation.map(|o| o.late_rms_n),
        Some(t0.elapsed().as_secs_f64()),
    ];
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axes() -> Vec<SweepAxis> {
        vec![
            SweepAxis {
                name: "controller.gamma".into(),
                values: vec![0.1, 0.2, 0.3],
            },
            SweepAxis {
                name: "environment.stiffness".into(),
                values: vec![1.0, 2.0],
            },
        ]
    }

    #[test]
    fn the_grid_is_row_major_with_the_first_axis_slowest() {
        let a = axes();
        assert_eq!(grid_size(&a), 6);
        let points: Vec<Vec<f64>> = (0..6).map(|i| grid_point(&a, i)).collect();
        assert_eq!(points[0], vec![0.1, 1.0]);
        assert_eq!(points[1], vec![0.1, 2.0]);
        assert_eq!(points[2], vec![0.2, 1.0]);
        assert_eq!(points[5], vec![0.3, 2.0]);
    }

    #[test]
    fn a_refused_value_makes_an_invalid_row_and_a_good_one_a_judged_run() {
        let text = include_str!("../../assets/scenarios/sweep-flat-wall.toml");
        let base = crate::scenario::load_str(text, "sweep-flat-wall.toml", std::path::Path::new(".")).unwrap();
        let axes = vec![SweepAxis {
            name: "controller.gamma".into(),
            values: vec![-1.0, 0.1],
        }];
        assert!(
            SweepPlan::new(&base, &[], &axes).is_err(),
            "the first point is checked up front"
        );
        let axes = vec![SweepAxis {
            name: "controller.gamma".into(),
            values: vec![0.1, -1.0],
        }];
        let plan = SweepPlan::new(&base, &[], &axes).unwrap();
        assert!(plan.shares_one_model());
        let bad = run_point(&plan, &axes, 1);
        assert_eq!(bad.status, "invalid");
        assert!(bad.message.contains("gamma"), "{}", bad.message);
        let good = run_point(&plan, &axes, 0);
        assert_eq!(good.status, "stable", "{}", good.message);
        assert!(good.metrics[5].is_some_and(|rms| rms.is_finite()));
        // A fixed run parameter reaches every point; a model field there is refused by name.
        let fixed = [("task.force_desired_n".to_string(), 30.0)];
        let plan = SweepPlan::new(&base, &fixed, &axes).unwrap();
        assert_ne!(
            run_point(&plan, &axes, 0).metrics[..10],
            good.metrics[..10],
            "wall_s aside"
        );
        let model_field = [("controller.control_rate_hz".to_string(), 500.0)];
        let err = SweepPlan::new(&base, &model_field, &axes).unwrap_err().to_string();
        assert!(err.contains("controller.control_rate_hz"), "{err}");
    }
}
