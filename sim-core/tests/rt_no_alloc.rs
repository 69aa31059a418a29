//! The real-time controller allocates nothing per step: a counting allocator (this test
//! binary's global allocator) counts every allocation of the stepping thread while the
//! controller runs the shipped crack (3 joints, TDE), a polishing raster on a mesh part (6
//! joints, the orientation held, a surface path) and the Panda's sinusoid (7 joints, damped
//! least squares with the posture in the null space), faults and a reset included.

// A global allocator is unsafe code by nature: the only unsafe in the workspace, in a test.
#![allow(unsafe_code, clippy::unwrap_used, missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::Path;

use sim_core::control::{RtOptions, RtStatus};
use sim_core::sim::Simulation;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is passed on to the system allocator unchanged; the counter is a
// thread-local Cell (no allocation, no lock).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = COUNTING.try_with(|on| {
            if on.get() {
                COUNT.with(|c| c.set(c.get() + 1));
            }
        });
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = COUNTING.try_with(|on| {
            if on.get() {
                COUNT.with(|c| c.set(c.get() + 1));
            }
        });
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations(f: impl FnOnce()) -> u64 {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|on| on.set(true));
    f();
    COUNTING.with(|on| on.set(false));
    COUNT.with(|c| c.get())
}

fn scenario(name: &str) -> sim_core::scenario::LoadedScenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/scenarios")
        .join(name);
    sim_core::scenario::load_file(&path).unwrap()
}

fn check(name: &str, steps: usize) {
    let loaded = scenario(name);
    let mut rt = sim_core::deploy::rt_controller(&loaded, &[], RtOptions::default()).unwrap();
    let n = rt.dof();
    // Inputs recorded from the simulation first (the simulation allocates its trace).
    let mut sim = Simulation::new(loaded).unwrap();
    let mut inputs = Vec::with_capacity(steps);
    let mut probe = rt.clone();
    for _ in 0..steps {
        let s = sim.sense();
        let f = s.force_sensor_n.to_array();
        assert_eq!(probe.step(s.time_s, &s.q_measured[..n], &[], &f), RtStatus::Ok);
        inputs.push((s.time_s, s.q_measured, f));
        sim.actuate(s, *probe.last_step()).unwrap();
    }
    let nan = [f64::NAN; 32];
    let mut sum = 0.0;
    let count = allocations(|| {
        for (t, q, f) in &inputs {
            rt.step(*t, &q[..n], &[], f);
            sum += rt.torques()[0];
        }
        // Faults and a reset, inside the counted region too.
        rt.step(1e6, &nan[..n], &[], &[0.0; 3]);
        rt.step(1e6, &q_of(&inputs)[..n - 1], &[], &[0.0; 3]);
        rt.reset();
        rt.reset_at(&q_of(&inputs)[..n]);
        rt.step(0.0, &q_of(&inputs)[..n], &[], &[0.0; 6]);
    });
    assert!(sum.is_finite());
    assert_eq!(count, 0, "{name}: {count} allocations in {steps} steps");
}

fn q_of(inputs: &[(f64, [f64; 32], [f64; 3])]) -> [f64; 32] {
    inputs[0].1
}

#[test]
fn the_crack_controller_allocates_nothing_per_step() {
    check("paper-crack-integral.toml", 3000);
}

#[test]
fn a_surface_path_controller_allocates_nothing_per_step() {
    check("puma-polish-door-panel.toml", 3000);
}

#[test]
fn a_redundant_arms_controller_allocates_nothing_per_step() {
    check("panda-sinusoid.toml", 3000);
}

#[test]
fn the_counter_counts() {
    let n = allocations(|| {
        let v: Vec<u64> = Vec::with_capacity(10);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);
}
