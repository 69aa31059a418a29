//! `scenario new --workpiece FILE`: the user's part instead of the task's analytic surface.
//! The part's own axes are the surface frame (its +z towards the tool); it is placed so that
//! the top of its middle lands where the placement search put the surface, and the straight
//! path becomes a three-pass raster over the middle of the part (as long as the path the
//! search checked, at most 8 cm wide).

use std::fmt::Write as _;
use std::path::PathBuf;

use glam::{DMat3, DVec3};

use super::placement::Candidate;
use crate::contact::{NormalMode, Workpiece};

/// The user's part for `scenario new`.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkpieceOption {
    /// The mesh file as this process reaches it.
    pub path: PathBuf,
    /// The file as the scenario names it (relative to where it is written).
    pub in_scenario: String,
    /// File units to metres.
    pub scale: f64,
}

/// Acceleration limit of the generated raster, m/s^2 (the shipped polishing scenarios').
const ACCELERATION_M_PER_S2: f64 = 0.05;

/// Rewrites the draft's surface, placement, path and duration for the part.
pub(super) fn apply(
    draft: &str,
    option: &WorkpieceOption,
    c: &Candidate,
    surface_point: DVec3,
) -> Result<String, String> {
    let part = Workpiece::from_file(&option.path, option.scale, NormalMode::Smooth)
        .map_err(|e| format!("{}: {e}", option.path.display()))?;
    let (lo, hi) = part.bounds_m;
    let (cx, cy) = (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y));
    let top = part.top_at(cx, cy).ok_or_else(|| {
        format!(
            "{}: no material at the middle of the part's bounds",
            option.path.display()
        )
    })?;
    // The surface frame's axes (as contact::Surface builds them) and the origin that puts the
    // middle of the part's top at the surface point.
    let x_axis = c.path_dir.normalize();
    let z_axis = c.normal.normalize();
    let world_from_part = DMat3::from_cols(x_axis, z_axis.cross(x_axis), z_axis);
    let origin = surface_point - world_from_part * top.point;
    let half_x = (0.4 * (hi.x - lo.x)).min(0.5 * c.length_m);
    let half_y = (0.3 * (hi.y - lo.y)).min(0.04);
    let speed = c.length_m / 6.0;
    let (passes, step_over) = if half_y > 1e-3 { (3.0, half_y) } else { (1.0, 0.01) };
    let pieces = [(2.0 * half_x, passes), (step_over, passes - 1.0)];
    let moving_s: f64 = pieces
        .iter()
        .map(|(len, count)| count * (len / speed + speed / ACCELERATION_M_PER_S2))
        .sum();
    let duration = (1.0 + moving_s + 2.0).ceil();

    let raster = Raster {
        origin,
        centre: (cx, cy),
        half_x,
        half_y,
        speed,
        passes,
        step_over,
        duration,
    };
    Ok(rewrite(draft, option, &raster))
}

/// The raster over the middle of the part that `apply` writes into the draft.
struct Raster {
    /// The part's origin in the world, m.
    origin: DVec3,
    /// The middle of the part's bounds in its own x and y, m.
    centre: (f64, f64),
    /// Half the raster's length and width, m.
    half_x: f64,
    half_y: f64,
    /// The tool's speed along the path, m/s.
    speed: f64,
    /// How many passes, and the step between them, m.
    passes: f64,
    step_over: f64,
    /// The run's length, s.
    duration: f64,
}

/// The draft with its surface, placement, duration and path lines replaced by the part's.
fn rewrite(draft: &str, option: &WorkpieceOption, r: &Raster) -> String {
    let (cx, cy) = r.centre;
    let mut out = String::new();
    let mut skip = false;
    for line in draft.lines() {
        if line.starts_with('[') {
            skip = false;
        }
        if skip {
            continue;
        }
        if line == "[environment.surface]" {
            let _ = writeln!(
                out,
                "{line}\nkind = \"mesh\"\nfile = {:?}\nscale = {}                          # file units to m\nnormals = \"smooth\"                    # interpolated vertex normals (docs/workpieces.md)\n",
                option.in_scenario, option.scale
            );
            skip = true;
            continue;
        }
        if line.starts_with("origin_m = ") {
            let _ = writeln!(
                out,
                "origin_m = [{:.4}, {:.4}, {:.4}]   # the part's own origin: the top of its middle at the surface point",
                r.origin.x, r.origin.y, r.origin.z
            );
            continue;
        }
        if line.starts_with("x_range_m = ")
            || line.starts_with("half_width_m = ")
            || line.starts_with("initial_tip_m = ")
        {
            continue;
        }
        if line.starts_with("duration_s = ") {
            let _ = writeln!(
                out,
                "duration_s = {:.1}                    # the raster, at rest at every turn",
                r.duration
            );
            continue;
        }
        if line.starts_with("path = { start_time_s") {
            let _ = writeln!(out, "path = {{ start_time_s = 1.0, speed_m_per_s = {:.7} }}", r.speed);
            let _ = writeln!(
                out,
                "\n[task.surface_path]                  # over the middle of the part, the tool along its normal\npattern = {{ kind = \"raster\", x_range_m = [{:.4}, {:.4}], y_range_m = [{:.4}, {:.4}], step_over_m = {:.4} }}\nacceleration_m_per_s2 = {ACCELERATION_M_PER_S2}",
                cx - r.half_x,
                cx + r.half_x,
                cy - if r.passes > 1.0 { r.half_y } else { 0.0 },
                cy + if r.passes > 1.0 { r.half_y } else { 0.0 },
                r.step_over,
            );
            continue;
        }
        let _ = writeln!(out, "{line}");
    }
    out
}
