//! Range checks of a parsed scenario: every value out of range is reported with its field
//! (and, through [`LoadedScenario::invalid`], the line and column of the value).

use super::{LoadedScenario, Scenario, ScenarioError};
use crate::control::{AxisGains, ForceLaw, InnerLoopSpec};
use crate::fields::{Axis, Gain, Tunable};

/// Checks every range a scenario's values must lie in.
pub(super) fn validate(l: &LoadedScenario) -> Result<(), ScenarioError> {
    let v = Checks { l };
    let s = &l.scenario;
    robot(&v, s)?;
    plant(&v, s)?;
    task(&v, s)?;
    controller(&v, s)?;
    simulation(&v, s)
}

/// The checks' vocabulary: each error names the field (and, through
/// [`LoadedScenario::invalid`], its line and column).
struct Checks<'a> {
    l: &'a LoadedScenario,
}

impl Checks<'_> {
    fn check(&self, ok: bool, field: &str, msg: String) -> Result<(), ScenarioError> {
        if ok { Ok(()) } else { Err(self.l.invalid(field, msg)) }
    }

    fn positive(&self, v: f64, field: &str, what: &str) -> Result<(), ScenarioError> {
        self.check(v.is_finite() && v > 0.0, field, format!("{v} is not a positive {what}"))
    }

    fn non_negative(&self, v: f64, field: &str, what: &str) -> Result<(), ScenarioError> {
        self.check(v.is_finite() && v >= 0.0, field, format!("{v} is not a {what} >= 0"))
    }

    /// A tunable field, by its rule in the one table (crate::fields).
    fn tunable(&self, t: Tunable, v: f64, field: &str) -> Result<(), ScenarioError> {
        t.rule().check(v).map_err(|m| self.l.invalid(field, m))
    }
}

/// The run's length and the robot's fields.
fn robot(v: &Checks<'_>, s: &Scenario) -> Result<(), ScenarioError> {
    v.positive(s.duration_s, "duration_s", "duration in s")?;
    v.check(
        s.duration_s <= 3600.0,
        "duration_s",
        format!("{} s is longer than the 3600 s a run may last", s.duration_s),
    )?;
    v.positive(s.robot.tool_radius_m, "robot.tool_radius_m", "radius in m")?;
    v.check(
        s.robot.initial_q_rad.iter().all(|q| q.is_finite()),
        "robot.initial_q_rad",
        "every angle must be a finite number of radians".into(),
    )?;
    v.check(
        s.robot.tool_offset_m.iter().all(|v| v.is_finite() && v.abs() <= 10.0),
        "robot.tool_offset_m",
        format!("{:?}: expected finite offsets of at most 10 m", s.robot.tool_offset_m),
    )?;
    if let Some(tip) = s.robot.initial_tip_m {
        v.check(
            tip.iter().all(|v| v.is_finite() && v.abs() <= 100.0),
            "robot.initial_tip_m",
            format!("{tip:?}: expected a finite point within 100 m"),
        )?;
    }
    for (name, angle) in &s.robot.locked_joints {
        v.check(
            angle.is_finite(),
            &format!("robot.locked_joints.{name}"),
            format!("{angle} is not a finite angle"),
        )?;
    }
    Ok(())
}

/// The plant's fields (payload, friction, elastic joints).
fn plant(v: &Checks<'_>, s: &Scenario) -> Result<(), ScenarioError> {
    if let Some(p) = &s.plant.payload {
        v.non_negative(p.mass_kg, "plant.payload.mass_kg", "mass in kg")?;
        v.check(
            p.com_m.iter().all(|v| v.is_finite() && v.abs() <= 10.0),
            "plant.payload.com_m",
            format!("{:?}: expected a finite centre of mass within 10 m", p.com_m),
        )?;
        v.check(
            p.inertia_kg_m2.iter().all(|i| i.is_finite() && *i >= 0.0),
            "plant.payload.inertia_kg_m2",
            "principal moments must be >= 0".into(),
        )?;
    }
    if let Some(f) = &s.plant.friction {
        v.non_negative(f.coulomb_n_m, "plant.friction.coulomb_n_m", "Coulomb level in N m")?;
        v.non_negative(
            f.viscous_n_m_s_per_rad,
            "plant.friction.viscous_n_m_s_per_rad",
            "viscous coefficient",
        )?;
    }
    for (i, f) in s.plant.joint_friction.iter().enumerate() {
        let field = |name: &str| format!("plant.joint_friction.{i}.{name}");
        v.non_negative(
            f.viscous_n_m_s_per_rad,
            &field("viscous_n_m_s_per_rad"),
            "viscous coefficient",
        )?;
        v.non_negative(f.coulomb_pos_n_m, &field("coulomb_pos_n_m"), "Coulomb level in N m")?;
        v.non_negative(f.coulomb_neg_n_m, &field("coulomb_neg_n_m"), "Coulomb level in N m")?;
    }
    if let Some(w) = s.plant.friction_smoothing_rad_per_s {
        v.positive(w, "plant.friction_smoothing_rad_per_s", "ramp width in rad/s")?;
    }
    if let Some(r) = s.plant.stiction_ratio {
        v.check(
            r.is_finite() && r >= 1.0,
            "plant.stiction_ratio",
            format!("must be a breakaway-over-Coulomb ratio >= 1 (1: no Stribeck term), got {r}"),
        )?;
    }
    if let Some(speed) = s.plant.stribeck_velocity_rad_per_s {
        v.positive(speed, "plant.stribeck_velocity_rad_per_s", "speed in rad/s")?;
    }
    for (i, k) in s.plant.joint_stiffness_n_m_per_rad.iter().flatten().enumerate() {
        v.check(
            *k > 0.0,
            &format!("plant.joint_stiffness_n_m_per_rad.{i}"),
            format!("{k} is not a positive stiffness in N m/rad (inf: a rigid joint)"),
        )?;
    }
    if let Some(z) = s.plant.joint_damping_ratio {
        v.non_negative(z, "plant.joint_damping_ratio", "damping ratio")?;
        v.check(
            s.plant.joint_stiffness_n_m_per_rad.is_some(),
            "plant.joint_damping_ratio",
            "damps elastic joints: set plant.joint_stiffness_n_m_per_rad too".into(),
        )?;
    }
    if s.plant.joint_stiffness_n_m_per_rad.is_some() {
        v.check(
            s.simulation.integrator == crate::plant::Integrator::SemiImplicitEuler,
            "simulation.integrator",
            "elastic joints (plant.joint_stiffness_n_m_per_rad) are integrated with semi_implicit_euler only".into(),
        )?;
    }
    Ok(())
}

/// The task's fields (f_d, the path, the force profile).
fn task(v: &Checks<'_>, s: &Scenario) -> Result<(), ScenarioError> {
    v.tunable(Tunable::ForceDesired, s.task.force_desired_n, "task.force_desired_n")?;
    v.check(
        s.task.wall_estimate_offset_m.is_finite(),
        "task.wall_estimate_offset_m",
        "must be a finite distance in m".into(),
    )?;
    v.non_negative(s.task.path.start_time_s, "task.path.start_time_s", "time in s")?;
    v.tunable(Tunable::PathSpeed, s.task.path.speed_m_per_s, "task.path.speed_m_per_s")?;
    match (s.task.path.length_m, &s.task.surface_path) {
        (Some(length), None) => v.non_negative(length, "task.path.length_m", "length in m")?,
        (None, None) => {
            return Err(v.l.invalid(
                "task.path",
                "length_m is missing: the straight path needs its length (or give a task.surface_path)",
            ));
        }
        (Some(_), Some(_)) => {
            return Err(v.l.invalid(
                "task.path.length_m",
                "a surface path has its own length; remove task.path.length_m",
            ));
        }
        (None, Some(_)) => {}
    }
    match s.task.force_profile {
        crate::control::ForceProfile::Constant => {}
        crate::control::ForceProfile::Ramp {
            start_time_s,
            duration_s,
            rate_n_per_s: slope,
        }
        | crate::control::ForceProfile::Parabola {
            start_time_s,
            duration_s,
            accel_n_per_s2: slope,
        } => {
            v.non_negative(start_time_s, "task.force_profile.start_time_s", "time in s")?;
            v.non_negative(duration_s, "task.force_profile.duration_s", "duration in s")?;
            v.check(
                slope.is_finite(),
                "task.force_profile",
                format!("the rate {slope} must be finite"),
            )?;
            let end = s.task.force_desired_n + s.task.force_profile.offset_n(start_time_s + duration_s);
            v.check(
                end > 0.0,
                "task.force_profile",
                format!("f_d would fall to {end} N at the profile's end; it must stay > 0 (pushing)"),
            )?;
        }
    }
    Ok(())
}

/// The controller's fields (rate, gains, gamma, alpha, the contact detector).
fn controller(v: &Checks<'_>, s: &Scenario) -> Result<(), ScenarioError> {
    let c = &s.controller;
    v.tunable(Tunable::ControlRate, c.control_rate_hz, "controller.control_rate_hz")?;
    for (axis, g) in [
        ("force", &c.gains.force),
        ("lateral", &c.gains.lateral),
        ("path", &c.gains.path),
    ] {
        check_gains(v.l, &format!("controller.gains.{axis}"), g)?;
    }
    if let Some(g) = &c.gains.rotation {
        check_gains(v.l, "controller.gains.rotation", g)?;
    }
    if let ForceLaw::Proposed { gamma } = c.law {
        v.tunable(Tunable::Gamma, gamma, "controller.law.gamma")?;
    }
    if let InnerLoopSpec::Tde { alpha: Some(alpha) } = c.inner_loop {
        v.tunable(Tunable::Alpha, alpha, "controller.inner_loop.alpha")?;
    }
    let d = &c.contact;
    v.non_negative(d.off_threshold_n, "controller.contact.off_threshold_n", "force in N")?;
    v.check(
        d.on_threshold_n.is_finite() && d.on_threshold_n > d.off_threshold_n,
        "controller.contact.on_threshold_n",
        format!(
            "{} N must exceed off_threshold_n ({} N)",
            d.on_threshold_n, d.off_threshold_n
        ),
    )?;
    v.non_negative(d.off_time_s, "controller.contact.off_time_s", "time in s")?;
    Ok(())
}

/// The simulation's and the metrics' fields.
fn simulation(v: &Checks<'_>, s: &Scenario) -> Result<(), ScenarioError> {
    let sim = &s.simulation;
    let c = &s.controller;
    v.positive(sim.physics_rate_hz, "simulation.physics_rate_hz", "rate in Hz")?;
    let ratio = sim.physics_rate_hz / c.control_rate_hz;
    v.check(
        (ratio - ratio.round()).abs() < 1e-9 && ratio.round() >= 1.0,
        "simulation.physics_rate_hz",
        format!(
            "{} Hz must be an integer multiple of the control rate {} Hz",
            sim.physics_rate_hz, c.control_rate_hz
        ),
    )?;
    v.check(
        s.duration_s * sim.physics_rate_hz <= 2e9,
        "simulation.physics_rate_hz",
        "too many physics steps for one run (at most 2e9)".into(),
    )?;
    if let Some(f) = sim.runaway_force_n {
        v.positive(f, "simulation.runaway_force_n", "force in N")?;
    }
    v.positive(s.metrics.settle_hold_s, "metrics.settle_hold_s", "time in s")?;
    v.check(
        s.metrics.settle_band > 0.0 && s.metrics.settle_band < 1.0,
        "metrics.settle_band",
        format!("{} must be a fraction between 0 and 1", s.metrics.settle_band),
    )?;
    v.positive(s.metrics.steady_window_s, "metrics.steady_window_s", "time in s")?;
    Ok(())
}

fn check_gains(l: &LoadedScenario, prefix: &str, g: &AxisGains) -> Result<(), ScenarioError> {
    for (name, gain, value) in [("m", Gain::M, g.m), ("b", Gain::B, g.b), ("k", Gain::K, g.k)] {
        // Every axis's gains (the rotation's too) follow the force axis's rules.
        Tunable::Gain(Axis::Force, gain)
            .rule()
            .check(value)
            .map_err(|m| l.invalid(&format!("{prefix}.{name}"), m))?;
    }
    Ok(())
}
