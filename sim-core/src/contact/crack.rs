//! The flat wall with a V-shaped crack: four parry cuboids (see the module docs of `contact`).

use glam::DVec3;
use parry3d_f64::math::{Pose, Rot3};
use parry3d_f64::query::contact::contact_convex_polyhedron_ball;
use parry3d_f64::shape::{Ball, Cuboid};

use super::{EnvironmentError, require};

#[derive(Clone, Debug)]
struct Piece {
    cuboid: Cuboid,
    /// `surface_from_piece`.
    pose: Pose,
    /// Local-x interval of the piece's top face.
    x_from: f64,
    x_to: f64,
}

#[derive(Clone, Debug)]
pub(crate) struct Crack {
    center_x_m: f64,
    half_width_m: f64,
    depth_m: f64,
    /// [flat left, slope left] and [slope right, flat right]: each group meets at a convex edge.
    groups: [[Piece; 2]; 2],
}

/// The four pieces of a crack centred at `x0` with half-width `w` and depth `d` in a wall of
/// thickness `t` over `x_range`, `half_extent_y` wide each side of the path.
fn pieces(x0: f64, w: f64, d: f64, t: f64, x_range: [f64; 2], half_extent_y: f64) -> [[Piece; 2]; 2] {
    let slab = |x_from: f64, x_to: f64| Piece {
        cuboid: Cuboid::new(DVec3::new(0.5 * (x_to - x_from), half_extent_y, 0.5 * t)),
        pose: Pose::from_translation(DVec3::new(0.5 * (x_from + x_to), 0.0, -0.5 * t)),
        x_from,
        x_to,
    };
    let len = w.hypot(d);
    let depth_of_slope_box = t - d;
    // A cuboid whose top face is the slope segment from `a` to `b` (local x-z), going down
    // perpendicular to it. Its local x is along the slope, its local z the slope's normal.
    let slope = |a: DVec3, b: DVec3, normal: DVec3| {
        let along = (b - a) / len;
        let angle = -along.z.atan2(along.x); // rotation about +y that takes x to `along`
        let rotation = Rot3::from_rotation_y(angle);
        let centre = (a + b) * 0.5 - normal * (0.5 * depth_of_slope_box);
        Piece {
            cuboid: Cuboid::new(DVec3::new(0.5 * len, half_extent_y, 0.5 * depth_of_slope_box)),
            pose: Pose::from_parts(centre, rotation),
            x_from: a.x,
            x_to: b.x,
        }
    };
    let left_lip = DVec3::new(x0 - w, 0.0, 0.0);
    let bottom = DVec3::new(x0, 0.0, -d);
    let right_lip = DVec3::new(x0 + w, 0.0, 0.0);
    let n_left = DVec3::new(d, 0.0, w) / len;
    let n_right = DVec3::new(-d, 0.0, w) / len;
    [
        [slab(x_range[0], x0 - w), slope(left_lip, bottom, n_left)],
        [slope(bottom, right_lip, n_right), slab(x0 + w, x_range[1])],
    ]
}

impl Crack {
    pub(crate) fn new(
        center_x_m: f64,
        half_width_m: f64,
        depth_m: f64,
        thickness_m: f64,
        x_range: [f64; 2],
        half_extent_y: f64,
        tool_radius_m: f64,
        prefix: &str,
    ) -> Result<Self, EnvironmentError> {
        let f = |n: &str| format!("{prefix}.{n}");
        require(
            half_width_m.is_finite() && half_width_m > 0.0,
            &f("half_width_m"),
            half_width_m,
            "a positive half-width",
        )?;
        require(
            depth_m.is_finite() && depth_m > 0.0,
            &f("depth_m"),
            depth_m,
            "a positive depth",
        )?;
        require(
            thickness_m.is_finite() && thickness_m > depth_m,
            &f("thickness_m"),
            thickness_m,
            &format!("a wall thicker than the crack is deep ({depth_m} m)"),
        )?;
        require(
            center_x_m - half_width_m > x_range[0] && center_x_m + half_width_m < x_range[1],
            &f("center_x_m"),
            center_x_m,
            &format!("a crack that lies inside the wall's x range {x_range:?} with its half-width {half_width_m} m"),
        )?;
        require(
            tool_radius_m < 0.5 * half_width_m,
            "robot.tool_radius_m",
            tool_radius_m,
            &format!(
                "a tool ball smaller than half the crack's half-width ({} m)",
                0.5 * half_width_m
            ),
        )?;
        let groups = pieces(center_x_m, half_width_m, depth_m, thickness_m, x_range, half_extent_y);
        Ok(Self {
            center_x_m,
            half_width_m,
            depth_m,
            groups,
        })
    }

    pub(crate) fn height_at(&self, x: f64) -> f64 {
        let u = (x - self.center_x_m).abs();
        if u >= self.half_width_m {
            0.0
        } else {
            -self.depth_m * (1.0 - u / self.half_width_m)
        }
    }

    pub(crate) fn profile(&self, x_range: [f64; 2]) -> Vec<(f64, f64)> {
        let (x0, w) = (self.center_x_m, self.half_width_m);
        vec![
            (x_range[0], 0.0),
            (x0 - w, 0.0),
            (x0, -self.depth_m),
            (x0 + w, 0.0),
            (x_range[1], 0.0),
        ]
    }

    /// Ball centre `c` in the surface frame; calls `push(point, normal, depth)` per contact.
    pub(crate) fn contacts(&self, c: DVec3, radius: f64, push: &mut impl FnMut(DVec3, DVec3, f64)) {
        // The whole surface is at z <= 0: a ball entirely above the plane touches nothing.
        if c.z - radius > 0.0 {
            return;
        }
        let ball = Ball::new(radius);
        for group in &self.groups {
            let mut deepest: Option<(DVec3, DVec3, f64)> = None;
            for piece in group {
                if c.x < piece.x_from - radius || c.x > piece.x_to + radius {
                    continue;
                }
                // pos12 = piece_from_ball: the ball (oriented like the surface) seen from the piece.
                let pos12 = Pose::from_parts(piece.pose.inverse_transform_point(c), piece.pose.rotation.inverse());
                if let Some(k) = contact_convex_polyhedron_ball(&pos12, &piece.cuboid, &ball, 0.0) {
                    // point1 and normal1 are on the cuboid, in its frame; normal1 points at the ball.
                    let depth = -k.dist;
                    if deepest.is_none_or(|(_, _, d)| depth > d) {
                        deepest = Some((
                            piece.pose.transform_point(k.point1),
                            piece.pose.transform_vector(k.normal1),
                            depth,
                        ));
                    }
                }
            }
            if let Some((point, normal, depth)) = deepest {
                push(point, normal, depth);
            }
        }
    }
}
