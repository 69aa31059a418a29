//! Contact query cost per physics step along the paper's paths: the crack wall (Task A) and the
//! sinusoid (Task B), the tool ball in contact at a penetration of f_d / k_e, sweeping the whole
//! path (flat parts, lips, slopes, bottom); and a 200 000-triangle mesh workpiece (the door
//! panel at 1.1 mm), in contact along a raster line, 3 mm above it (inside its bounding box, no
//! contact) and 5 cm above it. `cargo bench -p sim-core --bench contact`.

// Benchmark code: a shipped surface failing to build is a broken checkout, so expect() is right;
// criterion_group! generates an undocumented function.
#![allow(clippy::expect_used, missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use std::sync::Arc;

use sim_core::contact::{
    ContactSet, MeshPatch, NormalMode, Surface, SurfaceKind, SurfacePlacement, Workpiece, paper_wall_placement,
};
use sim_core::workpieces::{ShippedPart, samples, slab_mesh};

const RADIUS_M: f64 = 0.005;

fn path(surface: &Surface, steps: usize, penetration_m: f64) -> Vec<DVec3> {
    let [x0, x1] = surface.placement.x_range_m;
    (0..steps)
        .map(|i| {
            let x = x0 + (x1 - x0) * (i as f64 + 0.5) / steps as f64;
            // The ball's centre sits one radius above the surface, minus the penetration,
            // along the local normal.
            let local = DVec3::new(x, 0.0, surface.height_at(x) + RADIUS_M - penetration_m);
            surface.local_to_world(local)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let crack = Surface::new(
        SurfaceKind::Crack {
            center_x_m: 0.0,
            half_width_m: 0.05,
            depth_m: 0.02,
            thickness_m: 0.05,
        },
        paper_wall_placement(),
        RADIUS_M,
        "crack",
    )
    .expect("crack builds");
    let sine = Surface::new(
        SurfaceKind::Sinusoid {
            amplitude_m: 0.01,
            wavelength_m: 0.1,
            phase_rad: 0.0,
        },
        paper_wall_placement(),
        RADIUS_M,
        "sinusoid",
    )
    .expect("sinusoid builds");
    for (name, surface) in [("crack", &crack), ("sinusoid", &sine)] {
        // 6 s of a 10 kHz physics loop along the path; 20 N at 40000 N/m is 0.5 mm.
        let points = path(surface, 60_000, 5e-4);
        let mut set = ContactSet::default();
        let mut k = 0;
        c.bench_function(&format!("contact/{name}/in_contact_along_path"), |b| {
            b.iter(|| {
                k = (k + 1) % points.len();
                surface.contacts(points[k], RADIUS_M, &mut set);
                set.len()
            })
        });
        let free: Vec<DVec3> = points
            .iter()
            .map(|p| *p + surface.nominal_normal_world() * 0.05)
            .collect();
        c.bench_function(&format!("contact/{name}/free_space"), |b| {
            b.iter(|| {
                k = (k + 1) % free.len();
                surface.contacts(free[k], RADIUS_M, &mut set);
                set.len()
            })
        });
    }
}

fn bench_mesh(c: &mut Criterion) {
    let part = ShippedPart::DoorPanel;
    let (p, t) = slab_mesh(
        &samples(-0.2, 0.2, 0.0011),
        &samples(-0.15, 0.15, 0.0011),
        0.002,
        &|x, y| part.height(x, y),
    );
    let workpiece = Arc::new(Workpiece::from_triangles(&p, &t, NormalMode::Smooth).expect("the panel builds"));
    let triangles = workpiece.triangle_count();
    assert!(triangles >= 200_000, "{triangles} triangles");
    let placement = SurfacePlacement {
        origin_m: [0.55, 0.0, 0.3],
        normal: [0.0, 0.0, 1.0],
        path_direction: [1.0, 0.0, 0.0],
        x_range_m: [f64::NAN; 2],
        half_width_m: f64::NAN,
    };
    let surface = Surface::from_workpiece(workpiece, placement, RADIUS_M, "mesh").expect("placed");
    // A raster line across the panel at y = 0.03; the ball's centre one radius above the top
    // less the penetration, along the local z.
    let line = |lift_m: f64| -> Vec<DVec3> {
        (0..60_000)
            .map(|i| {
                let x = -0.19 + 0.38 * (i as f64 + 0.5) / 60_000.0;
                let (top, normal) = surface.point_over(x, 0.03).expect("on the part");
                surface.local_to_world(top + normal * (RADIUS_M + lift_m))
            })
            .collect()
    };
    let mut set = ContactSet::default();
    for (name, lift) in [
        ("in_contact_along_path", -5e-4),
        ("near_free_space_3mm", 0.003),
        ("free_space", 0.05),
    ] {
        let points = line(lift);
        // As a run queries (its patch of nearby triangles kept from one query to the next,
        // sim_core::contact::MeshPatch), and each query on its own (parry's walk from the root).
        let mut k = 0;
        let mut patch = MeshPatch::default();
        c.bench_function(&format!("contact/mesh_{}k/{name}", triangles / 1000), |b| {
            b.iter(|| {
                k = (k + 1) % points.len();
                surface.contacts_in(points[k], RADIUS_M, &mut set, &mut patch);
                set.len()
            })
        });
        c.bench_function(
            &format!("contact/mesh_{}k/{name}_whole_mesh_walk", triangles / 1000),
            |b| {
                b.iter(|| {
                    k = (k + 1) % points.len();
                    surface.contacts(points[k], RADIUS_M, &mut set);
                    set.len()
                })
            },
        );
    }
}

criterion_group!(benches, bench, bench_mesh);
criterion_main!(benches);
