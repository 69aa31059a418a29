//! The true plant: what the arm really does, including what a controller does not know — a
//! payload (the paper's 10 kg tool on link 3, via [`crate::RobotModel::with_payload`]), joint
//! friction and rotor inertia — and the fixed-step integrator that advances it.
//!
//! Integration: semi-implicit (symplectic) Euler by default: `qd += dt qdd(q, qd)`, then
//! `q += dt qd_new`. One dynamics evaluation per step (the 10 kHz loop's budget is 0.5 us),
//! no secular energy drift on the conservative arm (the error oscillates, bounded, O(dt)), and
//! it handles the contact and Coulomb discontinuities no worse than a higher-order method,
//! whose order they destroy anyway. Classic RK4 is available as the reference for convergence
//! checks.
//!
//! Elastic joints ([`JointCompliance`], off by default) put a spring and damper between each
//! drive (the rotor through the gears, which the encoders read) and its link; see
//! [`Plant::with_joint_compliance`].
//!
//! Friction: `f = -(Fv qd + Fc(sign qd))`, with separate Coulomb levels for each direction
//! (the motor data are asymmetric). The sign is a linear ramp over |qd| < `smoothing`
//! ([`smooth_sign`]): exact outside the ramp, continuous inside, so a joint at rest feels no
//! chattering torque. A Stribeck term ([`Stribeck`], off by default) raises the Coulomb level at
//! low speed to `ratio` times it, falling back as `exp(-(qd / v_s)^2)`: the breakaway friction
//! of a drive train, and the negative slope that feeds stick-slip. The ramp still holds at rest
//! (the model has no friction state, so no true sticking: a torque under the breakaway level
//! creeps the joint at a speed inside the ramp). Keep `dt * ratio * Fc / smoothing` well below
//! the joint's inertia (explicit stability of the ramp's slope); [`Plant::check_step`] tests it.

use crate::dynamics::{DynamicsWorkspace, ExternalForce, crba, forward_dynamics_in_place, forward_kinematics};
use crate::error::DynamicsError;
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::RobotModel;

mod elastic;
mod friction;

pub use elastic::JointCompliance;
pub use friction::{JointFriction, Stribeck, smooth_sign};

/// Which fixed-step integrator advances the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Symplectic Euler (default; see the module docs).
    #[default]
    SemiImplicitEuler,
    /// Classic fourth-order Runge-Kutta, for convergence checks.
    Rk4,
}

/// Joint state and time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Joint angles, rad.
    pub q: JointArray,
    /// Joint rates, rad/s.
    pub qd: JointArray,
    /// With joint compliance ([`Plant::compliance`]): the drive side's angles (the motor's
    /// angle over the gear ratio, link units), rad; otherwise equal to `q` at rest and unused.
    pub drive_q: JointArray,
    /// The drive side's rates, rad/s (compliant plants only).
    pub drive_qd: JointArray,
    /// Simulated time, s.
    pub time_s: f64,
}

impl PlantState {
    /// At rest at `q` (first `dof` entries), time 0, the drives where the links are.
    pub fn at_rest(q: &[f64]) -> Self {
        let mut s = Self {
            q: [0.0; MAX_DOF],
            qd: [0.0; MAX_DOF],
            drive_q: [0.0; MAX_DOF],
            drive_qd: [0.0; MAX_DOF],
            time_s: 0.0,
        };
        s.q[..q.len()].copy_from_slice(q);
        s.drive_q[..q.len()].copy_from_slice(q);
        s
    }
}

/// The true arm: its model (payload and rotor inertia included) and friction.
#[derive(Clone, Debug)]
pub struct Plant {
    /// The true model.
    pub model: RobotModel,
    /// Per-joint friction (length `model.dof()`).
    pub friction: Vec<JointFriction>,
    /// Width of the Coulomb sign ramp, rad/s.
    pub friction_smoothing_rad_per_s: f64,
    /// The Coulomb level's rise at low speed (off by default).
    pub stribeck: Stribeck,
    /// Elastic joints (off by default: rigid gears).
    pub compliance: Option<JointCompliance>,
}

/// Default width of the Coulomb ramp, rad/s.
pub const DEFAULT_FRICTION_SMOOTHING_RAD_PER_S: f64 = 0.01;

impl Plant {
    /// A frictionless plant of `model`.
    pub fn frictionless(model: RobotModel) -> Self {
        let n = model.dof();
        Self {
            model,
            friction: vec![JointFriction::default(); n],
            friction_smoothing_rad_per_s: DEFAULT_FRICTION_SMOOTHING_RAD_PER_S,
            stribeck: Stribeck::default(),
            compliance: None,
        }
    }

    /// Adds each joint's drive (motor) friction, where the URDF has drive data.
    pub fn with_drive_friction(mut self) -> Self {
        for (f, j) in self.friction.iter_mut().zip(&self.model.joints) {
            if let Some(d) = &j.drive {
                *f = f.plus(&JointFriction::from_drive(d));
            }
        }
        self
    }

    /// Adds the same friction to every joint.
    pub fn with_uniform_friction(mut self, extra: JointFriction) -> Self {
        for f in &mut self.friction {
            *f = f.plus(&extra);
        }
        self
    }

    /// Friction torques at joint rates `qd`.
    pub fn friction_torque(&self, qd: &[f64]) -> JointArray {
        let mut out = [0.0; MAX_DOF];
        for (i, f) in self.friction.iter().enumerate() {
            out[i] = f.torque_with(qd[i], self.friction_smoothing_rad_per_s, &self.stribeck);
        }
        out
    }

    /// Advances `state` by `dt_secs` with torques `tau` held constant (zero-order hold);
    /// `ext(ws, q, qd)` gives the external force on the robot at a state (contact), evaluated
    /// once per dynamics evaluation, with `ws.world_from_body` already computed for `q` (the
    /// same kinematics pass then serves the dynamics).
    pub fn step(
        &self,
        ws: &mut DynamicsWorkspace,
        state: &mut PlantState,
        tau: &[f64],
        ext: &mut impl FnMut(&DynamicsWorkspace, &[f64], &[f64]) -> Option<ExternalForce>,
        dt_secs: f64,
        integrator: Integrator,
    ) -> Result<(), DynamicsError> {
        let n = self.model.dof();
        if let Some(c) = &self.compliance {
            return self.step_elastic(c, ws, state, tau, ext, dt_secs, integrator);
        }
        // One dynamics evaluation; the accelerations are left in `ws.qdd`.
        let mut eval = |ws: &mut DynamicsWorkspace, q: &JointArray, qd: &JointArray| -> Result<(), DynamicsError> {
            forward_kinematics(&self.model, ws, &q[..n]);
            let e = ext(ws, &q[..n], &qd[..n]);
            let forces: &[ExternalForce] = match &e {
                Some(f) => std::slice::from_ref(f),
                None => &[],
            };
            let mut total = [0.0; MAX_DOF];
            for i in 0..n {
                let friction = self.friction.get(i).map_or(0.0, |f| {
                    f.torque_with(qd[i], self.friction_smoothing_rad_per_s, &self.stribeck)
                });
                total[i] = tau[i] + friction;
            }
            forward_dynamics_in_place(&self.model, ws, qd, &total, forces)
        };
        match integrator {
            Integrator::SemiImplicitEuler => {
                eval(ws, &state.q, &state.qd)?;
                for i in 0..n {
                    state.qd[i] += dt_secs * ws.qdd[i];
                    state.q[i] += dt_secs * state.qd[i];
                }
            }
            Integrator::Rk4 => {
                let (q0, v0) = (state.q, state.qd);
                eval(ws, &q0, &v0)?;
                let a1 = ws.qdd;
                let (mut q, mut v) = (q0, v0);
                let h = 0.5 * dt_secs;
                for i in 0..n {
                    q[i] = q0[i] + h * v0[i];
                    v[i] = v0[i] + h * a1[i];
                }
                let v2 = v;
                eval(ws, &q, &v)?;
                let a2 = ws.qdd;
                for i in 0..n {
                    q[i] = q0[i] + h * v2[i];
                    v[i] = v0[i] + h * a2[i];
                }
                let v3 = v;
                eval(ws, &q, &v)?;
                let a3 = ws.qdd;
                for i in 0..n {
                    q[i] = q0[i] + dt_secs * v3[i];
                    v[i] = v0[i] + dt_secs * a3[i];
                }
                let v4 = v;
                eval(ws, &q, &v)?;
                let a4 = ws.qdd;
                for i in 0..n {
                    state.q[i] = q0[i] + dt_secs / 6.0 * (v0[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
                    state.qd[i] = v0[i] + dt_secs / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
                }
            }
        }
        state.time_s += dt_secs;
        Ok(())
    }

    /// Total mechanical energy (kinetic with rotor inertia, plus gravitational potential), J,
    /// of a rigid plant; with elastic joints, the links' only (the drives and springs are not
    /// in it).
    pub fn energy(&self, ws: &mut DynamicsWorkspace, q: &[f64], qd: &[f64]) -> f64 {
        let n = self.model.dof();
        let m = crba(&self.model, ws, q);
        let mut mq = [0.0; MAX_DOF];
        m.mul_vec(qd, &mut mq);
        let kinetic = 0.5 * (0..n).map(|i| qd[i] * mq[i]).sum::<f64>();
        crate::dynamics::forward_kinematics(&self.model, ws, q);
        let potential: f64 = (0..n)
            .map(|i| {
                let b = &self.model.bodies[i];
                -b.mass_kg
                    * self
                        .model
                        .gravity_world
                        .dot(ws.world_from_body[i].transform_point(b.com))
            })
            .sum();
        kinetic + potential
    }

    /// Checks that `dt_secs` resolves the friction ramp: the ramp acts as a viscous slope
    /// `Fc / smoothing`; explicit integration needs `dt * slope / M_ii < 1` at `q`.
    pub fn check_step(&self, ws: &mut DynamicsWorkspace, q: &[f64], dt_secs: f64) -> Result<(), String> {
        let m = crba(&self.model, ws, q);
        if let Some(c) = &self.compliance {
            for i in (0..self.model.dof()).filter(|&i| c.is_elastic(i)) {
                // The drive against the link (reduced inertia): explicit Euler needs dt w < 2,
                // and the damper dt c / J < 1; a margin of two on both.
                let j = c.drive_inertia_kg_m2[i];
                let w = (c.stiffness_n_m_per_rad[i] * (1.0 / j + 1.0 / m.get(i, i))).sqrt();
                let damp = c.damping_n_m_s_per_rad[i] * (1.0 / j + 1.0 / m.get(i, i));
                if dt_secs * w >= 1.0 || dt_secs * damp >= 0.5 {
                    return Err(format!(
                        "joint '{}': physics step {dt_secs} s is too long for its elastic joint ({:.0} rad/s against the drive's inertia {j:.4} kg m^2: dt*w = {:.2}, needs < 1; dt*c/J = {:.2}, needs < 0.5); shorten the step",
                        self.model.joints[i].name,
                        w,
                        dt_secs * w,
                        dt_secs * damp
                    ));
                }
            }
        }
        for (i, f) in self.friction.iter().enumerate() {
            let slope = self.stribeck.static_ratio * f.coulomb_pos_n_m.max(f.coulomb_neg_n_m)
                / self.friction_smoothing_rad_per_s.max(1e-300)
                + f.viscous_n_m_s_per_rad;
            // Friction acts on the drive side of an elastic joint.
            let inertia = match &self.compliance {
                Some(c) if c.is_elastic(i) => c.drive_inertia_kg_m2[i],
                _ => m.get(i, i),
            };
            let ratio = dt_secs * slope / inertia;
            if ratio >= 1.0 {
                return Err(format!(
                    "joint '{}': physics step {dt_secs} s is too long for its friction (Coulomb ramp slope {slope:.1} N m s/rad against inertia {inertia:.3} kg m^2: dt*slope/M = {ratio:.2}, needs < 1); shorten the step or widen friction smoothing",
                    self.model.joints[i].name
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::puma;

    /// The step check counts the Stribeck rise: the ramp's slope at rest is r Fc / smoothing.
    #[test]
    fn the_step_check_counts_the_breakaway_level() {
        let q = [0.3, 0.6, 2.5, 0.2, 0.5, 0.1];
        let mut plant = Plant::frictionless(puma(true));
        let mut ws = DynamicsWorkspace::new(&plant.model);
        let lightest = (0..6)
            .map(|i| crba(&plant.model, &mut ws, &q).get(i, i))
            .fold(f64::INFINITY, f64::min);
        // dt Fc / (smoothing M) = 0.6 on the lightest joint: passes; three times that does not.
        let (dt, w) = (1e-4, 0.01);
        plant = plant.with_uniform_friction(JointFriction::symmetric(0.6 * lightest * w / dt, 0.0));
        plant.friction_smoothing_rad_per_s = w;
        assert!(plant.check_step(&mut ws, &q, dt).is_ok());
        plant.stribeck.static_ratio = 3.0;
        let e = plant.check_step(&mut ws, &q, dt).unwrap_err();
        assert!(
            e.contains("is too long for its friction") && e.contains("needs < 1"),
            "{e}"
        );
    }

    /// The frictionless free arm conserves energy: symplectic Euler keeps the error bounded
    /// (no drift) and RK4 keeps it tiny. The measured figures are in docs/dynamics.md.
    #[test]
    fn free_frictionless_arm_conserves_energy_over_10_s() {
        let plant = Plant::frictionless(puma(true));
        let mut ws = DynamicsWorkspace::new(&plant.model);
        // Measured: 1.30e-2 J (symplectic Euler) and 2.4e-12 J (RK4) of 175 J; an RK4 of lower
        // order (a slip in a stage) lands near 1e-8 J or above.
        for (integrator, tol_j) in [(Integrator::SemiImplicitEuler, 0.02), (Integrator::Rk4, 1e-10)] {
            let mut s = PlantState::at_rest(&[0.3, 0.6, 2.5, 0.2, 0.5, 0.1]);
            s.qd[..6].copy_from_slice(&[0.5, -0.3, 0.4, 1.0, -0.8, 0.6]);
            let e0 = plant.energy(&mut ws, &s.q, &s.qd);
            let mut worst: f64 = 0.0;
            for _ in 0..100_000 {
                plant
                    .step(&mut ws, &mut s, &[0.0; 6], &mut |_, _, _| None, 1e-4, integrator)
                    .unwrap();
                worst = worst.max((plant.energy(&mut ws, &s.q, &s.qd) - e0).abs());
            }
            assert!(
                worst < tol_j,
                "{integrator:?}: worst energy error {worst} J over 10 s (E0 = {e0} J)"
            );
        }
    }
}
