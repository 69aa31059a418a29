//! An orbit camera for a z-up world: it looks at a target from a yaw (about world z, from +x),
//! a pitch (above the horizon) and a distance, and is moved by orbiting, panning and zooming
//! (the GUI's mouse drags and wheel). `framing` gives a default that shows given bounds.

use glam::{Mat4, Vec3, Vec4Swizzles};

/// Orbit/pan/zoom camera, perspective projection, right-handed, z up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at, world frame, m.
    pub target_world_m: Vec3,
    /// Azimuth of the eye about world z, measured from +x, radians.
    pub yaw_rad: f32,
    /// Elevation of the eye above the target's horizontal plane, radians.
    pub pitch_rad: f32,
    /// Eye-to-target distance, m.
    pub distance_m: f32,
    /// Vertical field of view, radians.
    pub fov_y_rad: f32,
}

/// The pitch stays inside (-89°, 89°) so the view never flips over the pole.
const PITCH_LIMIT_RAD: f32 = 89.0 * std::f32::consts::PI / 180.0;

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target_world_m: Vec3::new(0.4, 0.0, 0.3),
            // From the front left of the arm, a little above: the side of a wall facing the arm.
            yaw_rad: (-125.0f32).to_radians(),
            pitch_rad: 18.0f32.to_radians(),
            distance_m: 2.0,
            fov_y_rad: 40.0f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    /// A camera at the default angles that shows the box `lo..hi` whole, at any aspect ratio
    /// from 1:1 to 2:1.
    pub fn framing(lo: Vec3, hi: Vec3) -> Self {
        let mut camera = Self {
            target_world_m: 0.5 * (lo + hi),
            ..Self::default()
        };
        let radius = (0.5 * (hi - lo).length()).max(0.05);
        camera.distance_m = 1.1 * radius / (0.5 * camera.fov_y_rad).sin();
        camera
    }

    /// A camera at the default angles as close as it can be while every corner of the box
    /// `lo..hi` stays inside 90 % of a `aspect` (width / height) viewport: tighter than
    /// [`Self::framing`], whose bounding sphere leaves a box's long thin parts small.
    pub fn framing_box(lo: Vec3, hi: Vec3, aspect: f32) -> Self {
        let corners: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                )
            })
            .collect();
        Self::framing_points(0.5 * (lo + hi), &corners, aspect)
    }

    /// A camera at the default angles looking at `target`, as close as it can be while every
    /// point stays inside 90 % of a viewport of `aspect` (width / height).
    pub fn framing_points(target: Vec3, points: &[Vec3], aspect: f32) -> Self {
        let mut camera = Self {
            target_world_m: target,
            ..Self::default()
        };
        let (sy, cy) = camera.yaw_rad.sin_cos();
        let (sp, cp) = camera.pitch_rad.sin_cos();
        let to_eye = Vec3::new(cp * cy, cp * sy, sp);
        let right = (-to_eye).cross(Vec3::Z).normalize_or_zero();
        let up = right.cross(-to_eye);
        let tan_y = 0.9 * (0.5 * camera.fov_y_rad).tan();
        let tan_x = tan_y * aspect.max(0.1);
        let mut distance: f32 = 0.05;
        for p in points {
            let c = *p - target;
            // The point's depth in front of the eye is distance - c.to_eye.
            let toward_eye = c.dot(to_eye);
            distance = distance
                .max(toward_eye + c.dot(up).abs() / tan_y)
                .max(toward_eye + c.dot(right).abs() / tan_x)
                // and never behind the eye.
                .max(toward_eye + 0.05);
        }
        camera.distance_m = distance;
        camera
    }

    /// Eye position, world frame, m.
    pub fn eye_world_m(&self) -> Vec3 {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        self.target_world_m + self.distance_m * Vec3::new(cp * cy, cp * sy, sp)
    }

    /// `view_from_world`.
    pub fn view_from_world(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye_world_m(), self.target_world_m, Vec3::Z)
    }

    /// `clip_from_world` for a viewport of `width_px` x `height_px` (depth 0..1, as wgpu).
    pub fn clip_from_world(&self, width_px: u32, height_px: u32) -> Mat4 {
        let aspect = width_px.max(1) as f32 / height_px.max(1) as f32;
        let near = (0.01 * self.distance_m).max(1e-3);
        let far = 100.0 * self.distance_m.max(0.1);
        // wgpu clip space: depth 0..1, y up (the "directx" convention).
        glam::camera::rh::proj::directx::perspective(self.fov_y_rad, aspect, near, far) * self.view_from_world()
    }

    /// Pixel coordinates (x right, y down, from the top-left corner) of a world point, or None
    /// when it is behind the camera.
    pub fn project_px(&self, point_world_m: Vec3, width_px: u32, height_px: u32) -> Option<(f32, f32)> {
        let clip = self.clip_from_world(width_px, height_px) * point_world_m.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.xyz() / clip.w;
        Some((
            (0.5 * ndc.x + 0.5) * width_px as f32,
            (0.5 - 0.5 * ndc.y) * height_px as f32,
        ))
    }

    /// Orbits by the given yaw and pitch increments, radians.
    pub fn orbit(&mut self, d_yaw_rad: f32, d_pitch_rad: f32) {
        self.yaw_rad = (self.yaw_rad + d_yaw_rad).rem_euclid(std::f32::consts::TAU);
        self.pitch_rad = (self.pitch_rad + d_pitch_rad).clamp(-PITCH_LIMIT_RAD, PITCH_LIMIT_RAD);
    }

    /// Pans the target in the view plane by a fraction of the view height (a drag of the whole
    /// viewport height moves the target by the visible height at the target's depth).
    pub fn pan(&mut self, right_fraction: f32, up_fraction: f32) {
        let view_height_m = 2.0 * self.distance_m * (0.5 * self.fov_y_rad).tan();
        let forward = (self.target_world_m - self.eye_world_m()).normalize_or_zero();
        let right = forward.cross(Vec3::Z).normalize_or_zero();
        let up = right.cross(forward);
        self.target_world_m += view_height_m * (-right_fraction * right + up_fraction * up);
    }

    /// Zooms: multiplies the distance by `factor` (< 1 moves closer), kept within 1 cm..1 km.
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m * factor).clamp(0.01, 1000.0);
        }
    }

    /// Parses `yaw=DEG,pitch=DEG,distance=M,target=X;Y;Z` (any subset; the rest keep their
    /// current values). Errors name the part and what was expected.
    pub fn apply_spec(&mut self, spec: &str) -> Result<(), String> {
        for part in spec.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| format!("camera part `{part}`: expected KEY=VALUE"))?;
            let number = |v: &str| -> Result<f32, String> {
                v.trim()
                    .parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| format!("camera `{key}`: expected a number, got `{v}`"))
            };
            match key.trim() {
                "yaw" => self.yaw_rad = number(value)?.to_radians(),
                "pitch" => {
                    let p = number(value)?;
                    if p.abs() >= 89.0 {
                        return Err(format!("camera `pitch`: expected -89..89 degrees, got {p}"));
                    }
                    self.pitch_rad = p.to_radians();
                }
                "distance" => {
                    let d = number(value)?;
                    if d <= 0.0 {
                        return Err(format!("camera `distance`: expected metres > 0, got {d}"));
                    }
                    self.distance_m = d;
                }
                "fov" => {
                    let f = number(value)?;
                    if !(1.0..=170.0).contains(&f) {
                        return Err(format!("camera `fov`: expected 1..170 degrees, got {f}"));
                    }
                    self.fov_y_rad = f.to_radians();
                }
                "target" => {
                    let xyz: Vec<f32> = value.split(';').map(number).collect::<Result<_, _>>()?;
                    let [x, y, z] = xyz[..] else {
                        return Err(format!("camera `target`: expected X;Y;Z in metres, got `{value}`"));
                    };
                    self.target_world_m = Vec3::new(x, y, z);
                }
                other => {
                    return Err(format!(
                        "unknown camera key `{other}`: expected yaw, pitch, distance, fov or target"
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn target_projects_to_the_centre_and_framing_keeps_bounds_inside() {
        let lo = Vec3::new(-0.2, -0.5, 0.0);
        let hi = Vec3::new(0.9, 0.5, 1.1);
        let cam = OrbitCamera::framing(lo, hi);
        let (x, y) = cam.project_px(cam.target_world_m, 640, 360).unwrap();
        assert!((x - 320.0).abs() < 1e-3 && (y - 180.0).abs() < 1e-3);
        for i in 0..8 {
            let corner = Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            );
            let (x, y) = cam.project_px(corner, 640, 640).unwrap();
            assert!(
                (0.0..640.0).contains(&x) && (0.0..640.0).contains(&y),
                "{corner} -> {x},{y}"
            );
        }
    }

    /// The tight framing keeps every corner inside the viewport, touches its 90 % margin with
    /// one of them, and comes closer than the bounding sphere's.
    #[test]
    fn the_box_framing_fits_the_corners_to_the_viewport() {
        let lo = Vec3::new(-0.3, -0.3, 0.0);
        let hi = Vec3::new(1.0, 0.4, 1.2);
        for (w, h) in [(660u32, 375u32), (400, 400), (300, 600)] {
            let cam = OrbitCamera::framing_box(lo, hi, w as f32 / h as f32);
            let mut widest = 0.0f32;
            for i in 0..8 {
                let corner = Vec3::new(
                    if i & 1 == 0 { lo.x } else { hi.x },
                    if i & 2 == 0 { lo.y } else { hi.y },
                    if i & 4 == 0 { lo.z } else { hi.z },
                );
                let (x, y) = cam.project_px(corner, w, h).unwrap();
                assert!(
                    (0.0..w as f32).contains(&x) && (0.0..h as f32).contains(&y),
                    "{w}x{h}: {corner} -> {x},{y}"
                );
                let fx = (x - 0.5 * w as f32).abs() / (0.5 * w as f32);
                let fy = (y - 0.5 * h as f32).abs() / (0.5 * h as f32);
                widest = widest.max(fx).max(fy);
            }
            assert!(
                (0.85..=0.91).contains(&widest),
                "{w}x{h}: the farthest corner at {widest} of the half-view"
            );
            if w >= h {
                // (The sphere's framing promises 1:1 to 2:1 only; a tall view needs more room.)
                assert!(cam.distance_m < OrbitCamera::framing(lo, hi).distance_m);
            }
        }
    }

    #[test]
    fn orbit_keeps_distance_and_clamps_pitch_pan_moves_target_zoom_scales() {
        let mut cam = OrbitCamera::default();
        let d = (cam.eye_world_m() - cam.target_world_m).length();
        cam.orbit(1.0, 10.0);
        assert!((cam.pitch_rad - PITCH_LIMIT_RAD).abs() < 1e-6);
        assert!(((cam.eye_world_m() - cam.target_world_m).length() - d).abs() < 1e-5);
        let before = cam.target_world_m;
        cam.pitch_rad = 0.0;
        cam.pan(0.0, 0.5);
        assert!(cam.target_world_m.z > before.z, "panning up raises the target");
        cam.zoom(0.5);
        assert!((cam.distance_m - 0.5 * d).abs() < 1e-5);
        cam.zoom(f32::NAN);
        assert!((cam.distance_m - 0.5 * d).abs() < 1e-5);
    }

    #[test]
    fn spec_parses_and_rejects_with_names() {
        let mut cam = OrbitCamera::default();
        cam.apply_spec("yaw=90, pitch=30, distance=1.5, target=0.1;0.2;0.3")
            .unwrap();
        assert!((cam.yaw_rad - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(cam.distance_m, 1.5);
        assert_eq!(cam.target_world_m, Vec3::new(0.1, 0.2, 0.3));
        assert!(
            cam.apply_spec("zoom=2")
                .unwrap_err()
                .contains("unknown camera key `zoom`")
        );
        assert!(cam.apply_spec("pitch=95").unwrap_err().contains("pitch"));
        assert!(cam.apply_spec("distance=-1").unwrap_err().contains("distance"));
        assert!(cam.apply_spec("target=1;2").unwrap_err().contains("X;Y;Z"));
        assert!(cam.apply_spec("yaw").unwrap_err().contains("KEY=VALUE"));
    }
}
