//! The offscreen renderer on the software adapter: golden images of a few scenes (tolerances in
//! `forcelab_tests`' one helper, regenerated with UPDATE_SNAPSHOTS=1) and properties of the
//! rendered images that hold whatever the rasteriser: the arm's pixels move between two
//! times, the force arrow appears at the projected contact point, the ghost arm shows.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::Mutex;

use forcelab::cli::render_cmd::advance;
use forcelab::render::camera::OrbitCamera;
use forcelab::render::offscreen::Offscreen;
use forcelab::render::{SceneView, default_camera};
use forcelab::tip_path::TipPath;
use forcelab_tests::{SNAPSHOT_CHANNEL_THRESHOLD, assert_snapshot};
use sim_core::scene::SceneFrame;
use sim_core::sim::Simulation;

const W: u32 = 320;
const H: u32 = 200;

/// One device for the whole test binary (opening one per test costs a second on lavapipe).
fn gpu() -> std::sync::MutexGuard<'static, Offscreen> {
    static GPU: std::sync::OnceLock<Mutex<Offscreen>> = std::sync::OnceLock::new();
    GPU.get_or_init(|| Mutex::new(Offscreen::new().expect("a GPU adapter (CI installs lavapipe)")))
        .lock()
        .unwrap_or_else(|e| e.into_inner())
}

fn sim(name: &str) -> Simulation {
    let loaded = forcelab::scenarios::load(std::path::Path::new(&format!("builtin:{name}"))).unwrap();
    Simulation::new(loaded).unwrap()
}

/// Simulates `name` to `t` and returns the sim, its frame and tip path.
fn at(name: &str, t: f64) -> (Simulation, SceneFrame, Vec<glam::DVec3>) {
    let mut s = sim(name);
    let mut path = TipPath::new(2.0, 60.0);
    advance(&mut s, t, &mut path).unwrap();
    let frame = s.scene_frame();
    let points = path.points().to_vec();
    (s, frame, points)
}

fn render(
    off: &mut Offscreen,
    s: &Simulation,
    frame: &SceneFrame,
    path: &[glam::DVec3],
    camera: &OrbitCamera,
) -> image::RgbaImage {
    off.renderer.set_scene(&s.scene_static(), frame);
    let view = SceneView {
        frame,
        tip_path_world_m: path,
        tip_path_force_n: &[],
        ghost_world_from_body: None,
    };
    off.capture(&view, camera, W, H).unwrap()
}

fn differs(a: &image::Rgba<u8>, b: &image::Rgba<u8>) -> bool {
    a.0.iter()
        .zip(b.0.iter())
        .any(|(x, y)| x.abs_diff(*y) > SNAPSHOT_CHANNEL_THRESHOLD)
}

fn differing_pixels(a: &image::RgbaImage, b: &image::RgbaImage) -> Vec<(u32, u32)> {
    a.enumerate_pixels()
        .filter(|(x, y, p)| differs(p, b.get_pixel(*x, *y)))
        .map(|(x, y, _)| (x, y))
        .collect()
}

#[test]
fn golden_images_of_the_paper_scenes() {
    let mut off = gpu();
    for (name, t) in [
        ("paper-crack-integral", 2.0),
        ("paper-sinusoid", 3.0),
        ("puma-curved-sheet", 2.0),
    ] {
        let (s, frame, path) = at(name, t);
        let camera = default_camera(&s.scene_static(), &frame);
        let image = render(&mut off, &s, &frame, &path, &camera);
        assert_snapshot(&format!("render-{name}"), &image);
    }
}

#[test]
fn the_arm_moves_between_two_times() {
    let mut off = gpu();
    let (s0, f0, _) = at("paper-crack-integral", 0.2);
    let (s1, f1, _) = at("paper-crack-integral", 5.5);
    let camera = default_camera(&s0.scene_static(), &f0);
    let a = render(&mut off, &s0, &f0, &[], &camera);
    let b = render(&mut off, &s1, &f1, &[], &camera);
    let moved = differing_pixels(&a, &b);
    assert!(moved.len() > 100, "only {} pixels changed", moved.len());
    // The change is where the tip went: around its projections at both times.
    for f in [&f0, &f1] {
        let (x, y) = camera.project_px(f.tip_world_m.as_vec3(), W, H).unwrap();
        let near = moved
            .iter()
            .filter(|(px, py)| (*px as f32 - x).abs() < 12.0 && (*py as f32 - y).abs() < 12.0)
            .count();
        assert!(near > 5, "no change near the tip at t = {}", f.time_s);
    }
    // A frame rendered twice is identical (deterministic).
    let again = render(&mut off, &s0, &f0, &[], &camera);
    assert_eq!(a.as_raw(), again.as_raw());
}

#[test]
fn the_force_arrow_starts_at_the_projected_contact_point() {
    let mut off = gpu();
    let (s, frame, _) = at("paper-crack-integral", 2.0);
    let contact = frame.contact.expect("in contact at 2 s");
    // A camera looking along the wall (the arrow is along -x, horizontal): from the side.
    let mut camera = default_camera(&s.scene_static(), &frame);
    camera.target_world_m = contact.point_world_m.as_vec3();
    camera.yaw_rad = (-90f32).to_radians();
    camera.pitch_rad = 10f32.to_radians();
    camera.distance_m = 0.6;
    let with = render(&mut off, &s, &frame, &[], &camera);
    let mut bare = frame.clone();
    bare.contact = None;
    let without = render(&mut off, &s, &bare, &[], &camera);
    let changed = differing_pixels(&with, &without);
    let scale = off.renderer.options.arrow_m_per_n as f64;
    let start = camera.project_px(contact.point_world_m.as_vec3(), W, H).unwrap();
    let mid = camera
        .project_px(
            (contact.point_world_m + 0.5 * scale * contact.force_measured_world_n).as_vec3(),
            W,
            H,
        )
        .unwrap();
    let near = |p: (f32, f32), r: f32| {
        changed
            .iter()
            .filter(|(x, y)| (*x as f32 - p.0).hypot(*y as f32 - p.1) < r)
            .count()
    };
    assert!(near(start, 4.0) > 0, "nothing drawn at the contact point {start:?}");
    assert!(near(mid, 3.0) > 0, "no arrow shaft half-way along the force {mid:?}");
    // The arrow's colour at mid-shaft is blue (measured) or red (desired): not the background.
    let p = with.get_pixel(mid.0.round() as u32, mid.1.round() as u32);
    assert!(p[2] > p[1] || p[0] > p[1], "mid-shaft pixel {p:?}");
}

#[test]
fn the_ghost_arm_is_drawn_translucent() {
    let mut off = gpu();
    let (s, frame, _) = at("paper-crack-integral", 1.0);
    let (_, other, _) = at("paper-crack-integral", 5.0);
    let camera = default_camera(&s.scene_static(), &frame);
    off.renderer.set_scene(&s.scene_static(), &frame);
    let draw = |off: &mut Offscreen, ghost: Option<&[sim_core::spatial::Iso]>| {
        let view = SceneView {
            frame: &frame,
            tip_path_world_m: &[],
            tip_path_force_n: &[],
            ghost_world_from_body: ghost,
        };
        off.capture(&view, &camera, W, H).unwrap()
    };
    let plain = draw(&mut off, None);
    let ghosted = draw(&mut off, Some(&other.world_from_body));
    let changed = differing_pixels(&plain, &ghosted);
    assert!(changed.len() > 50, "{} pixels", changed.len());
    // Translucent: an opaque ghost covers what is behind it differently.
    off.renderer.options.ghost_alpha = 1.0;
    let opaque = draw(&mut off, Some(&other.world_from_body));
    off.renderer.options.ghost_alpha = forcelab::render::DrawOptions::default().ghost_alpha;
    let by_alpha = differing_pixels(&ghosted, &opaque);
    assert!(
        by_alpha.len() > 20,
        "alpha made no difference ({} pixels)",
        by_alpha.len()
    );
}
