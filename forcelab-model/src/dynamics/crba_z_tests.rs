//! Tests of the axis-aligned chain CRBA against the general one (`crba_z.rs`).

use super::*;
use crate::dynamics::crba::crba_general;
use crate::dynamics::test_support::{puma, random_states};
use glam::DVec3;

use crate::model::z_chain::{PERMS, ZChain, max_abs};
use crate::model::{ModelOptions, TreeJoint};
use crate::rng::SplitMix64;
use crate::spatial::{Iso, RigidInertia};

#[test]
fn the_table_holds_the_24_rotations_once_each() {
    for (k, p) in PERMS.iter().enumerate() {
        let m = p.matrix();
        assert!((m.determinant() - 1.0).abs() < 1e-15, "{k}");
        assert!(max_abs(&(m * m.transpose() - glam::DMat3::IDENTITY)) < 1e-15);
        for (l, o) in PERMS.iter().enumerate().skip(k + 1) {
            assert!(p != o, "{k} and {l} repeat");
        }
    }
    assert_eq!(PERMS[0].matrix(), glam::DMat3::IDENTITY);
}

/// The z-frame pass against the general pass (transforms, full rotations) on the PUMA: 6
/// joints and 3 (wrist locked), rotor inertia on and off.
#[test]
fn the_puma_takes_the_z_chain_and_agrees_with_the_general_crba() {
    for rotor in [false, true] {
        let full = puma(rotor);
        assert!(full.z_chain.is_some(), "the PUMA's URDF is a z-axis chain");
        let desc = crate::urdf::load_urdf_file(&crate::puma560::urdf_path()).unwrap();
        let three = RobotModel::from_description(
            &desc,
            &ModelOptions {
                rotor_inertia: rotor,
                locked_joints: (4..=6).map(|j| (format!("joint{j}"), 0.3 * j as f64)).collect(),
                ..ModelOptions::default()
            },
        )
        .unwrap();
        assert!(three.z_chain.is_some());
        for model in [full, three] {
            let n = model.dof();
            let mut ws = DynamicsWorkspace::new(&model);
            let mut wg = DynamicsWorkspace::new(&model);
            for s in random_states(&model, 200, 31) {
                let fast = crate::dynamics::crba(&model, &mut ws, &s.q[..n]).clone();
                let general = crba_general(&model, &mut wg, &s.q[..n]).clone();
                assert_same(&fast, &general, n);
            }
        }
    }
}

/// A payload changes a body: `with_payload` derives the chain's inertias again.
#[test]
fn a_payload_reaches_the_z_chain_pass() {
    let model = puma(true);
    let tool = RigidInertia {
        mass_kg: 1.0,
        com: DVec3::new(0.01, -0.02, 0.05),
        inertia_about_com: glam::DMat3::from_diagonal(DVec3::new(2e-3, 3e-3, 1e-3)),
    };
    let loaded = model.with_payload("tool_flange", &tool).unwrap();
    assert!(loaded.z_chain.is_some() && loaded.z_chain != model.z_chain);
    let (mut ws, mut wg) = (DynamicsWorkspace::new(&loaded), DynamicsWorkspace::new(&loaded));
    for s in random_states(&loaded, 50, 3) {
        let fast = crate::dynamics::crba(&loaded, &mut ws, &s.q).clone();
        let general = crba_general(&loaded, &mut wg, &s.q).clone();
        assert_same(&fast, &general, 6);
        let unloaded = crate::dynamics::crba(&model, &mut ws, &s.q).clone();
        assert!((fast.get(0, 0) - unloaded.get(0, 0)).abs() > 1e-3);
    }
}

fn assert_same(a: &crate::linalg::JointMatrix, b: &crate::linalg::JointMatrix, n: usize) {
    let scale = (0..n).map(|i| b.get(i, i).abs()).fold(0.0, f64::max);
    for r in 0..n {
        for c in 0..n {
            assert!(
                (a.get(r, c) - b.get(r, c)).abs() <= 1e-13 * scale,
                "M[{r}][{c}]: z chain {} general {}",
                a.get(r, c),
                b.get(r, c)
            );
        }
    }
}

/// Random chains: every axis a coordinate axis (either sign), every placement one of the 24
/// rotations (with rounding noise as an `rpy` leaves), random offsets and inertias.
fn random_chain(rng: &mut SplitMix64, n: usize, oblique: bool) -> RobotModel {
    let mut model = puma(false);
    let mut tree = Vec::new();
    let mut bodies = Vec::new();
    let mut u = || 2.0 * rng.next_f64() - 1.0;
    for b in 0..n {
        let axis_k = ((u() + 1.0) * 1.5) as usize % 3;
        let mut axis = DVec3::ZERO;
        axis[axis_k] = if u() < 0.0 { -1.0 } else { 1.0 };
        let perm = ((u() + 1.0) * 12.0) as usize % 24;
        let noise = glam::DMat3::from_cols_array(&[6e-17, 0.0, -3e-17, 0.0, 0.0, 6e-17, 0.0, 1e-17, 0.0]);
        let mut rotation = PERMS[perm].matrix() + noise;
        if oblique && b == n / 2 {
            rotation = glam::DMat3::from_rotation_x(0.3) * rotation;
        }
        let origin = DVec3::new(u(), u(), u()) * 0.4;
        tree.push(TreeJoint::new(
            format!("j{b}"),
            b.checked_sub(1),
            Iso::new(rotation, origin),
            axis,
            false,
            b,
        ));
        let a = glam::DMat3::from_cols(
            DVec3::new(u(), u(), u()),
            DVec3::new(u(), u(), u()),
            DVec3::new(u(), u(), u()),
        );
        bodies.push(RigidInertia {
            mass_kg: 1.0 + 4.0 * (u() + 1.0),
            com: DVec3::new(u(), u(), u()) * 0.2,
            inertia_about_com: a * a.transpose() * 0.1 + glam::DMat3::IDENTITY * 0.01,
        });
    }
    model.tree = tree;
    model.bodies = bodies;
    model.joints.truncate(n.min(model.joints.len()));
    while model.joints.len() < n {
        let mut j = model.joints[0].clone();
        j.name = format!("extra{}", model.joints.len());
        model.joints.push(j);
    }
    model.armature = [0.0; crate::linalg::MAX_DOF];
    for b in 0..n {
        model.joints[b].body = b;
        model.armature[b] = 0.1 * b as f64;
    }
    model.z_chain = ZChain::of(&model);
    model
}

#[test]
fn chains_with_any_coordinate_axes_and_placements_agree_with_the_general_crba() {
    let mut rng = SplitMix64::new(5);
    for trial in 0..60 {
        let n = [1, 2, 3, 5, 6, 7, 9, 12][trial % 8];
        let model = random_chain(&mut rng, n, false);
        assert!(model.z_chain.is_some(), "trial {trial}");
        let mut ws = DynamicsWorkspace::new(&model);
        let mut wg = DynamicsWorkspace::new(&model);
        for _ in 0..20 {
            let q: Vec<f64> = (0..n).map(|_| 6.0 * rng.next_f64() - 3.0).collect();
            let fast = crate::dynamics::crba(&model, &mut ws, &q).clone();
            let general = crba_general(&model, &mut wg, &q).clone();
            assert_same(&fast, &general, n);
        }
    }
}

#[test]
#[allow(clippy::approx_constant)] // 1.5708: the hand-rounded rpy this test is about
fn an_oblique_placement_or_a_rounded_rpy_takes_the_general_pass() {
    let mut rng = SplitMix64::new(9);
    assert!(random_chain(&mut rng, 6, true).z_chain.is_none());
    let mut model = puma(false);
    let r = crate::spatial::Iso::from_xyz_rpy([0.0; 3], [1.5708, 0.0, 0.0]);
    let t = &model.tree[1];
    model.tree[1] = TreeJoint::new(t.name.clone(), t.parent, r, t.axis, false, 1);
    assert!(ZChain::of(&model).is_none());
}
