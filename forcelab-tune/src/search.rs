//! The search: argmin's Nelder-Mead (the default) or particle swarm over the unit box of the
//! varied parameters, stepped one iteration at a time so that a convergence test, a budget, a
//! stop flag (Ctrl-C) and a progress callback sit between iterations. The starting point (the
//! scenario's own values) is the first record and Nelder-Mead's first vertex, so the result is
//! never worse than an acceptable start. Every evaluation is recorded in a fixed order
//! (iteration, then position in the swarm), so a seed gives the same records, CSV and result
//! whatever the thread count. The best point is the best acceptable record.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use argmin::core::{CostFunction, Error, IterState, PopulationState, Problem as ArgminProblem, Solver, State};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use rand::SeedableRng;
use rayon::prelude::*;

use super::{Evaluation, Problem};

/// The optimiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// argmin's particle swarm: a population evaluated in parallel each iteration.
    Swarm,
    /// argmin's Nelder-Mead simplex: one or two evaluations an iteration.
    NelderMead,
    /// Every point of a grid with this many values per parameter (the reference the searches
    /// are measured against; the budget does not apply).
    Grid(usize),
}

impl Method {
    /// Parses `swarm` or `nelder-mead`.
    pub fn parse(text: &str) -> anyhow::Result<Self> {
        match text {
            "swarm" | "pso" => Ok(Self::Swarm),
            "nelder-mead" | "nm" => Ok(Self::NelderMead),
            other => match other.strip_prefix("grid").and_then(|n| n.parse::<usize>().ok()) {
                Some(n) if n >= 2 => Ok(Self::Grid(n)),
                _ => anyhow::bail!(
                    "--method {other}: expected swarm, nelder-mead or gridN (N >= 2 values per parameter)"
                ),
            },
        }
    }
}

/// How long and how wide to search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Most points evaluated (each costs one run per robust sample): a cap, not the usual end.
    pub max_points: usize,
    /// Converged: the best acceptable objective fell by less than this fraction of itself over
    /// the last `patience` points.
    pub tolerance: f64,
    /// Points the improvement is measured over (0: 10 per simplex vertex, 10 (d + 1)).
    pub patience: usize,
    /// Particles of the swarm.
    pub particles: usize,
    /// Seed of the swarm's random stream.
    pub seed: u64,
}

/// One recorded evaluation: (iteration, index in it, the evaluation).
pub type Record = (usize, usize, Evaluation);

/// Why the search ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Ending {
    /// The best fell by less than `tolerance` of itself over the last `patience` points, or
    /// Nelder-Mead's simplex collapsed to one cost.
    Converged {
        /// The relative tolerance.
        tolerance: f64,
        /// Over this many points.
        patience: usize,
    },
    /// Every point of the grid was evaluated.
    GridDone,
    /// The budget ran out before the search converged.
    Budget,
    /// The stop flag (Ctrl-C) ended it between iterations.
    Stopped,
}

impl Ending {
    /// One line for a report: "converged (...)", "stopped at the budget ...".
    pub fn describe(&self, max_points: usize) -> String {
        match self {
            Self::Converged { tolerance, patience } => format!(
                "converged: the best fell by less than {} % over the last {patience} points",
                100.0 * tolerance
            ),
            Self::GridDone => "the whole grid".into(),
            Self::Budget => format!("NOT converged: stopped at the budget of {max_points} points (raise --max-points)"),
            Self::Stopped => "stopped by Ctrl-C: the best so far".into(),
        }
    }
}

/// The search's result.
pub struct Outcome {
    /// Every evaluation, in order (the start first, when one was given).
    pub records: Vec<Record>,
    /// Index into `records` of the best acceptable point (None: none met the requirements and
    /// the margin).
    pub best: Option<usize>,
    /// Why it ended.
    pub ending: Ending,
    /// Iterations run.
    pub iterations: usize,
}

struct Cost<'a> {
    problem: &'a Problem,
    records: Mutex<Vec<Record>>,
    iteration: Mutex<usize>,
    /// The start's unit point and cost, already recorded: Nelder-Mead's first vertex is not
    /// run twice.
    known: Option<(Vec<f64>, f64)>,
}

impl Cost<'_> {
    fn judge_all(&self, points: &[&Vec<f64>]) -> Vec<f64> {
        if let ([p], Some((unit, cost))) = (points, &self.known)
            && *p == unit
        {
            return vec![*cost];
        }
        let iteration = {
            // A poisoned lock only means a panicking thread; the counter is still valid.
            let mut it = self.iteration.lock().unwrap_or_else(|e| e.into_inner());
            *it += 1;
            *it
        };
        let evals: Vec<Evaluation> = points
            .par_iter()
            .map(|u| self.problem.evaluate(&self.problem.values_of(u)))
            .collect();
        let costs = evals.iter().map(Evaluation::cost).collect();
        let mut records = self.records.lock().unwrap_or_else(|e| e.into_inner());
        records.extend(evals.into_iter().enumerate().map(|(k, e)| (iteration, k, e)));
        costs
    }
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, param: &Self::Param) -> Result<f64, Error> {
        Ok(self.judge_all(&[param])[0])
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, Error>
    where
        P: std::borrow::Borrow<Vec<f64>> + Sync,
    {
        let points: Vec<&Vec<f64>> = params.iter().map(|p| p.borrow()).collect();
        Ok(self.judge_all(&points))
    }
}

/// The points of an `n`-per-axis grid over the unit box of `d` axes (at most a million).
fn grid_points(n: usize, d: usize) -> anyhow::Result<Vec<Vec<f64>>> {
    let total = n
        .checked_pow(d as u32)
        .filter(|t| *t <= 1_000_000)
        .ok_or_else(|| anyhow::anyhow!("--method grid{n}: {n}^{d} points is more than a million"))?;
    Ok((0..total)
        .map(|mut i| {
            let mut u = vec![0.0; d];
            for k in (0..d).rev() {
                u[k] = (i % n) as f64 / (n - 1) as f64;
                i /= n;
            }
            u
        })
        .collect())
}

/// Nelder-Mead's initial simplex: the start (in the unit box) and a step of a quarter of the
/// box along each axis, towards the box's far side.
fn initial_simplex(start: &[f64]) -> Vec<Vec<f64>> {
    let mut simplex = vec![start.to_vec()];
    for k in 0..start.len() {
        let mut p = start.to_vec();
        p[k] += if p[k] <= 0.75 { 0.25 } else { -0.25 };
        simplex.push(p);
    }
    simplex
}

/// Runs the search from `start` (an evaluated point, e.g. the scenario's own values: the
/// first record and Nelder-Mead's first vertex; None: the box's centre); `progress(records so
/// far, best so far)` after every iteration. `stop` ends it between iterations, keeping what
/// was found.
pub fn run(
    problem: &Problem,
    method: Method,
    budget: Budget,
    start: Option<&Evaluation>,
    stop: &AtomicBool,
    mut progress: impl FnMut(usize, Option<&Evaluation>),
) -> anyhow::Result<Outcome> {
    let d = problem.spec.vary.len();
    let (start_unit, cost) = starting(problem, start);
    let patience = if budget.patience == 0 {
        10 * (d + 1)
    } else {
        budget.patience
    };
    let watch = Watch {
        tolerance: budget.tolerance,
        patience,
    };
    let mut argmin_problem = ArgminProblem::new(cost);
    let (iterations, ending) = match method {
        Method::Grid(n) => run_grid(&argmin_problem, n, d, stop, &mut progress)?,
        Method::Swarm => {
            let mut solver = ParticleSwarm::new((vec![0.0; d], vec![1.0; d]), budget.particles.max(2))
                .with_rng_generator(rand::rngs::StdRng::seed_from_u64(budget.seed));
            let room = budget.particles;
            iterate(
                &mut solver,
                PopulationState::new(),
                &mut argmin_problem,
                Limits {
                    room,
                    budget,
                    watch,
                    stop,
                },
                &mut progress,
                "the swarm",
            )?
        }
        Method::NelderMead => {
            let simplex = initial_simplex(&start_unit);
            let mut solver: NelderMead<Vec<f64>, f64> = NelderMead::new(simplex);
            let state: IterState<Vec<f64>, (), (), (), (), f64> = IterState::new();
            // Nelder-Mead stops one point earlier than its d evaluations an iteration would fill.
            iterate(
                &mut solver,
                state,
                &mut argmin_problem,
                Limits {
                    room: d + 1,
                    budget,
                    watch,
                    stop,
                },
                &mut progress,
                "Nelder-Mead",
            )?
        }
    };
    let records = argmin_problem
        .take_problem()
        .map(|c| c.records.into_inner().unwrap_or_else(|e| e.into_inner()))
        .unwrap_or_default();
    Ok(Outcome {
        best: best_index(&records),
        records,
        ending,
        iterations,
    })
}

/// The start in the unit box (clamped; the box's centre without one) and the cost function
/// with the start as its first record.
fn starting<'a>(problem: &'a Problem, start: Option<&Evaluation>) -> (Vec<f64>, Cost<'a>) {
    let start_unit: Vec<f64> = match start {
        Some(s) => problem
            .spec
            .vary
            .iter()
            .zip(&s.values)
            .map(|(v, x)| v.unit(*x).clamp(0.0, 1.0))
            .collect(),
        None => vec![0.5; problem.spec.vary.len()],
    };
    let inside = start.is_some_and(|s| problem.values_of(&start_unit) == s.values);
    let cost = Cost {
        problem,
        records: Mutex::new(start.map(|s| vec![(0, 0, s.clone())]).unwrap_or_default()),
        iteration: Mutex::new(0),
        known: start.filter(|_| inside).map(|s| (start_unit.clone(), s.cost())),
    };
    (start_unit, cost)
}

/// Every point of the `n`-per-axis grid, 64 at a time; returns (iterations, why it ended).
fn run_grid(
    problem: &ArgminProblem<Cost<'_>>,
    n: usize,
    d: usize,
    stop: &AtomicBool,
    progress: &mut impl FnMut(usize, Option<&Evaluation>),
) -> anyhow::Result<(usize, Ending)> {
    let points = grid_points(n, d)?;
    let mut iterations = 0;
    if let Some(c) = problem.problem.as_ref() {
        for chunk in points.chunks(64) {
            if stop.load(Ordering::SeqCst) {
                return Ok((iterations, Ending::Stopped));
            }
            let refs: Vec<&Vec<f64>> = chunk.iter().collect();
            c.judge_all(&refs);
            iterations += 1;
            progress(count(problem), best_of(problem).as_ref());
        }
    }
    Ok((iterations, Ending::GridDone))
}

/// Evaluations recorded so far.
fn count(p: &ArgminProblem<Cost<'_>>) -> usize {
    p.problem
        .as_ref()
        .map_or(0, |c| c.records.lock().unwrap_or_else(|e| e.into_inner()).len())
}

/// The best acceptable evaluation so far.
fn best_of(p: &ArgminProblem<Cost<'_>>) -> Option<Evaluation> {
    let c = p.problem.as_ref()?;
    let records = c.records.lock().unwrap_or_else(|e| e.into_inner());
    best_index(&records).map(|i| records[i].2.clone())
}

/// The convergence test: the best acceptable cost over the records against the best of all
/// but the last `patience` records.
#[derive(Clone, Copy)]
struct Watch {
    tolerance: f64,
    patience: usize,
}

impl Watch {
    fn converged(&self, records: &[Record]) -> bool {
        if records.len() <= self.patience {
            return false;
        }
        let best = |r: &[Record]| best_index(r).map(|i| r[i].2.cost());
        match (best(records), best(&records[..records.len() - self.patience])) {
            (Some(now), Some(then)) => then - now <= self.tolerance * now.abs(),
            _ => false,
        }
    }
}

/// When [`iterate`] stops: an iteration of up to `room` more points must fit the budget, the
/// watch must not see convergence, and `stop` must be clear.
struct Limits<'s> {
    room: usize,
    budget: Budget,
    watch: Watch,
    stop: &'s AtomicBool,
}

/// Starts `solver` and steps it within `limits`, reporting after each iteration; returns
/// (iterations, why it ended).
fn iterate<'a, S, I>(
    solver: &mut S,
    state: I,
    problem: &mut ArgminProblem<Cost<'a>>,
    limits: Limits<'_>,
    progress: &mut impl FnMut(usize, Option<&Evaluation>),
    name: &str,
) -> anyhow::Result<(usize, Ending)>
where
    S: Solver<Cost<'a>, I>,
    I: State,
{
    let (mut state, _) = solver
        .init(problem, state)
        .map_err(|e| anyhow::anyhow!("{name} could not start: {e}"))?;
    progress(count(problem), best_of(problem).as_ref());
    let converged = Ending::Converged {
        tolerance: limits.watch.tolerance,
        patience: limits.watch.patience,
    };
    let mut iterations = 0;
    loop {
        if limits.stop.load(Ordering::SeqCst) {
            return Ok((iterations, Ending::Stopped));
        }
        let done = problem.problem.as_ref().is_some_and(|c| {
            limits
                .watch
                .converged(&c.records.lock().unwrap_or_else(|e| e.into_inner()))
        });
        // Nelder-Mead's own test: the simplex's costs all equal (a collapsed simplex).
        if done || solver.terminate(&state).terminated() {
            return Ok((iterations, converged));
        }
        if count(problem) + limits.room > limits.budget.max_points {
            return Ok((iterations, Ending::Budget));
        }
        let (next, _) = solver
            .next_iter(problem, state)
            .map_err(|e| anyhow::anyhow!("{name} failed: {e}"))?;
        state = next;
        iterations += 1;
        progress(count(problem), best_of(problem).as_ref());
    }
}

/// The acceptable record with the lowest objective (the first of equals).
pub fn best_index(records: &[Record]) -> Option<usize> {
    records
        .iter()
        .enumerate()
        .filter(|(_, r)| r.2.acceptable())
        .min_by(|a, b| a.1.2.cost().total_cmp(&b.1.2.cost()).then(a.0.cmp(&b.0)))
        .map(|(i, _)| i)
}
