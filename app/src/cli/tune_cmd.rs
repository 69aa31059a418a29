//! `forcelab tune`: searches the named parameters for the best objective within the
//! requirements and the stability margin (the problem is [`crate::tune`]), then writes the
//! tuned scenario, a CSV of every evaluation and a PNG of the convergence.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;

use crate::tune::search::{self, Budget, Method, Outcome, Record};
use crate::tune::{Aggregate, Evaluation, Objective, Problem, Requirement, SampleReport, TuneSpec, Vary};

#[derive(Debug, Args)]
pub struct TuneCommand {
    /// Scenario TOML file, or builtin:NAME.
    pub scenario: PathBuf,
    /// A parameter to tune, NAME=LOW:HIGH[:log] (the names of `sweep --grid`); repeatable.
    #[arg(long = "vary", value_name = "NAME=LOW:HIGH[:log]", required = true)]
    pub vary: Vec<String>,
    /// What to minimise: rms, max, overshoot, settling, steady, path, or a weighted sum
    /// (`rms+0.02*overshoot`).
    #[arg(long, default_value = "rms")]
    pub objective: String,
    /// A requirement every run must meet, METRIC<=VALUE or METRIC>=VALUE; repeatable.
    #[arg(long = "require", value_name = "METRIC<=VALUE")]
    pub require: Vec<String>,
    /// gamma and alpha at most this fraction of their discrete bounds at every stiffness.
    #[arg(long)]
    pub margin: Option<f64>,
    /// Stiffnesses the margin must also hold at, LOW:HIGH N/m (an environment not known exactly).
    #[arg(long, value_name = "LOW:HIGH")]
    pub stiffness_range: Option<String>,
    /// A scenario variation for robust tuning, NAME=LOW:HIGH (stiffness, payload mass,
    /// friction, wall offset, path speed: any `--set` name); repeatable.
    #[arg(long = "robust", value_name = "NAME=LOW:HIGH")]
    pub robust: Vec<String>,
    /// Robust over a fit: each identifiable parameter of a `forcelab fit --json` report that
    /// the tuner can vary (the contact's stiffness, damping and friction, the sensor's bias),
    /// over its fitted value +- `--robust-sigma` standard deviations.
    #[arg(long, value_name = "FIT.json")]
    pub robust_from: Option<PathBuf>,
    /// How many standard deviations either way `--robust-from` spans.
    #[arg(long, default_value_t = 2.0)]
    pub robust_sigma: f64,
    /// Points drawn over the variations (the box's two extreme corners first).
    #[arg(long, default_value_t = 6)]
    pub robust_samples: usize,
    /// How the variations' objectives combine: worst, or qNN (a percentile).
    #[arg(long, default_value = "worst")]
    pub aggregate: String,
    /// nelder-mead (from the scenario's own values), swarm (argmin's particle swarm), or gridN
    /// (every point of a grid of N values per parameter).
    #[arg(long, default_value = "nelder-mead")]
    pub method: String,
    /// Most points to evaluate: a cap; the search ends when it converges (--tolerance).
    #[arg(long, default_value_t = 400)]
    pub max_points: usize,
    /// Converged when the best objective falls by less than this fraction of itself over the
    /// last --patience points.
    #[arg(long, default_value_t = 1e-3)]
    pub tolerance: f64,
    /// Points the convergence test looks back over (default 10 per simplex vertex: 10 (d + 1)
    /// for d varied parameters).
    #[arg(long)]
    pub patience: Option<usize>,
    /// Particles of the swarm.
    #[arg(long, default_value_t = 6)]
    pub particles: usize,
    /// Seed of the search.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The tuned scenario to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Every evaluation as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Convergence and the objective over the two most influential parameters, PNG.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

fn range(text: &str, what: &str) -> anyhow::Result<(f64, f64)> {
    let (a, b) = text
        .split_once(':')
        .with_context(|| format!("{what} {text}: expected LOW:HIGH"))?;
    let num = |s: &str| {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .with_context(|| format!("{what} {text}: '{s}' is not a number"))
    };
    let (lo, hi) = (num(a)?, num(b)?);
    if lo > hi {
        bail!("{what} {text}: LOW must not exceed HIGH");
    }
    Ok((lo, hi))
}

/// Parses the command into the problem's spec.
pub fn spec_of(cmd: &TuneCommand) -> anyhow::Result<TuneSpec> {
    let robust = cmd
        .robust
        .iter()
        .map(|r| {
            let (name, text) = r
                .split_once('=')
                .with_context(|| format!("--robust {r}: expected NAME=LOW:HIGH"))?;
            let (lo, hi) = range(text, "--robust")?;
            Ok((name.to_string(), lo, hi))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut robust = robust;
    if let Some(path) = &cmd.robust_from {
        robust.extend(super::tune_robust::robust_from_fit(path, cmd.robust_sigma)?);
    }
    let stiffness_range = match &cmd.stiffness_range {
        Some(t) => {
            let (lo, hi) = range(t, "--stiffness-range")?;
            if lo <= 0.0 {
                bail!("--stiffness-range {t}: stiffnesses must be positive");
            }
            Some((lo, hi))
        }
        None => None,
    };
    Ok(TuneSpec {
        vary: cmd.vary.iter().map(|v| Vary::parse(v)).collect::<anyhow::Result<_>>()?,
        objective: Objective::parse(&cmd.objective)?,
        require: cmd
            .require
            .iter()
            .map(|r| Requirement::parse(r))
            .collect::<anyhow::Result<_>>()?,
        margin: cmd.margin,
        stiffness_range,
        robust,
        robust_samples: cmd.robust_samples.max(1),
        aggregate: Aggregate::parse(&cmd.aggregate)?,
        fixed: Vec::new(),
    })
}

pub fn run(cmd: TuneCommand, out: &mut impl Write) -> anyhow::Result<()> {
    let spec = spec_of(&cmd)?;
    let method = Method::parse(&cmd.method)?;
    if cmd.max_points < 2 {
        bail!("--max-points {}: at least 2", cmd.max_points);
    }
    if !(cmd.tolerance >= 0.0 && cmd.tolerance.is_finite()) {
        bail!("--tolerance {}: expected a fraction >= 0 (e.g. 0.001)", cmd.tolerance);
    }
    if cmd.patience == Some(0) {
        bail!("--patience 0: expected at least 1 point");
    }
    let loaded = crate::scenarios::load(&cmd.scenario)?;
    let problem = checked_problem(&cmd, &loaded, spec)?;
    let pool = super::worker_pool(cmd.jobs)?;
    let t0 = Instant::now();
    // The scenario's own values of the varied parameters, judged the same way.
    let own = problem.own_values(&loaded)?;
    let mut baseline = pool.install(|| problem.evaluate(&own));
    if problem.spec.margin.is_some() {
        baseline.margin_used = problem.margin_used(&own)?;
    }
    writeln!(
        out,
        "scenario's own values: {}: {}",
        describe(&problem, &own),
        verdict(&baseline)
    )?;
    // The own values are the search's first candidate: it never returns worse than them.
    let outcome = pool.install(|| search_with_progress(&problem, method, &baseline, &cmd))?;
    let wall = t0.elapsed().as_secs_f64();
    let runs = outcome.records.len() * problem.runs_per_point();
    writeln!(
        out,
        "{} points ({runs} runs, {} iterations) in {wall:.1} s, {}",
        outcome.records.len(),
        outcome.iterations,
        outcome.ending.describe(cmd.max_points)
    )?;
    if let Some(csv) = &cmd.csv {
        write_csv(csv, &problem, &outcome.records)?;
        writeln!(out, "wrote {}", csv.display())?;
    }
    if let Some(png) = &cmd.plot {
        super::tune_plot::plot(png, &problem, &outcome.records)?;
        writeln!(out, "wrote {}", png.display())?;
    }
    let mut best = best_or_why(&problem, &outcome)?;
    if problem.spec.margin.is_some() {
        best.margin_used = problem.margin_used(&best.values)?;
    }
    let best = &best;
    writeln!(out, "best: {}: {}", describe(&problem, &best.values), verdict(best))?;
    if best.values == own && baseline.acceptable() {
        writeln!(
            out,
            "no point of the search beat the scenario's own values ({}): they are kept",
            crate::tune::fmt_opt(baseline.objective)
        )?;
    } else if let (Some(b), Some(own_value)) = (best.objective, baseline.objective.filter(|_| baseline.acceptable())) {
        writeln!(
            out,
            "{:.1} % {} than the scenario's own values ({own_value:.4} -> {b:.4})",
            100.0 * (1.0 - b / own_value).abs(),
            if b <= own_value { "lower" } else { "HIGHER" }
        )?;
    }
    if problem.runs_per_point() > 1 {
        let (a, b) = pool.install(|| (problem.sample_report(&own), problem.sample_report(&best.values)));
        write_sample_table(&a?, &b?, out)?;
    }
    write_scenario(&cmd, &loaded, &problem, best, &baseline, &outcome)?;
    writeln!(out, "wrote {}", cmd.out.display())?;
    Ok(())
}

/// The problem, once the outputs are writable and the run count within the limits.
fn checked_problem(
    cmd: &TuneCommand,
    loaded: &sim_core::scenario::LoadedScenario,
    spec: TuneSpec,
) -> anyhow::Result<Problem> {
    for p in [Some(&cmd.out), cmd.csv.as_ref(), cmd.plot.as_ref()]
        .into_iter()
        .flatten()
    {
        crate::export::check_writable(p)?;
    }
    crate::scenarios::check_size(&sim_core::tuning::run_with_overrides(loaded, &[])?)?;
    let problem = Problem::new(loaded, spec)?;
    let runs = cmd.max_points.saturating_mul(problem.runs_per_point());
    if runs > 100_000 && !crate::scenarios::allow_large() {
        bail!(
            "{} points x {} samples = {runs} runs, more than the 100000 a tuning runs without --allow-large",
            cmd.max_points,
            problem.runs_per_point()
        );
    }
    Ok(problem)
}

/// The best acceptable point, or an error saying why none was (the first refusal's note).
fn best_or_why(problem: &Problem, outcome: &Outcome) -> anyhow::Result<Evaluation> {
    let Some(best) = outcome.best.map(|i| outcome.records[i].2.clone()) else {
        let why = outcome
            .records
            .iter()
            .map(|r| r.2.note.as_str())
            .find(|n| !n.is_empty())
            .unwrap_or("");
        bail!(
            "no point of the {} evaluated meets the requirements{}: nothing tuned (e.g. {why})",
            outcome.records.len(),
            if problem.spec.margin.is_some() {
                " within the margin"
            } else {
                ""
            }
        );
    };
    Ok(best)
}

/// The search, with a progress bar on a terminal (a line per iteration otherwise); Ctrl-C ends
/// it between iterations with the best so far.
fn search_with_progress(
    problem: &Problem,
    method: Method,
    start: &Evaluation,
    cmd: &TuneCommand,
) -> anyhow::Result<Outcome> {
    let stop = interrupt_flag();
    let terminal = std::io::stderr().is_terminal();
    let bar = indicatif::ProgressBar::new(cmd.max_points as u64);
    if !terminal {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let budget = Budget {
        max_points: cmd.max_points,
        particles: cmd.particles,
        seed: cmd.seed,
        tolerance: cmd.tolerance,
        patience: cmd.patience.unwrap_or(0),
    };
    let outcome = search::run(problem, method, budget, Some(start), &stop, |points, best| {
        bar.set_position(points as u64);
        let best_text = best
            .and_then(|b| b.objective)
            .map_or("none yet".to_string(), |v| format!("{v:.4}"));
        bar.set_message(format!("best {best_text}"));
        if !terminal {
            eprintln!("tune: {points} points, best {best_text}");
        }
    });
    bar.finish_and_clear();
    outcome
}

/// Point by point over the robust samples: the scenario's own values against the tuned ones.
fn write_sample_table(own: &[SampleReport], tuned: &[SampleReport], out: &mut impl Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "| sample | own: spectral radius, alpha/bound, RMS moving | tuned: spectral radius, alpha/bound, RMS moving |\n|---|---|---|"
    )?;
    let cell = |r: &SampleReport| {
        format!(
            "{:.4}{}, {:.0} %, {}",
            r.spectral_radius,
            if r.spectral_radius >= 1.0 { " (UNSTABLE)" } else { "" },
            100.0 * r.alpha_of_bound,
            match &r.rms_moving_n {
                Ok(v) => format!("{v:.4} N"),
                Err(e) => e.clone(),
            }
        )
    };
    for (x, y) in own.iter().zip(tuned) {
        let what: Vec<String> = x.variations.iter().map(|(n, v)| format!("{n}={v:.6}")).collect();
        writeln!(out, "| {} | {} | {} |", what.join(", "), cell(x), cell(y))?;
    }
    Ok(())
}

fn describe(problem: &Problem, values: &[f64]) -> String {
    problem
        .spec
        .vary
        .iter()
        .zip(values)
        .map(|(v, x)| format!("{}={x:.5}", v.name))
        .collect::<Vec<_>>()
        .join(", ")
}

fn verdict(e: &Evaluation) -> String {
    let margin = if e.margin_used.0.is_nan() {
        String::new()
    } else if e.margin_used.0.is_finite() {
        format!(
            " (gamma at {:.0} %, alpha at {:.0} % of their bounds)",
            100.0 * e.margin_used.0,
            100.0 * e.margin_used.1
        )
    } else {
        format!(
            " (no small-signal bound on gamma at some sample: the loop is unstable there even at a tiny gamma; alpha at {:.0} % of its bound)",
            100.0 * e.margin_used.1
        )
    };
    match (e.acceptable(), e.objective) {
        (true, Some(v)) => format!("objective {v:.4}{margin}"),
        _ => format!("not acceptable: {}{margin}", e.note),
    }
}

fn interrupt_flag() -> std::sync::Arc<AtomicBool> {
    super::run_cmd::interrupt_flag()
}

fn write_csv(path: &Path, problem: &Problem, records: &[Record]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["iteration".to_string(), "index".to_string()];
    header.extend(problem.spec.vary.iter().map(|v| v.name.clone()));
    header.extend(
        [
            "within_margin",
            "gamma_of_bound",
            "alpha_of_bound",
            "feasible",
            "objective",
            "note",
        ]
        .map(String::from),
    );
    w.write_record(&header)?;
    for (it, k, e) in records {
        let mut row = vec![it.to_string(), k.to_string()];
        row.extend(e.values.iter().map(|v| v.to_string()));
        row.push(u8::from(e.within_margin).to_string());
        row.push(e.margin_used.0.to_string());
        row.push(e.margin_used.1.to_string());
        row.push(u8::from(e.feasible).to_string());
        row.push(e.objective.map_or(String::new(), |v| v.to_string()));
        row.push(e.note.clone());
        w.write_record(&row)?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
    crate::export::write_atomic(path, &bytes)?;
    Ok(())
}

/// The tuned scenario: the file with the best values, and a comment block saying how.
fn write_scenario(
    cmd: &TuneCommand,
    loaded: &sim_core::scenario::LoadedScenario,
    problem: &Problem,
    best: &Evaluation,
    baseline: &Evaluation,
    outcome: &Outcome,
) -> anyhow::Result<()> {
    let named: Vec<(String, f64)> = problem
        .spec
        .vary
        .iter()
        .zip(&best.values)
        .map(|(v, x)| {
            let path = sim_core::tuning::Tunable::from_name(&v.name).map_or(v.name.as_str(), |t| t.path());
            (path.to_string(), *x)
        })
        .collect();
    let tuned = sim_core::scenario::with_overrides(loaded, &named)
        .with_context(|| format!("cannot write the tuned values into {}", loaded.source_name))?;
    let head = tuned_header(cmd, &loaded.source_name, problem, best, baseline, outcome);
    crate::export::write_atomic(&cmd.out, format!("{head}{}", tuned.text).as_bytes())
}

/// The tuned scenario's comment block: what was varied, the objective and how it was
/// minimised, the requirements, margin and robust samples, and the result.
fn tuned_header(
    cmd: &TuneCommand,
    source_name: &str,
    problem: &Problem,
    best: &Evaluation,
    baseline: &Evaluation,
    outcome: &Outcome,
) -> String {
    let spec = &problem.spec;
    let mut head = format!(
        "# Tuned by `forcelab tune` from {}.\n# Varied: {}.\n# Objective: {} ({}), minimised by {} with seed {}: {} points, {} runs.\n",
        source_name,
        spec.vary
            .iter()
            .map(|v| format!(
                "{} in [{}, {}]{}",
                v.name,
                v.lo,
                v.hi,
                if v.log { " (log)" } else { "" }
            ))
            .collect::<Vec<_>>()
            .join(", "),
        spec.objective.text(),
        match spec.aggregate {
            Aggregate::Worst => "worst case over the samples".to_string(),
            Aggregate::Quantile(q) => format!("quantile {q} over the samples"),
        },
        cmd.method,
        cmd.seed,
        outcome.records.len(),
        outcome.records.len() * problem.runs_per_point(),
    );
    if !spec.require.is_empty() {
        head += &format!(
            "# Requirements (every run): {}.\n",
            spec.require
                .iter()
                .map(Requirement::text)
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if let Some(m) = spec.margin {
        head += &format!(
            "# Margin: gamma and alpha at most {:.0} % of their discrete bounds at every stiffness{}; the result uses gamma {:.0} %, alpha {:.0} %.\n",
            100.0 * m,
            spec.stiffness_range
                .map_or(String::new(), |(lo, hi)| format!(" and over {lo}..{hi} N/m")),
            100.0 * best.margin_used.0,
            100.0 * best.margin_used.1
        );
    }
    if !spec.robust.is_empty() {
        head += &format!(
            "# Robust over {} samples of {}.\n",
            problem.runs_per_point(),
            spec.robust
                .iter()
                .map(|(n, lo, hi)| format!("{n} in [{lo}, {hi}]"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    head += &format!(
        "# Result: {} = {:.4}; the original values gave {}.\n# Tuned: {}.\n\n",
        spec.objective.text(),
        best.objective.unwrap_or(f64::NAN),
        verdict(baseline),
        describe(problem, &best.values)
    );
    head
}
