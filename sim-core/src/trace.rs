//! The record of a run: one row per control step.

/// One control step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TraceRow {
    /// Time at the start of the step, s.
    pub time_s: f64,
    /// Desired force, N.
    pub force_desired_n: f64,
    /// Measured normal force (what the controller read), N, positive pushing.
    pub force_n: f64,
    /// True normal contact force, N.
    pub force_true_n: f64,
    /// The controller's contact state.
    pub in_contact: bool,
    /// Geometric contact.
    pub touching: bool,
    /// Ball centre, world frame, m.
    pub tip_m: [f64; 3],
    /// Ball centre along the force axis, m.
    pub tip_force_axis_m: f64,
    /// True surface position along the force axis under the tip, minus the ball radius (where
    /// the centre would touch), m.
    pub wall_depth_m: f64,
    /// The controller's wall estimate along the force axis, m.
    pub wall_estimate_m: f64,
    /// Desired and actual path coordinate, m.
    pub path_desired_m: f64,
    /// Actual path coordinate, m.
    pub path_m: f64,
    /// Lateral error (desired - actual), m.
    pub lateral_error_m: f64,
    /// The integral term gamma * S, N.
    pub integral_n: f64,
    /// Environment stiffness at the contact (or the schedule's value at the tip), N/m.
    pub stiffness_n_per_m: f64,
    /// The task Jacobian's manipulability `sqrt(det(J J^T))`, m^3 (small near a singularity).
    pub manipulability_m3: f64,
    /// The local surface normal, world frame: the contact's when touching, else the surface's
    /// under the tool.
    pub normal_world: [f64; 3],
    /// The friction (tangential) part of the true contact force, N.
    pub force_tangential_n: f64,
    /// Distance of the ball centre from the intended path in the tangent plane, m.
    pub path_distance_m: f64,
}

/// A run's rows, and the per-joint values of each row kept apart (any number of joints, no
/// per-row allocation): `4 dof` values per row, see [`JointValues`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// The rows.
    pub rows: Vec<TraceRow>,
    /// Moving joints.
    pub dof: usize,
    /// Row k's joint values at `[4 dof k, 4 dof (k + 1))`: tau, w_hat, w_true, q.
    pub joint_values: Vec<f64>,
}

/// One row's per-joint values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointValues<'a> {
    /// Joint torques, N m.
    pub tau_n_m: &'a [f64],
    /// TDE estimate of the unknown dynamics w, N m.
    pub w_hat_n_m: &'a [f64],
    /// The true w = tau - Dbar qdd over the step (what the TDE estimates), N m.
    pub w_true_n_m: &'a [f64],
    /// Joint values, rad (m for a prismatic joint).
    pub q_rad: &'a [f64],
}

impl Trace {
    /// An empty trace for `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self {
            rows: Vec::new(),
            dof,
            joint_values: Vec::new(),
        }
    }

    /// Appends a row with its joint values (the first `dof` of each slice).
    pub fn push(&mut self, row: TraceRow, tau: &[f64], w_hat: &[f64], w_true: &[f64], q: &[f64]) {
        let n = self.dof;
        self.rows.push(row);
        for values in [tau, w_hat, w_true, q] {
            self.joint_values.extend_from_slice(&values[..n]);
        }
    }

    /// Removes every row, keeping the allocations.
    pub fn clear(&mut self) {
        self.rows.clear();
        self.joint_values.clear();
    }

    /// Row `k`'s joint values.
    pub fn joints(&self, k: usize) -> JointValues<'_> {
        let n = self.dof;
        let v = &self.joint_values[4 * n * k..4 * n * (k + 1)];
        JointValues {
            tau_n_m: &v[..n],
            w_hat_n_m: &v[n..2 * n],
            w_true_n_m: &v[2 * n..3 * n],
            q_rad: &v[3 * n..4 * n],
        }
    }

    /// CSV header (the columns [`Self::csv_row`] writes).
    pub fn csv_header(&self) -> String {
        let mut h = String::from(
            "time_s,force_desired_n,force_n,force_true_n,in_contact,touching,tip_x_m,tip_y_m,tip_z_m,tip_force_axis_m,wall_depth_m,wall_estimate_m,path_desired_m,path_m,lateral_error_m,integral_n,stiffness_n_per_m,manipulability_m3,normal_x,normal_y,normal_z,force_tangential_n,path_distance_m",
        );
        for prefix in ["tau", "w_hat", "w_true", "q"] {
            for j in 0..self.dof {
                let unit = if prefix == "q" { "rad" } else { "n_m" };
                h.push_str(&format!(",{prefix}_{j}_{unit}"));
            }
        }
        h
    }

    /// Row `k` as CSV (shortest round-trip float formatting).
    pub fn csv_row(&self, k: usize) -> String {
        let r = &self.rows[k];
        let mut s = format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.time_s,
            r.force_desired_n,
            r.force_n,
            r.force_true_n,
            u8::from(r.in_contact),
            u8::from(r.touching),
            r.tip_m[0],
            r.tip_m[1],
            r.tip_m[2],
            r.tip_force_axis_m,
            r.wall_depth_m,
            r.wall_estimate_m,
            r.path_desired_m,
            r.path_m,
            r.lateral_error_m,
            r.integral_n,
            r.stiffness_n_per_m,
            r.manipulability_m3,
            r.normal_world[0],
            r.normal_world[1],
            r.normal_world[2],
            r.force_tangential_n,
            r.path_distance_m
        );
        let n = self.dof;
        for v in &self.joint_values[4 * n * k..4 * n * (k + 1)] {
            s.push(',');
            s.push_str(&v.to_string());
        }
        s
    }
}
