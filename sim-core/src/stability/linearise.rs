//! The arm seen along the force axis at one pose, for the force-loop model: its effective
//! inertia, how TDE's alpha appears in task space, the joint friction linearised about the path
//! motion, and the TDE bound on alpha. Moved here from the simulation so that the analysis has
//! one home.

use glam::DVec3;

use super::{InnerModel, tde_alpha_bound};
use crate::control::{TaskSpace, ToolMount};
use crate::dynamics::{DynamicsWorkspace, crba, forward_kinematics, frame_jacobian};
use crate::linalg::{JointMatrix, MAX_DOF};
use crate::plant::Plant;

/// The true arm linearised along the force axis `u` at one pose.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceAxisLinearisation {
    /// `1 / (u^T J D^-1 J^T u)` of the true inertia D, kg (NaN where D is not positive definite).
    pub effective_inertia_kg: f64,
    /// `|J^-1 u|^2`: TDE's alpha I seen along u is `alpha |J^-1 u|^2` (NaN at a singular pose).
    pub task_inverse_norm2: f64,
    /// Joint friction linearised about the path motion, along u, N s/m: `sum_j c_j (J^-1 u)_j^2`
    /// with `c_j` the viscous slope plus, where the joint's path speed lies inside the Coulomb
    /// ramp, the ramp's slope.
    pub friction_damping_n_s_per_m: f64,
    /// 2 lambda_min of the true inertia, kg m^2 (TDE is stable for alpha below it).
    pub alpha_bound: f64,
    /// Joint speeds of the path motion, rad/s (zero where the Jacobian cannot be inverted).
    pub joint_path_speed_rad_per_s: Vec<f64>,
}

/// TDE's bound on alpha for the joint-space inertia `d`. Above an elastic joint's resonance
/// TDE pushes its drive alone: the bound's inertia is the drive's there (the link block stays
/// for rigid joints).
fn alpha_bound(plant: &Plant, d: &JointMatrix) -> f64 {
    let n = plant.model.dof();
    match &plant.compliance {
        None => tde_alpha_bound(d),
        Some(c) => {
            let mut high_frequency = d.clone();
            for i in (0..n).filter(|&i| c.is_elastic(i)) {
                for j in 0..n {
                    high_frequency.set(i, j, 0.0);
                    high_frequency.set(j, i, 0.0);
                }
                high_frequency.set(i, i, c.drive_inertia_kg_m2[i]);
            }
            tde_alpha_bound(&high_frequency)
        }
    }
}

/// The joints' friction along the force axis, N s/m: each joint's slope at its path speed
/// `qd_path` (None where the speed is not known: the viscous part alone) through `jinv_u`.
/// With a Stribeck term the slope at path speed can be negative (it feeds stick-slip).
fn friction_damping(plant: &Plant, qd_path: Option<&[f64]>, jinv_u: &[f64]) -> f64 {
    let smoothing = plant.friction_smoothing_rad_per_s;
    (0..jinv_u.len())
        .map(|j| {
            let f = &plant.friction[j];
            let slope = match qd_path {
                Some(qd) => f.slope_n_m_s_per_rad(qd[j], smoothing, &plant.stribeck),
                None => f.viscous_n_m_s_per_rad,
            };
            slope * jinv_u[j] * jinv_u[j]
        })
        .sum()
}

/// Linearises `plant` at `q` with the tool moving at `path_velocity_world` along the surface.
pub fn linearise(
    plant: &Plant,
    task_space: TaskSpace,
    tool: &ToolMount,
    q: &[f64],
    force_axis: DVec3,
    path_velocity_world: DVec3,
) -> ForceAxisLinearisation {
    let model = &plant.model;
    let n = model.dof();
    let u = force_axis;
    let mut ws = DynamicsWorkspace::new(model);
    let d = crba(model, &mut ws, &q[..n]).clone();
    let alpha_bound = alpha_bound(plant, &d);
    forward_kinematics(model, &mut ws, &q[..n]);
    let jac = frame_jacobian(model, &ws, tool.body, tool.ball_centre_in_body);
    let mut jt_u = [0.0; MAX_DOF];
    for i in 0..n {
        jt_u[i] = jac.linear[i].dot(u);
    }
    let mut l = d.clone();
    let effective_inertia_kg = if l.cholesky_in_place().is_ok() {
        let mut y = jt_u;
        l.cholesky_solve_in_place(&mut y[..n]);
        1.0 / (0..n).map(|i| jt_u[i] * y[i]).sum::<f64>()
    } else {
        f64::NAN
    };
    let mut jinv_u = [0.0; MAX_DOF];
    jinv_u[..3].copy_from_slice(&u.to_array());
    let task_inverse_norm2 = match task_space.solve(&jac, n, &jinv_u) {
        Some(x) => {
            jinv_u = x;
            jinv_u[..n].iter().map(|v| v * v).sum::<f64>()
        }
        None => f64::NAN,
    };
    // Friction linearised about the path motion: joints whose path speed lies inside the
    // Coulomb ramp feel its slope as viscous damping.
    let mut qd_path = [0.0; MAX_DOF];
    qd_path[..3].copy_from_slice(&path_velocity_world.to_array());
    let joint_speed_known = match task_space.solve(&jac, n, &qd_path) {
        Some(x) => {
            qd_path = x;
            true
        }
        None => {
            qd_path = [0.0; MAX_DOF];
            false
        }
    };
    let friction_damping_n_s_per_m = friction_damping(plant, joint_speed_known.then_some(&qd_path[..n]), &jinv_u[..n]);
    ForceAxisLinearisation {
        effective_inertia_kg,
        task_inverse_norm2,
        friction_damping_n_s_per_m,
        alpha_bound,
        joint_path_speed_rad_per_s: qd_path[..n].to_vec(),
    }
}

impl ForceAxisLinearisation {
    /// The inner-loop model for TDE with `alpha` (None: computed torque, taken as ideal; also
    /// ideal where the pose gives no finite figures).
    pub fn inner_model(&self, alpha: Option<f64>) -> InnerModel {
        match alpha.map(|a| a * self.task_inverse_norm2) {
            Some(at) if at.is_finite() && self.effective_inertia_kg.is_finite() => InnerModel::Tde {
                effective_inertia_kg: self.effective_inertia_kg,
                alpha_task_kg: at,
                damping_n_s_per_m: self.friction_damping_n_s_per_m,
            },
            _ => InnerModel::Ideal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::TaskSpace;
    use crate::dynamics::test_support::puma;
    use crate::plant::JointFriction;

    /// The effective inertia along u equals the task-space inertia (J D^-1 J^T)^-1 seen along
    /// u, computed here through the full Jacobian inverse instead of a Cholesky solve.
    #[test]
    fn effective_inertia_matches_the_task_space_inertia_and_friction_needs_a_slow_joint() {
        let model = puma(true);
        let plant = Plant::frictionless(model.clone()).with_uniform_friction(JointFriction::symmetric(2.0, 0.5));
        let q = [0.1, -0.6, 0.9, 0.2, 0.5, -0.3];
        let tool = ToolMount {
            body: 5,
            ball_centre_in_body: DVec3::new(0.0, 0.0, 0.1),
            body_from_sensor: glam::DMat3::IDENTITY,
        };
        let u = DVec3::new(0.3, -0.2, -1.0).normalize();
        let lin = linearise(&plant, TaskSpace::Pose6, &tool, &q, u, DVec3::ZERO);
        // Lambda = (J D^-1 J^T)^-1 for the square 6x6 J: Lambda = J^-T D J^-1; u^T Lambda^-1 u.
        let mut ws = DynamicsWorkspace::new(&model);
        let d = crba(&model, &mut ws, &q).clone();
        forward_kinematics(&model, &mut ws, &q);
        let jac = frame_jacobian(&model, &ws, 5, tool.ball_centre_in_body);
        let jm = TaskSpace::Pose6.task_jacobian(&jac);
        let mut d_inv_cols = vec![[0.0; 6]; 6];
        for c in 0..6 {
            let mut e = [0.0; 6];
            e[c] = 1.0;
            let mut l = d.clone();
            l.cholesky_in_place().unwrap();
            l.cholesky_solve_in_place(&mut e);
            d_inv_cols[c] = e;
        }
        let ju: Vec<f64> = (0..6).map(|i| jac.linear[i].dot(u)).collect();
        let quad: f64 = (0..6)
            .map(|r| (0..6).map(|c| ju[r] * d_inv_cols[c][r] * ju[c]).sum::<f64>())
            .sum();
        assert!((lin.effective_inertia_kg - 1.0 / quad).abs() < 1e-9 * lin.effective_inertia_kg);
        let mut x = [u.x, u.y, u.z, 0.0, 0.0, 0.0];
        jm.solve_in_place(&mut x).unwrap();
        assert!((lin.task_inverse_norm2 - x.iter().map(|v| v * v).sum::<f64>()).abs() < 1e-12);
        // Standing still, every joint is inside the Coulomb ramp: the ramp's slope counts.
        let still: f64 = x
            .iter()
            .map(|j| (0.5 + 2.0 / plant.friction_smoothing_rad_per_s) * j * j)
            .sum();
        assert!((lin.friction_damping_n_s_per_m - still).abs() < 1e-9 * still);
        // Moving fast along the surface, joints leave the ramp and only the viscous part stays.
        let fast = linearise(&plant, TaskSpace::Pose6, &tool, &q, u, DVec3::new(1.0, 0.5, 0.0));
        assert!(fast.friction_damping_n_s_per_m < still);
        assert!(matches!(lin.inner_model(None), InnerModel::Ideal));
        let InnerModel::Tde { alpha_task_kg, .. } = lin.inner_model(Some(2.0)) else {
            panic!("TDE expected");
        };
        assert!((alpha_task_kg - 2.0 * lin.task_inverse_norm2).abs() < 1e-15);
    }
}
