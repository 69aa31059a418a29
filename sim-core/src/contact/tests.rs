//! Contact geometry against analytic values and against parry's ball-vs-TriMesh on the same
//! surfaces; the contact law; the sensor; parameter errors.

use glam::DVec3;
use parry3d_f64::math::Pose;
use parry3d_f64::shape::{Ball, TriMesh};

use super::*;
use crate::rng::SplitMix64;

const R: f64 = 0.005;

fn local_placement(x_range: [f64; 2]) -> SurfacePlacement {
    SurfacePlacement {
        origin_m: [0.0; 3],
        normal: [0.0, 0.0, 1.0],
        path_direction: [1.0, 0.0, 0.0],
        x_range_m: x_range,
        half_width_m: 0.1,
    }
}

fn crack() -> Surface {
    let kind = SurfaceKind::Crack {
        center_x_m: 0.0,
        half_width_m: 0.05,
        depth_m: 0.02,
        thickness_m: 0.05,
    };
    Surface::new(kind, local_placement([-0.2, 0.2]), R, "s").unwrap()
}

fn contacts_of(s: &Surface, c: DVec3) -> Vec<SurfaceContact> {
    let mut set = ContactSet::default();
    s.contacts(c, R, &mut set);
    set.iter().copied().collect()
}

/// Closest point on a segment in the x-z plane.
fn closest_on_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let (dx, dz) = (b.0 - a.0, b.1 - a.1);
    let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dz) / (dx * dx + dz * dz)).clamp(0.0, 1.0);
    (a.0 + t * dx, a.1 + t * dz)
}

fn closest_on_polyline(p: (f64, f64), pts: &[(f64, f64)]) -> (f64, f64) {
    pts.windows(2)
        .map(|s| closest_on_segment(p, s[0], s[1]))
        .min_by(|a, b| ((a.0 - p.0).hypot(a.1 - p.1)).total_cmp(&(b.0 - p.0).hypot(b.1 - p.1)))
        .unwrap()
}

#[test]
fn flat_wall_placed_in_the_world_matches_the_plane_distance() {
    let s = Surface::new(SurfaceKind::Flat, paper_wall_placement(), R, "s").unwrap();
    let mut rng = SplitMix64::new(1);
    for _ in 0..2000 {
        let y = -0.15 + 0.18 * (rng.next_f64() - 0.5);
        let z = 0.75 + 0.38 * (rng.next_f64() - 0.5);
        let x = 0.60 - 2.0 * R + 3.0 * R * rng.next_f64(); // from clear of the wall to deep in it
        let c = contacts_of(&s, DVec3::new(x, y, z));
        let expect_depth = R - (0.60 - x);
        if expect_depth <= 0.0 {
            assert!(c.is_empty(), "contact above the surface at x = {x}");
        } else {
            assert_eq!(c.len(), 1);
            assert!((c[0].depth_m - expect_depth).abs() < 1e-15);
            assert!((c[0].normal_world - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-15);
            assert!((c[0].point_world - DVec3::new(0.60, y, z)).length() < 1e-12);
        }
    }
    // Beyond the part's extent there is nothing to touch.
    assert!(contacts_of(&s, DVec3::new(0.601, -0.15, 1.2)).is_empty());
}

#[test]
fn crack_matches_the_analytic_profile_at_edges_slopes_and_bottom() {
    let s = crack();
    let left = [(-0.2, 0.0), (-0.05, 0.0), (0.0, -0.02)];
    let right = [(0.0, -0.02), (0.05, 0.0), (0.2, 0.0)];
    let mut rng = SplitMix64::new(2);
    let mut checked = [0usize; 3]; // one contact, two contacts, none
    // Dense around the lips (x = -0.05, 0.05) and the bottom (x = 0), plus uniform samples.
    let mut xs: Vec<f64> = (0..3000).map(|_| -0.19 + 0.38 * rng.next_f64()).collect();
    for centre in [-0.05, 0.0, 0.05] {
        xs.extend((0..1000).map(|_| centre + 3.0 * R * (2.0 * rng.next_f64() - 1.0)));
    }
    for x in xs {
        let h = s.height_at(x);
        // Ball centres from touching deeply (0.5 R above the surface) to clear (1.5 R above).
        let z = h + R * (0.5 + rng.next_f64());
        let p = (x, z);
        let mut expect = Vec::new();
        for group in [&left[..], &right[..]] {
            let q = closest_on_polyline(p, group);
            let d = (p.0 - q.0).hypot(p.1 - q.1);
            if R - d > 0.0 {
                expect.push((q, R - d));
            }
        }
        let got = contacts_of(&s, DVec3::new(x, 0.01, z));
        assert_eq!(got.len(), expect.len(), "x = {x}, z = {z}: {got:?} vs {expect:?}");
        checked[match got.len() {
            1 => 0,
            2 => 1,
            _ => 2,
        }] += 1;
        for (g, (q, depth)) in got.iter().zip(&expect) {
            assert!((g.depth_m - depth).abs() < 1e-12, "depth at x = {x}");
            assert!(
                (g.point_world - DVec3::new(q.0, 0.01, q.1)).length() < 1e-12,
                "point at x = {x}"
            );
            let n = (DVec3::new(x, 0.01, z) - g.point_world).normalize();
            assert!((g.normal_world - n).length() < 1e-9, "normal at x = {x}");
        }
    }
    assert!(checked.iter().all(|&k| k > 50), "every case exercised: {checked:?}");
    // In the bottom, on the bisector, both faces push equally.
    let bottom_ball = DVec3::new(0.0, 0.0, -0.02 + 0.9 * R / (0.05f64.atan2(0.02)).sin());
    let two = contacts_of(&s, bottom_ball);
    assert_eq!(two.len(), 2);
    assert!((two[0].depth_m - two[1].depth_m).abs() < 1e-12);
    assert!((two[0].normal_world.x + two[1].normal_world.x).abs() < 1e-12);
}

fn parry_depth(trimesh: &TriMesh, c: DVec3) -> Option<f64> {
    let ball = Ball::new(R);
    parry3d_f64::query::contact(&Pose::identity(), trimesh, &Pose::from_translation(c), &ball, 0.0)
        .unwrap()
        .map(|k| -k.dist)
}

/// Independent reference: parry's own ball-vs-TriMesh on a fine mesh of the same surface (the
/// sinusoid and the curved sheet are analytic in our code, the crack is parry's cuboids).
#[test]
fn sinusoid_crack_and_curved_sheet_agree_with_parry_trimesh() {
    let sine = Surface::new(
        SurfaceKind::Sinusoid {
            amplitude_m: 0.01,
            wavelength_m: 0.2,
            phase_rad: 0.3,
        },
        local_placement([-0.2, 0.2]),
        R,
        "s",
    )
    .unwrap();
    let curved = Surface::new(
        SurfaceKind::CurvedSheet {
            radius_m: 0.8,
            center_x_m: 0.05,
        },
        local_placement([-0.2, 0.2]),
        R,
        "s",
    )
    .unwrap();
    // 20000 samples per metre: chord sag A k^2 dx^2 / 8 = 1.2e-8 m on the sine, dx^2 / (8 r) =
    // 3.9e-10 m on the sheet.
    for (surface, samples, tol) in [
        (&sine, 20_000.0, 5e-8),
        (&crack(), 1.0, 1e-12),
        (&curved, 20_000.0, 5e-9),
    ] {
        let mesh = surface.mesh(samples);
        let trimesh = TriMesh::new(mesh.positions.clone(), mesh.triangles.clone()).unwrap();
        let mut rng = SplitMix64::new(3);
        let mut compared = 0;
        for _ in 0..300 {
            let x = -0.18 + 0.36 * rng.next_f64();
            let z = surface.height_at(x) + R * (0.2 + 0.7 * rng.next_f64());
            let c = DVec3::new(x, 0.0, z);
            let ours = contacts_of(surface, c).iter().map(|k| k.depth_m).fold(0.0, f64::max);
            if let Some(theirs) = parry_depth(&trimesh, c) {
                assert!((ours - theirs).abs() < tol, "x = {x}: ours {ours} parry {theirs}");
                compared += 1;
            }
        }
        assert!(compared > 250);
    }
}

#[test]
fn sinusoid_matches_a_brute_force_closest_point() {
    let (a, lambda, phase) = (0.008, 0.15, -1.0);
    let s = Surface::new(
        SurfaceKind::Sinusoid {
            amplitude_m: a,
            wavelength_m: lambda,
            phase_rad: phase,
        },
        local_placement([-0.3, 0.3]),
        R,
        "s",
    )
    .unwrap();
    let k = std::f64::consts::TAU / lambda;
    let mut rng = SplitMix64::new(4);
    for _ in 0..500 {
        let x = -0.25 + 0.5 * rng.next_f64();
        let z = a * (k * x + phase).sin() + R * (0.1 + 1.3 * rng.next_f64());
        // Brute force: the nearest of 20001 samples within +-2R, then a golden-section polish.
        let dist = |u: f64| (u - x).hypot(a * (k * u + phase).sin() - z);
        let best = (0..=20_000)
            .map(|i| x - 2.0 * R + 4.0 * R * f64::from(i) / 20_000.0)
            .min_by(|p, q| dist(*p).total_cmp(&dist(*q)))
            .unwrap();
        let (mut lo, mut hi) = (best - 4.0 * R / 20_000.0, best + 4.0 * R / 20_000.0);
        for _ in 0..100 {
            let m1 = lo + (hi - lo) * 0.382;
            let m2 = lo + (hi - lo) * 0.618;
            if dist(m1) < dist(m2) { hi = m2 } else { lo = m1 }
        }
        let expect = R - dist(0.5 * (lo + hi));
        let got = contacts_of(&s, DVec3::new(x, 0.0, z));
        if expect > 1e-12 {
            assert_eq!(got.len(), 1, "x {x} z {z}");
            assert!(
                (got[0].depth_m - expect).abs() < 1e-10,
                "x {x}: {} vs {expect}",
                got[0].depth_m
            );
        } else if expect < -1e-12 {
            assert!(got.is_empty());
        }
    }
}

#[test]
fn curved_sheet_is_a_circle() {
    let s = Surface::new(
        SurfaceKind::CurvedSheet {
            radius_m: 0.8,
            center_x_m: 0.05,
        },
        local_placement([-0.2, 0.3]),
        R,
        "s",
    )
    .unwrap();
    let mut rng = SplitMix64::new(5);
    for _ in 0..1000 {
        let x = -0.19 + 0.48 * rng.next_f64();
        let z = s.height_at(x) + R * (2.0 * rng.next_f64() - 0.5);
        let d = (x - 0.05).hypot(z + 0.8) - 0.8;
        let got = contacts_of(&s, DVec3::new(x, 0.0, z));
        if R - d > 0.0 {
            assert!((got[0].depth_m - (R - d)).abs() < 1e-13);
            let n = DVec3::new(x - 0.05, 0.0, z + 0.8).normalize();
            assert!((got[0].normal_world - n).length() < 1e-12);
        } else {
            assert!(got.is_empty());
        }
    }
}

fn flat_env(schedule: StiffnessSchedule, damping: f64) -> Environment {
    let s = Surface::new(SurfaceKind::Flat, local_placement([-1.0, 1.0]), R, "s").unwrap();
    Environment::new(
        s,
        ContactParams {
            stiffness: schedule,
            damping_n_s_per_m: damping,
            friction_coefficient: 0.0,
            friction_smoothing_m_per_s: 1e-3,
        },
        R,
        "environment",
    )
    .unwrap()
}

/// A 1-kg point mass pushed into the wall by 20 N settles at depth F / k_e; after the paper's
/// stiffness switch at 3 s the same depth produces twice the force (and the mass settles at half
/// the depth).
#[test]
fn point_mass_settles_at_f_over_k_and_the_switch_doubles_the_force() {
    let schedule = StiffnessSchedule::PiecewiseTime {
        segments: vec![(0.0, 40_000.0), (3.0, 80_000.0)],
    };
    let env = flat_env(schedule, 400.0); // about critical damping at 40000 N/m for 1 kg
    let (m, push, dt) = (1.0, 20.0, 1e-4);
    let mut z = R + 0.001; // ball centre 1 mm clear of the wall
    let mut v = 0.0;
    let mut t = 0.0;
    let mut depth_before = 0.0;
    while t < 6.0 {
        let r = env.reaction(
            &env.params.stiffness,
            t,
            DVec3::new(0.0, 0.0, z),
            DVec3::new(0.0, 0.0, v),
        );
        let a = (r.force_on_robot_world.z - push) / m;
        v += dt * a;
        z += dt * v;
        t += dt;
        if (t - 2.9).abs() < 0.5 * dt {
            depth_before = R - z;
        }
    }
    let depth_after = R - z;
    assert!((depth_before - push / 40_000.0).abs() < 1e-9, "{depth_before}");
    assert!((depth_after - push / 80_000.0).abs() < 1e-9, "{depth_after}");
    let fixed = DVec3::new(0.0, 0.0, R - 5e-4);
    let f1 = env
        .reaction(&env.params.stiffness, 2.999, fixed, DVec3::ZERO)
        .normal_force_n;
    let f2 = env
        .reaction(&env.params.stiffness, 3.0, fixed, DVec3::ZERO)
        .normal_force_n;
    assert!((f1 - 20.0).abs() < 1e-9 && (f2 - 40.0).abs() < 1e-9, "{f1} {f2}");
}

#[test]
fn contact_never_pulls_and_friction_opposes_sliding() {
    let mut env = flat_env(
        StiffnessSchedule::Constant {
            stiffness_n_per_m: 10_000.0,
        },
        500.0,
    );
    // Leaving fast: the damper would pull; the law clamps at zero.
    let r = env.reaction(
        &env.params.stiffness,
        0.0,
        DVec3::new(0.0, 0.0, R - 1e-4),
        DVec3::new(0.0, 0.0, 1.0),
    );
    assert_eq!(r.normal_force_n, 0.0);
    assert!(r.in_contact());
    env.params.friction_coefficient = 0.3;
    env.params.damping_n_s_per_m = 0.0;
    let r = env.reaction(
        &env.params.stiffness,
        0.0,
        DVec3::new(0.0, 0.0, R - 1e-3),
        DVec3::new(0.2, 0.0, 0.0),
    );
    assert!((r.force_on_robot_world - DVec3::new(-3.0, 0.0, 10.0)).length() < 1e-12);
}

#[test]
fn region_stiffness_applies_by_local_x() {
    let schedule = StiffnessSchedule::Regions {
        default_n_per_m: 1000.0,
        regions: vec![StiffnessRegion {
            x_range_m: [0.1, 0.2],
            stiffness_n_per_m: 5000.0,
        }],
    };
    let env = flat_env(schedule, 0.0);
    let f = |x: f64| {
        env.reaction(&env.params.stiffness, 0.0, DVec3::new(x, 0.0, R - 1e-3), DVec3::ZERO)
            .normal_force_n
    };
    assert!((f(0.0) - 1.0).abs() < 1e-12 && (f(0.15) - 5.0).abs() < 1e-12);
}

#[test]
fn sensor_is_deterministic_noisy_and_filtered() {
    let rot = glam::DMat3::from_rotation_z(0.5);
    let truth = DVec3::new(0.0, 0.0, 20.0);
    let mut clean = ForceSensor::new(1);
    assert!(
        (clean.sample(&SensorParams::default(), DVec3::new(3.0, 0.0, 0.0), &rot, 1e-3)
            - rot.transpose() * DVec3::new(3.0, 0.0, 0.0))
        .length()
            < 1e-15
    );
    let params = SensorParams {
        noise_std_n: 0.5,
        ..SensorParams::default()
    };
    let run = |seed| {
        let mut s = ForceSensor::new(seed);
        (0..20_000)
            .map(|_| s.sample(&params, truth, &glam::DMat3::IDENTITY, 1e-3).z)
            .collect::<Vec<_>>()
    };
    let a = run(9);
    assert_eq!(a, run(9));
    assert_ne!(a, run(10));
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    let std = (a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
    assert!((mean - 20.0).abs() < 0.02 && (std - 0.5).abs() < 0.02, "{mean} {std}");
    // First-order low-pass: 63.2 % of a step after one time constant.
    let fc = 10.0;
    let lp_params = SensorParams {
        cutoff_hz: Some(fc),
        ..SensorParams::default()
    };
    let mut lp = ForceSensor::new(1);
    lp.sample(&lp_params, DVec3::ZERO, &glam::DMat3::IDENTITY, 1e-3);
    let tau = 1.0 / (std::f64::consts::TAU * fc);
    let steps = (tau / 1e-3).round() as usize;
    let mut y = DVec3::ZERO;
    for _ in 0..steps {
        y = lp.sample(&lp_params, truth, &glam::DMat3::IDENTITY, 1e-3);
    }
    let expect = 20.0 * (1.0 - (-(steps as f64) * 1e-3 / tau).exp());
    assert!((y.z - expect).abs() < 1e-9, "{} vs {expect}", y.z);
    // Bias adds in the sensor's axes; a 250 Hz sensor read at 1 kHz holds each sample 4 steps.
    let slow = SensorParams {
        bias_n: Some([0.5, -0.25, 1.0]),
        sample_rate_hz: Some(250.0),
        ..SensorParams::default()
    };
    let mut s = ForceSensor::new(1);
    let ramp: Vec<f64> = (0..12)
        .map(|k| {
            s.sample(&slow, DVec3::new(0.0, 0.0, f64::from(k)), &glam::DMat3::IDENTITY, 1e-3)
                .z
        })
        .collect();
    assert_eq!(ramp, [1.0, 1.0, 1.0, 1.0, 5.0, 5.0, 5.0, 5.0, 9.0, 9.0, 9.0, 9.0]);
    let x = s.sample(&slow, DVec3::ZERO, &glam::DMat3::IDENTITY, 1e-3).x;
    assert_eq!(x, 0.5);
}

#[test]
fn bad_parameters_name_the_field() {
    let p = || local_placement([-0.2, 0.2]);
    let err = |kind: SurfaceKind| Surface::new(kind, p(), R, "environment").unwrap_err().to_string();
    let e = err(SurfaceKind::Sinusoid {
        amplitude_m: 0.01,
        wavelength_m: 0.0,
        phase_rad: 0.0,
    });
    assert!(e.starts_with("environment.surface.wavelength_m = 0: "), "{e}");
    let e = err(SurfaceKind::Crack {
        center_x_m: 0.0,
        half_width_m: 0.05,
        depth_m: 0.03,
        thickness_m: 0.02,
    });
    assert!(
        e.contains("environment.surface.thickness_m = 0.02") && e.contains("thicker than the crack is deep"),
        "{e}"
    );
    let e = err(SurfaceKind::CurvedSheet {
        radius_m: 0.1,
        center_x_m: 0.0,
    });
    assert!(e.contains("environment.surface.radius_m"), "{e}");
    let schedule = StiffnessSchedule::Constant {
        stiffness_n_per_m: -5.0,
    };
    let e = schedule.validate("environment.stiffness").unwrap_err().to_string();
    assert_eq!(
        e,
        "environment.stiffness.stiffness_n_per_m = -5: a positive stiffness in N/m"
    );
    let e = StiffnessSchedule::PiecewiseTime {
        segments: vec![(0.0, 1.0), (0.0, 2.0)],
    }
    .validate("k")
    .unwrap_err()
    .to_string();
    assert!(e.contains("k.segments[1]") && e.contains("increase"), "{e}");
    let mut far = p();
    far.origin_m = [5.0, 0.0, 0.0];
    let s = Surface::new(SurfaceKind::Flat, far, R, "environment").unwrap();
    let e = check_reachable(&s, DVec3::new(0.0, 0.0, 0.6718), 0.9, "environment.placement")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("environment.placement.origin_m = [5.0, 0.0, 0.0]: a surface the arm can reach"),
        "{e}"
    );
    let e = Surface::new(
        SurfaceKind::Flat,
        SurfacePlacement {
            normal: [0.0, 0.0, 0.0],
            ..p()
        },
        R,
        "environment",
    )
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("environment.placement.normal"), "{e}");
}

#[test]
fn meshes_cover_the_surface_and_face_outward() {
    for surface in [
        crack(),
        Surface::new(
            SurfaceKind::Sinusoid {
                amplitude_m: 0.01,
                wavelength_m: 0.1,
                phase_rad: 0.0,
            },
            local_placement([-0.2, 0.2]),
            R,
            "s",
        )
        .unwrap(),
    ] {
        let m = surface.mesh(500.0);
        assert_eq!(m.positions.len(), m.normals.len());
        // Each top-facing triangle's winding agrees with its vertex normals.
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let n = (b - a).cross(c - a);
            let vn = m.normals[t[0] as usize];
            assert!(n.dot(vn) > 0.0, "triangle {t:?} faces inward");
        }
    }
}
