//! The mesh workpiece against the analytic surfaces it approximates, and every bad-mesh case.

use std::sync::Arc;

use glam::DVec3;

use super::workpiece::{NormalMode, Workpiece};
use super::{ContactSet, Surface, SurfaceKind, SurfacePlacement};
use crate::rng::SplitMix64;
use crate::workpieces::{ShippedPart, samples, slab_mesh};

const RADIUS: f64 = 1.0;
const CENTER_X: f64 = -0.125;

fn sheet_height(x: f64) -> f64 {
    (RADIUS * RADIUS - (x - CENTER_X).powi(2)).sqrt() - RADIUS
}

fn placement() -> SurfacePlacement {
    SurfacePlacement {
        origin_m: [0.5, -0.1, 0.4],
        normal: [0.0, 0.3, 1.0],
        path_direction: [1.0, 0.0, 0.0],
        x_range_m: [-0.25, 0.25],
        half_width_m: 0.15,
    }
}

fn sheet_mesh(spacing_m: f64, normals: NormalMode) -> Arc<Workpiece> {
    let mesh = slab_mesh(
        &samples(-0.25, 0.25, spacing_m),
        &samples(-0.15, 0.15, 0.05),
        0.002,
        &|x, _| sheet_height(x),
    );
    Arc::new(Workpiece::from_triangles(&mesh.0, &mesh.1, normals).unwrap())
}

fn analytic() -> Surface {
    Surface::new(
        SurfaceKind::CurvedSheet {
            radius_m: RADIUS,
            center_x_m: CENTER_X,
        },
        placement(),
        0.005,
        "environment",
    )
    .unwrap()
}

/// Ball centres near the top surface, 0 to 4 mm deep.
fn probes(n: usize) -> Vec<DVec3> {
    let mut rng = SplitMix64::new(11);
    (0..n)
        .map(|_| {
            let x = -0.22 + 0.44 * rng.next_f64();
            let y = -0.12 + 0.24 * rng.next_f64();
            let depth = 0.004 * rng.next_f64();
            let normal = DVec3::new(-(x - CENTER_X), 0.0, sheet_height(x) + RADIUS).normalize();
            DVec3::new(x, y, sheet_height(x)) + normal * (0.005 - depth)
        })
        .collect()
}

#[test]
fn a_tessellated_sheet_matches_the_analytic_sheet_within_the_chordal_error() {
    let exact = analytic();
    for (spacing, normals, angle_tol) in [
        (0.001, NormalMode::Smooth, 2e-4),
        (0.005, NormalMode::Smooth, 1e-3),
        (0.001, NormalMode::Faceted, 0.6e-3),
        (0.02, NormalMode::Faceted, 1.1e-2),
    ] {
        let mesh = Surface::from_workpiece(sheet_mesh(spacing, normals), placement(), 0.005, "environment").unwrap();
        // The sagitta of a facet (plus a quarter for the ball meeting a facet off-centre).
        let chord = 1.25 * spacing * spacing / (8.0 * RADIUS);
        let (mut a, mut b) = (ContactSet::default(), ContactSet::default());
        for local in probes(300) {
            let c = exact.local_to_world(local);
            exact.contacts(c, 0.005, &mut a);
            mesh.contacts(c, 0.005, &mut b);
            let (ea, eb) = (a.iter().next().unwrap(), b.iter().next().unwrap());
            assert!(
                (ea.depth_m - eb.depth_m).abs() <= chord + 1e-9,
                "{spacing} {normals:?}: depth {} vs {}",
                ea.depth_m,
                eb.depth_m
            );
            let angle = ea.normal_world.angle_between(eb.normal_world);
            assert!(angle <= angle_tol, "{spacing} {normals:?}: normal off by {angle} rad");
        }
    }
}

#[test]
fn free_space_and_the_sheets_far_side_give_no_contact() {
    let w = sheet_mesh(0.005, NormalMode::Smooth);
    assert!(w.contact(DVec3::new(0.0, 0.0, 0.2), 0.005).is_none());
    // 1 mm above the top: the ball of radius 5 mm reaches 4 mm in.
    let top = DVec3::new(0.0, 0.0, sheet_height(0.0));
    let (_, n, d) = w.contact(top + DVec3::Z * 0.001, 0.005).unwrap();
    assert!((d - 0.004).abs() < 1e-4 && n.z > 0.99, "{d} {n}");
    // 6 mm above: nothing.
    assert!(w.contact(top + DVec3::Z * 0.006, 0.005).is_none());
}

#[test]
fn a_ray_from_above_finds_the_top_and_its_normal() {
    let (p, t) = ShippedPart::DoorPanel.mesh();
    let w = Workpiece::from_triangles(&p, &t, NormalMode::Smooth).unwrap();
    for (x, y) in [(0.0, 0.0), (0.1, -0.05), (-0.15, 0.12)] {
        let hit = w.top_at(x, y).unwrap();
        let h = ShippedPart::DoorPanel.height(x, y);
        assert!((hit.point.z - h).abs() < 2e-5, "{} vs {h}", hit.point.z);
        assert!(hit.normal.z > 0.9);
    }
    assert!(w.top_at(0.5, 0.0).is_none(), "off the part");
    assert_eq!(w.report.open_edges, 0, "the generated slab is closed");
    assert_eq!(w.report.flipped, 0, "and wound outwards");
}

#[test]
fn flipped_triangles_are_turned_back_and_counted() {
    let (p, mut t) = ShippedPart::TurbineBlade.mesh();
    let reference = Workpiece::from_triangles(&p, &t, NormalMode::Smooth).unwrap();
    let mut rng = SplitMix64::new(3);
    let mut flipped = 0;
    for tri in t.iter_mut() {
        if rng.next_f64() < 0.1 {
            tri.swap(1, 2);
            flipped += 1;
        }
    }
    let repaired = Workpiece::from_triangles(&p, &t, NormalMode::Smooth).unwrap();
    assert_eq!(repaired.report.flipped, flipped);
    assert!(repaired.report.warnings().iter().any(|w| w.contains("turned over")));
    // The whole part inside out: turned back as one piece.
    for tri in t.iter_mut() {
        tri.swap(1, 2);
    }
    let inside_out = Workpiece::from_triangles(&p, &t, NormalMode::Smooth).unwrap();
    assert_eq!(inside_out.report.flipped, t.len() - flipped);
    let c = DVec3::new(0.01, 0.0, ShippedPart::TurbineBlade.height(0.01, 0.0) + 0.002);
    let want = reference.contact(c, 0.005).unwrap();
    for w in [&repaired, &inside_out] {
        let got = w.contact(c, 0.005).unwrap();
        assert!((got.1 - want.1).length() < 1e-12 && (got.2 - want.2).abs() < 1e-12);
    }
}

#[test]
fn degenerate_duplicate_and_open_meshes_are_repaired_with_warnings() {
    // A 2 x 2 quad grid (8 triangles) as an open sheet, plus a duplicate and two degenerate ones.
    let mesh = slab_mesh(&[0.0, 0.05, 0.1], &[0.0, 0.05, 0.1], 0.01, &|_, _| 0.0);
    let top: Vec<[u32; 3]> = mesh.1[..8].to_vec();
    let mut soup = top.clone();
    soup.push(top[3]);
    soup.push([0, 0, 1]);
    soup.push([0, 1, 2]); // three collinear vertices along y = 0... (0,0) (0,0.05) (0,0.1)
    let w = Workpiece::from_triangles(&mesh.0, &soup, NormalMode::Smooth).unwrap();
    let r = &w.report;
    assert_eq!((r.duplicates_removed, r.degenerate_removed), (1, 2), "{r:?}");
    assert_eq!(w.triangle_count(), 8);
    assert_eq!(r.open_edges, 8);
    let warnings = r.warnings().join("; ");
    for word in ["degenerate", "duplicate", "not watertight"] {
        assert!(warnings.contains(word), "{warnings}");
    }
    // The open sheet faces +z whatever the file's winding.
    let flipped: Vec<[u32; 3]> = top.iter().map(|t| [t[0], t[2], t[1]]).collect();
    let w = Workpiece::from_triangles(&mesh.0, &flipped, NormalMode::Smooth).unwrap();
    let (_, n, _) = w.contact(DVec3::new(0.05, 0.05, 0.002), 0.005).unwrap();
    assert!(n.z > 0.999, "{n}");
}

#[test]
fn unusable_meshes_are_errors_that_say_what_is_wrong() {
    let tri = [[0u32, 1, 2]];
    let ok = [DVec3::ZERO, DVec3::X * 0.1, DVec3::Y * 0.1];
    type Case = (Vec<DVec3>, Vec<[u32; 3]>, &'static str);
    let cases: Vec<Case> = vec![
        (vec![], vec![], "no triangles"),
        (
            vec![DVec3::ZERO, DVec3::new(f64::NAN, 0.0, 0.0), DVec3::Y],
            tri.to_vec(),
            "vertex 1 is not finite",
        ),
        (ok.to_vec(), vec![[0, 1, 7]], "indexes vertex"),
        (ok.iter().map(|p| *p * 1000.0).collect(), tri.to_vec(), "millimetres"),
        (
            ok.iter().map(|p| *p * 1e-3).collect(),
            tri.to_vec(),
            "is the scale right",
        ),
        (
            vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
            tri.to_vec(),
            "every triangle is degenerate",
        ),
        (
            ok.to_vec(),
            vec![[0, 1, 2]; crate::contact::MAX_TRIANGLES + 1],
            "decimate",
        ),
    ];
    for (p, t, want) in cases {
        let e = Workpiece::from_triangles(&p, &t, NormalMode::Smooth)
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{e} (wanted '{want}')");
    }
}

#[test]
fn a_mesh_file_that_cannot_be_used_is_named_with_the_scenario_field() {
    let dir = std::env::temp_dir().join(format!("forcelab-workpiece-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("empty.stl"), "solid x\nendsolid x\n").unwrap();
    let kind = SurfaceKind::Mesh {
        file: "empty.stl".into(),
        scale: 1.0,
        normals: NormalMode::Smooth,
    };
    let e = Surface::new_in(kind, placement(), 0.005, "environment", &dir).unwrap_err();
    assert_eq!(e.field, "environment.surface.file");
    assert!(
        e.value.contains("empty.stl") && e.expected.contains("no triangles"),
        "{e}"
    );
    let kind = SurfaceKind::Mesh {
        file: "missing.stl".into(),
        scale: 1.0,
        normals: NormalMode::Smooth,
    };
    let e = Surface::new_in(kind, placement(), 0.005, "environment", &dir).unwrap_err();
    assert!(e.expected.contains("cannot read"), "{e}");
    let kind = SurfaceKind::Mesh {
        file: "empty.stl".into(),
        scale: -1.0,
        normals: NormalMode::Smooth,
    };
    let e = Surface::new_in(kind, placement(), 0.005, "environment", &dir).unwrap_err();
    assert_eq!(e.field, "environment.surface.scale");
}

#[test]
fn a_mesh_takes_its_extent_from_its_bounds_and_other_kinds_require_one() {
    let mut p = placement();
    p.x_range_m = [f64::NAN; 2];
    p.half_width_m = f64::NAN;
    let s = Surface::from_workpiece(sheet_mesh(0.01, NormalMode::Smooth), p.clone(), 0.005, "environment").unwrap();
    assert_eq!(s.placement.x_range_m, [-0.25, 0.25]);
    assert!((s.placement.half_width_m - 0.15).abs() < 1e-12);
    let e = Surface::new(SurfaceKind::Flat, p, 0.005, "environment").unwrap_err();
    assert_eq!(e.field, "environment.placement.x_range_m");
}
