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
    use crate::dynamics::{Workspace, forward_kinematics};
    use glam::{DMat3, DVec3};

    /// The UR5e URDF against a standard-DH product straight from the published table (an
    /// independent route to the same frames): the flange at random joint angles, to 1e-12.
    #[test]
    fn ur5e_urdf_matches_its_dh_table() {
        let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
        let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
        let alpha = [
            std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            0.0,
        ];
        let desc = crate::urdf::load_urdf_str(UR5E_URDF_TEXT, "ur5e.urdf").unwrap();
        let model = crate::Model::from_description(&desc, &crate::ModelOptions::default()).unwrap();
        assert_eq!(model.dof(), 6);
        assert!((model.moving_mass_kg() - (3.761 + 8.058 + 2.846 + 1.37 + 1.3 + 0.365)).abs() < 1e-12);
        let flange = model.links.iter().position(|l| l.name == "tool0").unwrap();
        let mut ws = Workspace::new(&model);
        let mut rng = crate::rng::SplitMix64::new(5);
        for _ in 0..100 {
            let q: Vec<f64> = (0..6).map(|_| 6.0 * rng.next_f64() - 3.0).collect();
            let mut t = crate::spatial::Iso::IDENTITY;
            for i in 0..6 {
                let rz = crate::spatial::Iso::new(DMat3::from_rotation_z(q[i]), DVec3::ZERO);
                let c = crate::spatial::Iso::new(DMat3::from_rotation_x(alpha[i]), DVec3::new(a[i], 0.0, d[i]));
                t = t.mul(&rz).mul(&c);
            }
            forward_kinematics(&model, &mut ws, &q);
            let tool = crate::dynamics::link_pose(&model, &ws, flange);
            assert!((tool.translation - t.translation).length() < 1e-12);
            assert!(
                (tool.rotation - t.rotation)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .all(|e| *e < 1e-12)
            );
        }
        assert!(builtin_urdf("builtin:nope").is_none());
    }

    /// The Panda URDF against Craig's (modified) DH product straight from Franka's table, the
    /// flange at random joint angles to 1e-12; its mass is the sum of the identified masses.
    #[test]
    fn panda_urdf_matches_its_modified_dh_table() {
        use std::f64::consts::FRAC_PI_2;
        let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
        let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
        let alpha = [0.0, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2, -FRAC_PI_2, FRAC_PI_2, FRAC_PI_2];
        let desc = crate::urdf::load_urdf_str(PANDA_URDF_TEXT, "panda.urdf").unwrap();
        let model = crate::Model::from_description(&desc, &crate::ModelOptions::default()).unwrap();
        assert_eq!(model.dof(), 7);
        let mass: f64 = [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
            .iter()
            .sum();
        assert!((model.moving_mass_kg() - mass).abs() < 1e-12);
        let flange = model.links.iter().position(|l| l.name == "panda_flange").unwrap();
        let mut ws = Workspace::new(&model);
        let mut rng = crate::rng::SplitMix64::new(6);
        for _ in 0..100 {
            let q: Vec<f64> = model
                .joints
                .iter()
                .map(|j| j.lower + (j.upper - j.lower) * rng.next_f64())
                .collect();
            let mut t = crate::spatial::Iso::IDENTITY;
            for i in 0..7 {
                let rx = crate::spatial::Iso::new(DMat3::from_rotation_x(alpha[i]), DVec3::ZERO);
                let tx = crate::spatial::Iso::new(DMat3::IDENTITY, DVec3::new(a[i], 0.0, d[i]));
                let rz = crate::spatial::Iso::new(DMat3::from_rotation_z(q[i]), DVec3::ZERO);
                t = t.mul(&rx).mul(&tx).mul(&rz);
            }
            t = t.mul(&crate::spatial::Iso::new(DMat3::IDENTITY, DVec3::new(0.0, 0.0, 0.107)));
            forward_kinematics(&model, &mut ws, &q);
            let tool = crate::dynamics::link_pose(&model, &ws, flange);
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
}
