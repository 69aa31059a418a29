//! Joint friction: Coulomb (a ramped sign, separate levels per direction) plus viscous, with an
//! optional Stribeck rise at low speed, and its local slope for the stability analysis (see the
//! plant module's docs for the model and its limits).

use crate::description::Drive;

/// Sign of `v` ramped linearly over |v| < `smoothing` (exact sign beyond; 0 at 0).
#[inline]
pub fn smooth_sign(v: f64, smoothing: f64) -> f64 {
    if smoothing > 0.0 {
        (v / smoothing).clamp(-1.0, 1.0)
    } else {
        v.signum() * f64::from(u8::from(v != 0.0))
    }
}

/// The Stribeck rise of the Coulomb level at low speed: `Fc (1 + (ratio - 1) exp(-(qd / v_s)^2))`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Stribeck {
    /// Breakaway over Coulomb level (>= 1; 1: no Stribeck term).
    pub static_ratio: f64,
    /// The speed over which the rise falls off, rad/s (> 0).
    pub velocity_rad_per_s: f64,
}

impl Default for Stribeck {
    fn default() -> Self {
        Self {
            static_ratio: 1.0,
            velocity_rad_per_s: 0.1,
        }
    }
}

impl Stribeck {
    /// The factor on the Coulomb level at speed `qd`, and its derivative with respect to |qd|.
    #[inline]
    fn gain_and_slope(&self, qd: f64) -> (f64, f64) {
        let x = qd / self.velocity_rad_per_s;
        let e = (-x * x).exp();
        let rise = self.static_ratio - 1.0;
        (
            1.0 + rise * e,
            -rise * e * 2.0 * qd.abs() / (self.velocity_rad_per_s * self.velocity_rad_per_s),
        )
    }
}

/// Link-side friction of one joint.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct JointFriction {
    /// Coulomb torque magnitude while qd > 0, N m (>= 0).
    pub coulomb_pos_n_m: f64,
    /// Coulomb torque magnitude while qd < 0, N m (>= 0).
    pub coulomb_neg_n_m: f64,
    /// Viscous coefficient, N m s/rad (>= 0).
    pub viscous_n_m_s_per_rad: f64,
}

impl JointFriction {
    /// Symmetric friction `coulomb * sgn(qd) + viscous * qd` (the paper's 5.0 and 8.0).
    pub fn symmetric(coulomb_n_m: f64, viscous_n_m_s_per_rad: f64) -> Self {
        Self {
            coulomb_pos_n_m: coulomb_n_m,
            coulomb_neg_n_m: coulomb_n_m,
            viscous_n_m_s_per_rad,
        }
    }

    /// The link-side equivalent of a drive's motor friction. Motor velocity is `G qd`; the
    /// motor-side friction `B w + Tc(sign w)` appears at the link multiplied by G, so the
    /// viscous term is `G^2 B` and the Coulomb level for qd > 0 is `|G| Tc+` when G > 0 and
    /// `|G| |Tc-|` when G < 0 (the motor then turns backwards).
    pub fn from_drive(d: &Drive) -> Self {
        let g = d.gear_ratio;
        let (pos, neg) = if g > 0.0 {
            (d.motor_coulomb_pos_n_m, -d.motor_coulomb_neg_n_m)
        } else {
            (-d.motor_coulomb_neg_n_m, d.motor_coulomb_pos_n_m)
        };
        Self {
            coulomb_pos_n_m: g.abs() * pos,
            coulomb_neg_n_m: g.abs() * neg,
            viscous_n_m_s_per_rad: g * g * d.motor_viscous_n_m_s_per_rad,
        }
    }

    /// Sum of two friction sources.
    pub fn plus(&self, other: &Self) -> Self {
        Self {
            coulomb_pos_n_m: self.coulomb_pos_n_m + other.coulomb_pos_n_m,
            coulomb_neg_n_m: self.coulomb_neg_n_m + other.coulomb_neg_n_m,
            viscous_n_m_s_per_rad: self.viscous_n_m_s_per_rad + other.viscous_n_m_s_per_rad,
        }
    }

    /// Whether the Coulomb level differs by direction (by more than a part in 1000): the PUMA's
    /// motors do (the toolbox's Tc+ and Tc-). Inside the ramp the friction's slope then differs
    /// by direction too, so a standing joint's small-signal response depends on which way it
    /// creeps (docs/integral-gain.md measures what that does to the stability bound).
    pub fn is_direction_dependent(&self) -> bool {
        (self.coulomb_pos_n_m - self.coulomb_neg_n_m).abs() > 1e-3 * self.coulomb_pos_n_m.max(self.coulomb_neg_n_m)
    }

    /// Friction torque on the joint at velocity `qd` (opposes the motion).
    #[inline]
    pub fn torque(&self, qd: f64, smoothing_rad_per_s: f64) -> f64 {
        let s = smooth_sign(qd, smoothing_rad_per_s);
        let coulomb = if s >= 0.0 {
            self.coulomb_pos_n_m * s
        } else {
            self.coulomb_neg_n_m * s
        };
        -(self.viscous_n_m_s_per_rad * qd + coulomb)
    }

    /// [`Self::torque`] with a Stribeck rise of the Coulomb level (bit-identical to it when
    /// `stribeck.static_ratio` is 1).
    #[inline]
    pub fn torque_with(&self, qd: f64, smoothing_rad_per_s: f64, stribeck: &Stribeck) -> f64 {
        if stribeck.static_ratio == 1.0 {
            return self.torque(qd, smoothing_rad_per_s);
        }
        let s = smooth_sign(qd, smoothing_rad_per_s);
        let level = if s >= 0.0 {
            self.coulomb_pos_n_m
        } else {
            self.coulomb_neg_n_m
        };
        let (gain, _) = stribeck.gain_and_slope(qd);
        -(self.viscous_n_m_s_per_rad * qd + level * gain * s)
    }

    /// The friction's local damping `d|torque|/d qd` at `qd`, N m s/rad, with the larger of
    /// the two Coulomb levels: inside the ramp its slope (times the Stribeck gain), outside
    /// the Stribeck term's falling slope (negative damping), plus the viscous part.
    pub fn slope_n_m_s_per_rad(&self, qd: f64, smoothing_rad_per_s: f64, stribeck: &Stribeck) -> f64 {
        let level = self.coulomb_pos_n_m.max(self.coulomb_neg_n_m);
        let (gain, dgain) = stribeck.gain_and_slope(qd);
        let ramp = smooth_sign(qd, smoothing_rad_per_s).abs();
        let inside = if qd.abs() < smoothing_rad_per_s {
            level * gain / smoothing_rad_per_s
        } else {
            0.0
        };
        self.viscous_n_m_s_per_rad + inside + level * ramp * dgain
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stribeck_term_raises_the_level_at_low_speed_and_is_off_at_ratio_one() {
        let f = JointFriction {
            coulomb_pos_n_m: 5.0,
            coulomb_neg_n_m: 3.0,
            viscous_n_m_s_per_rad: 8.0,
        };
        let off = Stribeck::default();
        let on = Stribeck {
            static_ratio: 1.5,
            velocity_rad_per_s: 0.05,
        };
        for qd in [-2.0, -0.3, -0.004, 0.0, 1e-5, 0.004, 0.02, 0.3, 2.0] {
            assert_eq!(f.torque_with(qd, 0.01, &off).to_bits(), f.torque(qd, 0.01).to_bits());
            // Never less friction than without the term, and always against the motion.
            let t = f.torque_with(qd, 0.01, &on);
            assert!(t * qd <= 0.0 && t.abs() >= f.torque(qd, 0.01).abs(), "{qd}: {t}");
        }
        // Just past the ramp the level is about 1.5 Fc; far past v_s it is back to Fc.
        let near = f.torque_with(0.0101, 0.01, &on) + 8.0 * 0.0101;
        let fc_near = 5.0 * (1.0 + 0.5 * (-(0.0101f64 / 0.05).powi(2)).exp());
        assert!((near + fc_near).abs() < 1e-12 && fc_near > 7.3, "{near}");
        assert!((f.torque_with(-1.0, 0.01, &on) - (8.0 + 3.0)).abs() < 1e-9);
    }

    /// The slope the stability analysis uses is the derivative of the torque the plant applies.
    #[test]
    fn the_friction_slope_is_the_torques_derivative() {
        let f = JointFriction {
            coulomb_pos_n_m: 5.0,
            coulomb_neg_n_m: 5.0,
            viscous_n_m_s_per_rad: 2.0,
        };
        for stribeck in [
            Stribeck::default(),
            Stribeck {
                static_ratio: 2.0,
                velocity_rad_per_s: 0.05,
            },
        ] {
            for qd in [0.0, 0.003, -0.006, 0.02, 0.05, -0.08, 0.3] {
                let h = 1e-7;
                let numeric =
                    -(f.torque_with(qd + h, 0.01, &stribeck) - f.torque_with(qd - h, 0.01, &stribeck)) / (2.0 * h);
                let analytic = f.slope_n_m_s_per_rad(qd, 0.01, &stribeck);
                assert!(
                    (numeric - analytic).abs() < 1e-5 * analytic.abs().max(1.0),
                    "{qd}: {numeric} vs {analytic}"
                );
            }
        }
        // Past the ramp, the falling Stribeck level is negative damping.
        let s = Stribeck {
            static_ratio: 2.0,
            velocity_rad_per_s: 0.05,
        };
        assert!(f.slope_n_m_s_per_rad(0.04, 0.01, &s) < 0.0);
    }

    #[test]
    fn friction_opposes_motion_and_ramps_through_zero() {
        let f = JointFriction {
            coulomb_pos_n_m: 5.0,
            coulomb_neg_n_m: 3.0,
            viscous_n_m_s_per_rad: 8.0,
        };
        assert_eq!(f.torque(0.0, 0.01), 0.0);
        assert!((f.torque(1.0, 0.01) - (-13.0)).abs() < 1e-12);
        assert!((f.torque(-1.0, 0.01) - 11.0).abs() < 1e-12);
        assert!((f.torque(0.005, 0.01) - (-(0.04 + 2.5))).abs() < 1e-12);
        for k in -100..=100 {
            let v = f64::from(k) * 0.013;
            assert!(f.torque(v, 0.01) * v <= 0.0, "friction does work at {v}");
        }
    }

    #[test]
    fn drive_friction_follows_the_motor_direction() {
        // G < 0: positive joint motion turns the motor backwards, so Tc- sets the level.
        let d = Drive {
            motor_inertia_kg_m2: 0.0,
            gear_ratio: -2.0,
            motor_viscous_n_m_s_per_rad: 0.5,
            motor_coulomb_pos_n_m: 0.3,
            motor_coulomb_neg_n_m: -0.4,
        };
        let f = JointFriction::from_drive(&d);
        assert!((f.coulomb_pos_n_m - 0.8).abs() < 1e-15 && (f.coulomb_neg_n_m - 0.6).abs() < 1e-15);
        assert!((f.viscous_n_m_s_per_rad - 2.0).abs() < 1e-15);
    }
}
