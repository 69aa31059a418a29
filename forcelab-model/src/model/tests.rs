//! The model builder: locked joints against the full arm, payloads, locking errors.

use super::*;
use crate::dynamics::test_support::{assert_close, puma, random_states};
use crate::dynamics::{DynamicsWorkspace, crba, forward_kinematics, gravity_torque, link_pose, rnea};
use crate::puma560;

fn locked_puma(wrist: [f64; 3]) -> RobotModel {
    let desc = crate::urdf::load_urdf_file(&puma560::urdf_path()).unwrap();
    let locked = vec![
        ("joint4".to_string(), wrist[0]),
        ("joint5".to_string(), wrist[1]),
        ("joint6".to_string(), wrist[2]),
    ];
    RobotModel::from_description(
        &desc,
        &ModelOptions {
            locked_joints: locked,
            ..ModelOptions::default()
        },
    )
    .unwrap()
}

/// Locking the wrist and lumping links 4-6 into link 3 reproduces the full arm's dynamics
/// for the first three joints (full arm with the wrist held still at the same angles).
#[test]
fn locked_wrist_model_equals_the_full_arm_with_a_still_wrist() {
    let full = puma(true);
    let mut wf = DynamicsWorkspace::new(&full);
    for s in random_states(&full, 100, 41) {
        let wrist = [s.q[3], s.q[4], s.q[5]];
        let three = locked_puma(wrist);
        assert_eq!(three.dof(), 3);
        let mut w3 = DynamicsWorkspace::new(&three);
        let mut qf = s.q;
        let mut qdf = s.qd;
        let mut qddf = s.qdd;
        for i in 3..6 {
            qdf[i] = 0.0;
            qddf[i] = 0.0;
        }
        qf[3..6].copy_from_slice(&wrist);
        let tf = rnea(&full, &mut wf, &qf, &qdf, &qddf, &[]);
        let t3 = rnea(&three, &mut w3, &s.q[..3], &s.qd[..3], &s.qdd[..3], &[]);
        let mf = crba(&full, &mut wf, &qf);
        let m3 = crba(&three, &mut w3, &s.q[..3]);
        for i in 0..3 {
            assert_close(t3[i], tf[i], 1e-11, "tau");
            for j in 0..3 {
                assert_close(m3.get(i, j), mf.get(i, j), 1e-12, "M");
            }
        }
        // The flange rides on body 2 now, at the same place.
        forward_kinematics(&full, &mut wf, &qf);
        forward_kinematics(&three, &mut w3, &s.q[..3]);
        let ff = link_pose(
            &full,
            &wf,
            full.links.iter().position(|l| l.name == "tool_flange").unwrap(),
        );
        let f3 = link_pose(
            &three,
            &w3,
            three.links.iter().position(|l| l.name == "tool_flange").unwrap(),
        );
        assert!((ff.translation - f3.translation).length() < 1e-12);
        assert_eq!(three.link("tool_flange").unwrap().body, Some(2));
    }
}

/// A point payload adds exactly m * (J_p^T g) to the gravity torque: an independent check
/// through the point's Jacobian.
#[test]
fn payload_adds_its_weight_through_the_jacobian() {
    let three = locked_puma([0.0, 0.0, 0.0]);
    let point = DVec3::new(0.02, 0.3, 0.15);
    let heavy = three.with_payload("link3", &RigidInertia::point(10.0, point)).unwrap();
    let mut ws = DynamicsWorkspace::new(&three);
    for s in random_states(&three, 50, 43) {
        let g0 = gravity_torque(&three, &mut ws, &s.q[..3]);
        let g1 = gravity_torque(&heavy, &mut ws, &s.q[..3]);
        forward_kinematics(&three, &mut ws, &s.q[..3]);
        let j = crate::dynamics::frame_jacobian(&three, &ws, 2, point);
        for i in 0..3 {
            assert_close(
                g1[i] - g0[i],
                -j.linear[i].dot(three.gravity_world * 10.0),
                1e-12,
                "payload",
            );
        }
    }
    assert!(
        three
            .with_payload("base_link", &RigidInertia::point(1.0, DVec3::ZERO))
            .is_err()
    );
    assert!(
        three
            .with_payload("nope", &RigidInertia::point(1.0, DVec3::ZERO))
            .unwrap_err()
            .to_string()
            .contains("no link 'nope'")
    );
}

#[test]
fn locking_errors_name_the_joint() {
    let desc = crate::urdf::load_urdf_file(&puma560::urdf_path()).unwrap();
    let bad = |name: &str, angle: f64| {
        let o = ModelOptions {
            locked_joints: vec![(name.to_string(), angle)],
            ..ModelOptions::default()
        };
        RobotModel::from_description(&desc, &o).unwrap_err().to_string()
    };
    assert!(bad("joint9", 0.0).contains("cannot lock joint 'joint9': no joint of that name"));
    assert!(bad("flange", 0.0).contains("already fixed"));
    assert!(bad("joint5", 3.0).contains("outside its limits"));
}
