//! Gain tuning: a search over named parameters (the names of `sweep --grid` and `--set`) for
//! the best value of an objective built from a run's metrics, subject to requirements on the
//! metrics and to a stability margin checked analytically before a run is spent on a point,
//! optionally robust over sampled scenario variations (worst case or a quantile).
//!
//! This module holds the problem (what a point is, how one is judged); [`search`] drives
//! argmin's particle swarm or Nelder-Mead over it; `forcelab tune` (cli/tune_cmd.rs) is the
//! command line.

pub mod search;
mod spec;

pub use spec::{Aggregate, Metric, Objective, Requirement, RunMetrics, Vary};

use std::sync::Arc;

use anyhow::{Context, bail};
use sim_core::scenario::LoadedScenario;
use sim_core::sim::{PathAnalysis, SimModel, Simulation, small_signal};
use sim_core::tuning::{Resolved, resolve};
use sim_core::tuning::{apply_overrides, build_model, split_overrides};

/// What to search and how to judge a point.
#[derive(Clone, Debug, PartialEq)]
pub struct TuneSpec {
    /// The varied parameters.
    pub vary: Vec<Vary>,
    /// Minimised.
    pub objective: Objective,
    /// Met by every run of a reported point.
    pub require: Vec<Requirement>,
    /// gamma and alpha at most this fraction of their discrete bounds (None: no margin).
    pub margin: Option<f64>,
    /// Stiffnesses beyond the scenario's the margin must hold at (LOW, HIGH), N/m.
    pub stiffness_range: Option<(f64, f64)>,
    /// Scenario variations (NAME, LOW, HIGH) sampled for a robust objective.
    pub robust: Vec<(String, f64, f64)>,
    /// Samples of the variations (each a deterministic low-discrepancy point, ends included).
    pub robust_samples: usize,
    /// How samples combine.
    pub aggregate: Aggregate,
    /// Run parameters set on every run before the point's own (the GUI's current sliders).
    pub fixed: Vec<(String, f64)>,
}

/// The judgement of one point.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// The parameter values, in `vary` order.
    pub values: Vec<f64>,
    /// Within the margin at every sample and stiffness (true without a margin).
    pub within_margin: bool,
    /// The worst gamma / bound and alpha / bound ratio over the samples (NaN where not
    /// computed: the search checks gamma by stability at gamma / margin; reports fill it in
    /// with [`Problem::margin_used`]).
    pub margin_used: (f64, f64),
    /// How far outside the margin (0 within): the spectral radius above 1 plus alpha's
    /// fraction above the margin; ranks the refused points for the optimiser.
    pub margin_excess: f64,
    /// Every sample ran without diverging, bouncing or losing contact, and met the requirements.
    pub feasible: bool,
    /// The aggregated objective (None when no sample defines it).
    pub objective: Option<f64>,
    /// What the sampled runs measured (one per sample; None where the run was not made).
    pub runs: Vec<Option<RunMetrics>>,
    /// Why the point was refused, if it was.
    pub note: String,
}

impl Evaluation {
    /// The cost the optimiser sees: the objective when feasible, else a penalty above every
    /// feasible value that still ranks near misses first.
    pub fn cost(&self) -> f64 {
        match (self.within_margin, self.feasible, self.objective) {
            (true, true, Some(v)) => v,
            (true, _, Some(v)) => 1e6 + v,
            (true, _, None) => 2e6,
            (false, ..) => 3e6 + 1e4 * self.margin_excess.min(1e2),
        }
    }

    /// A point the tuner may report: within the margin and feasible.
    pub fn acceptable(&self) -> bool {
        self.within_margin && self.feasible && self.objective.is_some()
    }
}

/// The built problem: the base scenario, one model per robust sample (built once), and the
/// spec.
pub struct Problem {
    /// The spec.
    pub spec: TuneSpec,
    /// The scenario's file name.
    pub source_name: String,
    samples: Vec<Sample>,
}

struct Sample {
    model: Arc<SimModel>,
    /// Run-level variations of this sample (stiffness, path speed, ...).
    live: Vec<(String, f64)>,
    /// The arm linearised along the path at this sample's path speed (for the margin; the
    /// gains, gamma and alpha enter only the bound computed from it). None when the path
    /// speed is tuned: then each point needs its own.
    analysis: Option<PathAnalysis>,
    /// Model-level variations of this sample (a payload mass, ...), for reports.
    model_level: Vec<(String, f64)>,
}

/// One sample in [`Problem::sample_report`].
#[derive(Clone, Debug, PartialEq)]
pub struct SampleReport {
    /// The sample's variations.
    pub variations: Vec<(String, f64)>,
    /// The whole loop's worst growth at the point's gamma over the stops and stiffnesses
    /// ([`small_signal::worst_growth_at`]; >= 1: unstable).
    pub spectral_radius: f64,
    /// alpha over its bound.
    pub alpha_of_bound: f64,
    /// The run's RMS force error while moving, or why it has none.
    pub rms_moving_n: Result<f64, String>,
}

/// `count` points over the box `ranges`: the corners' extremes first (every range at its low
/// and high end), then a Halton sequence (bases 2, 3, 5, ...), so that a small count still
/// covers the ends.
pub fn robust_points(ranges: &[(String, f64, f64)], count: usize) -> Vec<Vec<(String, f64)>> {
    if ranges.is_empty() {
        return vec![Vec::new()];
    }
    const PRIMES: [u32; 8] = [2, 3, 5, 7, 11, 13, 17, 19];
    let halton = |mut i: u32, b: u32| {
        let (mut f, mut r) = (1.0, 0.0);
        while i > 0 {
            f /= f64::from(b);
            r += f * f64::from(i % b);
            i /= b;
        }
        r
    };
    let mut units: Vec<Vec<f64>> = vec![vec![0.0; ranges.len()], vec![1.0; ranges.len()]];
    let mut i = 1;
    while units.len() < count.max(2) {
        units.push((0..ranges.len()).map(|d| halton(i, PRIMES[d % PRIMES.len()])).collect());
        i += 1;
    }
    units.truncate(count.max(1));
    units
        .into_iter()
        .map(|u| {
            ranges
                .iter()
                .zip(u)
                .map(|((name, lo, hi), t)| (name.clone(), lo + t * (hi - lo)))
                .collect()
        })
        .collect()
}

impl Problem {
    /// The scenario's own values of the varied parameters (after the spec's fixed ones): the
    /// point every search is judged against, in `vary` order.
    pub fn own_values(&self, base: &LoadedScenario) -> anyhow::Result<Vec<f64>> {
        let sim = sim_core::tuning::run_with_overrides(base, &self.spec.fixed)?;
        self.spec
            .vary
            .iter()
            .map(|v| {
                sim_core::tuning::Tunable::from_name(&v.name)
                    .and_then(|t| t.value(&sim))
                    .with_context(|| format!("--vary {}: the scenario has no value for it", v.name))
            })
            .collect()
    }

    /// Builds the samples' models (a model-level variation, e.g. a payload mass, gets its own).
    pub fn new(base: &LoadedScenario, spec: TuneSpec) -> anyhow::Result<Self> {
        if spec.vary.is_empty() {
            bail!("nothing to tune: give at least one --vary NAME=LOW:HIGH");
        }
        if let Some(m) = spec.margin
            && !(m > 0.0 && m <= 1.0)
        {
            bail!("--margin {m}: expected a fraction in (0, 1]");
        }
        for v in &spec.vary {
            if !matches!(resolve(&v.name), Resolved::Param(_)) {
                bail!(
                    "--vary {}: the tuner varies run parameters (gains, gamma, alpha, f_d, k_e, sensor noise, path speed); '{}' would rebuild the scenario for every point",
                    v.name,
                    v.name
                );
            }
        }
        let mut samples = Vec::new();
        for point in robust_points(&spec.robust, spec.robust_samples) {
            let (_, model_level) = split_overrides(&point);
            let (model, sampled) = build_model(base, &point).with_context(|| format!("--robust {model_level:?}"))?;
            let live: Vec<(String, f64)> = spec.fixed.iter().cloned().chain(sampled).collect();
            let speed_tuned = spec
                .vary
                .iter()
                .any(|v| resolve(&v.name) == Resolved::Param(sim_core::tuning::Tunable::PathSpeed));
            let analysis = if spec.margin.is_some() && !speed_tuned {
                let mut params = model.scenario_params();
                apply_overrides(&mut params, &live, &base.source_name)?;
                Some(PathAnalysis::new(&model, &params))
            } else {
                None
            };
            samples.push(Sample {
                model,
                live,
                analysis,
                model_level,
            });
        }
        Ok(Self {
            spec,
            source_name: base.source_name.clone(),
            samples,
        })
    }

    /// The point's values with their names.
    fn named(&self, values: &[f64]) -> Vec<(String, f64)> {
        self.spec
            .vary
            .iter()
            .map(|v| v.name.clone())
            .zip(values.iter().copied())
            .collect()
    }

    /// A sample's parameters with its variations and the point's values set.
    fn sample_params(
        &self,
        s: &Sample,
        named: &[(String, f64)],
    ) -> Result<sim_core::sim::Params, sim_core::scenario::ScenarioError> {
        let mut params = s.model.scenario_params();
        let all: Vec<(String, f64)> = s.live.iter().cloned().chain(named.iter().cloned()).collect();
        apply_overrides(&mut params, &all, &self.source_name)?;
        Ok(params)
    }

    /// The stiffnesses the margin holds at: the scenario's (per sample) and the range's.
    fn stiffnesses(&self, params: &sim_core::sim::Params) -> Vec<f64> {
        let mut stiffnesses = params.stiffness_values();
        if let Some((lo, hi)) = self.spec.stiffness_range {
            stiffnesses.extend((0..5).map(|k| (lo.ln() + (hi.ln() - lo.ln()) * f64::from(k) / 4.0).exp()));
        }
        stiffnesses
    }

    /// gamma as a fraction of the small-signal bound (the whole loop standing in contact at the
    /// path's stops, the bound `forcelab stability` reports) and alpha of its TDE bound, the
    /// worst over the samples and stiffnesses (a bisection per case: for reports, not for every
    /// point).
    pub fn margin_used(&self, values: &[f64]) -> anyhow::Result<(f64, f64)> {
        let named = self.named(values);
        let (mut g, mut a) = (0.0_f64, 0.0_f64);
        for s in &self.samples {
            let params = self.sample_params(s, &named)?;
            let analysis = PathAnalysis::new(&s.model, &params);
            let gamma = params.control.gamma();
            let cases =
                small_signal::loop_cases(&s.model, &params, &self.stiffnesses(&params), small_signal::PATH_STOPS)
                    .map_err(|e| {
                        anyhow::anyhow!("the loop could not be settled: at t = {:.4} s {}", e.time_s, e.what)
                    })?;
            g = g.max(
                match sim_core::stability::GammaBound::over(cases.iter().map(|c| (c.stiffness_n_per_m, c.gamma_max))) {
                    Some(b) if b.limit() > 0.0 => gamma / b.limit(),
                    Some(_) => f64::INFINITY,
                    None => 0.0,
                },
            );
            a = a.max(alpha_of_bound(&analysis, &params));
        }
        Ok((g, a))
    }

    /// Every sample at these values, margin or not: the variations, the worst spectral radius of
    /// the discrete force-axis loop at the point's own gamma (>= 1: unstable), alpha over its
    /// bound, and the run's RMS error while moving or why it has none. For comparing gains
    /// (the scenario's own against the tuned) point by point.
    pub fn sample_report(&self, values: &[f64]) -> anyhow::Result<Vec<SampleReport>> {
        use rayon::prelude::*;
        let named = self.named(values);
        self.samples
            .par_iter()
            .map(|s| {
                let params = self.sample_params(s, &named)?;
                let analysis = PathAnalysis::new(&s.model, &params);
                let stiffnesses = self.stiffnesses(&params);
                let rho = small_signal::worst_growth_at(
                    &s.model,
                    &params,
                    &stiffnesses,
                    small_signal::PATH_STOPS,
                    params.control.gamma(),
                )
                .unwrap_or(f64::INFINITY);
                let alpha_ratio = alpha_of_bound(&analysis, &params);
                let mut sim = Simulation::with_params(s.model.clone(), params);
                let result = sim.run();
                let m = sim.metrics();
                let run = match result {
                    Err(e) => Err(format!("diverged at {:.3} s", e.time_s)),
                    Ok(()) if m.contact_losses > 0 => Err(format!("lost contact {} times", m.contact_losses)),
                    Ok(()) => m.rms_error_moving_n.ok_or_else(|| "never moved in contact".to_string()),
                };
                Ok(SampleReport {
                    variations: [s.live.clone(), s.model_level.clone()].concat(),
                    spectral_radius: rho,
                    alpha_of_bound: alpha_ratio,
                    rms_moving_n: run,
                })
            })
            .collect()
    }

    /// How many runs one point costs.
    pub fn runs_per_point(&self) -> usize {
        self.samples.len()
    }

    /// The robust samples' variations.
    pub fn sample_variations(&self) -> Vec<Vec<(String, f64)>> {
        self.samples.iter().map(|s| s.live.clone()).collect()
    }

    /// The named values of a point given in the unit box.
    pub fn values_of(&self, unit: &[f64]) -> Vec<f64> {
        self.spec.vary.iter().zip(unit).map(|(v, u)| v.value(*u)).collect()
    }

    /// Judges the point with these parameter values: the margin first (analytically, at every
    /// sample and stiffness), then the runs.
    pub fn evaluate(&self, values: &[f64]) -> Evaluation {
        let named = self.named(values);
        let mut eval = Evaluation {
            values: values.to_vec(),
            within_margin: true,
            margin_used: (f64::NAN, f64::NAN),
            margin_excess: 0.0,
            feasible: true,
            objective: None,
            runs: vec![None; self.samples.len()],
            note: String::new(),
        };
        let mut params_per_sample = Vec::with_capacity(self.samples.len());
        for s in &self.samples {
            match self.sample_params(s, &named) {
                Ok(params) => params_per_sample.push(params),
                Err(e) => {
                    eval.within_margin = false;
                    eval.feasible = false;
                    eval.note = e.to_string();
                    return eval;
                }
            }
        }
        if let Some(margin) = self.spec.margin {
            // Within the margin: the loop still stable at gamma / margin (one spectral radius
            // per pose and stiffness) and alpha at most margin times its bound.
            let (worst_rho, worst_alpha) = self.worst_margin(margin, &params_per_sample);
            eval.margin_used = (f64::NAN, worst_alpha);
            eval.margin_excess = (worst_rho - 1.0).max(0.0) + (worst_alpha - margin).max(0.0);
            if worst_rho >= 1.0 || worst_alpha > margin {
                eval.within_margin = false;
                eval.feasible = false;
                eval.note = format!(
                    "outside the margin: the whole loop's growth {worst_rho:.4} at gamma / {margin} (must stay below 1 at every stop along the path and every stiffness), alpha at {:.0} % of its bound",
                    100.0 * worst_alpha
                );
                return eval;
            }
        }
        // The samples' runs in parallel, judged in order.
        use rayon::prelude::*;
        let finished: Vec<(Simulation, Result<(), sim_core::sim::SimError>)> = self
            .samples
            .par_iter()
            .zip(params_per_sample)
            .map(|(s, params)| {
                let mut sim = Simulation::with_params(s.model.clone(), params);
                let result = sim.run();
                (sim, result)
            })
            .collect();
        let objectives = self.judge_runs(finished, &mut eval);
        if objectives.len() == self.samples.len() {
            eval.objective = Some(self.spec.aggregate.apply(objectives));
        } else if eval.note.is_empty() {
            eval.note = "a sample never moved in contact: the objective is undefined".into();
        }
        eval
    }

    /// The worst growth of the whole loop at gamma / `margin` ([`small_signal::worst_growth_at`]:
    /// the linearised spectral radius, or the probe's where the friction differs by direction;
    /// infinite where the loop cannot be settled) and the worst alpha over its bound, over every
    /// sample (its stops and stiffnesses): within the margin, the loop stays stable at gamma /
    /// margin by the rule the reported small-signal bound is bisected with, and alpha is at most
    /// margin times its bound.
    fn worst_margin(&self, margin: f64, params_per_sample: &[sim_core::sim::Params]) -> (f64, f64) {
        let mut worst_rho = 0.0_f64;
        let mut worst_alpha = 0.0_f64;
        for (s, params) in self.samples.iter().zip(params_per_sample) {
            let stiffnesses = self.stiffnesses(params);
            let own;
            let analysis = match &s.analysis {
                Some(a) => a,
                None => {
                    own = PathAnalysis::new(&s.model, params);
                    &own
                }
            };
            let gamma = params.control.gamma();
            let growth =
                small_signal::worst_growth_at(&s.model, params, &stiffnesses, small_signal::PATH_STOPS, gamma / margin)
                    .unwrap_or(f64::INFINITY);
            worst_rho = worst_rho.max(growth);
            worst_alpha = worst_alpha.max(alpha_of_bound(analysis, params));
        }
        (worst_rho, worst_alpha)
    }

    /// Judges the samples' finished runs in order into `eval` (a divergence, a contact loss
    /// or a missed requirement makes it infeasible, the first one its note); the objective of
    /// each sample that has one.
    fn judge_runs(
        &self,
        finished: Vec<(Simulation, Result<(), sim_core::sim::SimError>)>,
        eval: &mut Evaluation,
    ) -> Vec<f64> {
        let mut objectives = Vec::with_capacity(self.samples.len());
        for (k, (sim, result)) in finished.into_iter().enumerate() {
            if let Err(e) = result {
                eval.feasible = false;
                eval.note = format!("sample {k} diverged: {}", e.what);
                eval.runs[k] = Some(RunMetrics::of(&sim));
                continue;
            }
            let metrics = RunMetrics::of(&sim);
            if metrics.contact_losses > 0 && eval.note.is_empty() {
                eval.feasible = false;
                eval.note = format!("sample {k} lost contact {} times", metrics.contact_losses);
            }
            for r in &self.spec.require {
                let miss = r.violation(&metrics);
                if miss > 0.0 {
                    eval.feasible = false;
                    if eval.note.is_empty() {
                        eval.note = format!("sample {k} misses {} ({})", r.text(), fmt_opt(metrics.get(r.metric)));
                    }
                }
            }
            if let Some(v) = self.spec.objective.value(&metrics) {
                objectives.push(v);
            }
            eval.runs[k] = Some(metrics);
        }
        objectives
    }
}

/// alpha over its TDE bound, the lowest over the path's poses (0 without TDE).
fn alpha_of_bound(analysis: &PathAnalysis, params: &sim_core::sim::Params) -> f64 {
    params.control.alpha().map_or(0.0, |alpha| {
        alpha
            / analysis
                .poses
                .iter()
                .map(|(_, l)| l.alpha_bound)
                .fold(f64::INFINITY, f64::min)
    })
}

/// A metric to four decimals, or "undefined".
pub fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "undefined".into(), |v| format!("{v:.4}"))
}
