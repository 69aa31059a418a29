//! The task space the controller works in, chosen when the model is built: the tool ball's
//! position (three to five joints) or its position and orientation (six or more). One task
//! Jacobian and one orientation error, shared by the controller, the inverse kinematics and
//! the stability analysis.
//!
//! With as many joints as task coordinates the task Jacobian is square and solved exactly.
//! A redundant arm (more joints) solves it by damped least squares, `qdd = J# a` with
//! `J# = J^T (J J^T + lambda^2 I)^-1`, and spends its extra joints on a posture impedance
//! projected into the null space, `(I - J# J) qdd_posture` (the usual redundant-arm impedance
//! controller; Nakamura 1986, Chiaverini 1997). The damping is zero away from singularities and
//! grows as the manipulability `w = sqrt(det(J J^T))` falls below [`MANIPULABILITY_THRESHOLD`]:
//! `lambda^2 = LAMBDA_MAX^2 (1 - (w / w_th)^2)`.

use glam::{DMat3, DQuat, DVec3};

use crate::dynamics::FrameJacobian;
use crate::linalg::JointMatrix;

/// What the task coordinates are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskSpace {
    /// The tool point's position: 3 task coordinates (3 to 5 joints).
    Position3,
    /// Position and orientation: 6 task coordinates (6 or more joints).
    Pose6,
}

/// An arm whose joint count fits no task space the controller has.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the controller needs at least 3 moving joints (a position task; 6 or more also hold the orientation); the model has {dof}"
)]
pub struct UnsupportedTaskSpace {
    /// Moving joints of the model.
    pub dof: usize,
}

/// Manipulability `sqrt(det(J J^T))` below which the damped least squares start damping, m^3
/// (for a position task the volume of the velocity ellipsoid per unit joint rate; a PUMA-sized
/// arm sits near 0.05-0.2 m^3 in its working poses).
pub const MANIPULABILITY_THRESHOLD: f64 = 2e-3;
/// The largest damping factor lambda (reached at a singularity), m.
pub const LAMBDA_MAX: f64 = 0.05;
/// Null-space posture impedance: stiffness, 1/s^2, and damping, 1/s (critically damped: a
/// joint pushed off its posture returns with a 0.4-s time constant).
pub const POSTURE_STIFFNESS_PER_S2: f64 = 25.0;
/// See [`POSTURE_STIFFNESS_PER_S2`].
pub const POSTURE_DAMPING_PER_S: f64 = 10.0;

/// A damped least-squares solution: the joint vector and the manipulability it was found at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DlsSolution {
    /// `J# rhs + (I - J# J) null`, per joint.
    pub joints: crate::linalg::JointArray,
    /// `sqrt(det(J J^T))` of the undamped Jacobian.
    pub manipulability: f64,
    /// The damping factor lambda that was used.
    pub lambda: f64,
}

impl TaskSpace {
    /// The task space for an arm with `dof` moving joints.
    pub fn for_arm(dof: usize) -> Result<Self, UnsupportedTaskSpace> {
        match dof {
            0..=2 => Err(UnsupportedTaskSpace { dof }),
            3..=5 => Ok(Self::Position3),
            _ => Ok(Self::Pose6),
        }
    }

    /// Entry (row, joint) of the task Jacobian: linear rows first, then angular.
    #[inline]
    fn entry(self, jac: &FrameJacobian, row: usize, joint: usize) -> f64 {
        if row < 3 {
            jac.linear[joint][row]
        } else {
            jac.angular[joint][row - 3]
        }
    }

    /// Damped least squares for `n` joints (any `n >= dim`): `J# rhs`, plus the part of
    /// `null` (a joint-space vector) that the task does not see, `(I - J# J) null`. None when
    /// the damped system cannot be factored (a NaN Jacobian). Allocates nothing.
    pub fn dls_solve(self, jac: &FrameJacobian, n: usize, rhs: &[f64], null: Option<&[f64]>) -> Option<DlsSolution> {
        let m = self.dim();
        let mut a = [[0.0; 6]; 6];
        for r in 0..m {
            for s in 0..=r {
                let v: f64 = (0..n).map(|c| self.entry(jac, r, c) * self.entry(jac, s, c)).sum();
                a[r][s] = v;
                a[s][r] = v;
            }
        }
        let manipulability = cholesky6(&a, m).map_or(0.0, |l| (0..m).map(|i| l[i][i]).product::<f64>());
        let ratio = manipulability / MANIPULABILITY_THRESHOLD;
        let lambda2 = if ratio < 1.0 {
            LAMBDA_MAX * LAMBDA_MAX * (1.0 - ratio * ratio)
        } else {
            0.0
        };
        for (r, row) in a.iter_mut().enumerate().take(m) {
            row[r] += lambda2;
        }
        let l = cholesky6(&a, m)?;
        let mut y = [0.0; 6];
        y[..m].copy_from_slice(&rhs[..m]);
        solve6(&l, m, &mut y);
        let mut joints = [0.0; crate::linalg::MAX_DOF];
        for c in 0..n {
            joints[c] = (0..m).map(|r| self.entry(jac, r, c) * y[r]).sum();
        }
        if let Some(z) = null {
            let mut jz = [0.0; 6];
            for (r, v) in jz.iter_mut().enumerate().take(m) {
                *v = (0..n).map(|c| self.entry(jac, r, c) * z[c]).sum();
            }
            solve6(&l, m, &mut jz);
            for c in 0..n {
                joints[c] += z[c] - (0..m).map(|r| self.entry(jac, r, c) * jz[r]).sum::<f64>();
            }
        }
        if joints[..n].iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(DlsSolution {
            joints,
            manipulability,
            lambda: lambda2.sqrt(),
        })
    }

    /// Solves `J x = rhs` for `n` joints: exactly when square (None at a singular pose), by
    /// damped least squares (minimum norm) when redundant. For analysis and set-up, not the
    /// hot loop (the square case allocates).
    pub fn solve(self, jac: &FrameJacobian, n: usize, rhs: &[f64]) -> Option<crate::linalg::JointArray> {
        if n == self.dim() {
            let mut x = [0.0; crate::linalg::MAX_DOF];
            x[..n].copy_from_slice(&rhs[..n]);
            self.task_jacobian(jac).solve_in_place(&mut x[..n])?;
            Some(x)
        } else {
            self.dls_solve(jac, n, rhs, None).map(|s| s.joints)
        }
    }

    /// Task coordinates.
    pub fn dim(self) -> usize {
        match self {
            Self::Position3 => 3,
            Self::Pose6 => 6,
        }
    }

    /// The task Jacobian: the linear rows (world axes), then for [`TaskSpace::Pose6`] the
    /// angular rows. Square, since the joint count equals [`Self::dim`].
    pub fn task_jacobian(self, jac: &FrameJacobian) -> JointMatrix {
        let mut jm = JointMatrix::zeros(self.dim());
        self.task_jacobian_into(jac, &mut jm);
        jm
    }

    /// [`Self::task_jacobian`] into a matrix the caller keeps (no allocation once sized).
    pub fn task_jacobian_into(self, jac: &FrameJacobian, jm: &mut JointMatrix) {
        let n = self.dim();
        jm.set_dim(n);
        for c in 0..n {
            for r in 0..3 {
                jm.set(r, c, jac.linear[c][r]);
                if self == Self::Pose6 {
                    jm.set(r + 3, c, jac.angular[c][r]);
                }
            }
        }
    }
}

/// Cholesky factor of the leading `m x m` block (lower triangle), None when not positive definite.
fn cholesky6(a: &[[f64; 6]; 6], m: usize) -> Option<[[f64; 6]; 6]> {
    let mut l = [[0.0; 6]; 6];
    for j in 0..m {
        let d = a[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        // `d > 0` is false for NaN too.
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        l[j][j] = d.sqrt();
        for i in (j + 1)..m {
            l[i][j] = (a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>()) / l[j][j];
        }
    }
    Some(l)
}

/// Solves `L L^T x = b` in place for the factor from [`cholesky6`].
fn solve6(l: &[[f64; 6]; 6], m: usize, x: &mut [f64; 6]) {
    for i in 0..m {
        x[i] = (x[i] - (0..i).map(|k| l[i][k] * x[k]).sum::<f64>()) / l[i][i];
    }
    for i in (0..m).rev() {
        x[i] = (x[i] - ((i + 1)..m).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
}

/// The rotation that takes `actual` to `desired` as a scaled axis (world frame, rad): the
/// shortest one (the quaternion's sign chosen with w >= 0).
pub fn orientation_error(desired: &DMat3, actual: &DMat3) -> DVec3 {
    let e = DQuat::from_mat3(&(*desired * actual.transpose())).normalize();
    let e = if e.w < 0.0 { -e } else { e };
    e.to_scaled_axis()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn task_space_follows_the_joint_count() {
        assert_eq!(TaskSpace::for_arm(3), Ok(TaskSpace::Position3));
        assert_eq!(TaskSpace::for_arm(5), Ok(TaskSpace::Position3));
        assert_eq!(TaskSpace::for_arm(6), Ok(TaskSpace::Pose6));
        assert_eq!(TaskSpace::for_arm(7), Ok(TaskSpace::Pose6));
        let e = TaskSpace::for_arm(2).unwrap_err();
        assert!(e.to_string().contains("the model has 2"), "{e}");
    }

    fn random_jacobian(seed: u64, n: usize, scale: f64) -> FrameJacobian {
        let mut rng = crate::rng::SplitMix64::new(seed);
        let mut j = FrameJacobian {
            linear: [DVec3::ZERO; crate::linalg::MAX_DOF],
            angular: [DVec3::ZERO; crate::linalg::MAX_DOF],
        };
        for c in 0..n {
            let mut r = || scale * (2.0 * rng.next_f64() - 1.0);
            j.linear[c] = DVec3::new(r(), r(), r());
            j.angular[c] = DVec3::new(r(), r(), r()) / scale;
        }
        j
    }

    /// Away from singularities the damped least squares solve the task exactly, and the null
    /// part moves the joints without moving the task: J (I - J# J) z = 0.
    #[test]
    fn dls_solves_the_task_and_keeps_the_posture_out_of_it() {
        for (space, n) in [(TaskSpace::Position3, 5), (TaskSpace::Pose6, 7), (TaskSpace::Pose6, 9)] {
            let m = space.dim();
            for seed in 0..20 {
                let jac = random_jacobian(seed, n, 0.5);
                let rhs = [0.3, -1.2, 0.7, 0.1, -0.4, 0.25];
                let z = [0.5, -0.2, 0.9, -1.0, 0.3, 0.7, -0.6, 0.2, 0.4];
                let plain = space.dls_solve(&jac, n, &rhs, None).unwrap();
                assert!(
                    plain.manipulability > MANIPULABILITY_THRESHOLD,
                    "{}",
                    plain.manipulability
                );
                assert_eq!(plain.lambda, 0.0);
                let with_null = space.dls_solve(&jac, n, &rhs, Some(&z)).unwrap();
                for r in 0..m {
                    let row =
                        |x: &crate::linalg::JointArray| (0..n).map(|c| space.entry(&jac, r, c) * x[c]).sum::<f64>();
                    assert!((row(&plain.joints) - rhs[r]).abs() < 1e-10, "task row {r}");
                    assert!(
                        (row(&with_null.joints) - rhs[r]).abs() < 1e-10,
                        "null part leaks into row {r}"
                    );
                }
                // The minimum-norm solution is orthogonal to the null-space motion it adds.
                let null_motion: Vec<f64> = (0..n).map(|c| with_null.joints[c] - plain.joints[c]).collect();
                let dot: f64 = (0..n).map(|c| plain.joints[c] * null_motion[c]).sum();
                assert!(dot.abs() < 1e-9, "{dot}");
            }
        }
    }

    /// At a singular pose (two identical columns on a 3-joint position task) the exact solve
    /// fails and the damped one stays finite and bounded.
    #[test]
    fn dls_damps_at_a_singularity() {
        let mut jac = random_jacobian(3, 3, 0.5);
        jac.linear[2] = jac.linear[1];
        let rhs = [0.3, -1.2, 0.7];
        assert!(
            TaskSpace::Position3
                .task_jacobian(&jac)
                .solve_in_place(&mut rhs.clone())
                .is_none()
        );
        let s = TaskSpace::Position3.dls_solve(&jac, 3, &rhs, None).unwrap();
        assert!(s.manipulability < 1e-12 && (s.lambda - LAMBDA_MAX).abs() < 1e-9);
        assert!(s.joints[..3].iter().all(|v| v.is_finite() && v.abs() < 1e3));
    }

    #[test]
    fn orientation_error_is_the_rotation_between_the_frames() {
        let actual = DMat3::from_rotation_z(0.3);
        let axis = DVec3::new(1.0, 2.0, -0.5).normalize();
        let turn = DMat3::from_axis_angle(axis, 0.7);
        let e = orientation_error(&(turn * actual), &actual);
        assert!((e - axis * 0.7).length() < 1e-12, "{e:?}");
        assert!(orientation_error(&actual, &actual).length() < 1e-12);
        // Beyond half a turn the shorter way round is taken.
        let e = orientation_error(&(DMat3::from_rotation_x(3.5) * actual), &actual);
        assert!((e.x + (std::f64::consts::TAU - 3.5)).abs() < 1e-9, "{e:?}");
    }
}
