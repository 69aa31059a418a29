//! The robot descriptions shipped inside the binary, named `builtin:NAME` in a scenario's
//! `robot.urdf`: the paper's PUMA 560 (`assets/puma560.urdf`, from `scripts/gen_puma560_urdf.py`)
//! and a UR5e from its published DH table, masses and centres of mass (`assets/ur5e.urdf`, from
//! `scripts/gen_ur5e_urdf.py`, which cites each number).

/// The UR5e's URDF text.
pub const UR5E_URDF_TEXT: &str = include_str!("../../assets/ur5e.urdf");

/// The URDF text of `builtin:NAME`, if NAME is shipped.
pub fn builtin_urdf(uri: &str) -> Option<&'static str> {
    match uri.strip_prefix("builtin:")? {
        "puma560" => Some(crate::puma560::URDF_TEXT),
        "ur5e" => Some(UR5E_URDF_TEXT),
        _ => None,
    }
}

/// The names `builtin_urdf` knows.
pub const BUILTIN_ROBOTS: [&str; 2] = ["builtin:puma560", "builtin:ur5e"];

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
}
