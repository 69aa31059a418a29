//! The curved sheet: an arc of a circle of radius R (axis along local y) with its apex at
//! (xc, 0): `z = sqrt(R^2 - (x - xc)^2) - R`. The tool presses on the convex side.

use glam::DVec3;

use super::{EnvironmentError, require};

#[derive(Clone, Debug)]
pub(crate) struct CurvedSheet {
    radius_m: f64,
    center_x_m: f64,
}

impl CurvedSheet {
    pub(crate) fn new(
        radius_m: f64,
        center_x_m: f64,
        x_range: [f64; 2],
        prefix: &str,
    ) -> Result<Self, EnvironmentError> {
        let f = |n: &str| format!("{prefix}.{n}");
        require(
            radius_m.is_finite() && radius_m > 0.0,
            &f("radius_m"),
            radius_m,
            "a positive bend radius",
        )?;
        require(
            center_x_m.is_finite(),
            &f("center_x_m"),
            center_x_m,
            "a finite apex position",
        )?;
        let reach = (x_range[0] - center_x_m).abs().max((x_range[1] - center_x_m).abs());
        require(
            reach < 0.9 * radius_m,
            &f("radius_m"),
            radius_m,
            &format!(
                "a bend radius well beyond the sheet's half-length from the apex ({reach} m; at least {:.4} m)",
                reach / 0.9
            ),
        )?;
        Ok(Self { radius_m, center_x_m })
    }

    pub(crate) fn height_at(&self, x: f64) -> f64 {
        let u = x - self.center_x_m;
        (self.radius_m * self.radius_m - u * u).max(0.0).sqrt() - self.radius_m
    }

    pub(crate) fn contact(&self, c: DVec3, radius: f64) -> Option<(DVec3, DVec3, f64)> {
        if c.z - radius > 0.0 {
            return None;
        }
        let axis = DVec3::new(self.center_x_m, c.y, -self.radius_m);
        let d = c - axis;
        let dist = d.length();
        if dist < 1e-12 {
            return None;
        }
        let normal = d / dist;
        let depth = radius - (dist - self.radius_m);
        (depth > 0.0).then_some((axis + normal * self.radius_m, normal, depth))
    }
}
