//! The algorithms on kinematic trees with every joint type: a torso carrying two arms (revolute,
//! continuous and prismatic joints, inertial frames with arbitrary rpy) and a two-finger
//! gripper whose second finger mimics the first. Each check runs two independent routes, as
//! Pinocchio's unit tests do: RNEA against CRBA + bias, forward dynamics against RNEA, the mass
//! matrix against the sum of the bodies' Jacobian quadratic forms, the Jacobian against finite
//! differences of the kinematics, and the coupled model against the uncoupled one through the
//! coupling matrix G.

use glam::DVec3;

use crate::dynamics::test_support::assert_close;
use crate::dynamics::{
    DynamicsWorkspace, ExternalForce, crba, forward_dynamics, forward_kinematics, frame_jacobian, gravity_torque, rnea,
};
use crate::linalg::{JointArray, MAX_DOF};
use crate::model::{ModelOptions, RobotModel};
use crate::rng::SplitMix64;

fn link(name: &str, rng: &mut SplitMix64) -> String {
    let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    // Principal moments that satisfy the triangle inequality, turned by a random rpy.
    let (a, b) = (r(0.01, 0.05), r(0.01, 0.05));
    let c = r((a - b).abs() + 0.001, a + b - 0.001);
    format!(
        r#"<link name="{name}"><inertial><origin xyz="{} {} {}" rpy="{} {} {}"/><mass value="{}"/>
<inertia ixx="{a}" ixy="0" ixz="0" iyy="{b}" iyz="0" izz="{c}"/></inertial></link>
"#,
        r(-0.1, 0.1),
        r(-0.1, 0.1),
        r(0.0, 0.2),
        r(-3.0, 3.0),
        r(-1.5, 1.5),
        r(-3.0, 3.0),
        r(0.3, 3.0)
    )
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, rng: &mut SplitMix64, extra: &str) -> String {
    let mut r = |lo: f64, hi: f64| lo + (hi - lo) * rng.next_f64();
    let axis = DVec3::new(r(-1.0, 1.0), r(-1.0, 1.0), r(-1.0, 1.0)).normalize();
    let limit = match kind {
        "prismatic" => r#"<limit lower="-0.2" upper="0.3" effort="1" velocity="1"/>"#,
        "revolute" => r#"<limit lower="-2.5" upper="2.5" effort="1" velocity="1"/>"#,
        _ => "",
    };
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>
<origin xyz="{} {} {}" rpy="{} {} {}"/><axis xyz="{} {} {}"/>{limit}{extra}</joint>
"#,
        r(-0.2, 0.2),
        r(-0.2, 0.2),
        r(0.05, 0.3),
        r(-3.0, 3.0),
        r(-1.5, 1.5),
        r(-3.0, 3.0),
        axis.x,
        axis.y,
        axis.z
    )
}

/// The test tree; `mimic` couples finger_b to finger_a (else finger_b is independent).
fn tree_urdf(mimic: bool, seed: u64) -> String {
    let mut rng = SplitMix64::new(seed);
    let mut s = String::from("<robot name=\"tree\">\n<link name=\"world\"/>\n");
    let links = [
        "torso", "l1", "l2", "l3", "l4", "r1", "r2", "r3", "hand", "finger_a", "finger_b",
    ];
    for l in links {
        s += &link(l, &mut rng);
    }
    s += "<link name=\"l_tool\"/>\n";
    let couple = if mimic {
        r#"<mimic joint="finger_a_joint" multiplier="-0.7" offset="0.05"/>"#
    } else {
        ""
    };
    let joints: [(&str, &str, &str, &str, &str); 12] = [
        ("waist", "continuous", "world", "torso", ""),
        ("l_j1", "revolute", "torso", "l1", ""),
        ("l_j2", "prismatic", "l1", "l2", ""),
        ("l_j3", "revolute", "l2", "l3", ""),
        ("l_j4", "continuous", "l3", "l4", ""),
        ("l_tool_mount", "fixed", "l4", "l_tool", ""),
        ("r_j1", "revolute", "torso", "r1", ""),
        ("r_j2", "revolute", "r1", "r2", ""),
        ("r_j3", "prismatic", "r2", "r3", ""),
        ("r_wrist", "fixed", "r3", "hand", ""),
        ("finger_a_joint", "prismatic", "hand", "finger_a", ""),
        ("finger_b_joint", "prismatic", "hand", "finger_b", couple),
    ];
    for (name, kind, parent, child, extra) in joints {
        s += &joint(name, kind, parent, child, &mut rng, extra);
    }
    s + "</robot>\n"
}

fn build(mimic: bool, seed: u64) -> RobotModel {
    let desc = crate::urdf::load_urdf_str(&tree_urdf(mimic, seed), "tree.urdf").unwrap();
    RobotModel::from_description(&desc, &ModelOptions::default()).unwrap()
}

fn random_vec(model: &RobotModel, rng: &mut SplitMix64, scale: f64) -> JointArray {
    let mut v = [0.0; MAX_DOF];
    for (i, j) in model.joints.iter().enumerate() {
        v[i] = if scale == 0.0 {
            // A position within the limits (continuous joints anywhere in +-pi).
            let (lo, hi) = (j.lower.max(-3.1), j.upper.min(3.1));
            lo + (hi - lo) * rng.next_f64()
        } else {
            scale * (2.0 * rng.next_f64() - 1.0)
        };
    }
    v
}

#[test]
fn the_tree_has_the_shape_and_order_of_the_urdf() {
    let m = build(true, 1);
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "waist",
            "l_j1",
            "l_j2",
            "l_j3",
            "l_j4",
            "r_j1",
            "r_j2",
            "r_j3",
            "finger_a_joint"
        ]
    );
    assert_eq!((m.dof(), m.body_count()), (9, 10));
    assert!(!m.is_serial_chain());
    for (b, t) in m.tree.iter().enumerate() {
        assert!(t.parent.is_none_or(|p| p < b), "parent after child at {b}");
    }
    assert_eq!(build(false, 1).dof(), 10);
}

#[test]
fn rnea_equals_crba_times_qdd_plus_bias_on_the_tree() {
    for mimic in [false, true] {
        for seed in 1..=4 {
            let model = build(mimic, seed);
            let n = model.dof();
            let mut ws = DynamicsWorkspace::new(&model);
            let mut rng = SplitMix64::new(seed + 100);
            for _ in 0..50 {
                let q = random_vec(&model, &mut rng, 0.0);
                let qd = random_vec(&model, &mut rng, 2.0);
                let qdd = random_vec(&model, &mut rng, 5.0);
                let tau = rnea(&model, &mut ws, &q, &qd, &qdd, &[]);
                let bias = rnea(&model, &mut ws, &q, &qd, &[0.0; MAX_DOF], &[]);
                let m = crba(&model, &mut ws, &q).clone();
                assert!(m.asymmetry() < 1e-14);
                let mut mq = [0.0; MAX_DOF];
                m.mul_vec(&qdd, &mut mq);
                for i in 0..n {
                    assert_close(tau[i], mq[i] + bias[i], 1e-10, "tau");
                }
                let g = gravity_torque(&model, &mut ws, &q);
                let r0 = rnea(&model, &mut ws, &q, &[0.0; MAX_DOF], &[0.0; MAX_DOF], &[]);
                for i in 0..n {
                    assert_close(g[i], r0[i], 1e-11, "gravity");
                }
            }
        }
    }
}

#[test]
fn forward_dynamics_inverts_rnea_on_the_tree_with_an_external_force() {
    for mimic in [false, true] {
        let model = build(mimic, 7);
        let n = model.dof();
        let mut ws = DynamicsWorkspace::new(&model);
        let mut rng = SplitMix64::new(8);
        let tool = model.link("l_tool").unwrap().body.unwrap();
        for _ in 0..100 {
            let q = random_vec(&model, &mut rng, 0.0);
            let qd = random_vec(&model, &mut rng, 2.0);
            let qdd = random_vec(&model, &mut rng, 5.0);
            let ext = [ExternalForce {
                body: tool,
                point_in_body: DVec3::new(0.01, 0.02, 0.05),
                force_world: DVec3::new(3.0, -20.0, 7.0),
                moment_world: DVec3::new(0.2, 0.1, -0.3),
            }];
            let tau = rnea(&model, &mut ws, &q, &qd, &qdd, &ext);
            let back = forward_dynamics(&model, &mut ws, &q, &qd, &tau, &ext).unwrap();
            for i in 0..n {
                assert_close(back[i], qdd[i], 1e-9, "qdd");
            }
        }
    }
}

/// M = sum over bodies of m J_v^T J_v + J_w^T I J_w, with each body's Jacobian at its COM: a
/// route through the Jacobian code that shares nothing with CRBA but the kinematics.
#[test]
fn crba_equals_the_sum_of_jacobian_quadratic_forms_on_the_tree() {
    for mimic in [false, true] {
        let model = build(mimic, 3);
        let n = model.dof();
        let mut ws = DynamicsWorkspace::new(&model);
        let mut rng = SplitMix64::new(4);
        for _ in 0..30 {
            let q = random_vec(&model, &mut rng, 0.0);
            let m = crba(&model, &mut ws, &q).clone();
            forward_kinematics(&model, &mut ws, &q);
            let mut expect = vec![vec![0.0; n]; n];
            for (k, b) in model.bodies.iter().enumerate() {
                let j = frame_jacobian(&model, &ws, k, b.com);
                let r = ws.world_from_body[k].rotation;
                let iw = r * b.inertia_about_com * r.transpose();
                for a in 0..n {
                    for c in 0..n {
                        expect[a][c] += b.mass_kg * j.linear[a].dot(j.linear[c]) + j.angular[a].dot(iw * j.angular[c]);
                    }
                }
            }
            for a in 0..n {
                expect[a][a] += model.armature[a];
                for c in 0..n {
                    assert_close(m.get(a, c), expect[a][c], 1e-11, "M");
                }
            }
        }
    }
}

/// Column j of the Jacobian is the derivative of the point's position (and the rotation) with
/// respect to q_j: central differences of the forward kinematics, step 1e-6.
#[test]
fn jacobian_matches_finite_differences_of_the_kinematics() {
    let model = build(true, 5);
    let n = model.dof();
    let mut ws = DynamicsWorkspace::new(&model);
    let mut rng = SplitMix64::new(6);
    let point = DVec3::new(0.03, -0.02, 0.07);
    for body in [model.link("l_tool").unwrap().body.unwrap(), model.body_count() - 1] {
        for _ in 0..10 {
            let q = random_vec(&model, &mut rng, 0.0);
            forward_kinematics(&model, &mut ws, &q);
            let jac = frame_jacobian(&model, &ws, body, point);
            let h = 1e-6;
            for j in 0..n {
                let mut qp = q;
                let mut qm = q;
                qp[j] += h;
                qm[j] -= h;
                forward_kinematics(&model, &mut ws, &qp);
                let (pp, rp) = (
                    ws.world_from_body[body].transform_point(point),
                    ws.world_from_body[body].rotation,
                );
                forward_kinematics(&model, &mut ws, &qm);
                let (pm, rm) = (
                    ws.world_from_body[body].transform_point(point),
                    ws.world_from_body[body].rotation,
                );
                let v = (pp - pm) / (2.0 * h);
                // dR/dq R^T = [w]x.
                let d = (rp - rm) * (1.0 / (2.0 * h)) * ws.world_from_body[body].rotation.transpose();
                let w = DVec3::new(d.y_axis.z, d.z_axis.x, d.x_axis.y);
                assert!(
                    (v - jac.linear[j]).length() < 1e-7,
                    "linear column {j}: {v} vs {}",
                    jac.linear[j]
                );
                assert!(
                    (w - jac.angular[j]).length() < 1e-6,
                    "angular column {j}: {w} vs {}",
                    jac.angular[j]
                );
            }
        }
    }
}

/// The coupled model (finger_b mimics finger_a) equals the uncoupled one restricted by the
/// coupling: q_u = G q + o, M_c = G^T M_u G, tau_c = G^T tau_u(q_u, G qd, G qdd).
#[test]
fn the_mimic_coupling_equals_the_uncoupled_model_through_g() {
    let coupled = build(true, 9);
    let free = build(false, 9);
    let (nc, nu) = (coupled.dof(), free.dof());
    assert_eq!(nu, nc + 1);
    let leader = coupled.joint_index("finger_a_joint").unwrap();
    let follower = free.joint_index("finger_b_joint").unwrap();
    assert_eq!(follower, nu - 1);
    let expand = |x: &JointArray, offset: f64| {
        let mut out = [0.0; MAX_DOF];
        out[..nc].copy_from_slice(&x[..nc]);
        out[follower] = -0.7 * x[leader] + offset;
        out
    };
    let mut wc = DynamicsWorkspace::new(&coupled);
    let mut wu = DynamicsWorkspace::new(&free);
    let mut rng = SplitMix64::new(10);
    for _ in 0..50 {
        let q = random_vec(&coupled, &mut rng, 0.0);
        let qd = random_vec(&coupled, &mut rng, 2.0);
        let qdd = random_vec(&coupled, &mut rng, 5.0);
        let tc = rnea(&coupled, &mut wc, &q, &qd, &qdd, &[]);
        let tu = rnea(
            &free,
            &mut wu,
            &expand(&q, 0.05),
            &expand(&qd, 0.0),
            &expand(&qdd, 0.0),
            &[],
        );
        for i in 0..nc {
            let g_t_tau = tu[i] + if i == leader { -0.7 * tu[follower] } else { 0.0 };
            assert_close(tc[i], g_t_tau, 1e-10, "tau");
        }
        let mc = crba(&coupled, &mut wc, &q).clone();
        let mu = crba(&free, &mut wu, &expand(&q, 0.05)).clone();
        let g = |r: usize, c: usize| -> f64 {
            if r < nc {
                f64::from(u8::from(r == c))
            } else if c == leader {
                -0.7
            } else {
                0.0
            }
        };
        for a in 0..nc {
            for c in 0..nc {
                let mut v = 0.0;
                for r in 0..nu {
                    for s in 0..nu {
                        v += g(r, a) * mu.get(r, s) * g(s, c);
                    }
                }
                assert_close(mc.get(a, c), v, 1e-11, "G^T M G");
            }
        }
    }
}

/// Power balance without gravity: d/dt (1/2 qd^T M(q) qd) = qd^T tau, tau = RNEA(q, qd, qdd),
/// the derivative by central differences along the motion. It checks RNEA's velocity terms
/// (Coriolis, centrifugal, the prismatic joints' 2 w x v) against CRBA's M, which has none.
#[test]
fn rnea_velocity_terms_satisfy_the_power_balance() {
    use crate::dynamics::rnea::rnea_with_gravity;
    for mimic in [false, true] {
        let model = build(mimic, 11);
        let n = model.dof();
        let mut ws = DynamicsWorkspace::new(&model);
        let mut rng = SplitMix64::new(12);
        let energy = |ws: &mut DynamicsWorkspace, q: &JointArray, qd: &JointArray| {
            let m = crba(&model, ws, q);
            let mut mq = [0.0; MAX_DOF];
            m.mul_vec(qd, &mut mq);
            0.5 * (0..n).map(|i| qd[i] * mq[i]).sum::<f64>()
        };
        for _ in 0..30 {
            let q = random_vec(&model, &mut rng, 0.0);
            let qd = random_vec(&model, &mut rng, 2.0);
            let qdd = random_vec(&model, &mut rng, 5.0);
            let tau = rnea_with_gravity(&model, &mut ws, &q, &qd, &qdd, &[], DVec3::ZERO);
            let power: f64 = (0..n).map(|i| qd[i] * tau[i]).sum();
            let h = 1e-5;
            let at = |sign: f64| {
                let mut qs = [0.0; MAX_DOF];
                let mut qds = [0.0; MAX_DOF];
                for i in 0..n {
                    qs[i] = q[i] + sign * h * qd[i] + 0.5 * h * h * qdd[i];
                    qds[i] = qd[i] + sign * h * qdd[i];
                }
                (qs, qds)
            };
            let (qp, qdp) = at(1.0);
            let (qm, qdm) = at(-1.0);
            let de = (energy(&mut ws, &qp, &qdp) - energy(&mut ws, &qm, &qdm)) / (2.0 * h);
            assert!(
                (de - power).abs() < 1e-6 * (1.0 + power.abs()),
                "dT/dt {de} vs qd.tau {power}"
            );
        }
    }
}
