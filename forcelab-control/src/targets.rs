//! What the outer loop tracks at one step: the orientation target, the desired task position
//! from a surface path's point or the fixed frame, and the lateral and path axes' targets with
//! their world acceleration.

use glam::{DMat3, DVec3};

use crate::TaskFrame;
use crate::outer;
use crate::params::TaskGains;
use crate::surface_path::{PathPoint, SurfacePath};

/// The orientation the rotational impedance tracks: the pose, and its rate and acceleration.
pub(crate) struct OrientationTarget {
    pub(crate) orientation: DMat3,
    pub(crate) omega: DVec3,
    pub(crate) alpha: DVec3,
}

impl OrientationTarget {
    /// The surface path's orientation at the reference, moving at `path_v` (accelerating at
    /// `path_a`), or the task frame's fixed one.
    pub(crate) fn of(frame: &TaskFrame, reference: Option<PathPoint>, path_v: f64, path_a: f64) -> Self {
        match reference {
            Some(r) => Self {
                orientation: r.orientation,
                omega: r.omega_per_m * path_v,
                alpha: r.omega_per_m * path_a,
            },
            None => Self {
                orientation: frame.orientation_world,
                omega: DVec3::ZERO,
                alpha: DVec3::ZERO,
            },
        }
    }
}

/// The desired task position (wall estimate, lateral, path coordinate along the task axes `t`)
/// and the force offset along the path there, N: from the surface path's point at `path_d`, or
/// the fixed frame's straight path.
pub(crate) fn desired_task(
    frame: &TaskFrame,
    t: &DMat3,
    reference: Option<(&SurfacePath, PathPoint)>,
    path_d: f64,
) -> (f64, f64, f64, f64) {
    match reference {
        Some((p, r)) => {
            let c = t.mul_transpose_vec3(r.centre);
            (c.x + p.wall_offset_m, c.y, c.z, p.force_offset_at(path_d))
        }
        None => (frame.wall_estimate_m, frame.lateral_m, path_d, 0.0),
    }
}

/// Where the lateral and path axes are told to go at one step: the lateral position, the path
/// coordinate with its rate and acceleration, and a surface path's turning rate.
pub(crate) struct PathTarget {
    pub(crate) lateral_m: f64,
    pub(crate) path_m: f64,
    pub(crate) path_v: f64,
    pub(crate) path_a: f64,
    pub(crate) tangent_rate_per_m: Option<DVec3>,
}

impl PathTarget {
    /// The desired task acceleration in world axes: `v_force` along the force axis, the lateral
    /// and path impedances on the others (task position `x`, rate `xd`, in the task axes `t`).
    pub(crate) fn world_acceleration(&self, g: &TaskGains, t: &DMat3, v_force: f64, x: DVec3, xd: DVec3) -> DVec3 {
        let v_lateral = outer::position_acceleration(&g.lateral, self.lateral_m, 0.0, 0.0, x.y, xd.y);
        let v_path = outer::position_acceleration(&g.path, self.path_m, self.path_v, self.path_a, x.z, xd.z);
        let v = *t * DVec3::new(v_force, v_lateral, v_path);
        match self.tangent_rate_per_m {
            // The reference turns with the surface: its acceleration has the curvature term
            // (tangent_rate v^2) besides the tangent's a.
            Some(rate) => v + rate * (self.path_v * self.path_v),
            None => v,
        }
    }
}
