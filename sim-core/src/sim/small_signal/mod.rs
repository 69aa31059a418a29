//! Small-signal stability of the whole simulated loop in contact, found two independent ways:
//!
//! - **by linearisation** ([`linear_gamma_bound`]): the Jacobian of one control period
//!   ([`super::step`]: sensing, the controller, every physics substep) over the loop's full
//!   continuous state (joint angles and rates, the controller's previous two angles, previous
//!   torque and integral term, the sensor filter), by central differences about a state settled
//!   in contact; the loop is stable iff its spectral radius is below 1
//!   ([`crate::stability::spectral_radius_by_powers`]). Nothing is modelled apart from the
//!   simulation itself: the multi-joint arm, its friction at the state's joint rates, the
//!   sensor filter, TDE's delays and the physics substeps are all in it.
//! - **by simulation** ([`simulated_gamma_bound`], `probe.rs`): from the same settled state,
//!   gamma is switched to the value under test and two copies run, one with its joint rates
//!   nudged; the loop is unstable if the gap between their forces grows over the next second
//!   (or a run diverges or loses contact). A bisection on gamma gives the boundary.
//!
//! Both start in contact with the arm standing (path speed 0): the small-signal boundary. What
//! happens at impact (bouncing) is a large-signal effect neither sees; [`bouncing_gamma_bound`]
//! (`bouncing.rs`) finds that boundary by simulating the scenario's own approach.

use super::step::{Encoders, step_unexplained as step, step_with};
use super::{Params, SimData, SimError, SimModel};
use crate::control::ForceLaw;
use crate::stability::spectral_radius_by_powers;

mod bouncing;
mod cache;
mod probe;
mod verify;

pub use bouncing::{IMPACT_WINDOW_S, bounces, bouncing_gamma_bound};
pub use cache::{BoundCache, SettledCases, bouncing_key, cases_key};
pub use probe::{
    GAP_FLOOR_N, GAP_FLOOR_RELATIVE, RINGS_DOWN_BELOW, gap_growth, long_run_gamma_bound, rings_down,
    simulated_gamma_bound, simulated_unstable,
};
pub use verify::{BoundCheck, check_bound, worst_growth_at};

/// How [`settle_in_contact`]'s error starts when the run kept going but out of contact (not a
/// divergence).
pub const NOT_SETTLED: &str = "the tool did not settle in contact within";
/// How long the loop settles in contact before a probe, s.
pub const SETTLE_S: f64 = 1.5;
/// The gamma it settles with: small enough to be stable on any wall the analysis meets.
pub const SETTLE_GAMMA: f64 = 0.02;
/// The nudge on every joint rate at the start of a simulated probe, rad/s (inside the Coulomb
/// ramp of the shipped friction models, so that the probe stays small-signal).
pub const NUDGE_RAD_PER_S: f64 = 1e-4;
/// How long a simulated probe watches the loop after the nudge, s.
pub const PROBE_S: f64 = 1.2;
/// How long each probe of the [`BoundMethod::SimulatedProbe`] bound runs, s, judged by
/// [`rings_down`] and bracketed about the linearised bound ([`long_run_gamma_bound`]): a
/// standing joint whose friction differs by direction creeps and switches slope over seconds,
/// and a 1.2-s probe judged on growth alone read the turbine blade's bound 12 % low and the
/// limit-cycle sheet's 17 % high against 12-s runs, a 6-s one the weld plate's 23 % high.
pub const PROBED_BOUND_S: f64 = 12.0;
/// Bisection steps on gamma (the bracket shrinks by 2^-n).
pub const BISECTION_STEPS: usize = 14;
/// The smallest gamma a bound's search judges the loop at. The integral's pole sits about
/// `gamma` below 1 per sample; the central-difference Jacobian moves eigenvalues by up to a few
/// 1e-7, so at gamma = 1e-6 a loop that is stable (and stable at every gamma up to 0.2) was
/// measured at a spectral radius of 1.0000001 and reported "unstable without the integral" (the
/// flat table at alpha = 0.03, 0.25 m along the path); at 1e-4 the pole stands clear by 1e-4.
pub const GAMMA_FLOOR: f64 = 1e-4;

/// The loop's continuous state, in the order [`step_jacobian`] uses.
/// With `elastic` joints the drive side's angles and rates come last.
fn pack(data: &SimData, n: usize, elastic: bool) -> Vec<f64> {
    let mut x = Vec::with_capacity(5 * n + 4);
    x.extend_from_slice(&data.state.q[..n]);
    x.extend_from_slice(&data.state.qd[..n]);
    data.controller.push_linear_state(n, &mut x);
    data.sensor.push_linear_state(&mut x);
    for tau in &data.tau_queue {
        x.extend_from_slice(&tau[..n]);
    }
    if elastic {
        x.extend_from_slice(&data.state.drive_q[..n]);
        x.extend_from_slice(&data.state.drive_qd[..n]);
    }
    x
}

fn unpack(data: &mut SimData, n: usize, x: &[f64], elastic: bool) {
    data.state.q[..n].copy_from_slice(&x[..n]);
    data.state.qd[..n].copy_from_slice(&x[n..2 * n]);
    let mut at = 2 * n;
    at += data.controller.set_linear_state(n, &x[at..]);
    at += data.sensor.set_linear_state(&x[at..]);
    for tau in &mut data.tau_queue {
        tau[..n].copy_from_slice(&x[at..at + n]);
        at += n;
    }
    if elastic {
        data.state.drive_q[..n].copy_from_slice(&x[at..at + n]);
        data.state.drive_qd[..n].copy_from_slice(&x[at + n..at + 2 * n]);
    }
}

/// The run's data without its trace (a probe's clones stay small).
fn without_trace(data: &SimData) -> SimData {
    let mut d = data.clone();
    d.trace = crate::trace::Trace::new(d.trace.dof);
    d
}

/// The scenario settled in contact with the arm standing: the path speed set to 0, the
/// proposed law with the parameters' gamma but at most [`SETTLE_GAMMA`], run for
/// [`SETTLE_S`]. Errors if the run fails or ends out of contact.
pub fn settle_in_contact(model: &SimModel, params: &Params) -> Result<(Params, SimData), SimError> {
    let mut p = params.clone();
    p.control.path_speed_m_per_s = 0.0;
    p.control.law = ForceLaw::Proposed {
        gamma: params.control.gamma().min(SETTLE_GAMMA),
    };
    let mut data = SimData::new(model);
    let steps = (SETTLE_S * model.control_rate_hz()).round() as u64;
    for _ in 0..steps {
        step(model, &p, &mut data)?;
    }
    if !(data.last_control.in_contact && data.last_reaction.in_contact()) {
        return Err(SimError {
            time_s: data.state.time_s,
            what: format!("{NOT_SETTLED} {SETTLE_S} s"),
            likely_cause: "the start pose is too far from the surface, or the wall estimate lies outside it".into(),
        });
    }
    Ok((p, without_trace(&data)))
}

/// Control periods in one period of the loop: 1, or with a force sensor slower than the
/// control rate the periods between its samples (the loop is then periodic, and the map over
/// that many periods is the one whose spectral radius decides).
pub fn loop_period_steps(model: &SimModel) -> usize {
    model
        .sensor
        .sample_rate_hz
        .map_or(1, |r| (model.control_rate_hz() / r).round().max(1.0) as usize)
}

/// The Jacobian of one loop period ([`loop_period_steps`] control periods) over the loop's
/// continuous state at `at`, by central differences (steps scaled to each entry's units: rad,
/// rad/s, N m, N).
pub fn step_jacobian(model: &SimModel, params: &Params, at: &SimData) -> Result<Vec<Vec<f64>>, SimError> {
    let steps = loop_period_steps(model);
    let n = model.dof();
    let base = without_trace(at);
    let elastic = model.plant.compliance.is_some();
    let x0 = pack(&base, n, elastic);
    let dim = x0.len();
    // Angles (q, the controller's two previous ones: blocks 0, 2, 3 of `pack`, and an elastic
    // drive's, the last but one block) by 1e-8 rad; everything else (rad/s, N m, N, the
    // filters) by 1e-6, inside any Coulomb ramp.
    let drive_angles = if elastic { dim - 2 * n..dim - n } else { 0..0 };
    let h_for = |j: usize| {
        if matches!(j / n, 0 | 2 | 3) && j < dim - 2 * n * usize::from(elastic) || drive_angles.contains(&j) {
            1e-8
        } else {
            1e-6
        }
    };
    let mut a = vec![vec![0.0; dim]; dim];
    for j in 0..dim {
        let h = h_for(j);
        let image = |sign: f64| -> Result<Vec<f64>, SimError> {
            let mut d = base.clone();
            let mut x = x0.clone();
            x[j] += sign * h;
            unpack(&mut d, n, &x, elastic);
            // Rounding to encoder counts has no derivative: the linearisation reads exact angles.
            for _ in 0..steps {
                step_with(model, params, &mut d, Encoders::Exact)?;
            }
            Ok(pack(&d, n, elastic))
        };
        let (plus, minus) = (image(1.0)?, image(-1.0)?);
        for i in 0..dim {
            a[i][j] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    Ok(a)
}

/// The spectral radius per control period at `at` with `gamma` (the loop period's, to the
/// power 1 / its length in control periods).
pub fn spectral_radius_at(model: &SimModel, params: &Params, at: &SimData, gamma: f64) -> Result<f64, SimError> {
    let mut p = params.clone();
    p.control.law = ForceLaw::Proposed { gamma };
    let rho = spectral_radius_by_powers(&step_jacobian(model, &p, at)?);
    Ok(rho.powf(1.0 / loop_period_steps(model) as f64))
}

/// Where `unstable` starts, searching from the stable value `stable` through `beyond`: while
/// `beyond` is stable it moves on by `factor` (at most 6 times; then infinity for a factor
/// above 1, 0 below), then the bracket is bisected [`BISECTION_STEPS`] times.
fn edge(
    mut stable: f64,
    mut beyond: f64,
    factor: f64,
    mut unstable: impl FnMut(f64) -> Result<bool, SimError>,
) -> Result<f64, SimError> {
    let mut moves = 0;
    while !unstable(beyond)? {
        stable = beyond;
        beyond *= factor;
        moves += 1;
        if moves > 6 {
            return Ok(if factor > 1.0 { f64::INFINITY } else { 0.0 });
        }
    }
    for _ in 0..BISECTION_STEPS {
        let mid = 0.5 * (stable + beyond);
        if unstable(mid)? { beyond = mid } else { stable = mid }
    }
    Ok(0.5 * (stable + beyond))
}

/// The boundary of `unstable` on gamma (None: unstable already at [`GAMMA_FLOOR`]; infinite:
/// stable up to 64 x twice the continuous bound `lambda b / m`, where the search starts).
fn gamma_edge(
    model: &SimModel,
    params: &Params,
    mut unstable: impl FnMut(f64) -> Result<bool, SimError>,
) -> Result<Option<f64>, SimError> {
    let lo = GAMMA_FLOOR;
    if unstable(lo)? {
        return Ok(None);
    }
    let g = &params.control.gains.force;
    let start = (2.0 * model.controller.dt_secs * g.b / g.m).max(1e-3);
    edge(lo, start, 2.0, unstable).map(Some)
}

/// The largest stable gamma of the linearised loop, standing in contact at the start (None:
/// unstable without the integral; infinite: stable up to a large gamma).
pub fn linear_gamma_bound(model: &SimModel, params: &Params) -> Result<Option<f64>, SimError> {
    let (p, at) = settle_in_contact(model, params)?;
    gamma_edge(model, &p, |gamma| Ok(spectral_radius_at(model, &p, &at, gamma)? >= 1.0))
}

/// The range of TDE alpha around the parameters' own alpha over which the linearised loop,
/// standing in contact at the start with the parameters' gamma, stays stable: (lower, upper)
/// (None: not TDE with `Dbar = alpha I`, or unstable at its own alpha). Too small an alpha makes
/// the force loop ring (docs/integral-gain.md), too large a one the TDE loop; with computation
/// delay or a joint-rate filter this is the bound that counts, `2 lambda_min(D)` holds only
/// without them. Each side is bisected to [`BISECTION_STEPS`]; a side not found within a factor
/// 64 is reported as 0 or infinity.
pub fn linear_alpha_range(model: &SimModel, params: &Params) -> Result<Option<(f64, f64)>, SimError> {
    let crate::control::InnerLoop::Tde { alpha } = params.control.inner_loop else {
        return Ok(None);
    };
    let (p, at) = settle_in_contact(model, params)?;
    let gamma = params.control.gamma();
    // The equilibrium does not depend on alpha: each trial alpha is linearised about the state
    // settled with the scenario's.
    let unstable = |a: f64| -> Result<bool, SimError> {
        let mut q = p.clone();
        q.control.inner_loop = crate::control::InnerLoop::Tde { alpha: a };
        Ok(spectral_radius_at(model, &q, &at, gamma)? >= 1.0)
    };
    if unstable(alpha)? {
        return Ok(None);
    }
    let side = |factor: f64| edge(alpha, alpha * factor, factor, &unstable);
    let upper = side(2.0)?;
    let lower = side(0.5)?;
    Ok(Some((lower, upper)))
}

/// Stops along the path where the loop is linearised standing: the start, the middle, the end.
pub const PATH_STOPS: usize = 3;
/// How long the loop stands at each later stop before it is linearised, s.
pub const STAND_S: f64 = 0.5;

/// How a case's bound on gamma is found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundMethod {
    /// The linearised loop's spectral radius: the loop's own boundary wherever the loop is
    /// smooth about the settled state (to 1e-4 against probes on the sweep arm).
    Linearised,
    /// The simulated two-copy probe ([`simulated_unstable`]): where a joint's Coulomb friction
    /// differs by direction, a standing joint's friction slope switches with the sign of its
    /// creep and the linearisation, which averages the two slopes, read 23-37 % above the
    /// loop's own boundary (the PUMA's drives); the probe lives through the switching.
    SimulatedProbe,
}

impl BoundMethod {
    /// The probe where the plant's friction differs by direction on a joint (inside a smoothing
    /// ramp), else the linearisation.
    pub fn for_model(model: &SimModel) -> Self {
        if model.plant.friction_smoothing_rad_per_s > 0.0
            && model
                .plant
                .friction
                .iter()
                .any(crate::plant::JointFriction::is_direction_dependent)
        {
            Self::SimulatedProbe
        } else {
            Self::Linearised
        }
    }
}

/// The whole loop at one stiffness and one stop along the path.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LoopCase {
    /// k_e, N/m.
    pub stiffness_n_per_m: f64,
    /// Where along the path the loop stood, m from the start.
    pub path_position_m: f64,
    /// The largest stable gamma (None: unstable even near gamma = 0; infinite: stable up to
    /// 64 x the continuous bound).
    pub gamma_max: Option<f64>,
    /// The spectral radius of one control period at the parameters' gamma (the linearised
    /// loop's, whichever method found `gamma_max`).
    pub spectral_radius: f64,
    /// How `gamma_max` was found.
    pub method: BoundMethod,
}

/// States settled in contact, standing, at `stops` stops along the path (the start, then evenly
/// to the end; [`PATH_STOPS`] in the full analysis), with the constant stiffness `k_e`:
/// settled at the start ([`settle_in_contact`]), then moved along the path at the parameters'
/// speed to each stop and held there for [`STAND_S`].
pub fn settled_along_path(
    model: &SimModel,
    params: &Params,
    k_e: f64,
    stops: usize,
) -> Result<Vec<(f64, Params, SimData)>, SimError> {
    let p = params.with_constant_stiffness(k_e);
    let speed = params.control.path_speed_m_per_s;
    let (standing, mut d) = settle_in_contact(model, &p)?;
    let mut out = vec![(0.0, standing.clone(), d.clone())];
    let length = model.path.length_m;
    if speed <= 0.0 || length <= 0.0 || stops < 2 {
        return Ok(out);
    }
    let rate = model.control_rate_hz();
    let mut moving = standing.clone();
    moving.control.path_speed_m_per_s = speed;
    for k in 1..stops {
        let segment_m = length / (stops - 1) as f64;
        let now = d.control_steps_done as f64 / rate;
        d.controller.path.reanchor(0.0, now, model.controller.stops());
        let steps = (segment_m / speed * rate).round() as u64;
        for _ in 0..steps {
            step(model, &moving, &mut d)?;
        }
        let now = d.control_steps_done as f64 / rate;
        d.controller.path.reanchor(speed, now, model.controller.stops());
        for _ in 0..(STAND_S * rate).round() as u64 {
            step(model, &standing, &mut d)?;
        }
        d.trace.clear();
        out.push((segment_m * k as f64, standing.clone(), d.clone()));
    }
    Ok(out)
}

/// The small-signal bound of gamma at one constant stiffness `k_e` over the path's stops (None
/// where the loop cannot be settled there): one point of a gamma-vs-k_e map (the GUI's
/// stability panel, the sweep's boundary line). With a `cache`, found there when it was asked
/// before with the same parameters but for gamma ([`BoundCache`]).
pub fn gamma_bound_at_stiffness(
    model: &SimModel,
    params: &Params,
    k_e: f64,
    cache: Option<&BoundCache>,
) -> Option<crate::stability::GammaBound> {
    let p = params.with_constant_stiffness(k_e);
    let cases = loop_cases_cached(model, &p, &[k_e], PATH_STOPS, cache).ok()?;
    crate::stability::GammaBound::over(cases.iter().map(|c| (k_e, c.gamma_max)))
}

/// The whole-loop analysis over `stiffnesses` at `stops` stops along the path ([`PATH_STOPS`]
/// for the full analysis; 1, the start alone, where it must be quick: a divergence's likely
/// cause), each case's bound by the model's [`BoundMethod`].
pub fn loop_cases(
    model: &SimModel,
    params: &Params,
    stiffnesses: &[f64],
    stops: usize,
) -> Result<Vec<LoopCase>, SimError> {
    loop_cases_cached(model, params, stiffnesses, stops, None)
}

/// [`loop_cases`], the settled states and their bounds taken from `cache` where it holds them
/// (only each case's spectral radius at the parameters' gamma is computed again) and kept there
/// where it did not.
pub fn loop_cases_cached(
    model: &SimModel,
    params: &Params,
    stiffnesses: &[f64],
    stops: usize,
    cache: Option<&BoundCache>,
) -> Result<Vec<LoopCase>, SimError> {
    let gamma_now = params.control.gamma();
    let method = BoundMethod::for_model(model);
    // Per stiffness: its cache key and whether its stops came from the cache with their bounds.
    let mut groups: Vec<(String, bool)> = Vec::with_capacity(stiffnesses.len());
    let mut settled: Vec<CaseInput> = Vec::new();
    for &k_e in stiffnesses {
        let key = cases_key(params, k_e, stops);
        let (stops_here, known) = match cache.and_then(|c| c.cases(&key)) {
            Some(found) => (found, true),
            None => {
                let fresh = settled_along_path(model, params, k_e, stops)?;
                (fresh.into_iter().map(|(s, p, at)| (s, p, at, None)).collect(), false)
            }
        };
        let group = groups.len();
        groups.push((key, known));
        settled.extend(stops_here.into_iter().map(|stop| (k_e, group, stop)));
    }
    // Each case on a thread of its own where the probe bisects (seconds of simulation per
    // case; the cases are independent, so the result does not depend on the threads).
    let case = |(k_e, group, (s, p, at, bound)): CaseInput| -> Result<(usize, LoopCase, SettledCase), SimError> {
        let spectral_radius = spectral_radius_at(model, &p, &at, gamma_now)?;
        let gamma_max = if groups[group].1 {
            bound
        } else {
            case_bound(model, params, method, &p, &at)?
        };
        let case = LoopCase {
            stiffness_n_per_m: k_e,
            path_position_m: s,
            gamma_max,
            spectral_radius,
            method,
        };
        Ok((group, case, (s, p, at, gamma_max)))
    };
    let done: Vec<_> = if method == BoundMethod::Linearised || groups.iter().all(|g| g.1) {
        settled.into_iter().map(case).collect::<Result<_, _>>()?
    } else {
        std::thread::scope(|scope| {
            let case = &case;
            let handles: Vec<_> = settled.into_iter().map(|c| scope.spawn(move || case(c))).collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join().unwrap_or_else(|_| {
                        Err(SimError {
                            time_s: 0.0,
                            what: "a probe's thread panicked".into(),
                            likely_cause: String::new(),
                        })
                    })
                })
                .collect::<Result<_, _>>()
        })?
    };
    if let Some(cache) = cache {
        // The cases come one stiffness after another, in order.
        for stiffness in done.chunk_by(|a, b| a.0 == b.0) {
            let (key, known) = &groups[stiffness[0].0];
            if !known {
                cache.keep_cases(key.clone(), stiffness.iter().map(|c| c.2.clone()).collect());
            }
        }
    }
    Ok(done.into_iter().map(|(_, case, _)| case).collect())
}

/// One case to bound: (k_e, its stiffness's index in the call, its stop: m along the path, the
/// standing parameters, the settled loop, the cached bound).
type CaseInput = (f64, usize, SettledCase);
/// What the cache keeps of a case (see [`cache::SettledCases`]).
type SettledCase = (f64, Params, SimData, Option<f64>);

/// One case's bound on gamma by `method`, at the settled loop `at` (standing with `p`).
fn case_bound(
    model: &SimModel,
    params: &Params,
    method: BoundMethod,
    p: &Params,
    at: &SimData,
) -> Result<Option<f64>, SimError> {
    let linear = gamma_edge(model, params, |gamma| {
        Ok(spectral_radius_at(model, p, at, gamma)? >= 1.0)
    })?;
    Ok(match (method, linear) {
        // The probe's edge, bracketed about the linearised one (not from gamma = 0, where the
        // integral's slow pole does not ring down within a long probe).
        (BoundMethod::SimulatedProbe, Some(guess)) if guess.is_finite() => {
            long_run_gamma_bound(model, &(p.clone(), at.clone()), guess, PROBED_BOUND_S).or(Some(guess))
        }
        _ => linear,
    })
}

#[cfg(test)]
mod tests;
