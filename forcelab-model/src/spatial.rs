//! Small 3-D helpers shared by the dynamics algorithms: rigid transforms, rotations about an
//! axis, and rigid-body inertia (mass, centre of mass, rotational inertia about the COM).
//!
//! Everything is f64 on glam's `DVec3`/`DMat3`. A transform named `a_from_b` maps coordinates
//! in frame `b` to frame `a`: `p_in_a = a_from_b.transform_point(p_in_b)`.

use glam::{DMat3, DVec3};

/// A rigid transform `a_from_b`: rotation then translation (`p_a = R p_b + t`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iso {
    /// Rotation `a_from_b` (columns are b's axes in a).
    pub rotation: DMat3,
    /// Origin of b expressed in a, metres.
    pub translation: DVec3,
}

impl Default for Iso {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Iso {
    /// The identity transform.
    pub const IDENTITY: Self = Self {
        rotation: DMat3::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// From a rotation and a translation.
    pub const fn new(rotation: DMat3, translation: DVec3) -> Self {
        Self { rotation, translation }
    }

    /// URDF `<origin xyz rpy>`: rotation Rz(yaw) Ry(pitch) Rx(roll) (fixed axes X, Y, Z).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        Self::new(rotation_from_rpy(rpy), DVec3::from_array(xyz))
    }

    /// `self * other`: `a_from_b * b_from_c = a_from_c`.
    #[inline]
    pub fn mul(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// Maps a point in b to a.
    #[inline]
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// Maps a direction in b to a.
    #[inline]
    pub fn transform_vector(&self, v: DVec3) -> DVec3 {
        self.rotation * v
    }

    /// `b_from_a`.
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// As a glam affine transform (for renderers and exporters).
    pub fn to_affine(&self) -> glam::DAffine3 {
        glam::DAffine3::from_mat3_translation(self.rotation, self.translation)
    }
}

/// URDF roll-pitch-yaw: `Rz(yaw) * Ry(pitch) * Rx(roll)`.
pub fn rotation_from_rpy(rpy: [f64; 3]) -> DMat3 {
    DMat3::from_rotation_z(rpy[2]) * DMat3::from_rotation_y(rpy[1]) * DMat3::from_rotation_x(rpy[0])
}

/// Rotation by `angle` radians about the unit `axis` (Rodrigues' formula).
#[inline]
pub fn rotation_about_axis(axis: DVec3, angle: f64) -> DMat3 {
    let (s, c) = angle.sin_cos();
    rotation_about_axis_sc(axis, s, c)
}

/// Rotation about the unit `axis` given the angle's sine and cosine.
#[inline]
pub fn rotation_about_axis_sc(axis: DVec3, s: f64, c: f64) -> DMat3 {
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    DMat3::from_cols(
        DVec3::new(t * x * x + c, t * x * y + s * z, t * x * z - s * y),
        DVec3::new(t * x * y - s * z, t * y * y + c, t * y * z + s * x),
        DVec3::new(t * x * z + s * y, t * y * z - s * x, t * z * z + c),
    )
}

/// The matrix `[v]x` with `[v]x w = v x w`.
pub fn skew(v: DVec3) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(0.0, v.z, -v.y),
        DVec3::new(-v.z, 0.0, v.x),
        DVec3::new(v.y, -v.x, 0.0),
    )
}

/// Rigid-body inertia in some frame: mass (kg), centre of mass (m) and rotational inertia about
/// the centre of mass (kg m^2), both expressed in that frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass in the frame, m.
    pub com: DVec3,
    /// Rotational inertia about the centre of mass, frame axes, kg m^2.
    pub inertia_about_com: DMat3,
}

impl RigidInertia {
    /// No mass at all.
    pub const ZERO: Self = Self {
        mass_kg: 0.0,
        com: DVec3::ZERO,
        inertia_about_com: DMat3::ZERO,
    };

    /// A point mass.
    pub fn point(mass_kg: f64, com: DVec3) -> Self {
        Self {
            mass_kg,
            com,
            inertia_about_com: DMat3::ZERO,
        }
    }

    /// Expressed in frame a, given `a_from_b` and this inertia in b.
    pub fn transformed(&self, a_from_b: &Iso) -> Self {
        let r = a_from_b.rotation;
        Self {
            mass_kg: self.mass_kg,
            com: a_from_b.transform_point(self.com),
            inertia_about_com: r * self.inertia_about_com * r.transpose(),
        }
    }

    /// Rotational inertia about the frame origin (parallel-axis theorem).
    pub fn inertia_about_origin(&self) -> DMat3 {
        self.inertia_about_com + parallel_axis(self.mass_kg, self.com)
    }

    /// Two bodies rigidly joined, both expressed in the same frame.
    pub fn combined(&self, other: &Self) -> Self {
        let mass = self.mass_kg + other.mass_kg;
        if mass <= 0.0 {
            return Self::ZERO;
        }
        let com = (self.com * self.mass_kg + other.com * other.mass_kg) / mass;
        let inertia = self.inertia_about_com
            + parallel_axis(self.mass_kg, self.com - com)
            + other.inertia_about_com
            + parallel_axis(other.mass_kg, other.com - com);
        Self {
            mass_kg: mass,
            com,
            inertia_about_com: inertia,
        }
    }
}

/// `m (|d|^2 I - d d^T)`: the inertia a point mass m at offset d adds about the origin.
#[inline]
pub fn parallel_axis(mass_kg: f64, d: DVec3) -> DMat3 {
    let dd = d.length_squared();
    DMat3::from_cols(
        DVec3::new(dd - d.x * d.x, -d.x * d.y, -d.x * d.z) * mass_kg,
        DVec3::new(-d.y * d.x, dd - d.y * d.y, -d.y * d.z) * mass_kg,
        DVec3::new(-d.z * d.x, -d.z * d.y, dd - d.z * d.z) * mass_kg,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rodrigues_matches_glam_axis_angle() {
        let axis = DVec3::new(0.3, -0.5, 0.8).normalize();
        for &angle in &[0.0, 0.4, -2.1, 3.0] {
            let ours = rotation_about_axis(axis, angle);
            let glams = DMat3::from_axis_angle(axis, angle);
            assert!((ours - glams).abs().to_cols_array().iter().all(|&e| e < 1e-14));
        }
    }

    #[test]
    fn rpy_is_fixed_axis_xyz() {
        let r = rotation_from_rpy([0.1, 0.2, 0.3]);
        let q = glam::DQuat::from_euler(glam::EulerRot::ZYX, 0.3, 0.2, 0.1);
        assert!(
            (r - DMat3::from_quat(q))
                .abs()
                .to_cols_array()
                .iter()
                .all(|&e| e < 1e-14)
        );
    }

    #[test]
    fn combining_is_the_parallel_axis_sum_about_any_point() {
        let a = RigidInertia {
            mass_kg: 2.0,
            com: DVec3::new(0.1, 0.0, 0.2),
            inertia_about_com: DMat3::from_diagonal(DVec3::new(0.1, 0.2, 0.25)),
        };
        let b = RigidInertia::point(3.0, DVec3::new(-0.3, 0.4, 0.0));
        let c = a.combined(&b);
        let about_origin = a.inertia_about_origin() + b.inertia_about_origin();
        assert!(
            (c.inertia_about_origin() - about_origin)
                .abs()
                .to_cols_array()
                .iter()
                .all(|&e| e < 1e-14)
        );
        assert!((c.mass_kg - 5.0).abs() < 1e-15);
    }

    #[test]
    fn iso_inverse_round_trips() {
        let t = Iso::from_xyz_rpy([0.1, -0.2, 0.3], [0.4, -0.5, 0.6]);
        let p = DVec3::new(1.0, 2.0, -3.0);
        assert!((t.inverse().transform_point(t.transform_point(p)) - p).length() < 1e-14);
        assert!((skew(p) * DVec3::X - p.cross(DVec3::X)).length() < 1e-15);
    }
}
