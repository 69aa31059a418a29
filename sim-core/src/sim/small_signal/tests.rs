//! The small-signal analysis against simulated probes, the bouncing boundary and the
//! Jacobian's consistency (tests of `mod.rs`, `probe.rs` and `bouncing.rs`).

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

/// A divergence the integral cannot have caused gets that said, not "none of the quickly checked
/// bounds is violated": the UR5e with TDE at its derived alpha (0.00037 kg m^2, inside 2
/// lambda_min(D) = 0.0007) spins its wrist past joint 4's limit at 0.503 s, and the loop cannot
/// even stand in contact with gamma 0.02; the message says so and names alpha.
#[test]
fn a_loop_that_cannot_stand_in_contact_is_named_as_the_cause() {
    let text = include_str!("../../../../assets/scenarios/ur5e-crack-integral.toml");
    let start = text.find("inner_loop = ").unwrap();
    let end = start + text[start..].find('\n').unwrap();
    let text = format!("{}inner_loop = {{ kind = \"tde\" }}{}", &text[..start], &text[end..]);
    let base = load_str(&text, "ur5e-tde.toml", std::path::Path::new(".")).unwrap();
    let mut sim = Simulation::new(base).unwrap();
    let e = sim.run().unwrap_err();
    assert!(e.what.contains("joint 'joint4' reached"), "{e}");
    assert!(
        e.likely_cause
            .starts_with("the loop diverges even standing in contact at the start of the path with gamma at most 0.02")
            && e.likely_cause.contains("TDE's alpha = 0.00037 kg m^2"),
        "{}",
        e.likely_cause
    );
}
