//! The controller against fake plants and direct checks of each step's parts.

use glam::DVec3;

use super::*;
use crate::dynamics::{DynamicsWorkspace, forward_kinematics};
use crate::linalg::MAX_DOF;
use crate::scenario::load_str;
use crate::sim::SimModel;

/// The crack scenario's controller driving a fake plant: joint-space `alpha qdd = tau - w`
/// with a constant unknown `w`, integrated exactly over each period with the torque held.
/// TDE must learn w, and the outer loop must settle the tip where eqs. 7 and 22 put it.
#[test]
fn controller_on_a_fake_plant_learns_w_and_settles_where_the_impedance_says() {
    let text = include_str!("../../../assets/scenarios/paper-crack-integral.toml");
    let model = SimModel::new(load_str(text, "crack.toml", std::path::Path::new(".")).unwrap()).unwrap();
    let c = &model.controller;
    let mut params = model.scenario_params();
    params.control.path_speed_m_per_s = 0.0; // hold the start point
    // Critically damped axes (the paper's b = 440, k = 300 leave a slow pole at -0.7 1/s).
    for g in [
        &mut params.control.gains.force,
        &mut params.control.gains.lateral,
        &mut params.control.gains.path,
    ] {
        *g = AxisGains {
            m: 1.0,
            b: 40.0,
            k: 400.0,
        };
    }
    let alpha = params.control.alpha().unwrap();
    let n = c.nominal.dof();
    let w = [3.0, -20.0, 7.0];
    let mut q = model.q0;
    let mut qd = [0.0; MAX_DOF];
    let mut st = c.initial_state(&q[..n], model.path);
    let dt = c.dt_secs;
    let mut last = ControlStep::default();
    for k in 0..4000 {
        last = c
            .step(&params.control, &mut st, k as f64 * dt, &q[..n], DVec3::ZERO)
            .unwrap();
        for i in 0..n {
            let a = (last.tau[i] - w[i]) / alpha;
            q[i] += qd[i] * dt + 0.5 * a * dt * dt;
            qd[i] += a * dt;
        }
    }
    for i in 0..n {
        assert!(
            (last.w_hat[i] - w[i]).abs() < 1e-6 * w[i].abs().max(1.0),
            "joint {i}: w_hat {} vs {}",
            last.w_hat[i],
            w[i]
        );
    }
    assert!(!last.in_contact && last.integral_term_n == 0.0);
    let mut ws = DynamicsWorkspace::new(&c.nominal);
    forward_kinematics(&c.nominal, &mut ws, &q[..n]);
    let tip = ws.world_from_body[c.tool.body].transform_point(c.tool.ball_centre_in_body);
    let x = c.frame.world_from_task.mul_transpose_vec3(tip);
    // Free space, eq. 7: m e2'' + b e2' + k e2 = -f_d settles at e2 = -f_d / k.
    let g = &params.control.gains;
    let e2 = c.frame.wall_estimate_m - x.x;
    assert!(
        (e2 + params.control.force_desired_n / g.force.k).abs() < 1e-7,
        "e2 {e2}"
    );
    assert!((x.y - c.frame.lateral_m).abs() < 1e-9, "lateral {}", x.y);
    assert!((x.z - model.path.start_m).abs() < 1e-9, "path {}", x.z);
}

/// The manipulability a control step reports (|det J| from the LU pivots for the square
/// crack arm) equals sqrt(det(J J^T)) from a Cholesky factor of J J^T (the damped
/// least-squares route), at the start pose and at a perturbed one.
#[test]
fn manipulability_is_the_jacobian_volume_by_two_routes() {
    let text = include_str!("../../../assets/scenarios/paper-crack-integral.toml");
    let model = SimModel::new(load_str(text, "crack.toml", std::path::Path::new(".")).unwrap()).unwrap();
    let c = &model.controller;
    let params = model.scenario_params();
    let n = c.nominal.dof();
    for shift in [0.0, 0.3] {
        let mut q = model.q0;
        q[1] += shift;
        let mut st = c.initial_state(&q[..n], model.path);
        let step = c.step(&params.control, &mut st, 0.0, &q[..n], DVec3::ZERO).unwrap();
        let mut ws = DynamicsWorkspace::new(&c.nominal);
        forward_kinematics(&c.nominal, &mut ws, &q[..n]);
        let jac = crate::dynamics::frame_jacobian(&c.nominal, &ws, c.tool.body, c.tool.ball_centre_in_body);
        let w = c.task_space.dls_solve(&jac, n, &[0.0; 6], None).unwrap().manipulability;
        assert!(
            (step.manipulability - w).abs() < 1e-12 * w.max(1.0),
            "{} vs {w}",
            step.manipulability
        );
        assert!(w > 1e-3, "{w}");
    }
}

/// The crack scenario's model, and the sensor reading (sensor axes) of a force `f` pressing the
/// tool into the wall at the start pose: the sensor reads the force ON the tool, so pushing
/// into the wall (+u) gives -u.
fn crack_model_and_reading() -> (SimModel, impl Fn(f64) -> glam::DVec3) {
    let text = include_str!("../../../assets/scenarios/paper-crack-integral.toml");
    let model = SimModel::new(load_str(text, "crack.toml", std::path::Path::new(".")).unwrap()).unwrap();
    let c = &model.controller;
    let n = c.nominal.dof();
    let world_from_sensor = {
        let mut ws = DynamicsWorkspace::new(&c.nominal);
        forward_kinematics(&c.nominal, &mut ws, &model.q0[..n]);
        ws.world_from_body[c.tool.body].rotation * c.tool.body_from_sensor
    };
    let u = c.frame.world_from_task.x_axis;
    (model, move |f: f64| world_from_sensor.transpose() * (-u * f))
}

/// In contact the proposed law drops k and integrates eps once per step; the detector
/// needs the on-threshold.
#[test]
fn contact_switches_the_law_and_the_integral_grows_by_eps_per_step() {
    let (model, reading) = crack_model_and_reading();
    let c = &model.controller;
    let params = model.scenario_params();
    let n = c.nominal.dof();
    let mut st = c.initial_state(&model.q0[..n], model.path);
    let q = &model.q0[..n];
    let s0 = c.step(&params.control, &mut st, 0.0, q, reading(0.5)).unwrap();
    assert!(!s0.in_contact && (s0.force_n - 0.5).abs() < 1e-12);
    let s1 = c.step(&params.control, &mut st, 0.001, q, reading(15.0)).unwrap();
    assert!(s1.in_contact);
    let s2 = c.step(&params.control, &mut st, 0.002, q, reading(15.0)).unwrap();
    let gamma = params.control.gamma();
    let eps = params.control.force_desired_n - 15.0;
    assert!(
        (s1.integral_term_n - gamma * eps).abs() < 1e-9,
        "{}",
        s1.integral_term_n
    );
    assert!(
        (s2.integral_term_n - 2.0 * gamma * eps).abs() < 1e-9,
        "{}",
        s2.integral_term_n
    );
}

/// A gamma changed during a run changes how fast the integral's term moves, not the term: the
/// step after the change adds the new gamma times eps to what was there (keeping the sum of
/// eps instead would have multiplied the whole term by the ratio of the gammas).
#[test]
fn changing_gamma_mid_run_leaves_the_integral_term_where_it_was() {
    let (model, reading) = crack_model_and_reading();
    let c = &model.controller;
    let mut params = model.scenario_params();
    let n = c.nominal.dof();
    let mut st = c.initial_state(&model.q0[..n], model.path);
    let q = &model.q0[..n];
    let eps = params.control.force_desired_n - 15.0;
    let mut last = 0.0;
    for k in 0..10 {
        last = c
            .step(&params.control, &mut st, 0.001 * k as f64, q, reading(15.0))
            .unwrap()
            .integral_term_n;
    }
    let gamma = params.control.gamma();
    assert!((last - 10.0 * gamma * eps).abs() < 1e-9, "{last}");
    params.control.law = crate::control::ForceLaw::Proposed { gamma: 4.0 * gamma };
    let after = c
        .step(&params.control, &mut st, 0.010, q, reading(15.0))
        .unwrap()
        .integral_term_n;
    assert!(
        (after - (last + 4.0 * gamma * eps)).abs() < 1e-9,
        "{after} after {last}"
    );
}
