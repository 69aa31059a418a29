//! The real-time controller's step (`RtController::step`, what a robot's loop calls and what the
//! C API wraps): 1000 recorded control periods per iteration, the inputs taken from the
//! simulator's own closed loop, the controller reset before each iteration (outside the timing).
//! Divide by 1000 for the time per call. `cargo bench -p sim-core --bench controller`.

// Benchmark code: a shipped scenario failing to load is a broken checkout, so expect() is right;
// criterion_group! generates an undocumented function.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use sim_core::control::{RtController, RtOptions};
use sim_core::sim::Simulation;

type Inputs = Vec<(f64, [f64; 32], [f64; 3])>;

/// The controller of `name` and 1000 periods of inputs from 1 s into its run (in contact).
fn recorded(name: &str) -> (RtController, Inputs) {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/scenarios")).join(name);
    let loaded = sim_core::scenario::load_file(&path).expect("shipped scenario loads");
    let mut sim = Simulation::new(loaded.clone()).expect("scenario builds");
    let mut rt = sim_core::deploy::rt_controller(&loaded, &[], RtOptions::default()).expect("controller builds");
    let n = rt.dof();
    let mut inputs = Vec::new();
    while inputs.len() < 2000 {
        let s = sim.sense();
        let f = s.force_sensor_n.to_array();
        rt.step(s.time_s, &s.q_measured[..n], &[], &f);
        inputs.push((s.time_s, s.q_measured, f));
        sim.actuate(s, *rt.last_step()).expect("the run succeeds");
    }
    rt.reset();
    (rt, inputs.split_off(1000))
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("rt_controller_step_x1000");
    for name in [
        "paper-crack-integral.toml",
        "puma-flat-surface.toml",
        "panda-sinusoid.toml",
    ] {
        let (rt, inputs) = recorded(name);
        let n = rt.dof();
        group.bench_function(name.trim_end_matches(".toml"), |b| {
            b.iter_batched_ref(
                || rt.clone(),
                |rt| {
                    let mut sum = 0.0;
                    for (t, q, f) in &inputs {
                        rt.step(*t, &q[..n], &[], f);
                        sum += rt.torques()[0];
                    }
                    sum
                },
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
