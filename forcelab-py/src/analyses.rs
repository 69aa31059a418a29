//! The analyses over many runs: `sweep`, `stability`, `tune` (the CLI's commands of those names).

use std::sync::atomic::Ordering;

use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use sim_core::sweep::{METRICS, SweepAxis, SweepPlan, grid_size, run_point};

use crate::scenario::Scenario;
use crate::{interrupted, interruptible, refused};

/// Runs every point of the grid (`axes`: name -> values), in parallel over `jobs` threads
/// (all cores by default); returns the rows by column.
#[pyfunction]
#[pyo3(signature = (scenario, axes, jobs=None))]
pub(crate) fn sweep<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    axes: Vec<(String, Vec<f64>)>,
    jobs: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    use rayon::prelude::*;
    let axes: Vec<SweepAxis> = axes
        .into_iter()
        .map(|(name, values)| SweepAxis { name, values })
        .collect();
    if axes.is_empty() || axes.iter().any(|a| a.values.is_empty()) {
        return Err(PyValueError::new_err(
            "sweep: give at least one axis, each with at least one value",
        ));
    }
    let (base, fixed) = scenario.split()?;
    let plan = SweepPlan::new(&base, &fixed, &axes).map_err(refused)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(refused)?;
    let total = grid_size(&axes);
    let rows = interruptible(py, |stop| {
        pool.install(|| {
            (0..total)
                .into_par_iter()
                .map(|k| (!stop.load(Ordering::Relaxed)).then(|| run_point(&plan, &axes, k)))
                .collect::<Option<Vec<_>>>()
        })
    })?
    .ok_or_else(interrupted)?;
    let out = PyDict::new(py);
    out.set_item(
        "index",
        PyArray1::from_vec(py, rows.iter().map(|r| r.index as u64).collect()),
    )?;
    for (k, axis) in axes.iter().enumerate() {
        out.set_item(
            &axis.name,
            PyArray1::from_vec(py, rows.iter().map(|r| r.params[k]).collect()),
        )?;
    }
    out.set_item("status", PyList::new(py, rows.iter().map(|r| r.status))?)?;
    for (k, metric) in METRICS.iter().enumerate() {
        let values: Vec<f64> = rows.iter().map(|r| r.metrics[k].unwrap_or(f64::NAN)).collect();
        out.set_item(*metric, PyArray1::from_vec(py, values))?;
    }
    out.set_item("message", PyList::new(py, rows.iter().map(|r| r.message.as_str()))?)?;
    Ok(out)
}

/// The stability analysis (`forcelab stability --json`), as JSON text.
#[pyfunction]
pub(crate) fn stability(py: Python<'_>, scenario: &Scenario) -> PyResult<String> {
    let (model, params) = sim_core::tuning::build_run(&scenario.loaded, &scenario.overrides).map_err(refused)?;
    let summary = interruptible(py, |_| sim_core::sim::stability_summary(&model, &params))?;
    serde_json::to_string(&summary).map_err(refused)
}

/// One evaluated point as JSON: its values by name, objective and verdicts.
fn evaluation_json(problem: &forcelab_tune::Problem, e: &forcelab_tune::Evaluation) -> serde_json::Value {
    let values: serde_json::Map<String, serde_json::Value> = problem
        .spec
        .vary
        .iter()
        .zip(&e.values)
        .map(|(v, x)| (v.name.clone(), (*x).into()))
        .collect();
    serde_json::json!({
        "values": values,
        "objective": e.objective,
        "acceptable": e.acceptable(),
        "within_margin": e.within_margin,
        "feasible": e.feasible,
        "note": e.note,
    })
}

/// The search as JSON: the best point, the scenario's own values, every record.
fn report_json(
    problem: &forcelab_tune::Problem,
    own_eval: &forcelab_tune::Evaluation,
    outcome: &forcelab_tune::search::Outcome,
    max_points: usize,
) -> serde_json::Value {
    let best = outcome.best.map(|i| evaluation_json(problem, &outcome.records[i].2));
    let records: Vec<serde_json::Value> = outcome
        .records
        .iter()
        .map(|(it, k, e)| {
            let mut v = evaluation_json(problem, e);
            v["iteration"] = (*it).into();
            v["index"] = (*k).into();
            v
        })
        .collect();
    serde_json::json!({
        "best": best,
        "own": evaluation_json(problem, own_eval),
        "points": outcome.records.len(),
        "runs": outcome.records.len() * problem.runs_per_point(),
        "iterations": outcome.iterations,
        "ending": outcome.ending.describe(max_points),
        "converged": matches!(outcome.ending, forcelab_tune::search::Ending::Converged { .. }),
        "records": records,
    })
}

/// The tuner (`forcelab tune`): `vary` as NAME=LOW:HIGH[:log] texts, the rest as the CLI's
/// options. Returns the search as JSON text.
#[pyfunction]
#[pyo3(signature = (scenario, vary, objective, require, margin, stiffness_range, robust, robust_samples, aggregate, method, max_points, particles, seed, jobs, tolerance, patience))]
pub(crate) fn tune(
    py: Python<'_>,
    scenario: &Scenario,
    vary: Vec<String>,
    objective: &str,
    require: Vec<String>,
    margin: Option<f64>,
    stiffness_range: Option<(f64, f64)>,
    robust: Vec<(String, f64, f64)>,
    robust_samples: usize,
    aggregate: &str,
    method: &str,
    max_points: usize,
    particles: usize,
    seed: u64,
    jobs: Option<usize>,
    tolerance: f64,
    patience: usize,
) -> PyResult<String> {
    use forcelab_tune::{Aggregate, Objective, Problem, Requirement, TuneSpec, Vary, search};
    let (base, fixed) = scenario.split()?;
    let spec = TuneSpec {
        vary: vary
            .iter()
            .map(|v| Vary::parse(v))
            .collect::<anyhow::Result<_>>()
            .map_err(refused)?,
        objective: Objective::parse(objective).map_err(refused)?,
        require: require
            .iter()
            .map(|r| Requirement::parse(r))
            .collect::<anyhow::Result<_>>()
            .map_err(refused)?,
        margin,
        stiffness_range,
        robust,
        robust_samples: robust_samples.max(1),
        aggregate: Aggregate::parse(aggregate).map_err(refused)?,
        fixed,
    };
    let method = search::Method::parse(method).map_err(refused)?;
    if max_points < 2 {
        return Err(PyValueError::new_err(format!("max_points {max_points}: at least 2")));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(refused)?;
    if !(tolerance >= 0.0 && tolerance.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "tolerance {tolerance}: expected a fraction >= 0 (e.g. 0.001)"
        )));
    }
    let budget = search::Budget {
        max_points,
        particles,
        seed,
        tolerance,
        patience,
    };
    let (report, stopped) = interruptible(py, |stop| {
        pool.install(|| -> anyhow::Result<(serde_json::Value, bool)> {
            let problem = Problem::new(&base, spec)?;
            let own = problem.own_values(&base)?;
            let own_eval = problem.evaluate(&own);
            // The own values are the first candidate: the result is never worse.
            let outcome = search::run(&problem, method, budget, Some(&own_eval), stop, |_, _| {})?;
            Ok((
                report_json(&problem, &own_eval, &outcome, max_points),
                outcome.ending == search::Ending::Stopped,
            ))
        })
    })?
    .map_err(|e| refused(format!("{e:#}")))?;
    if stopped {
        return Err(interrupted());
    }
    Ok(report.to_string())
}

/// The fit of a measured log (`forcelab fit`) to the scenario as written: the report as JSON
/// and the fitted scenario's text.
#[pyfunction]
#[pyo3(signature = (scenario, log, map, wrench_frame, joint_topic, wrench_topic, fix, max_delay_s, contact_threshold_n, rate_cutoff_hz, equation_error_only))]
#[allow(clippy::too_many_arguments)] // the CLI's options, spelled out
pub(crate) fn fit(
    py: Python<'_>,
    scenario: &Scenario,
    log: std::path::PathBuf,
    map: Vec<(String, String)>,
    wrench_frame: Option<String>,
    joint_topic: Option<String>,
    wrench_topic: Option<String>,
    fix: Vec<String>,
    max_delay_s: f64,
    contact_threshold_n: f64,
    rate_cutoff_hz: f64,
    equation_error_only: bool,
) -> PyResult<(String, String)> {
    if !scenario.overrides.is_empty() {
        return Err(PyValueError::new_err(
            "fit: the prior is the scenario as written, and this one has values set on it; write them into its file (or fit the file) instead",
        ));
    }
    let mut options = sim_core::fit::FitOptions {
        fixed: fix,
        equation_error_only,
        ..Default::default()
    };
    options.contact.max_delay_s = max_delay_s;
    options.contact.contact_force_n = contact_threshold_n;
    options.contact.free_force_n = contact_threshold_n.min(1.0);
    options.contact.rate_cutoff_hz = rate_cutoff_hz;
    options.check().map_err(refused)?;
    let log_options = sim_core::measured::LogOptions {
        map,
        wrench_frame,
        joint_topic,
        wrench_topic,
    };
    let loaded = &scenario.loaded;
    interruptible(py, |_| -> Result<(String, String), String> {
        let (model, _) = sim_core::tuning::build_model(loaded, &[]).map_err(|e| e.to_string())?;
        let joints: Vec<String> = model.plant.model.joints.iter().map(|j| j.name.clone()).collect();
        let log = sim_core::measured::read_log(&log, &joints, &log_options).map_err(|e| e.to_string())?;
        let report = sim_core::fit::fit(&model, &log, &options).map_err(|e| e.to_string())?;
        let fitted = sim_core::fit::fitted_scenario(loaded, &model, &report).map_err(|e| e.to_string())?;
        let json = serde_json::to_string(&report).map_err(|e| e.to_string())?;
        Ok((json, fitted))
    })?
    .map_err(refused)
}
