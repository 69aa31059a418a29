//! The paper's claims, reproduced as numbers (docs/paper-reproduction.md lists them). Each test
//! runs shipped scenarios in-process through sim-core, the same code the `forcelab` binary runs.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::asset;
use sim_core::control::{ForceLaw, InnerLoop};
use sim_core::scenario::{self, LoadedScenario};
use sim_core::sim::Simulation;
use sim_core::trace::TraceRow;

fn load(name: &str) -> LoadedScenario {
    scenario::load_file(&asset(&format!("scenarios/{name}.toml"))).unwrap()
}

fn run(loaded: LoadedScenario) -> Simulation {
    let mut sim = Simulation::new(loaded).unwrap();
    sim.run().unwrap();
    sim
}

/// Local x of the ball along the wall (0 at the crack's centre), for the paper's wall.
fn wall_x(r: &TraceRow) -> f64 {
    -(r.tip_m[2] - 0.75)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// Fig. 2: on the flat parts the force error is within 2 % of f_d; along the slopes it is
/// b times the wall's normal speed (440 N s/m x 0.02/0.05 x 0.0367 m/s = 6.45 N), negative
/// force error where the wall recedes and positive where it approaches.
#[test]
fn fig2_flat_parts_track_and_slopes_err_by_b_times_normal_speed() {
    let sim = run(load("paper-crack-no-integral"));
    let f_d = 20.0;
    let t_contact = sim.metrics().first_contact_time_s.unwrap();
    let rows = &sim.data.trace.rows;
    let flat: Vec<f64> = rows
        .iter()
        .filter(|r| r.time_s > t_contact + 0.3 && (wall_x(r) < -0.06 || wall_x(r) > 0.07))
        .map(|r| f_d - r.force_n)
        .collect();
    assert!(flat.len() > 1000, "{}", flat.len());
    let worst = flat.iter().fold(0.0_f64, |m, e| m.max(e.abs()));
    assert!(worst <= 0.02 * f_d, "flat-part error {worst} N");
    let expected = 440.0 * 0.02 / 0.05 * 0.036_666_7;
    let mean = |lo: f64, hi: f64, t_lo: f64, t_hi: f64| {
        let v: Vec<f64> = rows
            .iter()
            .filter(|r| wall_x(r) > lo && wall_x(r) < hi && r.time_s > t_lo && r.time_s < t_hi)
            .map(|r| f_d - r.force_n)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let left = mean(-0.045, -0.005, 0.0, 2.95);
    let right = mean(0.005, 0.045, 3.3, 6.0);
    assert!(
        (left - expected).abs() < 0.02 * expected,
        "left slope error {left} vs {expected}"
    );
    assert!(
        (right + expected).abs() < 0.02 * expected,
        "right slope error {right} vs {}",
        -expected
    );
}

/// Fig. 3: with the integral the error along the crack is a small fraction of Fig. 2's.
#[test]
fn fig3_integral_removes_most_of_the_crack_error() {
    let crack_rms = |sim: &Simulation| {
        // Along the slopes, leaving out the 0.3 s after the stiffness doubles at 3 s (which hits
        // both runs alike; the sinusoid test covers how fast it is absorbed).
        let e: Vec<f64> = sim
            .data
            .trace
            .rows
            .iter()
            .filter(|r| wall_x(r).abs() < 0.05 && !(3.0..3.3).contains(&r.time_s))
            .map(|r| r.force_desired_n - r.force_n)
            .collect();
        rms(&e)
    };
    let without = crack_rms(&run(load("paper-crack-no-integral")));
    let with = crack_rms(&run(load("paper-crack-integral")));
    assert!(without > 5.0, "Fig. 2 crack RMS error {without}");
    assert!(
        with < 0.1 * without,
        "Fig. 3 crack RMS error {with} vs Fig. 2 {without}"
    );
}

/// Figs. 5, 6: the sinusoid is tracked with a small RMS error, and the stiffness doubling at
/// 3 s is absorbed within 0.1 s.
#[test]
fn sinusoid_tracks_and_absorbs_the_stiffness_jump() {
    let sim = run(load("paper-sinusoid"));
    let m = sim.metrics();
    let f_d = m.force_desired_n;
    assert!(m.rms_error_moving_n.unwrap() < 0.05 * f_d, "{m:?}");
    let after: Vec<f64> = sim
        .data
        .trace
        .rows
        .iter()
        .filter(|r| r.time_s > 3.1 && r.time_s < 3.6)
        .map(|r| (f_d - r.force_n).abs())
        .collect();
    let worst_after = after.iter().fold(0.0_f64, |a, e| a.max(*e));
    assert!(
        worst_after < 0.1 * f_d,
        "error 0.1-0.6 s after the jump: {worst_after} N"
    );
}

/// The conventional impedance baseline keeps K in the force direction: its force error follows
/// the position error against the overestimated wall, k (xe_est - x) ~ 300 x 0.03 = 9 N.
#[test]
fn conventional_impedance_has_the_predicted_offset() {
    let sim = run(load("conventional-impedance-crack"));
    let m = sim.metrics();
    // f_e = (f_d + k (xe_est - xe)) / (1 + k / k_e) at the end, on the flat, k_e = 80000 N/m.
    let (k, offset, f_d, k_e) = (300.0, 0.03, 20.0, 80_000.0);
    let expected = f_d - (f_d + k * offset) / (1.0 + k / k_e);
    assert!(
        (m.steady_state_error_n - expected).abs() < 0.05,
        "{} vs {expected}",
        m.steady_state_error_n
    );
}

/// The experiments (Section 5) side by side with the paper's ~60 % overshoot, ~2 s settling
/// and 20 % worst error while moving: the flat surface settles in under 2 s and tracks the
/// motion within 5 % RMS. Overshoot and worst error are reported in docs/paper-reproduction.md.
#[test]
fn flat_surface_experiment_settles_and_tracks() {
    let sim = run(load("puma-flat-surface"));
    let m = sim.metrics();
    assert!(m.settling_time_s.unwrap() < 2.0, "{m:?}");
    assert!(m.rms_error_moving_n.unwrap() < 0.05 * m.force_desired_n, "{m:?}");
    assert!(m.steady_state_error_n.abs() < 0.05 * m.force_desired_n, "{m:?}");
    assert_eq!(m.contact_losses, 0);
}

/// TDE against computed torque with the nominal model, which the 10 kg tool and the friction
/// make wrong: TDE tracks force and path several times better.
#[test]
fn tde_beats_nominal_computed_torque_with_the_unknown_tool() {
    let tde = run(load("paper-crack-integral"));
    let mut ct_scenario = load("paper-crack-integral");
    ct_scenario.scenario.controller.inner_loop = InnerLoop::ComputedTorque;
    let ct = run(ct_scenario);
    let path_rms = |sim: &Simulation| {
        rms(&sim
            .data
            .trace
            .rows
            .iter()
            .map(|r| r.path_desired_m - r.path_m)
            .collect::<Vec<_>>())
    };
    let (f_tde, f_ct) = (
        tde.metrics().rms_error_moving_n.unwrap(),
        ct.metrics().rms_error_moving_n.unwrap(),
    );
    let (p_tde, p_ct) = (path_rms(&tde), path_rms(&ct));
    assert!(f_ct > 2.0 * f_tde, "force RMS: TDE {f_tde} N, computed torque {f_ct} N");
    assert!(p_ct > 5.0 * p_tde, "path RMS: TDE {p_tde} m, computed torque {p_ct} m");
}

#[test]
fn reruns_are_bit_identical_and_noise_follows_the_seed() {
    let bits = |sim: &Simulation| {
        sim.data
            .trace
            .rows
            .iter()
            .flat_map(|r| [r.force_n.to_bits(), r.tip_m[0].to_bits(), r.tau_n_m[1].to_bits()])
            .collect::<Vec<_>>()
    };
    let mut noisy = load("paper-crack-integral");
    noisy.scenario.sensor.noise_std_n = 0.2;
    let a = run(noisy.clone());
    let b = run(noisy.clone());
    assert_eq!(bits(&a), bits(&b));
    noisy.scenario.seed = 2;
    assert_ne!(bits(&a), bits(&run(noisy)));
}

/// Halving the physics step changes the force trace by far less than 1 % of f_d (RMS).
#[test]
fn halving_the_physics_step_barely_changes_the_force() {
    let base = run(load("paper-crack-integral"));
    let mut fine = load("paper-crack-integral");
    fine.scenario.simulation.physics_rate_hz = 20_000.0;
    let fine = run(fine);
    let diff: Vec<f64> = base
        .data
        .trace
        .rows
        .iter()
        .zip(&fine.data.trace.rows)
        .map(|(a, b)| a.force_n - b.force_n)
        .collect();
    let d = rms(&diff);
    assert!(d < 0.01 * 20.0, "RMS difference {d} N");
}

/// A gamma far above the bound makes the tool hammer the wall; past the scenario's runaway
/// force the run stops with a message saying when, what and the likely cause.
#[test]
fn a_gamma_above_its_bound_stops_with_the_likely_cause() {
    let mut l = load("paper-crack-integral");
    l.scenario.controller.law = ForceLaw::Proposed { gamma: 20.0 };
    l.scenario.simulation.runaway_force_n = Some(150.0);
    let mut sim = Simulation::new(l).unwrap();
    let err = sim.run().unwrap_err().to_string();
    assert!(err.starts_with("the run stopped at t = "), "{err}");
    assert!(err.contains("runaway contact force"), "{err}");
    assert!(
        err.contains("gamma = 20 is above the force loop's stability bound"),
        "{err}"
    );
    assert!(!sim.data.trace.rows.is_empty(), "the trace up to the failure is kept");
}

/// The simulated stability boundary of gamma lies within 10 % of the analytic discrete bound.
/// Simulated: the frictionless arm settles on a flat wall with a stable gamma, then gamma is
/// switched to the value under test and the joint rates are nudged; the loop is unstable when
/// the force oscillation grows over the following 1.5 s (or has grown into bouncing). (Friction makes the loop nonlinear;
/// docs/integral-gain.md compares that case separately.)
#[test]
fn simulated_gamma_boundary_matches_the_analytic_bound() {
    let mut base = load("paper-crack-integral");
    base.scenario.environment.surface = sim_core::contact::SurfaceKind::Flat;
    base.scenario.environment.contact.stiffness = sim_core::contact::StiffnessSchedule::Constant {
        stiffness_n_per_m: 40_000.0,
    };
    base.scenario.plant.friction = None;
    base.scenario.duration_s = 3.6;
    let analytic = Simulation::new(base.clone()).unwrap().stability().per_stiffness[0]
        .gamma_bound_discrete
        .unwrap();
    let unstable = |gamma: f64| {
        let mut sim = Simulation::new(base.clone()).unwrap();
        while sim.data.state.time_s < 2.0 {
            sim.step().unwrap();
        }
        sim.params.control.law = ForceLaw::Proposed { gamma };
        sim.data.state.qd[1] += 2e-3;
        if sim.run().is_err() {
            return true;
        }
        let swing = |lo: f64, hi: f64| {
            sim.data
                .trace
                .rows
                .iter()
                .filter(|r| r.time_s >= lo && r.time_s < hi)
                .map(|r| (r.force_desired_n - r.force_n).abs())
                .fold(0.0, f64::max)
        };
        // Growing, or already saturated into bouncing (a stable loop leaves far less than 1 N
        // of the nudge's 1e-4 N-scale response).
        let (early, late) = (swing(2.2, 2.7), swing(3.0, 3.5));
        late > early || late > 1.0
    };
    let (mut lo, mut hi) = (0.5 * analytic, 1.5 * analytic);
    assert!(!unstable(lo) && unstable(hi), "bracket [{lo}, {hi}] around {analytic}");
    for _ in 0..7 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) { hi = mid } else { lo = mid }
    }
    let simulated = 0.5 * (lo + hi);
    eprintln!("gamma bound: simulated {simulated:.4}, analytic {analytic:.4}");
    assert!(
        (simulated - analytic).abs() < 0.1 * analytic,
        "simulated {simulated} vs analytic {analytic}"
    );
}
