//! The search: argmin's particle swarm (the default) or Nelder-Mead over the unit box of the
//! varied parameters, stepped one iteration at a time so that a budget, a stop flag (Ctrl-C)
//! and a progress callback sit between iterations. Every evaluation is recorded in a fixed
//! order (iteration, then position in the swarm), so a seed gives the same records, CSV and
//! result whatever the thread count. The best point is the best acceptable record.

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
    /// Most points evaluated (each costs one run per robust sample).
    pub max_points: usize,
    /// Particles of the swarm.
    pub particles: usize,
    /// Seed of the swarm's random stream.
    pub seed: u64,
}

/// One recorded evaluation: (iteration, index in it, the evaluation).
pub type Record = (usize, usize, Evaluation);

/// The search's result.
pub struct Outcome {
    /// Every evaluation, in order.
    pub records: Vec<Record>,
    /// Index into `records` of the best acceptable point (None: none met the requirements and
    /// the margin).
    pub best: Option<usize>,
    /// Stopped early by the stop flag.
    pub stopped: bool,
    /// Iterations run.
    pub iterations: usize,
}

struct Cost<'a> {
    problem: &'a Problem,
    records: Mutex<Vec<Record>>,
    iteration: Mutex<usize>,
}

impl Cost<'_> {
    fn judge_all(&self, points: &[&Vec<f64>]) -> Vec<f64> {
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

/// Nelder-Mead's initial simplex: the box's centre and a step of a quarter of the box along
/// each axis.
fn initial_simplex(d: usize) -> Vec<Vec<f64>> {
    let centre = vec![0.5; d];
    let mut simplex = vec![centre.clone()];
    for k in 0..d {
        let mut p = centre.clone();
        p[k] += 0.25;
        simplex.push(p);
    }
    simplex
}

/// Runs the search; `progress(records so far, best so far)` after every iteration. `stop`
/// ends it between iterations, keeping what was found.
pub fn run(
    problem: &Problem,
    method: Method,
    budget: Budget,
    stop: &AtomicBool,
    mut progress: impl FnMut(usize, Option<&Evaluation>),
) -> anyhow::Result<Outcome> {
    let d = problem.spec.vary.len();
    let cost = Cost {
        problem,
        records: Mutex::new(Vec::new()),
        iteration: Mutex::new(0),
    };
    let mut argmin_problem = ArgminProblem::new(cost);
    let mut iterations = 0;
    let mut stopped = false;
    match method {
        Method::Grid(n) => {
            let points = grid_points(n, d)?;
            if let Some(c) = argmin_problem.problem.as_ref() {
                for chunk in points.chunks(64) {
                    if stop.load(Ordering::SeqCst) {
                        stopped = true;
                        break;
                    }
                    let refs: Vec<&Vec<f64>> = chunk.iter().collect();
                    c.judge_all(&refs);
                    iterations += 1;
                    progress(count(&argmin_problem), best_of(&argmin_problem).as_ref());
                }
            }
        }
        Method::Swarm => {
            let mut solver = ParticleSwarm::new((vec![0.0; d], vec![1.0; d]), budget.particles.max(2))
                .with_rng_generator(rand::rngs::StdRng::seed_from_u64(budget.seed));
            let room = budget.particles;
            (iterations, stopped) = iterate(
                &mut solver,
                PopulationState::new(),
                &mut argmin_problem,
                room,
                budget,
                stop,
                &mut progress,
                "the swarm",
            )?;
        }
        Method::NelderMead => {
            let simplex = initial_simplex(d);
            let mut solver: NelderMead<Vec<f64>, f64> = NelderMead::new(simplex);
            let state: IterState<Vec<f64>, (), (), (), (), f64> = IterState::new();
            // Nelder-Mead stops one point earlier than its d evaluations an iteration would fill.
            (iterations, stopped) = iterate(
                &mut solver,
                state,
                &mut argmin_problem,
                d + 1,
                budget,
                stop,
                &mut progress,
                "Nelder-Mead",
            )?;
        }
    }
    let records = argmin_problem
        .take_problem()
        .map(|c| c.records.into_inner().unwrap_or_else(|e| e.into_inner()))
        .unwrap_or_default();
    Ok(Outcome {
        best: best_index(&records),
        records,
        stopped,
        iterations,
    })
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

/// Starts `solver` and steps it while an iteration of up to `room` more points fits the budget
/// and `stop` is not set, reporting after each; returns (iterations, stopped).
#[allow(clippy::too_many_arguments)]
fn iterate<'a, S, I>(
    solver: &mut S,
    state: I,
    problem: &mut ArgminProblem<Cost<'a>>,
    room: usize,
    budget: Budget,
    stop: &AtomicBool,
    progress: &mut impl FnMut(usize, Option<&Evaluation>),
    name: &str,
) -> anyhow::Result<(usize, bool)>
where
    S: Solver<Cost<'a>, I>,
    I: State,
{
    let (mut state, _) = solver
        .init(problem, state)
        .map_err(|e| anyhow::anyhow!("{name} could not start: {e}"))?;
    progress(count(problem), best_of(problem).as_ref());
    let mut iterations = 0;
    while count(problem) + room <= budget.max_points {
        if stop.load(Ordering::SeqCst) {
            return Ok((iterations, true));
        }
        let (next, _) = solver
            .next_iter(problem, state)
            .map_err(|e| anyhow::anyhow!("{name} failed: {e}"))?;
        state = next;
        iterations += 1;
        progress(count(problem), best_of(problem).as_ref());
    }
    Ok((iterations, false))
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
