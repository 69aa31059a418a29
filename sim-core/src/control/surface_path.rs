//! Tool paths on the part: a polyline or a raster (zig-zag) given in the part's own (x, y), or
//! 3-D points, projected onto the surface along a direction, resampled every millimetre, with
//! the surface normal, the direction of travel and the tool orientation at each sample.
//!
//! The task frame moves with the path: at the reference's arc length s the force axis is the
//! surface normal there (into the part), the path axis the direction of travel and the lateral
//! axis their cross product. The tool axis (flange to ball) follows the normal, turned by the
//! smallest rotation from the start orientation (so the tool does not spin about its own
//! axis), tilted by a lead angle towards the part's +x and a tilt angle towards its +y (fixed
//! directions of the part, so that a zig-zag does not rock the tool at every turn). The motion
//! along the path comes to rest at every vertex of the pattern, with the acceleration limited
//! ([`super::PathPlan::motion`]).

use glam::{DMat3, DQuat, DVec3};
use serde::{Deserialize, Serialize};

use crate::contact::{EnvironmentError, Surface};
pub use forcelab_control::surface_path::{PathPoint, PathSample, SurfacePath};

/// Most samples a path may have (200 m at 1 mm).
pub const MAX_PATH_SAMPLES: usize = 200_000;

/// A path on the surface, as a scenario gives it (`[task.surface_path]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfacePathSpec {
    /// The pattern.
    pub pattern: PathPattern,
    /// Acceleration limit along the path, m/s^2.
    #[serde(default = "default_acceleration")]
    pub acceleration_m_per_s2: f64,
    /// Direction the pattern is projected along, part frame (default straight down, -z).
    #[serde(default = "down")]
    pub project_direction: [f64; 3],
    /// Tool axis tilted towards the part's +x by this angle, rad.
    #[serde(default)]
    pub lead_angle_rad: f64,
    /// Tool axis tilted towards the part's +y by this angle, rad.
    #[serde(default)]
    pub tilt_angle_rad: f64,
    /// Added to f_d along the path: (arc length m, offset N) pairs, linear in between, held
    /// beyond the ends (default: none).
    #[serde(default)]
    pub force_offset_along_path: Vec<[f64; 2]>,
    /// Resampling step, m.
    #[serde(default = "default_spacing")]
    pub sample_spacing_m: f64,
}

fn default_acceleration() -> f64 {
    0.5
}

fn down() -> [f64; 3] {
    [0.0, 0.0, -1.0]
}

fn default_spacing() -> f64 {
    1e-3
}

/// How the path is drawn on the part.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PathPattern {
    /// Vertices in the part's (x, y), m.
    Polyline {
        /// (x, y) per vertex, m.
        points_m: Vec<[f64; 2]>,
    },
    /// 3-D points in the part's frame, m, each projected along the projection direction.
    Points {
        /// (x, y, z) per vertex, m.
        points_m: Vec<[f64; 3]>,
    },
    /// A zig-zag: passes along `along` over the rectangle, `step_over_m` apart.
    Raster {
        /// x extent, m.
        x_range_m: [f64; 2],
        /// y extent, m.
        y_range_m: [f64; 2],
        /// Distance between passes, m.
        step_over_m: f64,
        /// Direction of the passes.
        #[serde(default)]
        along: RasterAxis,
    },
}

/// The direction of a raster's passes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RasterAxis {
    /// Passes along the part's x, stepping over in y.
    #[default]
    X,
    /// Passes along y, stepping over in x.
    Y,
}

fn invalid(field: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> EnvironmentError {
    EnvironmentError::new(format!("task.surface_path.{field}"), value, expected)
}

impl SurfacePathSpec {
    /// The pattern's vertices in the part frame (z = 0 for 2-D patterns) and whether they are
    /// 3-D points.
    fn vertices(&self) -> Result<(Vec<DVec3>, bool), EnvironmentError> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match &self.pattern {
            PathPattern::Polyline { points_m } => {
                if points_m.len() < 2 || !points_m.iter().all(|p| finite(p)) {
                    return Err(invalid(
                        "pattern.points_m",
                        points_m.len(),
                        "at least two finite (x, y) points",
                    ));
                }
                Ok((points_m.iter().map(|p| DVec3::new(p[0], p[1], 0.0)).collect(), false))
            }
            PathPattern::Points { points_m } => {
                if points_m.len() < 2 || !points_m.iter().all(|p| finite(p)) {
                    return Err(invalid(
                        "pattern.points_m",
                        points_m.len(),
                        "at least two finite (x, y, z) points",
                    ));
                }
                Ok((points_m.iter().map(|p| DVec3::from_array(*p)).collect(), true))
            }
            PathPattern::Raster {
                x_range_m,
                y_range_m,
                step_over_m,
                along,
            } => {
                for (name, r) in [("x_range_m", x_range_m), ("y_range_m", y_range_m)] {
                    if !(finite(r) && r[0] <= r[1]) {
                        return Err(invalid(
                            &format!("pattern.{name}"),
                            format!("{r:?}"),
                            "[min, max] with min <= max",
                        ));
                    }
                }
                let (pass, across) = match along {
                    RasterAxis::X => (x_range_m, y_range_m),
                    RasterAxis::Y => (y_range_m, x_range_m),
                };
                let width = across[1] - across[0];
                if !(step_over_m.is_finite() && *step_over_m > 0.0 && width / step_over_m <= 10_000.0) {
                    return Err(invalid(
                        "pattern.step_over_m",
                        step_over_m,
                        "a positive distance, at most 10000 passes over the width",
                    ));
                }
                let passes = (width / step_over_m + 1e-9).floor() as usize + 1;
                let mut v = Vec::with_capacity(2 * passes);
                for k in 0..passes {
                    let c = across[0] + *step_over_m * k as f64;
                    let (a, b) = if k % 2 == 0 {
                        (pass[0], pass[1])
                    } else {
                        (pass[1], pass[0])
                    };
                    for p in [a, b] {
                        v.push(match along {
                            RasterAxis::X => DVec3::new(p, c, 0.0),
                            RasterAxis::Y => DVec3::new(c, p, 0.0),
                        });
                    }
                }
                Ok((v, false))
            }
        }
    }

    fn validate(&self) -> Result<(), EnvironmentError> {
        let positive = |field: &str, v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(field, v, what))
            }
        };
        positive(
            "acceleration_m_per_s2",
            self.acceleration_m_per_s2,
            "a positive acceleration in m/s^2",
        )?;
        if !(self.sample_spacing_m.is_finite() && (1e-4..=0.05).contains(&self.sample_spacing_m)) {
            return Err(invalid(
                "sample_spacing_m",
                self.sample_spacing_m,
                "a spacing from 0.1 to 50 mm",
            ));
        }
        for (name, a) in [
            ("lead_angle_rad", self.lead_angle_rad),
            ("tilt_angle_rad", self.tilt_angle_rad),
        ] {
            if !(a.is_finite() && a.abs() < 1.2) {
                return Err(invalid(name, a, "an angle within +-1.2 rad (about 70 degrees)"));
            }
        }
        let d = DVec3::from_array(self.project_direction);
        if !(d.is_finite() && d.length() > 1e-9) {
            return Err(invalid(
                "project_direction",
                format!("{:?}", self.project_direction),
                "a non-zero direction",
            ));
        }
        for (i, w) in self.force_offset_along_path.windows(2).enumerate() {
            // (Written so that a NaN arc length fails too.)
            if w[1][0].partial_cmp(&w[0][0]) != Some(std::cmp::Ordering::Greater) {
                return Err(invalid(
                    &format!("force_offset_along_path[{}]", i + 1),
                    w[1][0],
                    "arc lengths that increase",
                ));
            }
        }
        if let Some(i) = self
            .force_offset_along_path
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(invalid(
                &format!("force_offset_along_path[{i}]"),
                format!("{:?}", self.force_offset_along_path[i]),
                "finite numbers",
            ));
        }
        Ok(())
    }
}

/// The tool orientation to hold along the path: the start orientation and the tool axis in
/// the sensor frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolAxis {
    /// world_from_sensor at the start.
    pub start_orientation: DMat3,
    /// Unit tool axis (flange towards the ball), sensor frame.
    pub axis_in_sensor: DVec3,
}

/// The sample count of a segment `length_m` long at `spacing_m`, after `so_far` samples;
/// an error where the path would pass `MAX_PATH_SAMPLES`.
fn segment_steps(length_m: f64, spacing_m: f64, so_far: usize) -> Result<usize, EnvironmentError> {
    // Checked as a float first: a huge pattern would overflow the count.
    let steps_f = (length_m / spacing_m).ceil().max(1.0);
    if !(steps_f.is_finite() && so_far as f64 + steps_f + 1.0 <= MAX_PATH_SAMPLES as f64) {
        return Err(invalid(
            "sample_spacing_m",
            spacing_m,
            format!("a path of at most {MAX_PATH_SAMPLES} samples"),
        ));
    }
    Ok(steps_f as usize)
}

/// Tangents within a segment's samples (one-sided at its ends), in the tangent plane, and
/// their rates along the path.
fn segment_tangents(seg_samples: &mut [PathSample]) {
    let m = seg_samples.len();
    for k in 0..m {
        let (a, b) = (
            seg_samples[k.saturating_sub(1)].centre,
            seg_samples[(k + 1).min(m - 1)].centre,
        );
        let n = seg_samples[k].normal;
        let d = b - a;
        seg_samples[k].tangent = (d - n * d.dot(n)).try_normalize().unwrap_or(n.any_orthonormal_vector());
    }
    for k in 0..m {
        let (a, b) = (&seg_samples[k.saturating_sub(1)], &seg_samples[(k + 1).min(m - 1)]);
        let ds = b.s_m - a.s_m;
        if ds > 1e-12 {
            seg_samples[k].tangent_rate_per_m = (b.tangent - a.tangent) / ds;
        }
    }
}

/// The tool's angular rate along the path at each sample (forward differences; a repeated
/// point keeps the rate before it).
fn angular_rates(samples: &mut [PathSample]) {
    for k in 0..samples.len() {
        let j = (k + 1).min(samples.len() - 1);
        let (a, b) = (samples[k], samples[j]);
        let ds = b.s_m - a.s_m;
        if ds > 1e-12 {
            let r = (b.orientation * a.orientation.inverse()).normalize();
            let r = if r.w < 0.0 { -r } else { r };
            samples[k].omega_per_m = r.to_scaled_axis() / ds;
        } else if k > 0 {
            samples[k].omega_per_m = samples[k - 1].omega_per_m;
        }
    }
}

/// Projects and resamples `spec` on `surface` for a ball of `tool_radius_m`.
pub fn build_surface_path(
    spec: &SurfacePathSpec,
    surface: &Surface,
    tool_radius_m: f64,
    wall_offset_m: f64,
    tool: ToolAxis,
) -> Result<SurfacePath, EnvironmentError> {
    spec.validate()?;
    let (vertices, three_d) = spec.vertices()?;
    let dir = DVec3::from_array(spec.project_direction).normalize();
    let w = &surface.world_from_surface;
    let project = |p: DVec3, vertex: usize| -> Result<(DVec3, DVec3), EnvironmentError> {
        let hit = if three_d {
            surface.project(p, dir)
        } else {
            surface.project_xy(p.x, p.y, dir)
        };
        hit.ok_or_else(|| {
            invalid(
                "pattern",
                format!("({:.4}, {:.4}, {:.4}) near vertex {vertex}", p.x, p.y, p.z),
                "a path whose every point projects onto the surface along project_direction",
            )
        })
    };
    let x_part = w.rotation.x_axis;
    let (tan_lead, tan_tilt) = (spec.lead_angle_rad.tan(), spec.tilt_angle_rad.tan());
    let start_axis = tool.start_orientation * tool.axis_in_sensor;
    let orientation_for = |normal: DVec3| {
        // Part x and y in the tangent plane, for the lead and tilt.
        let xt = (x_part - normal * x_part.dot(normal))
            .try_normalize()
            .unwrap_or(normal.any_orthonormal_vector());
        let yt = normal.cross(xt);
        let axis = (-normal + xt * tan_lead + yt * tan_tilt).normalize();
        DQuat::from_rotation_arc(start_axis, axis) * DQuat::from_mat3(&tool.start_orientation)
    };
    let mut samples: Vec<PathSample> = Vec::new();
    let mut stops_m = Vec::new();
    let mut s = 0.0;
    for (i, seg) in vertices.windows(2).enumerate() {
        let steps = segment_steps((seg[1] - seg[0]).length(), spec.sample_spacing_m, samples.len())?;
        let first = samples.len();
        let mut prev: Option<DVec3> = None;
        for k in 0..=steps {
            let p = seg[0].lerp(seg[1], k as f64 / steps as f64);
            let (point, normal) = project(p, if k == steps { i + 1 } else { i })?;
            let (point, normal) = (w.transform_point(point), w.transform_vector(normal));
            let centre = point + normal * tool_radius_m;
            if let Some(q) = prev {
                s += (centre - q).length();
            }
            prev = Some(centre);
            samples.push(PathSample {
                s_m: s,
                centre,
                normal,
                tangent: DVec3::ZERO,
                tangent_rate_per_m: DVec3::ZERO,
                orientation: orientation_for(normal),
                omega_per_m: DVec3::ZERO,
            });
        }
        segment_tangents(&mut samples[first..]);
        stops_m.push(s);
    }
    angular_rates(&mut samples);
    Ok(SurfacePath {
        length_m: s,
        samples,
        stops_m,
        acceleration_m_per_s2: spec.acceleration_m_per_s2,
        wall_offset_m,
        force_offset: spec.force_offset_along_path.clone(),
    })
}
