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
    /// The sensor's reading (noise, bias, filter and all) in world axes: the force on the tool,
    /// N. With the joint angles it makes a trace a log `forcelab fit` reads.
    pub force_sensor_world_n: [f64; 3],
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
    /// The true joint values at the row's time (the period's start), rad (m for a prismatic
    /// joint).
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

    /// The column names, in order: [`ROW_COLUMNS`], then per joint j `tau_j_n_m`,
    /// `w_hat_j_n_m`, `w_true_j_n_m` and `q_j_rad` (each prefix over every joint first).
    pub fn column_names(&self) -> Vec<String> {
        let mut names: Vec<String> = ROW_COLUMNS.iter().map(|c| (*c).to_string()).collect();
        for prefix in ["tau", "w_hat", "w_true", "q"] {
            for j in 0..self.dof {
                let unit = if prefix == "q" { "rad" } else { "n_m" };
                names.push(format!("{prefix}_{j}_{unit}"));
            }
        }
        names
    }

    /// The trace by column, named as [`Self::column_names`] (the flags as 0 and 1): what a
    /// caller that wants arrays (the Python package) takes.
    pub fn columns(&self) -> Vec<(String, Vec<f64>)> {
        self.column_names()
            .into_iter()
            .enumerate()
            .map(|(c, name)| (name, self.column(c)))
            .collect()
    }

    /// Column `index` of [`Self::column_names`] over every row (empty past the last column).
    pub fn column(&self, index: usize) -> Vec<f64> {
        let n = self.dof;
        if index < ROW_COLUMNS.len() {
            return self.rows.iter().map(|r| row_values(r)[index]).collect();
        }
        let j = index - ROW_COLUMNS.len();
        if j >= 4 * n {
            return Vec::new();
        }
        // Row k's joint values sit at [4 n k, 4 n (k + 1)), prefix-major: the same offset j.
        self.joint_values.iter().skip(j).step_by(4 * n).copied().collect()
    }

    /// CSV header (the columns [`Self::csv_row`] writes).
    pub fn csv_header(&self) -> String {
        self.column_names().join(",")
    }

    /// Row `k` as CSV (shortest round-trip float formatting; the flags as 0 and 1).
    pub fn csv_row(&self, k: usize) -> String {
        let n = self.dof;
        let joints = &self.joint_values[4 * n * k..4 * n * (k + 1)];
        let mut s = String::new();
        for (i, v) in row_values(&self.rows[k]).iter().chain(joints).enumerate() {
            if i > 0 {
                s.push(',');
            }
            s.push_str(&v.to_string());
        }
        s
    }
}

/// The names of a row's own columns (before the per-joint ones), in the order of [`row_values`].
pub const ROW_COLUMNS: [&str; 26] = [
    "time_s",
    "force_desired_n",
    "force_n",
    "force_true_n",
    "in_contact",
    "touching",
    "tip_x_m",
    "tip_y_m",
    "tip_z_m",
    "tip_force_axis_m",
    "wall_depth_m",
    "wall_estimate_m",
    "path_desired_m",
    "path_m",
    "lateral_error_m",
    "integral_n",
    "stiffness_n_per_m",
    "manipulability_m3",
    "normal_x",
    "normal_y",
    "normal_z",
    "force_tangential_n",
    "path_distance_m",
    "force_x_n",
    "force_y_n",
    "force_z_n",
];

/// A row's own values in the order of [`ROW_COLUMNS`] (the flags as 0 and 1).
fn row_values(r: &TraceRow) -> [f64; ROW_COLUMNS.len()] {
    [
        r.time_s,
        r.force_desired_n,
        r.force_n,
        r.force_true_n,
        f64::from(u8::from(r.in_contact)),
        f64::from(u8::from(r.touching)),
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
        r.path_distance_m,
        r.force_sensor_world_n[0],
        r.force_sensor_world_n[1],
        r.force_sensor_world_n[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arrays and the CSV are one table: each column holds what the CSV writes there.
    #[test]
    fn the_columns_hold_what_the_csv_writes() {
        let mut trace = Trace::new(2);
        let row = |t: f64, contact: bool| TraceRow {
            time_s: t,
            force_n: 19.5 + t,
            in_contact: contact,
            tip_m: [0.6, -0.15, 0.8 - t],
            path_distance_m: 1e-7,
            ..TraceRow::default()
        };
        trace.push(row(0.0, false), &[1.0, 2.0], &[3.0, 4.0], &[5.0, 6.0], &[0.1, 0.2]);
        trace.push(row(0.001, true), &[1.5, 2.5], &[3.5, 4.5], &[5.5, 6.5], &[0.3, -0.4]);
        let columns = trace.columns();
        let header: Vec<String> = trace.csv_header().split(',').map(String::from).collect();
        assert_eq!(header.len(), ROW_COLUMNS.len() + 8);
        assert_eq!(columns.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>(), header);
        for k in 0..2 {
            let fields: Vec<f64> = trace.csv_row(k).split(',').map(|f| f.parse().unwrap()).collect();
            let from_columns: Vec<f64> = columns.iter().map(|(_, c)| c[k]).collect();
            assert_eq!(fields, from_columns, "row {k}");
        }
        assert!(trace.column(header.len()).is_empty(), "past the last column");
        let get = |name: &str| &columns.iter().find(|(n, _)| n == name).unwrap().1;
        assert_eq!(get("in_contact"), &vec![0.0, 1.0]);
        assert_eq!(get("tau_1_n_m"), &vec![2.0, 2.5]);
        assert_eq!(get("q_1_rad"), &vec![0.2, -0.4]);
        assert_eq!(
            trace.csv_row(0).split(',').nth(4),
            Some("0"),
            "a flag is written 0 or 1"
        );
    }
}
