//! Elastic joints: a spring and damper between each drive (the rotor through the gears, which
//! the encoders read) and its link, the drive side's state, and its integration step.

use super::{Integrator, Plant, PlantState};
use crate::dynamics::{DynamicsWorkspace, ExternalForce, forward_dynamics_in_place, forward_kinematics};
use crate::error::DynamicsError;
use crate::linalg::{JointArray, MAX_DOF};

/// Elastic joints: a spring and damper between each drive (its motor's rotor, through the
/// gears) and its link. The rotor's inertia moves to the drive side; friction (the drives'
/// and any added) acts on the drive side; the encoders read the drive side.
#[derive(Clone, Debug, PartialEq)]
pub struct JointCompliance {
    /// Joint stiffness, link side, N m/rad (> 0; infinite: a rigid joint, its drive is its link).
    pub stiffness_n_m_per_rad: JointArray,
    /// Damping across the spring, N m s/rad (>= 0).
    pub damping_n_m_s_per_rad: JointArray,
    /// The drive side's inertia (rotor through the gears), kg m^2 (> 0).
    pub drive_inertia_kg_m2: JointArray,
}

impl JointCompliance {
    /// Whether joint `i` has a spring (an infinite stiffness keeps it rigid).
    #[inline]
    pub fn is_elastic(&self, i: usize) -> bool {
        self.stiffness_n_m_per_rad[i] != f64::INFINITY
    }
}

impl Plant {
    /// Makes the joints elastic: `stiffness_n_m_per_rad` per joint, damped at
    /// `damping_ratio` of the spring against the drive's inertia (`c = 2 zeta sqrt(k J)`). The
    /// drives' inertia is the URDF's rotor data (through the gears); it leaves the link model.
    /// An infinite stiffness keeps that joint rigid.
    /// Errors: a stiffness count other than the joints', or a joint without rotor inertia to
    /// put on the drive side (named).
    pub fn with_joint_compliance(mut self, stiffness_n_m_per_rad: &[f64], damping_ratio: f64) -> Result<Self, String> {
        let n = self.model.dof();
        if stiffness_n_m_per_rad.len() != n {
            return Err(format!(
                "has {} values; the arm has {n} joints",
                stiffness_n_m_per_rad.len()
            ));
        }
        let mut c = JointCompliance {
            stiffness_n_m_per_rad: [0.0; MAX_DOF],
            damping_n_m_s_per_rad: [0.0; MAX_DOF],
            drive_inertia_kg_m2: [0.0; MAX_DOF],
        };
        for i in 0..n {
            let k = stiffness_n_m_per_rad[i];
            if k == f64::INFINITY {
                // A rigid joint among elastic ones: the drive is the link.
                c.stiffness_n_m_per_rad[i] = k;
                continue;
            }
            let j = self.model.rotor_inertia_data[i];
            if j.is_nan() || j <= 0.0 {
                return Err(format!(
                    "joint '{}' has no rotor inertia in the URDF's drive data: an elastic joint needs the drive side's inertia",
                    self.model.joints[i].name
                ));
            }
            c.stiffness_n_m_per_rad[i] = k;
            c.damping_n_m_s_per_rad[i] = 2.0 * damping_ratio * (k * j).sqrt();
            c.drive_inertia_kg_m2[i] = j;
            self.model.armature[i] = 0.0;
        }
        self.compliance = Some(c);
        Ok(self)
    }

    /// The angles and rates the encoders see: the drive side's with elastic joints.
    pub fn encoder_side<'s>(&self, state: &'s PlantState) -> (&'s JointArray, &'s JointArray) {
        if self.compliance.is_some() {
            (&state.drive_q, &state.drive_qd)
        } else {
            (&state.q, &state.qd)
        }
    }

    /// At rest at `q`, holding still under gravity: with elastic joints the drives stand
    /// ahead of the links by the springs' static deflection `g(q) / k`.
    pub fn rest_state(&self, ws: &mut DynamicsWorkspace, q: &[f64]) -> PlantState {
        let mut s = PlantState::at_rest(q);
        if let Some(c) = &self.compliance {
            let g = crate::dynamics::gravity_torque(&self.model, ws, q);
            for i in 0..q.len() {
                // g / inf = 0: a rigid joint's drive stands at its link.
                s.drive_q[i] = q[i] + g[i] / c.stiffness_n_m_per_rad[i];
            }
        }
        s
    }

    /// [`Self::step`] with elastic joints (symplectic Euler: the spring is stiff, and a step
    /// that resolves it is checked by [`Self::check_step`]; RK4 is refused at load).
    #[allow(clippy::too_many_arguments)] // the arguments of `step`, plus the compliance
    pub(super) fn step_elastic(
        &self,
        c: &JointCompliance,
        ws: &mut DynamicsWorkspace,
        state: &mut PlantState,
        tau: &[f64],
        ext: &mut impl FnMut(&DynamicsWorkspace, &[f64], &[f64]) -> Option<ExternalForce>,
        dt_secs: f64,
        integrator: Integrator,
    ) -> Result<(), DynamicsError> {
        let n = self.model.dof();
        if integrator != Integrator::SemiImplicitEuler {
            return Err(DynamicsError::Unsupported {
                what: "elastic joints with the RK4 integrator (use semi_implicit_euler)",
            });
        }
        let friction = |i: usize, qd: f64| {
            self.friction.get(i).map_or(0.0, |f| {
                f.torque_with(qd, self.friction_smoothing_rad_per_s, &self.stribeck)
            })
        };
        // The torque on each link: its spring's, or a rigid joint's drive torque and friction.
        let mut spring = [0.0; MAX_DOF];
        for i in 0..n {
            spring[i] = if !c.is_elastic(i) {
                tau[i] + friction(i, state.qd[i])
            } else {
                c.stiffness_n_m_per_rad[i] * (state.drive_q[i] - state.q[i])
                    + c.damping_n_m_s_per_rad[i] * (state.drive_qd[i] - state.qd[i])
            };
        }
        forward_kinematics(&self.model, ws, &state.q[..n]);
        let e = ext(ws, &state.q[..n], &state.qd[..n]);
        let forces: &[ExternalForce] = match &e {
            Some(f) => std::slice::from_ref(f),
            None => &[],
        };
        forward_dynamics_in_place(&self.model, ws, &state.qd, &spring, forces)?;
        for i in 0..n {
            state.qd[i] += dt_secs * ws.qdd[i];
            state.q[i] += dt_secs * state.qd[i];
            if !c.is_elastic(i) {
                state.drive_qd[i] = state.qd[i];
                state.drive_q[i] = state.q[i];
            } else {
                let drive_qdd = (tau[i] - spring[i] + friction(i, state.drive_qd[i])) / c.drive_inertia_kg_m2[i];
                state.drive_qd[i] += dt_secs * drive_qdd;
                state.drive_q[i] += dt_secs * state.drive_qd[i];
            }
        }
        state.time_s += dt_secs;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::crba;
    use crate::dynamics::test_support::puma;

    /// An elastic arm started by `rest_state` and driven by its gravity torque stays put: the
    /// springs hold the links' weight with the drives ahead by g / k.
    #[test]
    fn an_elastic_arm_at_rest_holds_still_under_its_gravity_torque() {
        let q = [0.3, 0.6, 2.5, 0.2, 0.5, 0.1];
        let k = [2e4, 5e4, 2e4, f64::INFINITY, 1e4, f64::INFINITY];
        let rigid = Plant::frictionless(puma(true));
        let plant = rigid.clone().with_joint_compliance(&k, 0.05).unwrap();
        let mut ws = DynamicsWorkspace::new(&plant.model);
        let mut s = plant.rest_state(&mut ws, &q);
        let g = crate::dynamics::gravity_torque(&plant.model, &mut ws, &q);
        assert!(
            (s.drive_q[1] - q[1] - g[1] / 5e4).abs() < 1e-15 && g[1].abs() > 1.0,
            "{g:?}"
        );
        assert_eq!(s.drive_q[3], q[3], "a rigid joint's drive stands at its link");
        for _ in 0..10_000 {
            plant
                .step(
                    &mut ws,
                    &mut s,
                    &g,
                    &mut |_, _, _| None,
                    1e-4,
                    Integrator::SemiImplicitEuler,
                )
                .unwrap();
        }
        for i in 0..6 {
            assert!(
                (s.q[i] - q[i]).abs() < 1e-9 && s.qd[i].abs() < 1e-9,
                "joint {i}: {:?}",
                s.q
            );
        }
        // The drives' inertia left the link model; rigid joints keep theirs.
        assert_eq!(plant.model.armature[1], 0.0);
        assert_eq!(plant.model.armature[3], rigid.model.armature[3]);
        // RK4 is refused, not silently replaced.
        let e = plant.step(&mut ws, &mut s, &g, &mut |_, _, _| None, 1e-4, Integrator::Rk4);
        assert!(matches!(e, Err(DynamicsError::Unsupported { .. })), "{e:?}");
    }

    /// Stiff joints behave as rigid ones; a soft joint rings at the two-mass frequency
    /// `sqrt(k (1 / J + 1 / M))` (the base joint, whose axis is vertical: no gravity in it).
    #[test]
    fn an_elastic_joint_rings_at_its_two_mass_frequency() {
        let q = [0.0, 0.6, 2.5, 0.0, 0.5, 0.0];
        let k = 2e4;
        let stiff = [
            k,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
            f64::INFINITY,
        ];
        let plant = Plant::frictionless(puma(true))
            .with_joint_compliance(&stiff, 0.0)
            .unwrap();
        let mut ws = DynamicsWorkspace::new(&plant.model);
        let mut s = plant.rest_state(&mut ws, &q);
        let g = crate::dynamics::gravity_torque(&plant.model, &mut ws, &q);
        s.drive_q[0] += 1e-4;
        let c = plant.compliance.clone().unwrap();
        let m00 = crba(&plant.model, &mut ws, &q).get(0, 0);
        let w = (k * (1.0 / c.drive_inertia_kg_m2[0] + 1.0 / m00)).sqrt();
        // Zero crossings of the spring's stretch over 0.5 s give the frequency.
        let dt = 1e-5;
        let (mut crossings, mut last) = (Vec::new(), s.drive_q[0] - s.q[0]);
        for step in 0..50_000 {
            plant
                .step(
                    &mut ws,
                    &mut s,
                    &g,
                    &mut |_, _, _| None,
                    dt,
                    Integrator::SemiImplicitEuler,
                )
                .unwrap();
            let stretch = s.drive_q[0] - s.q[0];
            if stretch.signum() != last.signum() {
                crossings.push(f64::from(step) * dt);
            }
            last = stretch;
        }
        let half_periods = (crossings.len() - 1) as f64;
        let measured = std::f64::consts::PI * half_periods / (crossings[crossings.len() - 1] - crossings[0]);
        // The other joints are rigid but not held: joint 0's link inertia is M00 only while
        // the coupling terms of M vanish, as they nearly do at this pose.
        assert!(
            (measured - w).abs() < 0.02 * w,
            "measured {measured} rad/s, two-mass {w} rad/s"
        );
    }
}
