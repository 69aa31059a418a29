//! The whole paper-crack scenario (6 s simulated, 1 kHz control, 10 kHz physics, contact):
//! criterion's median of complete runs, building the simulation excluded.
//! `cargo bench -p sim-core --bench scenario`; divide by 60 000 for the cost per physics step.

// Benchmark code: the shipped scenario failing to load is a broken checkout, so expect() is
// right; criterion_group! generates an undocumented function.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use sim_core::scenario;
use sim_core::sim::Simulation;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/scenarios/paper-crack-integral.toml"
    ));
    let loaded = scenario::load_file(path).expect("shipped scenario loads");
    let mut group = c.benchmark_group("scenario");
    group.sample_size(20);
    group.bench_function("paper-crack-integral/6s", |b| {
        b.iter_batched(
            || Simulation::new(loaded.clone()).expect("scenario builds"),
            |mut sim| {
                sim.run().expect("the run succeeds");
                sim.data.trace.rows.len()
            },
            BatchSize::LargeInput,
        )
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
