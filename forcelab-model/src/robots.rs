//! The robot descriptions shipped inside the binary, named `builtin:NAME` in a scenario's
//! `robot.urdf`: the paper's PUMA 560 (`assets/puma560.urdf`, from `scripts/gen_puma560_urdf.py`)
//! a UR5e from its published DH table, masses and centres of mass (`assets/ur5e.urdf`, from
//! `scripts/gen_ur5e_urdf.py`) and a Franka Emika Panda arm from Franka's published kinematics
//! and the dynamics identified by Gaz et al. (`assets/panda.urdf`, from
//! `scripts/gen_panda_urdf.py`); the scripts cite each number.

/// The UR5e's URDF text.
pub const UR5E_URDF_TEXT: &str = include_str!("../../assets/ur5e.urdf");

/// The Panda's URDF text.
pub const PANDA_URDF_TEXT: &str = include_str!("../../assets/panda.urdf");

/// The URDF text of `builtin:NAME`, if NAME is shipped.
pub fn builtin_urdf(uri: &str) -> Option<&'static str> {
    match uri.strip_prefix("builtin:")? {
        "puma560" => Some(crate::puma560::URDF_TEXT),
        "ur5e" => Some(UR5E_URDF_TEXT),
        "panda" => Some(PANDA_URDF_TEXT),
        _ => None,
    }
}

/// The names `builtin_urdf` knows.
pub const BUILTIN_ROBOTS: [&str; 3] = ["builtin:puma560", "builtin:ur5e", "builtin:panda"];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{DynamicsWorkspace, forward_kinematics};
    use crate::spatial::Iso;
    use glam::{DMat3, DVec3};
    use std::f64::consts::FRAC_PI_2;

    fn shipped(text: &str) -> crate::RobotModel {
        let desc = crate::urdf::load_urdf_str(text, "shipped.urdf").unwrap();
        crate::RobotModel::from_description(&desc, &crate::ModelOptions::default()).unwrap()
    }

    fn rot_x(alpha: f64) -> Iso {
        Iso::new(DMat3::from_rotation_x(alpha), DVec3::ZERO)
    }

    fn rot_z(q: f64) -> Iso {
        Iso::new(DMat3::from_rotation_z(q), DVec3::ZERO)
    }

    fn shift(x: f64, z: f64) -> Iso {
        Iso::new(DMat3::IDENTITY, DVec3::new(x, 0.0, z))
    }

    /// The URDF link `flange` against `table(q)`, a product straight from a published table (an
    /// independent route to the same frame), at 100 random joint angles within the limits (and
    /// within +-3 rad), to 1e-12.
    fn flange_matches(model: &crate::RobotModel, flange: &str, table: impl Fn(&[f64]) -> Iso) {
        let flange = model.links.iter().position(|l| l.name == flange).unwrap();
        let mut ws = DynamicsWorkspace::new(model);
        let mut rng = crate::rng::SplitMix64::new(5);
        for _ in 0..100 {
            let q: Vec<f64> = model
                .joints
                .iter()
                .map(|j| {
                    let (lo, hi) = (j.lower.max(-3.0), j.upper.min(3.0));
                    lo + (hi - lo) * rng.next_f64()
                })
                .collect();
            let t = table(&q);
            forward_kinematics(model, &mut ws, &q);
            let tool = crate::dynamics::link_pose(model, &ws, flange);
            assert!((tool.translation - t.translation).length() < 1e-12);
            assert!(
                (tool.rotation - t.rotation)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .all(|e| *e < 1e-12)
            );
        }
    }

    /// The UR5e URDF against the standard-DH product of the published table; its mass is the
    /// sum of the published masses.
    #[test]
    fn ur5e_urdf_matches_its_dh_table() {
        let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
        let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
        let alpha = [FRAC_PI_2, 0.0, 0.0, FRAC_PI_2, -FRAC_PI_2, 0.0];
        let model = shipped(UR5E_URDF_TEXT);
        assert_eq!(model.dof(), 6);
        assert!((model.moving_mass_kg() - (3.761 + 8.058 + 2.846 + 1.37 + 1.3 + 0.365)).abs() < 1e-12);
        flange_matches(&model, "tool0", |q| {
            (0..6).fold(Iso::IDENTITY, |t, i| {
                t.mul(&rot_z(q[i])).mul(&shift(a[i], d[i]).mul(&rot_x(alpha[i])))
            })
        });
        assert!(builtin_urdf("builtin:nope").is_none());
    }

    /// The Panda URDF against Craig's (modified) DH product of Franka's table and the 0.107 m
    /// flange; its mass is the sum of the identified masses.
    #[test]
    fn panda_urdf_matches_its_modified_dh_table() {
        let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
        let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
        let alpha = [0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2];
        let model = shipped(PANDA_URDF_TEXT);
        assert_eq!(model.dof(), 7);
        let mass: f64 = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
            .iter()
            .sum();
        assert!((model.moving_mass_kg() - mass).abs() < 1e-12);
        flange_matches(&model, "panda_flange", |q| {
            (0..7)
                .fold(Iso::IDENTITY, |t, i| {
                    t.mul(&rot_x(alpha[i])).mul(&shift(a[i], d[i])).mul(&rot_z(q[i]))
                })
                .mul(&shift(0.0, 0.107))
        });
    }
}
