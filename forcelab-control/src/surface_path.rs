//! The reference a surface path gives the controller: resampled points of the tool ball's
//! centre on the part, with the surface normal, the direction of travel and the tool
//! orientation at each sample (built from a scenario's pattern by `sim-core`, which projects
//! it onto the surface).
//!
//! The task frame moves with the path: at the reference's arc length s the force axis is the
//! surface normal there (into the part), the path axis the direction of travel and the lateral
//! axis their cross product. The motion along the path comes to rest at every vertex of the
//! pattern, with the acceleration limited ([`crate::PathPlan::motion`]).

use glam::{DMat3, DQuat, DVec3};

/// One resampled point of the path, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathSample {
    /// Arc length of the ball centre's path, m.
    pub s_m: f64,
    /// Where the ball's centre should be (the surface point plus one radius along the normal), m.
    pub centre: DVec3,
    /// Unit outward surface normal.
    pub normal: DVec3,
    /// Unit direction of travel (in the tangent plane).
    pub tangent: DVec3,
    /// How the direction of travel turns per metre, 1/m (the path's curvature vector: the
    /// reference's acceleration has `tangent_rate_per_m v^2` besides `tangent a`).
    pub tangent_rate_per_m: DVec3,
    /// The tool's orientation there (world_from_sensor), for six-coordinate tasks.
    pub orientation: DQuat,
    /// The orientation's rate of change per metre of path, rad/m (world frame).
    pub omega_per_m: DVec3,
}

/// The reference at one arc length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    /// Desired ball centre, m.
    pub centre: DVec3,
    /// Task frame: columns force axis (into the part), lateral, path.
    pub world_from_task: DMat3,
    /// Tool orientation, world_from_sensor.
    pub orientation: DMat3,
    /// Orientation rate per metre, rad/m.
    pub omega_per_m: DVec3,
    /// Curvature vector of the centre path, 1/m.
    pub tangent_rate_per_m: DVec3,
}

/// A built path.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfacePath {
    /// The samples, arc length ascending (a vertex appears twice: arriving and leaving).
    pub samples: Vec<PathSample>,
    /// Arc lengths where the motion comes to rest (the pattern's vertices after the first).
    pub stops_m: Vec<f64>,
    /// Total arc length, m.
    pub length_m: f64,
    /// Acceleration limit, m/s^2.
    pub acceleration_m_per_s2: f64,
    /// The wall estimate's offset along the force axis from the true surface, m.
    pub wall_offset_m: f64,
    /// Added to f_d along the path: (arc length m, offset N) pairs, linear in between, held
    /// beyond the ends.
    pub force_offset: Vec<[f64; 2]>,
}

impl SurfacePath {
    /// Index of the last sample at or before `s_m` (clamped to the path).
    fn index_at(&self, s_m: f64) -> usize {
        self.samples
            .partition_point(|p| p.s_m <= s_m)
            .saturating_sub(1)
            .min(self.samples.len() - 2)
    }

    /// The reference at arc length `s_m` (linear between samples; orientation by slerp).
    pub fn point_at(&self, s_m: f64) -> PathPoint {
        let k = self.index_at(s_m);
        let (a, b) = (&self.samples[k], &self.samples[k + 1]);
        let ds = b.s_m - a.s_m;
        let f = if ds > 0.0 {
            ((s_m - a.s_m) / ds).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let normal = a.normal.lerp(b.normal, f).normalize();
        let tangent = a.tangent.lerp(b.tangent, f);
        let tangent = (tangent - normal * tangent.dot(normal))
            .try_normalize()
            .unwrap_or(a.tangent);
        let u = -normal;
        PathPoint {
            centre: a.centre.lerp(b.centre, f),
            world_from_task: DMat3::from_cols(u, tangent.cross(u), tangent),
            orientation: DMat3::from_quat(a.orientation.slerp(b.orientation, f)),
            omega_per_m: a.omega_per_m,
            tangent_rate_per_m: a.tangent_rate_per_m.lerp(b.tangent_rate_per_m, f),
        }
    }

    /// The force offset at arc length `s_m`, N.
    pub fn force_offset_at(&self, s_m: f64) -> f64 {
        let f = &self.force_offset;
        match f.iter().position(|p| p[0] > s_m) {
            None => f.last().map_or(0.0, |p| p[1]),
            Some(0) => f[0][1],
            Some(i) => {
                let (a, b) = (f[i - 1], f[i]);
                a[1] + (b[1] - a[1]) * (s_m - a[0]) / (b[0] - a[0])
            }
        }
    }

    /// Distance in the tangent plane from a ball centre to the nearest point of the intended
    /// centre path, searched within 5 cm of arc length `s_hint`, m.
    pub fn distance_from_path(&self, centre: DVec3, s_hint: f64) -> f64 {
        let (d, _, n) = self.nearest(centre, Some(s_hint));
        // Drop the component along the normal (how far the ball has pressed in).
        (d - n * d.dot(n)).length()
    }

    /// The arc length of the intended centre path's point nearest a ball centre, searched
    /// within 5 cm of `s_hint` (the whole path where it is None), m.
    pub fn arc_length_nearest(&self, centre: DVec3, s_hint: Option<f64>) -> f64 {
        self.nearest(centre, s_hint).1
    }

    /// The nearest point of the centre path to `centre` among the segments within 5 cm of
    /// `s_hint` (all where None): `centre` minus it, its arc length, the normal there.
    fn nearest(&self, centre: DVec3, s_hint: Option<f64>) -> (DVec3, f64, DVec3) {
        let (lo, hi) = match s_hint {
            Some(s) => (
                self.index_at(s - 0.05),
                (self.index_at(s + 0.05) + 1).min(self.samples.len() - 1),
            ),
            None => (0, self.samples.len() - 1),
        };
        let mut best = (f64::INFINITY, DVec3::ZERO, s_hint.unwrap_or(0.0), DVec3::Z);
        for w in self.samples[lo..=hi].windows(2) {
            let (a, b) = (w[0].centre, w[1].centre);
            let ab = b - a;
            let f = if ab.length_squared() > 0.0 {
                ((centre - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = centre - a.lerp(b, f);
            if d.length() < best.0 {
                best = (d.length(), d, w[0].s_m + f * (w[1].s_m - w[0].s_m), w[0].normal);
            }
        }
        (best.1, best.2, best.3)
    }
}
