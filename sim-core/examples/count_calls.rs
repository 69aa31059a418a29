//! Runs one dynamics call many times, or one shipped scenario once, for an instruction counter
//! (`valgrind --tool=callgrind`): on a shared machine whose clock varies the count is the
//! figure that repeats. Instructions per call = (count at N calls - count at 0 calls) / N.
//!
//! `cargo build --release -p sim-core --example count_calls`, then
//! `valgrind --tool=callgrind target/release/examples/count_calls crba 20000` (also `fd`,
//! `rnea`, `crba3`, `fd3`: the wrist locked) or `... count_calls scenario paper-crack-integral`.
//! Without valgrind it prints the wall time per call.

// A measuring tool over the shipped model and scenarios: a failure to load them is a broken
// checkout, so expect() is right.
#![allow(clippy::expect_used)]

use sim_core::dynamics::{DynamicsWorkspace, crba, forward_dynamics, rnea};
use sim_core::rng::SplitMix64;
use sim_core::{ModelOptions, RobotModel, puma560, urdf};
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "crba".to_string());
    if what == "scenario" {
        let name = args.next().unwrap_or_else(|| "paper-crack-integral".to_string());
        let path = format!("{}/../assets/scenarios/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let loaded = sim_core::scenario::load_file(std::path::Path::new(&path)).expect("shipped scenario loads");
        let mut sim = sim_core::sim::Simulation::new(loaded).expect("scenario builds");
        let t0 = std::time::Instant::now();
        sim.run().expect("the run succeeds");
        println!(
            "{name}: {:.1} ms, {} rows",
            t0.elapsed().as_secs_f64() * 1e3,
            sim.data.trace.rows.len()
        );
        return;
    }
    let calls: usize = args.next().map_or(100_000, |s| s.parse().expect("a call count"));
    let locked = what.ends_with('3');
    let desc = urdf::load_urdf_str(puma560::URDF_TEXT, "puma560.urdf").expect("shipped URDF loads");
    let options = ModelOptions {
        locked_joints: if locked {
            (4..=6).map(|j| (format!("joint{j}"), 0.0)).collect()
        } else {
            Vec::new()
        },
        ..ModelOptions::default()
    };
    let model = RobotModel::from_description(&desc, &options).expect("model builds");
    let n = model.dof();
    let mut rng = SplitMix64::new(7);
    let states: Vec<[[f64; 6]; 3]> = (0..256)
        .map(|_| {
            let mut s = [[0.0; 6]; 3];
            for row in &mut s {
                for v in row.iter_mut().take(n) {
                    *v = 4.0 * rng.next_f64() - 2.0;
                }
            }
            s
        })
        .collect();
    let mut ws = DynamicsWorkspace::new(&model);
    let mut sink = 0.0;
    let t0 = std::time::Instant::now();
    for k in 0..calls {
        let [q, qd, x] = &states[k % states.len()];
        let (q, qd, x) = (black_box(&q[..n]), &qd[..n], &x[..n]);
        sink += match what.trim_end_matches('3') {
            "crba" => crba(&model, &mut ws, q).get(1, 0),
            "fd" => forward_dynamics(&model, &mut ws, q, qd, x, &[]).map_or(f64::NAN, |a| a[0]),
            "rnea" => rnea(&model, &mut ws, q, qd, x, &[])[0],
            other => panic!("unknown call '{other}' (crba, fd, rnea, with 3 for the wrist locked)"),
        };
    }
    let ns = t0.elapsed().as_nanos() as f64 / calls.max(1) as f64;
    println!("{what}: {ns:.1} ns per call over {calls} calls (checksum {sink:.3})");
}
