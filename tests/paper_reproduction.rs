//! The paper's claims, reproduced as numbers (docs/paper-reproduction.md lists them). Each test
//! runs shipped scenarios in-process through sim-core, the same code the `forcelab` binary runs.

// Test code: an unwrap that fails is a test failure with a clear location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use forcelab_tests::asset;
use sim_core::control::{ForceLaw, InnerLoopSpec};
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

/// Figs. 4 and 6: in contact the tip follows the REAL wall (the crack, the sinusoid), not the
/// estimate, which lies 1-4 cm inside it: from 0.3 s after first contact on, the tip is within
/// `tol_m` of the real wall along the force axis (measured 0.50 mm on the crack and 0.82 mm on
/// the sinusoid: the penetration f / k_e plus the sinusoid's slope), and the estimate is at
/// least 1 cm away from it.
#[test]
fn figs4_and_6_the_tip_follows_the_real_wall_not_the_estimate() {
    for (name, tol_m) in [("paper-crack-integral", 1.0e-3), ("paper-sinusoid", 1.5e-3)] {
        let sim = run(load(name));
        let rows = &sim.data.trace.rows;
        let t_c = sim.metrics().first_contact_time_s.unwrap();
        let settled: Vec<&TraceRow> = rows.iter().filter(|r| r.time_s > t_c + 0.3).collect();
        assert!(settled.len() > 4000, "{name}: {} rows", settled.len());
        let worst = settled
            .iter()
            .map(|r| (r.tip_force_axis_m - r.wall_depth_m).abs())
            .fold(0.0_f64, f64::max);
        assert!(worst < tol_m, "{name}: the tip strays {worst} m from the real wall");
        let nearest_estimate = settled
            .iter()
            .map(|r| (r.wall_estimate_m - r.wall_depth_m).abs())
            .fold(f64::MAX, f64::min);
        assert!(
            nearest_estimate >= 0.0099,
            "{name}: the estimate comes within {nearest_estimate} m"
        );
        // The wall really moves under the tip (the crack is 2 cm deep, the sinusoid 2 cm
        // peak to peak): following it is not standing still.
        let (lo, hi) = settled.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
            (lo.min(r.tip_force_axis_m), hi.max(r.tip_force_axis_m))
        });
        assert!(
            hi - lo > 0.015,
            "{name}: the tip moved only {} m along the force axis",
            hi - lo
        );
    }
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

/// Largest minus smallest measured force in `[t0, t1)`, N.
fn force_swing(sim: &Simulation, t0: f64, t1: f64) -> f64 {
    let f: Vec<f64> = sim
        .data
        .trace
        .rows
        .iter()
        .filter(|r| r.time_s >= t0 && r.time_s < t1)
        .map(|r| r.force_n)
        .collect();
    f.iter().copied().fold(f64::MIN, f64::max) - f.iter().copied().fold(f64::MAX, f64::min)
}

/// Section 5's three numbers, for both experiments, within report.md's tolerances: "the
/// initial overshoot is approximately 60 %" (40-80 %), "the force settles to -20 N in
/// approximately two seconds" (1-3 s, 5 % band) and "during the motion the force is controlled
/// to within 20 %". Measured: table 58.8 %, 1.65 s, 15.9 %; sheet 50.2 %, 2.25 s, 11.2 %
/// (docs/paper-reproduction.md). Neither hunts while it stands.
#[test]
fn experiments_show_the_papers_overshoot_settling_and_moving_error() {
    for name in ["puma-flat-surface", "puma-curved-sheet"] {
        let sim = run(load(name));
        let m = sim.metrics();
        let overshoot = m.overshoot_percent.unwrap();
        assert!((40.0..=80.0).contains(&overshoot), "{name}: overshoot {overshoot} %");
        let settle = m.settling_time_s.unwrap();
        assert!((1.0..=3.0).contains(&settle), "{name}: settling {settle} s");
        let worst = m.max_abs_error_moving_percent.unwrap();
        assert!(worst <= 20.0, "{name}: worst error while moving {worst} % of f_d");
        assert_eq!(m.contact_losses, 0, "{name}");
        // Standing before the motion (2-5 s) and after it (25-30 s): no limit cycle (the
        // limit-cycle scenario swings by 35-40 N; the encoders' ripple here is about 3 N).
        for (t0, t1) in [(2.5, 5.0), (25.0, 30.0)] {
            let swing = force_swing(&sim, t0, t1);
            assert!(swing < 5.0, "{name}: the force swings {swing} N in [{t0}, {t1}) s");
        }
    }
}

/// The limit-cycle scenario: with the drive friction switching within 0.01 rad/s the same
/// controller hunts while the arm stands (a swing of tens of newtons, contact lost), and calms
/// while the arm slides.
#[test]
fn sharp_drive_friction_makes_the_curved_sheet_hunt_while_standing() {
    let sim = run(load("puma-curved-sheet-limit-cycle"));
    let m = sim.metrics();
    for (t0, t1) in [(2.0, 5.0), (25.0, 30.0)] {
        let swing = force_swing(&sim, t0, t1);
        assert!(swing > 25.0, "the force swings only {swing} N in [{t0}, {t1}) s");
    }
    assert!(m.contact_losses >= 1, "{m:?}");
    // Sliding (10-18 s, well inside the 5-20 s motion) keeps the joints out of the band.
    let sliding = force_swing(&sim, 10.0, 18.0);
    assert!(sliding < 3.0, "the force swings {sliding} N while sliding");
}

/// Stiction (a Stribeck rise of the drives' Coulomb level) does not give the table its slow
/// settling: with it the table settles sooner (0.42 s against 1.65 s measured), while the sheet
/// hunts longer (3.97 s against 2.25 s; docs/paper-reproduction.md, "Other candidates").
#[test]
fn stiction_slows_the_sheet_but_not_the_table() {
    let with_stiction = |name: &str| {
        let mut l = load(name);
        l.scenario.plant.stiction_ratio = Some(2.0);
        l.scenario.plant.stribeck_velocity_rad_per_s = Some(0.1);
        run(l).metrics()
    };
    let (table, sheet) = (with_stiction("puma-flat-surface"), with_stiction("puma-curved-sheet"));
    let (table_without, sheet_without) = (
        run(load("puma-flat-surface")).metrics(),
        run(load("puma-curved-sheet")).metrics(),
    );
    let settling = |m: &sim_core::metrics::Metrics| m.settling_time_s.expect("settles");
    assert!(
        settling(&table) < settling(&table_without),
        "{table:?} against {table_without:?}"
    );
    assert!(
        settling(&sheet) > 1.5 * settling(&sheet_without),
        "{sheet:?} against {sheet_without:?}"
    );
}

/// Nor do elastic joints (drive-side encoders, the rotor's inertia behind a spring): soft or
/// stiff, lightly damped or not, the table settles no later than the rigid arm's 1.65 s
/// (measured 0.57 s at 1e4 N m/rad, 1.55 s at 1e5; docs/paper-reproduction.md, "Other
/// candidates").
#[test]
fn elastic_joints_do_not_slow_the_table_either() {
    let rigid = run(load("puma-flat-surface"))
        .metrics()
        .settling_time_s
        .expect("settles");
    for (k, zeta) in [(1e4, 0.005), (1e5, 0.02)] {
        let mut l = load("puma-flat-surface");
        l.scenario.plant.joint_stiffness_n_m_per_rad = Some(vec![k, k, k, f64::INFINITY, f64::INFINITY, f64::INFINITY]);
        l.scenario.plant.joint_damping_ratio = Some(zeta);
        let m = run(l).metrics();
        assert!(
            m.settling_time_s.expect("settles") < 1.05 * rigid,
            "k {k}, zeta {zeta}: {m:?}, rigid {rigid} s"
        );
        assert_eq!(m.contact_losses, 0, "k {k}: {m:?}");
    }
}

/// TDE against computed torque with the nominal model, which the 10 kg tool and the friction
/// make wrong: TDE tracks force and path several times better.
#[test]
fn tde_beats_nominal_computed_torque_with_the_unknown_tool() {
    let tde = run(load("paper-crack-integral"));
    let mut ct_scenario = load("paper-crack-integral");
    ct_scenario.scenario.controller.inner_loop = InnerLoopSpec::ComputedTorque;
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

/// The other reading of Section 4, nominal D-hat(q), h-hat(q, qdot) plus TDE of the remainder,
/// tracks as well as TDE with Dbar = alpha I on the crack (Fig. 3) and in both experiments with
/// ideal sensing (no `[hardware]`), and unlike computed torque it is not thrown off by the
/// unknown tool. Measured (RMS force error while moving, alpha I / nominal + TDE): crack
/// 0.556 / 0.583 N, flat table 0.157 / 0.035 N, curved sheet 0.177 / 0.043 N
/// (docs/paper-reproduction.md; with the encoders and the delay the nominal model amplifies the
/// quantisation through D_hat, a separate row there).
#[test]
fn nominal_model_plus_tde_tracks_like_tde() {
    for (name, rms_max) in [
        ("paper-crack-integral", 0.7),
        ("puma-flat-surface", 0.2),
        ("puma-curved-sheet", 0.2),
    ] {
        let ideal = |mut l: LoadedScenario| {
            l.scenario.hardware = sim_core::sim::hardware::HardwareSpec::default();
            l
        };
        let tde = run(ideal(load(name))).metrics();
        let mut l = ideal(load(name));
        l.scenario.controller.inner_loop = InnerLoopSpec::NominalTde;
        let sim = run(l);
        let m = sim.metrics();
        let rms = m.rms_error_moving_n.unwrap();
        assert!(rms < rms_max, "{name}: nominal + TDE RMS error moving {rms} N");
        assert!(
            rms < 1.5 * tde.rms_error_moving_n.unwrap(),
            "{name}: {rms} N against TDE's {:?}",
            tde.rms_error_moving_n
        );
        assert!(
            m.max_abs_error_moving_percent.unwrap() <= 20.0 || name == "paper-crack-integral",
            "{m:?}"
        );
        assert_eq!(m.contact_losses, 0, "{name}");
        // The estimate w_hat is the model's error: on the crack the 10 kg tool's weight, which
        // the nominal model lacks, dominates it at the shoulder joint.
        if name == "paper-crack-integral" {
            let last = sim.data.trace.joints(sim.data.trace.rows.len() - 1);
            assert!(last.w_hat_n_m[1].abs() > 10.0, "{:?}", last.w_hat_n_m);
        }
    }
}

#[test]
fn reruns_are_bit_identical_and_noise_follows_the_seed() {
    let bits = |sim: &Simulation| {
        let t = &sim.data.trace;
        t.rows
            .iter()
            .enumerate()
            .flat_map(|(k, r)| {
                [
                    r.force_n.to_bits(),
                    r.tip_m[0].to_bits(),
                    t.joints(k).tau_n_m[1].to_bits(),
                ]
            })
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

/// The simulated stability boundary of gamma lies within 5 % of the analysis's small-signal
/// bound (the whole loop linearised; `sim-core/src/sim/small_signal/` has its own bisection
/// test on the sweep scenario with friction). Simulated here by a second, independent probe: the
/// frictionless arm settles on a flat wall with a stable gamma, then gamma is switched to the
/// value under test and a joint rate is nudged; the loop is unstable when the force error grows
/// over the following 1.5 s (or has grown into bouncing).
#[test]
fn simulated_gamma_boundary_matches_the_analytic_bound() {
    let mut base = load("paper-crack-integral");
    base.scenario.environment.surface = sim_core::contact::SurfaceKind::Flat;
    base.scenario.environment.contact.stiffness = sim_core::contact::StiffnessSchedule::Constant {
        stiffness_n_per_m: 40_000.0,
    };
    base.scenario.plant.friction = None;
    base.scenario.duration_s = 3.6;
    // The arm stands at the start of the path (the analysis's first stop).
    base.scenario.task.path.speed_m_per_s = 0.0;
    let summary = Simulation::new(base.clone()).unwrap().stability();
    let analytic = summary.small_signal[0].gamma_max.unwrap();
    assert_eq!(summary.small_signal[0].path_position_m, 0.0);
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
        (simulated - analytic).abs() < 0.05 * analytic,
        "simulated {simulated} vs analytic {analytic}"
    );
}

/// Time-varying f_d (the paper mentions ramp and parabolic force commands), on the sweep
/// scenario's flat wall with the arm standing: with k = 0 in contact the force obeys
/// `m f''/k_e + b f'/k_e = eps + gamma_c * integral(eps)` (gamma_c = gamma / lambda), so a ramp
/// of rate r leaves a lag `b r / k_e` without the integral and none with it, and a parabola
/// of acceleration c leaves `b c lambda / (k_e gamma)` with it (and a growing lag without).
/// Measured against those predictions: ramp lag 0.2209 N (predicted 0.2200), parabola
/// 0.01105 / 0.00221 / 0.00074 N at gamma 0.02 / 0.1 / 0.3 (predicted 0.0110 / 0.0022 / 0.00073).
#[test]
fn the_integral_tracks_ramp_and_parabolic_force_commands_as_predicted() {
    use sim_core::control::ForceProfile;
    let (b, k_e, lambda, rate) = (440.0, 40_000.0, 1e-3, 20.0);
    let mean_error = |gamma: f64, profile: ForceProfile, t0: f64| {
        let mut l = load("sweep-flat-wall");
        l.scenario.duration_s = 3.6;
        l.scenario.task.path.speed_m_per_s = 0.0;
        l.scenario.task.force_profile = profile;
        l.scenario.controller.law = ForceLaw::Proposed { gamma };
        let sim = run(l);
        let e: Vec<f64> = sim
            .data
            .trace
            .rows
            .iter()
            .filter(|r| r.time_s >= t0 && r.time_s < t0 + 0.5)
            .map(|r| r.force_desired_n - r.force_n)
            .collect();
        assert!(e.len() >= 499, "{}", e.len());
        e.iter().sum::<f64>() / e.len() as f64
    };
    let ramp = ForceProfile::Ramp {
        start_time_s: 1.5,
        rate_n_per_s: rate,
        duration_s: 2.0,
    };
    let parabola = ForceProfile::Parabola {
        start_time_s: 1.5,
        accel_n_per_s2: rate,
        duration_s: 2.0,
    };
    let lag = mean_error(0.0, ramp, 2.5);
    assert!(
        (lag - b * rate / k_e).abs() < 0.02 * b * rate / k_e,
        "ramp lag without the integral {lag} N"
    );
    let with = mean_error(0.3, ramp, 2.5);
    assert!(with.abs() < 1e-3, "ramp error with the integral {with} N");
    for gamma in [0.02, 0.1] {
        let predicted = b * rate * lambda / (k_e * gamma);
        let e = mean_error(gamma, parabola, 2.5);
        assert!(
            (e - predicted).abs() < 0.03 * predicted,
            "gamma {gamma}: parabola error {e} N vs {predicted} N"
        );
    }
    // Without the integral the parabola's lag grows as b c (t - t0) / k_e.
    let (early, late) = (mean_error(0.0, parabola, 2.0), mean_error(0.0, parabola, 3.0));
    let predicted = |t_mid: f64| b * rate * (t_mid - 1.5) / k_e;
    assert!((early - predicted(2.25)).abs() < 0.02 * predicted(2.25), "{early}");
    assert!((late - predicted(3.25)).abs() < 0.02 * predicted(3.25), "{late}");
}

/// The paper's Fig. 2 / Fig. 3 contrast on a current arm: the shipped UR5e (assets/ur5e.urdf,
/// from Universal Robots' published DH table, masses and centres of mass) on the crack wall
/// and the sinusoid. With the integral the RMS force error while moving is at most a quarter
/// of the error without it (measured: crack 0.81 vs 11.22 N, sinusoid 1.04 vs 17.24 N).
#[test]
fn the_integral_contrast_holds_on_the_ur5e() {
    integral_contrast("ur5e");
}

/// The same contrast on the shipped Panda (assets/panda.urdf: Franka's kinematics, Gaz et al.'s
/// identified dynamics), with the paper's alpha I TDE (measured: crack 1.37 vs 35.55 N,
/// sinusoid 2.43 vs 60.60 N).
#[test]
fn the_integral_contrast_holds_on_the_panda() {
    integral_contrast("panda");
}

/// `ARM-crack-integral` against `ARM-crack-no-integral`, and `ARM-sinusoid` against itself
/// without the integral: the RMS force error while moving at most a quarter.
fn integral_contrast(arm: &str) {
    let rms = |loaded: LoadedScenario| run(loaded).metrics().rms_error_moving_n.unwrap();
    let with = rms(load(&format!("{arm}-crack-integral")));
    let without = rms(load(&format!("{arm}-crack-no-integral")));
    assert!(with <= 0.25 * without, "{arm} crack: {with} vs {without}");
    let mut no_integral = load(&format!("{arm}-sinusoid"));
    no_integral.scenario.controller.law = sim_core::control::ForceLaw::Proposed { gamma: 0.0 };
    let sine_with = rms(load(&format!("{arm}-sinusoid")));
    let sine_without = rms(no_integral);
    assert!(
        sine_with <= 0.25 * sine_without,
        "{arm} sinusoid: {sine_with} vs {sine_without}"
    );
}

/// A scenario that leaves TDE's alpha out gets it from the arm at its start pose, by the rule
/// `forcelab scenario new` writes down (alpha = m_eff / |J# u|^2, at most lambda_min(M(q0))):
/// the shipped Panda crack was generated with alpha = 0.20947; the same file without it
/// resolves to that value (the generator's pose and force axis, found again from the file's
/// start point) and tracks as well. A run parameter like any other: `--set` still overrides it.
#[test]
fn a_left_out_alpha_is_derived_from_the_arm_at_its_start_pose() {
    let path = asset("scenarios/panda-crack-integral.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("alpha = 0.20947"));
    let auto_text = text.replace("alpha = 0.20947", "");
    let auto = scenario::load_str(&auto_text, "panda-crack-auto.toml", path.parent().unwrap()).unwrap();
    assert_eq!(auto.scenario.controller.inner_loop, InnerLoopSpec::Tde { alpha: None });
    let derived = run(auto.clone());
    let alpha = derived.params.control.alpha().unwrap();
    // The generator evaluated the rule at the path's start on the surface, the file starts the
    // tool 2.5 cm above it (measured: 0.2094865, 8e-5 relative).
    assert!((alpha / 0.20947 - 1.0).abs() <= 2e-4, "derived alpha {alpha}");
    let written = run(load("panda-crack-integral"));
    let (a, b) = (
        derived.metrics().rms_error_moving_n.unwrap(),
        written.metrics().rms_error_moving_n.unwrap(),
    );
    assert!((a - b).abs() <= 0.02 * b, "moving RMS {a} (derived) vs {b} (written)");
    let set = sim_core::tuning::run_with_overrides(&auto, &[("controller.inner_loop.alpha".into(), 0.1)]).unwrap();
    assert_eq!(set.params.control.alpha(), Some(0.1));
}
