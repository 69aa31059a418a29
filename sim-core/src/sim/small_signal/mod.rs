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
mod probe;

pub use bouncing::{IMPACT_WINDOW_S, bounces, bouncing_gamma_bound};
pub use probe::{simulated_gamma_bound, simulated_unstable};

/// How long the loop settles in contact before a probe, s.
pub const SETTLE_S: f64 = 1.5;
/// The gamma it settles with: small enough to be stable on any wall the analysis meets.
pub const SETTLE_GAMMA: f64 = 0.02;
/// The nudge on every joint rate at the start of a simulated probe, rad/s (inside the Coulomb
/// ramp of the shipped friction models, so that the probe stays small-signal).
pub const NUDGE_RAD_PER_S: f64 = 1e-4;
/// How long a simulated probe watches the loop after the nudge, s.
pub const PROBE_S: f64 = 1.2;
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
            what: format!("the tool did not settle in contact within {SETTLE_S} s"),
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
    /// The spectral radius of one control period at the parameters' gamma.
    pub spectral_radius: f64,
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
/// stability panel, the sweep's boundary line).
pub fn gamma_bound_at_stiffness(model: &SimModel, params: &Params, k_e: f64) -> Option<crate::stability::GammaBound> {
    let p = params.with_constant_stiffness(k_e);
    let cases = loop_cases(model, &p, &[k_e], PATH_STOPS).ok()?;
    crate::stability::GammaBound::over(cases.iter().map(|c| (k_e, c.gamma_max)))
}

/// The whole-loop analysis over `stiffnesses` at `stops` stops along the path ([`PATH_STOPS`]
/// for the full analysis; 1, the start alone, where it must be quick: a divergence's likely
/// cause).
pub fn loop_cases(
    model: &SimModel,
    params: &Params,
    stiffnesses: &[f64],
    stops: usize,
) -> Result<Vec<LoopCase>, SimError> {
    let gamma_now = params.control.gamma();
    let mut out = Vec::new();
    for &k_e in stiffnesses {
        for (s, p, at) in settled_along_path(model, params, k_e, stops)? {
            let gamma_max = gamma_edge(model, params, |gamma| {
                Ok(spectral_radius_at(model, &p, &at, gamma)? >= 1.0)
            })?;
            out.push(LoopCase {
                stiffness_n_per_m: k_e,
                path_position_m: s,
                gamma_max,
                spectral_radius: spectral_radius_at(model, &p, &at, gamma_now)?,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::load_str;
    use crate::sim::Simulation;

    fn sweep_at(k_e: f64) -> Simulation {
        let text = include_str!("../../../../assets/scenarios/sweep-flat-wall.toml");
        let base = load_str(text, "sweep.toml", std::path::Path::new(".")).unwrap();
        crate::tuning::run_with_overrides(&base, &[("environment.stiffness".into(), k_e)]).unwrap()
    }

    /// The linearised whole loop predicts the boundary that simulated probes find (nudge the
    /// settled loop, watch it grow or decay), within 5 %, over 10-200 kN/m on the sweep
    /// scenario's arm with the paper's friction. Measured: they agree to 0.03 % or better
    /// (docs/integral-gain.md has the table).
    #[test]
    fn the_linearised_loop_predicts_the_simulated_small_signal_boundary() {
        for k_e in [10_000.0, 40_000.0, 100_000.0, 200_000.0] {
            let sim = sweep_at(k_e);
            let (m, p) = (&sim.model, &sim.params);
            let linear = linear_gamma_bound(m, p).unwrap().unwrap();
            let simulated = simulated_gamma_bound(m, p).unwrap().unwrap();
            assert!(
                (linear - simulated).abs() < 0.05 * simulated,
                "k_e {k_e}: linearised {linear}, simulated {simulated}"
            );
            // And the probe itself tells the two sides apart (it is not always "stable").
            let settled = settle_in_contact(m, p).unwrap();
            assert!(!simulated_unstable(m, &settled, 0.9 * simulated), "k_e {k_e}");
            assert!(simulated_unstable(m, &settled, 1.1 * simulated), "k_e {k_e}");
        }
    }

    /// With elastic joints the drive side is part of the linearised state, and the two ways
    /// still agree; the springs move the boundary, so they are not left out. Measured: 0.1665
    /// both ways at 1e6 N m/rad, against 0.1793 for the rigid arm at the same alpha.
    #[test]
    fn elastic_joints_keep_the_linearisation_and_the_probes_in_agreement() {
        const STIFFNESS: f64 = 1e6;
        let text = include_str!("../../../../assets/scenarios/sweep-flat-wall.toml");
        let mut base = load_str(text, "sweep.toml", std::path::Path::new(".")).unwrap();
        // TDE now sees the drive's inertia above the joints' resonance (0.58 kg m^2 at joint
        // 3): alpha must stay under about twice it; the scenario's 2.0 diverges.
        let alpha = [("controller.inner_loop.alpha".to_string(), 0.5)];
        let rigid = crate::tuning::run_with_overrides(&base, &alpha).unwrap();
        base.scenario.plant.joint_stiffness_n_m_per_rad = Some(vec![STIFFNESS; 3]);
        let sim = crate::tuning::run_with_overrides(&base, &alpha).unwrap();
        let (m, p) = (&sim.model, &sim.params);
        assert!(m.plant.compliance.is_some());
        let linear = linear_gamma_bound(m, p).unwrap().unwrap();
        let simulated = simulated_gamma_bound(m, p).unwrap().unwrap();
        assert!(
            (linear - simulated).abs() < 0.05 * simulated,
            "linearised {linear}, simulated {simulated}"
        );
        let stiff = linear_gamma_bound(&rigid.model, &rigid.params).unwrap().unwrap();
        assert!((linear - stiff).abs() > 0.02 * stiff, "elastic {linear}, rigid {stiff}");
    }

    /// Elastic joints' options are checked where the scenario is read, with the field named.
    #[test]
    fn elastic_joint_options_are_checked() {
        let text = include_str!("../../../../assets/scenarios/sweep-flat-wall.toml");
        let with = |lines: &str| -> String {
            let t = text.replacen("[plant]", &format!("[plant]\n{lines}"), 1);
            match load_str(&t, "sweep.toml", std::path::Path::new(".")) {
                Ok(l) => Simulation::new(l).map(|_| ()).unwrap_err().to_string(),
                Err(e) => e.to_string(),
            }
        };
        let e = with("joint_stiffness_n_m_per_rad = [1e5, 1e5]");
        assert!(
            e.contains("plant.joint_stiffness_n_m_per_rad: has 2 values; the arm has 3 joints"),
            "{e}"
        );
        let e = with("joint_stiffness_n_m_per_rad = [1e5, -1.0, 1e5]");
        assert!(
            e.contains("plant.joint_stiffness_n_m_per_rad.1: -1 is not a positive stiffness"),
            "{e}"
        );
        let e = with("joint_damping_ratio = 0.05");
        assert!(e.contains("plant.joint_damping_ratio: damps elastic joints"), "{e}");
        let t = text
            .replacen("[plant]", "[plant]\njoint_stiffness_n_m_per_rad = [1e5, 1e5, 1e5]", 1)
            .replacen("integrator = \"semi_implicit_euler\"", "integrator = \"rk4\"", 1);
        let e = load_str(&t, "sweep.toml", std::path::Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(e.contains("simulation.integrator: elastic joints"), "{e}");
        // inf keeps a joint rigid.
        let t = text.replacen("[plant]", "[plant]\njoint_stiffness_n_m_per_rad = [1e6, inf, 1e6]", 1);
        let sim = Simulation::new(load_str(&t, "sweep.toml", std::path::Path::new(".")).unwrap()).unwrap();
        assert_eq!(
            sim.model.plant.compliance.as_ref().unwrap().stiffness_n_m_per_rad[1],
            f64::INFINITY
        );
        // The scenario's alpha = 2 is above twice the drives' inertia: the run diverges and
        // says why.
        let t = text.replacen("[plant]", "[plant]\njoint_stiffness_n_m_per_rad = [1e6, 1e6, 1e6]", 1);
        let mut sim = Simulation::new(load_str(&t, "sweep.toml", std::path::Path::new(".")).unwrap()).unwrap();
        let e = sim.run().unwrap_err();
        assert!(e.time_s < 0.1, "{e:?}");
        let cause = super::super::analysis::likely_cause(&sim.model, &sim.params);
        assert!(
            cause.contains("alpha = 2 is above") && cause.contains("elastic joints"),
            "{cause}"
        );
    }

    /// The Jacobian by central differences matches a one-sided one (the map is smooth where it
    /// is taken), and without the integral the loop in contact is stable.
    #[test]
    fn the_step_jacobian_is_consistent_and_the_loop_without_integral_is_stable() {
        let sim = sweep_at(40_000.0);
        let (m, p) = (&sim.model, &sim.params);
        let (p, at) = settle_in_contact(m, p).unwrap();
        let a = step_jacobian(m, &p, &at).unwrap();
        let n = m.dof();
        let x0 = pack(&at, n, false);
        let mut d = without_trace(&at);
        step(m, &p, &mut d).unwrap();
        let f0 = pack(&d, n, false);
        let j = n + 1; // a joint rate
        let h = 1e-6;
        let mut d = without_trace(&at);
        let mut x = x0.clone();
        x[j] += h;
        unpack(&mut d, n, &x, false);
        step(m, &p, &mut d).unwrap();
        let f1 = pack(&d, n, false);
        for i in 0..x0.len() {
            let one_sided = (f1[i] - f0[i]) / h;
            assert!(
                (one_sided - a[i][j]).abs() <= 1e-3 * a[i][j].abs().max(1.0),
                "entry ({i}, {j}): {one_sided} vs {}",
                a[i][j]
            );
        }
        // At gamma = 0 exactly the integral's term is a constant state (eigenvalue 1, the
        // estimate lands within rounding either side of it): the loop is judged at the gamma
        // the bound's search starts from, as `gamma_edge` does.
        let rho = spectral_radius_at(m, &p, &at, GAMMA_FLOOR).unwrap();
        assert!(rho < 1.0, "spectral radius {rho}");
    }

    /// A loop that is stable at every gamma from the floor up to its bound gets a bound at every
    /// stop, not "unstable without the integral": the flat table at alpha = 0.03 read a spectral
    /// radius of 1.0000001 at gamma = 1e-6 at the path's end (central-difference noise on the
    /// integral's pole), 0.99989 at [`GAMMA_FLOOR`], and stays below 1 up to gamma = 0.2 there.
    #[test]
    fn a_stable_loop_is_not_judged_by_the_jacobians_rounding() {
        let text = include_str!("../../../../assets/scenarios/puma-flat-surface.toml");
        let base = load_str(text, "puma-flat-surface.toml", std::path::Path::new(".")).unwrap();
        let mut sim = crate::tuning::run_with_overrides(&base, &[]).unwrap();
        sim.params.control.inner_loop = crate::control::InnerLoop::Tde { alpha: 0.03 };
        let (m, p) = (&sim.model, &sim.params);
        let cases = loop_cases(m, p, &[100_000.0], 3).unwrap();
        assert_eq!(cases.len(), 3);
        for c in &cases {
            assert!(c.gamma_max.is_some_and(|g| g > 0.05), "{c:?}");
            assert!(c.spectral_radius < 1.0, "{c:?}");
        }
    }

    /// The simulated probe watches the gap between a nudged and an un-nudged copy, so that the
    /// sensor's noise (the same draws in both), its bias and quantisation-free angles leave it
    /// a clean response: on the curved-sheet experiment (noise 0.05 N, a 100 Hz filter, one
    /// period of delay) it finds a boundary, and is decided on either side of it. Watching the
    /// force's own sample-to-sample change instead, it called the loop unstable at gamma = 1e-4
    /// (the noise's steps are as large late as early).
    #[test]
    fn the_simulated_probe_sees_through_sensor_noise() {
        let text = include_str!("../../../../assets/scenarios/puma-curved-sheet.toml");
        let base = load_str(text, "puma-curved-sheet.toml", std::path::Path::new(".")).unwrap();
        let sim = crate::tuning::run_with_overrides(&base, &[]).unwrap();
        let (m, p) = (&sim.model, &sim.params);
        let bound = simulated_gamma_bound(m, p)
            .unwrap()
            .expect("a boundary above the floor");
        assert!(bound > 0.02, "{bound}");
        let settled = settle_in_contact(m, p).unwrap();
        assert!(!simulated_unstable(m, &settled, 0.5 * bound));
        assert!(simulated_unstable(m, &settled, 2.0 * bound));
    }

    /// The bouncing boundary is the scenario's own: just below it the full run keeps contact,
    /// just above it the run loses contact after impact.
    #[test]
    fn the_bouncing_boundary_separates_runs_that_keep_contact() {
        let sim = sweep_at(80_000.0);
        let (m, p) = (&sim.model, &sim.params);
        let window = m.loaded.scenario.duration_s;
        let bound = bouncing_gamma_bound(m, p, window).unwrap().unwrap();
        let run = |gamma: f64| {
            let mut s = sim.clone();
            s.params.control.law = ForceLaw::Proposed { gamma };
            let ok = s.run().is_ok();
            (ok, s.metrics().contact_losses)
        };
        assert_eq!(run(0.98 * bound), (true, 0), "below {bound}");
        let (ok, losses) = run(1.02 * bound);
        assert!(!ok || losses > 0, "above {bound}: ok {ok}, losses {losses}");
    }
}
