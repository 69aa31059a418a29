//! The sinusoidal surface `z = A sin(k x + phi)`, k = 2 pi / wavelength: exact closest point by
//! Newton's method on the squared distance (no parry shape is exact for it).

use glam::DVec3;

use super::{EnvironmentError, require};

#[derive(Clone, Debug)]
pub(crate) struct Sinusoid {
    amplitude_m: f64,
    wavenumber_per_m: f64,
    phase_rad: f64,
}

impl Sinusoid {
    pub(crate) fn new(
        amplitude_m: f64,
        wavelength_m: f64,
        phase_rad: f64,
        tool_radius_m: f64,
        prefix: &str,
    ) -> Result<Self, EnvironmentError> {
        let f = |n: &str| format!("{prefix}.{n}");
        require(
            wavelength_m.is_finite() && wavelength_m > 0.0,
            &f("wavelength_m"),
            wavelength_m,
            "a positive wavelength",
        )?;
        require(
            amplitude_m.is_finite() && amplitude_m >= 0.0,
            &f("amplitude_m"),
            amplitude_m,
            "an amplitude >= 0",
        )?;
        require(phase_rad.is_finite(), &f("phase_rad"), phase_rad, "a finite phase")?;
        let k = std::f64::consts::TAU / wavelength_m;
        // The ball touches the troughs at one point only if it is smaller than their radius of
        // curvature 1 / (A k^2); beyond that the closest point is not unique.
        let min_curvature_radius = 1.0 / (amplitude_m * k * k).max(1e-300);
        require(
            tool_radius_m < 0.9 * min_curvature_radius,
            "robot.tool_radius_m",
            tool_radius_m,
            &format!(
                "a tool ball smaller than the troughs' radius of curvature ({min_curvature_radius:.4} m; 90 % of it at most)"
            ),
        )?;
        Ok(Self {
            amplitude_m,
            wavenumber_per_m: k,
            phase_rad,
        })
    }

    pub(crate) fn height_at(&self, x: f64) -> f64 {
        self.amplitude_m * (self.wavenumber_per_m * x + self.phase_rad).sin()
    }

    /// Closest surface point to the ball centre `c` (surface frame), its outward normal and the
    /// penetration depth, if the ball penetrates.
    pub(crate) fn contact(&self, c: DVec3, radius: f64) -> Option<(DVec3, DVec3, f64)> {
        let (a, k) = (self.amplitude_m, self.wavenumber_per_m);
        if c.z - radius > a {
            return None;
        }
        // Minimise (x - cx)^2 + (h(x) - cz)^2: g(x) = (x - cx) + (h - cz) h' = 0,
        // g'(x) = 1 + h'^2 + (h - cz) h'' > 0 near the surface (radius < curvature radius).
        let mut x = c.x;
        for _ in 0..8 {
            let (s, co) = (k * x + self.phase_rad).sin_cos();
            let h = a * s;
            let dh = a * k * co;
            let ddh = -a * k * k * s;
            let g = (x - c.x) + (h - c.z) * dh;
            let dg = 1.0 + dh * dh + (h - c.z) * ddh;
            let step = g / dg.max(1e-3);
            // Never step further than a quarter wavelength: keeps Newton in the basin.
            let step = step.clamp(-0.25 / k * std::f64::consts::TAU, 0.25 / k * std::f64::consts::TAU);
            x -= step;
            if step.abs() < 1e-14 {
                break;
            }
        }
        let (s, co) = (k * x + self.phase_rad).sin_cos();
        let point = DVec3::new(x, c.y, a * s);
        let slope = a * k * co;
        let normal = DVec3::new(-slope, 0.0, 1.0) / (1.0 + slope * slope).sqrt();
        let signed_distance = (c - point).dot(normal);
        let depth = radius - signed_distance;
        (depth > 0.0).then_some((point, normal, depth))
    }
}
