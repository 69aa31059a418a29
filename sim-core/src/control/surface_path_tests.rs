//! The path on the part: the rest-to-rest motion profile, the raster's geometry on an analytic
//! and a mesh surface, the moving frame, and the distance from the path.

use glam::{DMat3, DVec3};

use super::PathPlan;
use super::surface_path::{PathPattern, RasterAxis, SurfacePathSpec, ToolAxis, build_surface_path};
use crate::contact::{NormalMode, Surface, SurfaceKind, SurfacePlacement, Workpiece};
use crate::workpieces::ShippedPart;

fn plan(length_m: f64, accel: f64) -> PathPlan {
    PathPlan {
        start_m: 0.0,
        start_time_s: 1.0,
        length_m,
        acceleration_m_per_s2: accel,
        from_rest: true,
    }
}

/// Samples the profile every 0.1 ms: positions continuous, speed and acceleration within their
/// limits, at rest at each stop, and the numerically differentiated s matching v.
fn check_profile(p: &PathPlan, speed: f64, stops: &[f64], t_end: f64) -> f64 {
    let dt = 1e-4;
    let (mut s_prev, _, _) = p.motion(speed, 0.0, stops);
    let mut t = dt;
    let mut max_v: f64 = 0.0;
    while t < t_end {
        let (s, v, a) = p.motion(speed, t, stops);
        assert!(
            (s - s_prev).abs() <= speed * dt * 1.0001 + 1e-12,
            "jump at {t}: {s_prev} -> {s}"
        );
        assert!(v <= speed * (1.0 + 1e-12) && v >= 0.0, "{v} at {t}");
        assert!(a.abs() <= p.acceleration_m_per_s2 * (1.0 + 1e-9), "{a} at {t}");
        let (s_next, _, _) = p.motion(speed, t + 1e-7, stops);
        assert!(((s_next - s) / 1e-7 - v).abs() < 1e-4, "v {v} vs ds/dt at {t}");
        max_v = max_v.max(v);
        s_prev = s;
        t += dt;
    }
    max_v
}

#[test]
fn the_motion_comes_to_rest_at_every_stop_with_limited_acceleration() {
    let p = plan(0.5, 0.05);
    // Long pieces reach the speed (trapezoid); a 5 mm piece cannot (triangle, peak sqrt(a L)).
    let stops = [0.2, 0.205, 0.4];
    assert!((check_profile(&p, 0.04, &stops, 40.0) - 0.04).abs() < 1e-12);
    for &stop in &stops {
        // Where the reference first reaches the stop, it is (within one sample) at rest.
        let mut t = 1.0;
        while p.motion(0.04, t, &stops).0 < stop - 1e-12 {
            t += 1e-4;
        }
        let (_, v, _) = p.motion(0.04, t, &stops);
        assert!(v <= 0.05 * 1e-4 * 1.0001, "{v} m/s at {stop}");
    }
    // The 5 mm piece's duration: 2 sqrt(L / a).
    let only_short = plan(0.005, 0.05);
    let expected = 2.0 * (0.005_f64 / 0.05).sqrt();
    let (s, v, _) = only_short.motion(0.04, 1.0 + expected - 1e-6, &[]);
    assert!(v > 0.0 && s < 0.005);
    let (s, v, _) = only_short.motion(0.04, 1.0 + expected + 1e-6, &[]);
    assert_eq!((s, v), (0.005, 0.0));
    // Whole run: the end, at rest.
    assert_eq!(p.motion(0.04, 100.0, &stops), (0.5, 0.0, 0.0));
    assert_eq!(p.motion(0.04, 0.5, &stops), (0.0, 0.0, 0.0), "before the start");
}

#[test]
fn without_stops_or_limit_the_profile_is_the_papers_constant_speed() {
    let p = plan(0.2, f64::INFINITY);
    for t in [0.0, 1.0, 1.5, 3.0, 10.0] {
        assert_eq!(p.motion(0.05, t, &[]), p.at(0.05, t));
    }
}

#[test]
fn a_new_speed_mid_piece_goes_on_from_where_the_reference_is() {
    let stops = [0.1];
    let mut p = plan(0.2, 0.1);
    let t = 2.5;
    let (s_before, v_before, _) = p.motion(0.04, t, &stops);
    assert!(v_before > 0.0);
    p.reanchor(0.04, t, &stops);
    assert!(!p.from_rest);
    let (s_after, v_after, _) = p.motion(0.02, t, &stops);
    assert!((s_after - s_before).abs() < 1e-15, "no jump");
    assert_eq!(v_after, 0.02, "goes on at the new speed");
    check_profile(&p, 0.02, &stops, 30.0);
    assert_eq!(p.motion(0.02, 100.0, &stops).0, 0.2);
}

fn flat() -> Surface {
    Surface::new(
        SurfaceKind::Flat,
        SurfacePlacement {
            origin_m: [0.5, 0.0, 0.3],
            normal: [0.0, 0.0, 1.0],
            path_direction: [1.0, 0.0, 0.0],
            x_range_m: [-0.2, 0.2],
            half_width_m: 0.1,
        },
        0.005,
        "environment",
    )
    .unwrap()
}

fn raster(step_over_m: f64) -> SurfacePathSpec {
    SurfacePathSpec {
        pattern: PathPattern::Raster {
            x_range_m: [-0.1, 0.1],
            y_range_m: [-0.05, 0.05],
            step_over_m,
            along: RasterAxis::X,
        },
        acceleration_m_per_s2: 0.5,
        project_direction: [0.0, 0.0, -1.0],
        lead_angle_rad: 0.0,
        tilt_angle_rad: 0.0,
        force_offset_along_path: vec![[0.0, 0.0], [0.5, 10.0]],
        sample_spacing_m: 1e-3,
    }
}

fn down_tool() -> ToolAxis {
    // Flange pointing down: sensor z along world -z.
    ToolAxis {
        start_orientation: DMat3::from_rotation_x(std::f64::consts::PI),
        axis_in_sensor: DVec3::Z,
    }
}

#[test]
fn a_raster_on_a_flat_table_has_its_passes_step_overs_and_frames() {
    let path = build_surface_path(&raster(0.05), &flat(), 0.005, 0.0, down_tool()).unwrap();
    // Three passes of 0.2 m, two step-overs of 0.05 m.
    assert!((path.length_m - 0.7).abs() < 1e-12, "{}", path.length_m);
    let want = [0.2, 0.25, 0.45, 0.5, 0.7];
    for (got, want) in path.stops_m.iter().zip(want) {
        assert!((got - want).abs() < 1e-12);
    }
    // On the first pass: centre 5 mm above the table, travelling +x, force axis down.
    let p = path.point_at(0.1);
    assert!(
        (p.centre - DVec3::new(0.5, -0.05, 0.305)).length() < 1e-12,
        "{}",
        p.centre
    );
    assert!((p.world_from_task.x_axis - DVec3::NEG_Z).length() < 1e-12);
    assert!((p.world_from_task.z_axis - DVec3::X).length() < 1e-12);
    assert!((p.world_from_task.determinant() - 1.0).abs() < 1e-12, "right-handed");
    // The second pass runs back along -x; the tool axis stays down, unturned.
    let p = path.point_at(0.35);
    assert!((p.world_from_task.z_axis + DVec3::X).length() < 1e-12);
    assert!((p.orientation - down_tool().start_orientation).abs_diff_eq(DMat3::ZERO, 1e-12));
    assert!((path.force_offset_at(0.25) - 5.0).abs() < 1e-12);
    assert_eq!(path.force_offset_at(2.0), 10.0);
    // Distance from the path: zero on it, the offset in the tangent plane beside it (the
    // normal part ignored).
    assert!(path.distance_from_path(DVec3::new(0.5, -0.05, 0.305), 0.1) < 1e-12);
    let beside = DVec3::new(0.5, -0.05 + 0.002, 0.305 - 0.001);
    assert!((path.distance_from_path(beside, 0.1) - 0.002).abs() < 1e-12);
    // The arc length nearest a point: on each pass, pressed in or beside it, with and without
    // a hint (the second pass runs back, so its x decreases with the arc length).
    for s in [0.05, 0.1, 0.35, 0.6] {
        let p = path.point_at(s);
        let pressed = p.centre + p.world_from_task.x_axis * 0.001 + p.world_from_task.y_axis * 0.002;
        for hint in [None, Some(s + 0.02)] {
            let got = path.arc_length_nearest(pressed, hint);
            assert!((got - s).abs() < 1e-9, "s {s}, hint {hint:?}: {got}");
        }
    }
}

#[test]
fn lead_and_tilt_turn_the_tool_axis_towards_the_parts_x_and_y() {
    let mut spec = raster(0.05);
    spec.lead_angle_rad = 0.2;
    let path = build_surface_path(&spec, &flat(), 0.005, 0.0, down_tool()).unwrap();
    let axis = path.point_at(0.1).orientation * DVec3::Z;
    assert!(
        (axis - DVec3::new(0.2f64.sin(), 0.0, -0.2f64.cos())).length() < 1e-12,
        "{axis}"
    );
    spec.lead_angle_rad = 0.0;
    spec.tilt_angle_rad = -0.1;
    let path = build_surface_path(&spec, &flat(), 0.005, 0.0, down_tool()).unwrap();
    let axis = path.point_at(0.35).orientation * DVec3::Z;
    assert!(
        (axis - DVec3::new(0.0, -(0.1f64.sin()), -0.1f64.cos())).length() < 1e-12,
        "{axis}"
    );
}

#[test]
fn on_a_curved_mesh_the_path_follows_the_surface_and_its_normal() {
    let part = ShippedPart::DoorPanel;
    let (p, t) = part.mesh();
    let w = std::sync::Arc::new(Workpiece::from_triangles(&p, &t, NormalMode::Smooth).unwrap());
    let placement = SurfacePlacement {
        origin_m: [0.55, -0.15, 0.45],
        normal: [0.0, 0.0, 1.0],
        path_direction: [1.0, 0.0, 0.0],
        x_range_m: [f64::NAN; 2],
        half_width_m: f64::NAN,
    };
    let surface = Surface::from_workpiece(w, placement, 0.005, "environment").unwrap();
    let path = build_surface_path(&raster(0.05), &surface, 0.005, 0.0, down_tool()).unwrap();
    assert!(path.length_m > 0.7, "longer than its flat plan: {}", path.length_m);
    for s in [0.05, 0.22, 0.4, 0.6] {
        let p = path.point_at(s);
        let local = surface.world_to_local(p.centre);
        let n = -p.world_from_task.x_axis;
        // The centre one radius off the part along the normal, the normal the part's own.
        let surface_point = surface.world_to_local(p.centre - n * 0.005);
        let h = part.height(surface_point.x, surface_point.y);
        assert!((surface_point.z - h).abs() < 5e-5, "{s}: {} vs {h}", surface_point.z);
        let dh = |dx: f64, dy: f64| part.height(surface_point.x + dx, surface_point.y + dy);
        let exact = DVec3::new(
            -(dh(1e-6, 0.0) - dh(-1e-6, 0.0)) / 2e-6,
            -(dh(0.0, 1e-6) - dh(0.0, -1e-6)) / 2e-6,
            1.0,
        )
        .normalize();
        assert!(
            n.angle_between(exact) < 2e-3,
            "{s}: normal off by {}",
            n.angle_between(exact)
        );
        // The tool axis points into the part.
        assert!((p.orientation * DVec3::Z).dot(-n) > 1.0 - 1e-9);
        assert!(local.z > 0.0);
    }
}

#[test]
fn a_path_off_the_part_is_an_error_naming_the_field() {
    let mut spec = raster(0.05);
    spec.pattern = PathPattern::Polyline {
        points_m: vec![[0.0, 0.0], [0.6, 0.0]],
    };
    let (p, t) = ShippedPart::WeldPlate.mesh();
    let w = std::sync::Arc::new(Workpiece::from_triangles(&p, &t, NormalMode::Smooth).unwrap());
    let mut placement = flat().placement;
    placement.x_range_m = [f64::NAN; 2];
    placement.half_width_m = f64::NAN;
    let surface = Surface::from_workpiece(w, placement, 0.005, "environment").unwrap();
    let e = build_surface_path(&spec, &surface, 0.005, 0.0, down_tool()).unwrap_err();
    assert_eq!(e.field, "task.surface_path.pattern");
    assert!(e.expected.contains("projects onto the surface"), "{e}");
    spec.pattern = PathPattern::Raster {
        x_range_m: [0.1, -0.1],
        y_range_m: [0.0, 0.0],
        step_over_m: 0.01,
        along: RasterAxis::X,
    };
    let e = build_surface_path(&spec, &surface, 0.005, 0.0, down_tool()).unwrap_err();
    assert_eq!(e.field, "task.surface_path.pattern.x_range_m");
    spec = raster(0.0);
    let e = build_surface_path(&spec, &surface, 0.005, 0.0, down_tool()).unwrap_err();
    assert_eq!(e.field, "task.surface_path.pattern.step_over_m");
}

/// A force offset along the path is what the controller tracks: the trace's f_d follows it,
/// and the measured force follows f_d.
#[test]
fn the_desired_force_follows_the_offset_along_the_path() {
    let text = include_str!("../../../assets/scenarios/panda-polish-door-panel.toml").replace(
        "acceleration_m_per_s2 = 0.05",
        "acceleration_m_per_s2 = 0.05\nforce_offset_along_path = [[0.05, 0.0], [0.15, 10.0]]",
    );
    let loaded = crate::scenario::load_str(&text, "offset.toml", std::path::Path::new(".")).unwrap();
    let mut sim = crate::sim::Simulation::new(loaded).unwrap();
    let path = sim.model.controller.surface_path.clone().unwrap();
    while sim.time_s() < 9.0 {
        sim.step().unwrap();
    }
    let rows = &sim.data.trace.rows;
    for r in rows.iter().filter(|r| r.time_s > 3.0) {
        let want = 20.0 + path.force_offset_at(r.path_desired_m);
        assert!(
            (r.force_desired_n - want).abs() < 1e-12,
            "{} vs {want}",
            r.force_desired_n
        );
    }
    // Past the ramp (s > 0.15 m, well into the first pass) the tool pushes 30 N.
    let late: Vec<_> = rows
        .iter()
        .filter(|r| r.path_desired_m > 0.16 && r.time_s < 9.0)
        .collect();
    assert!(!late.is_empty());
    for r in late {
        assert!(
            (r.force_n - 30.0).abs() < 1.5,
            "{} N at s = {}",
            r.force_n,
            r.path_desired_m
        );
    }
}
