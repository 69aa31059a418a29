//! The wrist force sensor (a JR3-like six-axis sensor; forces only here): the true contact
//! force on the tool, plus seeded Gaussian noise, through an optional first-order low-pass
//! filter, sampled at the control rate and expressed in the sensor's axes.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

use super::{EnvironmentError, require};
use crate::rng::SplitMix64;

/// Sensor settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Standard deviation of the white noise on each axis, N (default 0).
    #[serde(default)]
    pub noise_std_n: f64,
    /// Cut-off of the first-order low-pass filter, Hz (absent: no filter).
    #[serde(default)]
    pub cutoff_hz: Option<f64>,
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            noise_std_n: 0.0,
            cutoff_hz: None,
        }
    }
}

/// The sensor's running state.
#[derive(Clone, Debug)]
pub struct ForceSensor {
    params: SensorParams,
    rng: SplitMix64,
    filtered: Option<DVec3>,
}

impl ForceSensor {
    /// A sensor with its own noise stream for `seed`; `prefix` names fields in errors.
    pub fn new(params: SensorParams, seed: u64, prefix: &str) -> Result<Self, EnvironmentError> {
        require(
            params.noise_std_n.is_finite() && params.noise_std_n >= 0.0,
            &format!("{prefix}.noise_std_n"),
            params.noise_std_n,
            "a standard deviation >= 0",
        )?;
        if let Some(fc) = params.cutoff_hz {
            require(
                fc.is_finite() && fc > 0.0,
                &format!("{prefix}.cutoff_hz"),
                fc,
                "a positive cut-off frequency",
            )?;
        }
        Ok(Self {
            params,
            rng: SplitMix64::new(seed ^ 0x5E45_0F0C_E5E4_5011),
            filtered: None,
        })
    }

    /// Its parameters.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// Changes the noise level from the next sample on (the noise stream continues).
    pub fn set_noise_std(&mut self, noise_std_n: f64) {
        self.params.noise_std_n = noise_std_n.max(0.0);
    }

    /// One sample: the force the environment exerts ON the tool (world axes) read by a sensor
    /// whose axes are `world_from_sensor`, after `dt_secs` since the last sample.
    pub fn sample(&mut self, force_on_tool_world: DVec3, world_from_sensor: &DMat3, dt_secs: f64) -> DVec3 {
        let mut f = world_from_sensor.mul_transpose_vec3(force_on_tool_world);
        if self.params.noise_std_n > 0.0 {
            let n = DVec3::new(
                self.rng.next_gaussian(),
                self.rng.next_gaussian(),
                self.rng.next_gaussian(),
            );
            f += n * self.params.noise_std_n;
        }
        if let Some(fc) = self.params.cutoff_hz {
            // Exact discretisation of dy/dt = (x - y) / tau for a held input.
            let alpha = 1.0 - (-dt_secs * std::f64::consts::TAU * fc).exp();
            let y = self.filtered.map_or(f, |y| y + (f - y) * alpha);
            self.filtered = Some(y);
            return y;
        }
        f
    }
}
