//! Criterion benchmarks of the dynamics algorithms on the 6-DOF PUMA and the paper's 3-DOF arm
//! (wrist locked). `cargo bench -p sim-core --bench dynamics`; the CLI's
//! `forcelab model bench` measures the same calls without criterion.

// Benchmark code: the shipped model failing to load is a broken checkout, so expect() is right;
// criterion_group! generates an undocumented function.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use sim_core::dynamics::{DynamicsWorkspace, crba, forward_dynamics, gravity_torque, rnea};
use sim_core::rng::SplitMix64;
use sim_core::{ModelOptions, RobotModel, puma560, urdf};

fn model(locked: bool) -> RobotModel {
    let desc = urdf::load_urdf_str(puma560::URDF_TEXT, "puma560.urdf").expect("shipped URDF loads");
    let locked_joints = if locked {
        (4..=6).map(|j| (format!("joint{j}"), 0.0)).collect()
    } else {
        Vec::new()
    };
    RobotModel::from_description(
        &desc,
        &ModelOptions {
            locked_joints,
            ..ModelOptions::default()
        },
    )
    .expect("model builds")
}

fn states(model: &RobotModel) -> Vec<[[f64; 6]; 3]> {
    let mut rng = SplitMix64::new(7);
    (0..256)
        .map(|_| {
            let mut s = [[0.0; 6]; 3];
            for i in 0..model.dof() {
                s[0][i] = 4.0 * rng.next_f64() - 2.0;
                s[1][i] = 2.0 * rng.next_f64() - 1.0;
                s[2][i] = 2.0 * rng.next_f64() - 1.0;
            }
            s
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for (name, locked) in [("puma6", false), ("puma3", true)] {
        let m = model(locked);
        let st = states(&m);
        let mut ws = DynamicsWorkspace::new(&m);
        let mut k = 0;
        let mut next = || {
            k = (k + 1) % st.len();
            st[k]
        };
        c.bench_function(&format!("{name}/rnea"), |b| {
            b.iter(|| {
                let s = next();
                rnea(&m, &mut ws, &s[0], &s[1], &s[2], &[])
            })
        });
        c.bench_function(&format!("{name}/crba"), |b| {
            b.iter(|| {
                let s = next();
                crba(&m, &mut ws, &s[0]).get(1, 0)
            })
        });
        c.bench_function(&format!("{name}/forward_dynamics"), |b| {
            b.iter(|| {
                let s = next();
                forward_dynamics(&m, &mut ws, &s[0], &s[1], &s[2], &[])
            })
        });
        c.bench_function(&format!("{name}/gravity"), |b| {
            b.iter(|| {
                let s = next();
                gravity_torque(&m, &mut ws, &s[0])
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
