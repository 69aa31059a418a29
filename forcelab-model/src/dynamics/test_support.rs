//! Shared helpers for the algorithm tests: the shipped PUMA, an independent standard-DH
//! forward kinematics straight from the table, and seeded random states. Compiled always (the
//! crates above test with them too) but hidden from the docs: test code, so it may unwrap.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use glam::{DMat3, DVec3};

use crate::model::{ModelOptions, RobotModel};
use crate::puma560;
use crate::spatial::Iso;

pub fn puma(rotor: bool) -> RobotModel {
    let desc = crate::urdf::load_urdf_file(&puma560::urdf_path()).unwrap();
    RobotModel::from_description(
        &desc,
        &ModelOptions {
            rotor_inertia: rotor,
            ..ModelOptions::default()
        },
    )
    .unwrap()
}

/// DH frames 0..6 in the world, from the DH table alone (no URDF).
pub fn dh_world_from_frame(q: &[f64]) -> [Iso; 7] {
    let mut out = [Iso::IDENTITY; 7];
    let mut t = Iso::new(DMat3::IDENTITY, DVec3::new(0.0, 0.0, puma560::PEDESTAL_M));
    out[0] = t;
    for i in 0..6 {
        let dh = &puma560::DH[i];
        let rz = Iso::new(DMat3::from_rotation_z(q[i]), DVec3::ZERO);
        let c = Iso::new(DMat3::from_rotation_x(dh.alpha_rad), DVec3::new(dh.a_m, 0.0, dh.d_m));
        t = t.mul(&rz).mul(&c);
        out[i + 1] = t;
    }
    out
}

pub struct State {
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub qdd: [f64; 6],
}

/// Deterministic pseudo-random states within the joint limits (SplitMix64).
pub fn random_states(model: &RobotModel, count: usize, seed: u64) -> Vec<State> {
    let mut rng = crate::rng::SplitMix64::new(seed);
    (0..count)
        .map(|_| {
            let mut s = State {
                q: [0.0; 6],
                qd: [0.0; 6],
                qdd: [0.0; 6],
            };
            for i in 0..model.dof() {
                let j = &model.joints[i];
                s.q[i] = j.lower + (j.upper - j.lower) * rng.next_f64();
                s.qd[i] = 4.0 * rng.next_f64() - 2.0;
                s.qdd[i] = 10.0 * rng.next_f64() - 5.0;
            }
            s
        })
        .collect()
}

pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    let scale = 1.0_f64.max(a.abs()).max(b.abs());
    assert!(
        (a - b).abs() <= tol * scale,
        "{what}: {a} vs {b} (diff {:e})",
        (a - b).abs()
    );
}
