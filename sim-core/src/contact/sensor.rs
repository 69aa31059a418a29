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

impl SensorParams {
    /// Checks both values; `prefix` names the fields in errors.
    pub fn validate(&self, prefix: &str) -> Result<(), EnvironmentError> {
        require(
            self.noise_std_n.is_finite() && self.noise_std_n >= 0.0,
            &format!("{prefix}.noise_std_n"),
            self.noise_std_n,
            "a standard deviation >= 0",
        )?;
        if let Some(fc) = self.cutoff_hz {
            require(
                fc.is_finite() && fc > 0.0,
                &format!("{prefix}.cutoff_hz"),
                fc,
                "a positive cut-off frequency",
            )?;
        }
        Ok(())
    }
}

/// The sensor's running state (its noise stream and filter); its settings are handed in at
/// every sample, so that the noise level can change during a run.
#[derive(Clone, Debug)]
pub struct ForceSensor {
    rng: SplitMix64,
    filtered: Option<DVec3>,
}

impl ForceSensor {
    /// The low-pass filter's output (None before the first sample or without a filter).
    pub(crate) fn filter_state(&self) -> Option<DVec3> {
        self.filtered
    }

    /// Sets the low-pass filter's output (for linearising the loop).
    pub(crate) fn set_filter_state(&mut self, y: Option<DVec3>) {
        self.filtered = y;
    }

    /// A sensor with its own noise stream for `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64::new(seed ^ 0x5E45_0F0C_E5E4_5011),
            filtered: None,
        }
    }

    /// One sample: the force the environment exerts ON the tool (world axes) read by a sensor
    /// whose axes are `world_from_sensor`, after `dt_secs` since the last sample.
    pub fn sample(
        &mut self,
        params: &SensorParams,
        force_on_tool_world: DVec3,
        world_from_sensor: &DMat3,
        dt_secs: f64,
    ) -> DVec3 {
        let mut f = world_from_sensor.mul_transpose_vec3(force_on_tool_world);
        if params.noise_std_n > 0.0 {
            let n = DVec3::new(
                self.rng.next_gaussian(),
                self.rng.next_gaussian(),
                self.rng.next_gaussian(),
            );
            f += n * params.noise_std_n;
        }
        if let Some(fc) = params.cutoff_hz {
            // Exact discretisation of dy/dt = (x - y) / tau for a held input.
            let alpha = 1.0 - (-dt_secs * std::f64::consts::TAU * fc).exp();
            let y = self.filtered.map_or(f, |y| y + (f - y) * alpha);
            self.filtered = Some(y);
            return y;
        }
        f
    }
}
