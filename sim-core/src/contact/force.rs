//! The contact force: a penalty spring (and optional damper) along each contact normal that
//! never pulls, optional Coulomb friction along the surface, and an environment stiffness that
//! may change in time or from region to region. The stiffness is the environment's alone; no
//! controller reads it.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::mesh_patch::MeshPatch;
use super::surface::{ContactSet, Surface};
use super::{EnvironmentError, require};

/// How the environment's stiffness k_e varies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum StiffnessSchedule {
    /// One value, N/m.
    Constant {
        /// k_e, N/m.
        stiffness_n_per_m: f64,
    },
    /// Piecewise constant in time: `[(start_s, k_e)]`, the first starting at 0 (the paper's
    /// 40000 N/m for 0-3 s, then 80000 N/m).
    PiecewiseTime {
        /// (start time s, stiffness N/m), ascending start times, first at 0.
        segments: Vec<(f64, f64)>,
    },
    /// A default value and stiffer or softer regions along the surface's local x.
    Regions {
        /// k_e outside every region, N/m.
        default_n_per_m: f64,
        /// The regions.
        regions: Vec<StiffnessRegion>,
    },
}

/// A stretch of surface with its own stiffness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StiffnessRegion {
    /// Local-x interval [from, to], m.
    pub x_range_m: [f64; 2],
    /// k_e there, N/m.
    pub stiffness_n_per_m: f64,
}

impl StiffnessSchedule {
    /// Checks every value; `prefix` names the field in errors.
    pub fn validate(&self, prefix: &str) -> Result<(), EnvironmentError> {
        // The stiffness's rule in the one table (crate::fields).
        let rule = crate::fields::Tunable::Stiffness.rule();
        let positive = |field: String, k: f64| require(rule.holds(k), &field, k, &rule.expected());
        match self {
            Self::Constant { stiffness_n_per_m } => positive(format!("{prefix}.stiffness_n_per_m"), *stiffness_n_per_m),
            Self::PiecewiseTime { segments } => {
                let Some(first) = segments.first() else {
                    return Err(EnvironmentError::new(
                        format!("{prefix}.segments"),
                        "[]",
                        "at least one (start_s, stiffness) pair",
                    ));
                };
                require(
                    first.0 == 0.0,
                    &format!("{prefix}.segments[0]"),
                    first.0,
                    "a first segment starting at 0 s",
                )?;
                for (i, (t, k)) in segments.iter().enumerate() {
                    positive(format!("{prefix}.segments[{i}]"), *k)?;
                    // Written so that a NaN start time fails too.
                    let increasing = i == 0 || *t > segments[i - 1].0;
                    if !increasing {
                        return Err(EnvironmentError::new(
                            format!("{prefix}.segments[{i}]"),
                            t,
                            "start times that increase",
                        ));
                    }
                }
                Ok(())
            }
            Self::Regions {
                default_n_per_m,
                regions,
            } => {
                positive(format!("{prefix}.default_n_per_m"), *default_n_per_m)?;
                for (i, r) in regions.iter().enumerate() {
                    positive(format!("{prefix}.regions[{i}].stiffness_n_per_m"), r.stiffness_n_per_m)?;
                    let ordered = r.x_range_m[0] < r.x_range_m[1];
                    if !ordered {
                        return Err(EnvironmentError::new(
                            format!("{prefix}.regions[{i}].x_range_m"),
                            format!("{:?}", r.x_range_m),
                            "[from, to] with from < to",
                        ));
                    }
                }
                Ok(())
            }
        }
    }

    /// k_e at time `t_s` for a contact at local x, N/m.
    #[inline]
    pub fn stiffness_at(&self, t_s: f64, local_x_m: f64) -> f64 {
        match self {
            Self::Constant { stiffness_n_per_m } => *stiffness_n_per_m,
            Self::PiecewiseTime { segments } => segments
                .iter()
                .rev()
                .find(|(start, _)| t_s >= *start)
                .map_or(segments[0].1, |s| s.1),
            Self::Regions {
                default_n_per_m,
                regions,
            } => regions
                .iter()
                .find(|r| local_x_m >= r.x_range_m[0] && local_x_m <= r.x_range_m[1])
                .map_or(*default_n_per_m, |r| r.stiffness_n_per_m),
        }
    }
}

/// The contact law's parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactParams {
    /// k_e (in time and space).
    pub stiffness: StiffnessSchedule,
    /// b_e, N s/m (default 0, as in the paper).
    #[serde(default)]
    pub damping_n_s_per_m: f64,
    /// Coulomb friction coefficient along the surface (default 0: off, as in the paper).
    #[serde(default)]
    pub friction_coefficient: f64,
    /// Sliding speed over which the friction direction ramps in, m/s.
    #[serde(default = "default_friction_smoothing")]
    pub friction_smoothing_m_per_s: f64,
}

fn default_friction_smoothing() -> f64 {
    1e-3
}

impl ContactParams {
    /// Checks every value; `prefix` names the field in errors.
    pub fn validate(&self, prefix: &str) -> Result<(), EnvironmentError> {
        self.stiffness.validate(&format!("{prefix}.stiffness"))?;
        require(
            self.damping_n_s_per_m.is_finite() && self.damping_n_s_per_m >= 0.0,
            &format!("{prefix}.damping_n_s_per_m"),
            self.damping_n_s_per_m,
            "a damping >= 0",
        )?;
        require(
            self.friction_coefficient.is_finite() && self.friction_coefficient >= 0.0,
            &format!("{prefix}.friction_coefficient"),
            self.friction_coefficient,
            "a coefficient >= 0",
        )?;
        require(
            self.friction_smoothing_m_per_s.is_finite() && self.friction_smoothing_m_per_s > 0.0,
            &format!("{prefix}.friction_smoothing_m_per_s"),
            self.friction_smoothing_m_per_s,
            "a positive speed",
        )
    }
}

/// The environment's reaction on the tool at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactResult {
    /// Total force ON the robot's tool, world frame, N.
    pub force_on_robot_world: DVec3,
    /// Sum of the normal force magnitudes, N (>= 0).
    pub normal_force_n: f64,
    /// Moment of the contact forces about the ball's centre, world frame, N m (friction only:
    /// normal forces pass through the centre).
    pub moment_about_centre_world: DVec3,
    /// The geometric contacts.
    pub contacts: ContactSet,
}

impl ContactResult {
    /// Touching at all.
    pub fn in_contact(&self) -> bool {
        !self.contacts.is_empty()
    }
}

/// A surface, its contact law and the tool ball: everything the plant needs for contact.
#[derive(Clone, Debug)]
pub struct Environment {
    /// The geometry.
    pub surface: Surface,
    /// The contact law as the scenario gives it (a run's stiffness is its parameter, see
    /// [`Environment::reaction`]).
    pub params: ContactParams,
    /// Radius of the tool's ball tip, m.
    pub tool_radius_m: f64,
}

impl Environment {
    /// Validates the contact law (the surface validated itself).
    pub fn new(
        surface: Surface,
        params: ContactParams,
        tool_radius_m: f64,
        prefix: &str,
    ) -> Result<Self, EnvironmentError> {
        params.validate(prefix)?;
        Ok(Self {
            surface,
            params,
            tool_radius_m,
        })
    }

    /// The reaction at time `t_s` on a tool ball centred at `center_world` moving at
    /// `velocity_world`, for the stiffness `stiffness` (a run's parameter: the scenario's
    /// `params.stiffness` unless the user changed it).
    pub fn reaction(
        &self,
        stiffness: &StiffnessSchedule,
        t_s: f64,
        center_world: DVec3,
        velocity_world: DVec3,
    ) -> ContactResult {
        self.reaction_with(stiffness, t_s, center_world, velocity_world, None)
    }

    /// [`Self::reaction`] with a run's local patch of a mesh surface (the same reaction).
    pub fn reaction_in(
        &self,
        stiffness: &StiffnessSchedule,
        t_s: f64,
        center_world: DVec3,
        velocity_world: DVec3,
        patch: &mut MeshPatch,
    ) -> ContactResult {
        self.reaction_with(stiffness, t_s, center_world, velocity_world, Some(patch))
    }

    fn reaction_with(
        &self,
        stiffness: &StiffnessSchedule,
        t_s: f64,
        center_world: DVec3,
        velocity_world: DVec3,
        patch: Option<&mut MeshPatch>,
    ) -> ContactResult {
        let mut out = ContactResult::default();
        match patch {
            Some(patch) => self
                .surface
                .contacts_in(center_world, self.tool_radius_m, &mut out.contacts, patch),
            None => self
                .surface
                .contacts(center_world, self.tool_radius_m, &mut out.contacts),
        }
        for c in out.contacts.iter() {
            let k = stiffness.stiffness_at(t_s, c.local_x_m);
            // Penetration rate: the ball moving against the normal deepens the contact.
            let depth_rate = -velocity_world.dot(c.normal_world);
            let normal_force = (k * c.depth_m + self.params.damping_n_s_per_m * depth_rate).max(0.0);
            let mut f = c.normal_world * normal_force;
            if self.params.friction_coefficient > 0.0 && normal_force > 0.0 {
                let v_t = velocity_world - c.normal_world * velocity_world.dot(c.normal_world);
                let speed = v_t.length();
                if speed > 0.0 {
                    let ramp = (speed / self.params.friction_smoothing_m_per_s).min(1.0);
                    f -= v_t / speed * (self.params.friction_coefficient * normal_force * ramp);
                }
            }
            out.force_on_robot_world += f;
            out.moment_about_centre_world += (c.point_world - center_world).cross(f);
            out.normal_force_n += normal_force;
        }
        out
    }
}
