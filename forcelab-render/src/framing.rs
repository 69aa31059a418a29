//! What a camera frames: a scene's outline points (each visual's box placed at a frame, the
//! surface mesh's vertices), their bounds, and the default and fitted cameras built on them.

use glam::Vec3;
use sim_core::description::Shape;
use sim_core::scene::{SceneFrame, SceneStatic};
use sim_core::spatial::Iso;

use crate::camera::OrbitCamera;
use crate::mat4;

/// The box a shape occupies in its own frame, m (min, max).
fn shape_bounds(shape: &Shape) -> (Vec3, Vec3) {
    let half = match shape {
        Shape::Box { size_m } => 0.5 * Vec3::from(size_m.map(|s| s as f32)),
        Shape::Cylinder { radius_m, length_m } => Vec3::new(*radius_m as f32, *radius_m as f32, 0.5 * *length_m as f32),
        Shape::Sphere { radius_m } => Vec3::splat(*radius_m as f32),
        Shape::Mesh { scale, mesh, .. } => {
            let s = Vec3::from(scale.map(|s| s as f32));
            let (a, b) = (Vec3::from(mesh.bounds.0) * s, Vec3::from(mesh.bounds.1) * s);
            return (a.min(b), a.max(b));
        }
    };
    (-half, half)
}

/// The points that outline the scene: the 8 corners of every visual's own box, placed at
/// `frame`, and the surface mesh's vertices; world frame, m.
pub fn scene_points(stat: &SceneStatic, frame: &SceneFrame) -> Vec<Vec3> {
    let mut points = Vec::with_capacity(8 * stat.visuals.len() + stat.surface.positions.len());
    for v in &stat.visuals {
        let world_from_body = v
            .body
            .and_then(|b| frame.world_from_body.get(b))
            .copied()
            .unwrap_or(Iso::IDENTITY);
        let m = mat4(&world_from_body) * mat4(&v.body_from_visual);
        let (a, b) = shape_bounds(&v.shape);
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { a.x } else { b.x },
                if i & 2 == 0 { a.y } else { b.y },
                if i & 4 == 0 { a.z } else { b.z },
            );
            points.push(m.transform_point3(corner));
        }
    }
    points.extend(stat.surface.positions.iter().map(|p| p.as_vec3()));
    points
}

/// The world-frame box around [`scene_points`] (a unit box at the origin for an empty scene).
pub fn scene_bounds(stat: &SceneStatic, frame: &SceneFrame) -> (Vec3, Vec3) {
    let points = scene_points(stat, frame);
    if points.is_empty() {
        return (Vec3::splat(-0.5), Vec3::splat(0.5));
    }
    points
        .iter()
        .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        })
}

/// The default camera: the default angles, framing the arm (at `frame`) and the surface.
pub fn default_camera(stat: &SceneStatic, frame: &SceneFrame) -> OrbitCamera {
    let (lo, hi) = scene_bounds(stat, frame);
    OrbitCamera::framing(lo, hi)
}

/// The default angles, as close as the arm (at `frame`) and the surface allow in a viewport of
/// `aspect` (width / height): what the GUI shows on load and on F.
pub fn framing_camera(stat: &SceneStatic, frame: &SceneFrame, aspect: f32) -> OrbitCamera {
    let (lo, hi) = scene_bounds(stat, frame);
    OrbitCamera::framing_points(0.5 * (lo + hi), &scene_points(stat, frame), aspect)
}
