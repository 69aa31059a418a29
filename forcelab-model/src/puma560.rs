//! PUMA 560 facts used by tests, the CLI and the scenarios: the standard-DH table the URDF was
//! generated from (scripts/gen_puma560_urdf.py), named poses, and the published toolbox
//! reference values (docs/paper-notes.md section 4). The URDF itself is embedded too, so
//! the binary needs no asset directory for the default robot.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::path::PathBuf;

/// One row of a standard-DH table.
#[derive(Clone, Copy, Debug)]
pub struct DhRow {
    /// Offset along the previous z, m.
    pub d_m: f64,
    /// Length along the new x, m.
    pub a_m: f64,
    /// Twist about the new x, rad.
    pub alpha_rad: f64,
}

/// Height of joint 1 above the floor (the base frame), m.
pub const PEDESTAL_M: f64 = 0.6718;

/// The PUMA 560 standard-DH kinematics (Corke's Robotics Toolbox).
pub const DH: [DhRow; 6] = [
    DhRow {
        d_m: 0.0,
        a_m: 0.0,
        alpha_rad: FRAC_PI_2,
    },
    DhRow {
        d_m: 0.0,
        a_m: 0.4318,
        alpha_rad: 0.0,
    },
    DhRow {
        d_m: 0.15005,
        a_m: 0.0203,
        alpha_rad: -FRAC_PI_2,
    },
    DhRow {
        d_m: 0.4318,
        a_m: 0.0,
        alpha_rad: FRAC_PI_2,
    },
    DhRow {
        d_m: 0.0,
        a_m: 0.0,
        alpha_rad: -FRAC_PI_2,
    },
    DhRow {
        d_m: 0.0,
        a_m: 0.0,
        alpha_rad: 0.0,
    },
];

/// Named pose qz (all zero).
pub const QZ: [f64; 6] = [0.0; 6];
/// Named pose qr (ready).
pub const QR: [f64; 6] = [0.0, FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0, 0.0];
/// Named pose qs (stretch).
pub const QS: [f64; 6] = [0.0, 0.0, -FRAC_PI_2, 0.0, 0.0, 0.0];
/// Named pose qn (nominal).
pub const QN: [f64; 6] = [0.0, FRAC_PI_4, PI, 0.0, FRAC_PI_4, 0.0];

/// Toolbox gravity torque at qn (g = 9.81), N m, to 4 decimals.
pub const GRAVITY_AT_QN: [f64; 6] = [0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0];
/// Toolbox inertia-matrix diagonal at qn, rotor inertia included, kg m^2, to 4 decimals.
pub const MASS_DIAGONAL_AT_QN: [f64; 6] = [3.6594, 4.4137, 0.9378, 0.1925, 0.1713, 0.1941];
/// Toolbox off-diagonal inertia entries at qn as (row, col, value), 1-based, to 4 decimals.
pub const MASS_OFF_DIAGONAL_AT_QN: [(usize, usize, f64); 6] = [
    (1, 2, -0.4044),
    (1, 3, 0.1006),
    (2, 3, 0.3509),
    (1, 4, -0.0025),
    (2, 5, 0.0024),
    (3, 5, 0.0015),
];
/// Link-side rotor inertia G^2 Jm, kg m^2, to 5 decimals.
pub const ROTOR_INERTIA: [f64; 6] = [0.78403, 2.32481, 0.57687, 0.19079, 0.17071, 0.19406];

/// The shipped URDF's text.
pub const URDF_TEXT: &str = include_str!("../../assets/puma560.urdf");

/// Where the shipped URDF lives in the source tree.
pub fn urdf_path() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/puma560.urdf"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::puma;
    use crate::dynamics::{DynamicsWorkspace, crba, gravity_torque};

    /// The toolbox's published values, to their printed precision (half a unit in the last place).
    #[test]
    fn matches_toolbox_gravity_and_inertia_at_qn() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let g = gravity_torque(&model, &mut ws, &QN);
        for i in 0..6 {
            assert!(
                (g[i] - GRAVITY_AT_QN[i]).abs() <= 0.5e-4 + 1e-12,
                "gravity[{i}] = {} vs {}",
                g[i],
                GRAVITY_AT_QN[i]
            );
        }
        let m = crba(&model, &mut ws, &QN);
        for i in 0..6 {
            let v = m.get(i, i);
            assert!(
                (v - MASS_DIAGONAL_AT_QN[i]).abs() <= 0.5e-4 + 1e-12,
                "M[{i}][{i}] = {v} vs {}",
                MASS_DIAGONAL_AT_QN[i]
            );
        }
        for (r, c, expect) in MASS_OFF_DIAGONAL_AT_QN {
            let v = m.get(r - 1, c - 1);
            assert!((v - expect).abs() <= 0.5e-4 + 1e-12, "M[{r}][{c}] = {v} vs {expect}");
        }
        for i in 0..6 {
            assert!(
                (model.rotor_inertia_data[i] - ROTOR_INERTIA[i]).abs() <= 0.5e-5 + 1e-12,
                "rotor {i}"
            );
        }
    }

    #[test]
    fn embedded_text_is_the_asset_file() {
        assert_eq!(std::fs::read_to_string(urdf_path()).unwrap(), URDF_TEXT);
    }
}
