//! The stability analysis of a scenario with its parameters, `(&SimModel, &Params)`, in three
//! parts:
//!
//! - the **small-signal bound** the verdicts use ([`StabilitySummary::gamma_bound`]): the whole
//!   simulated loop linearised standing in contact at stops along the path
//!   ([`super::small_signal`]); it predicts the simulated boundary (tested against a simulated
//!   bisection);
//! - the **bouncing boundary** ([`StabilitySummary::bouncing`]): the largest gamma whose own
//!   approach does not lose contact after impact, by simulation (a large-signal effect no
//!   linear analysis sees);
//! - the **force-axis model** ([`PathAnalysis`], `force_axis_model_bound`): the arm reduced to
//!   one mass along the force axis at poses along the path, with the joint friction linearised
//!   at the path speed (docs/integral-gain.md). Cheap and explanatory (poles, polynomials), but
//!   it leaves out the other joints' dynamics and friction while standing, so it overestimates
//!   the bound (docs/integral-gain.md measures by how much).

use glam::DVec3;
use serde::Serialize;

use super::small_signal::{self, LoopCase};
use super::{Params, SimModel};
use crate::control::{ForceLaw, PathPlan};
use crate::linalg::JointArray;
use crate::stability::{ForceAxisLinearisation, ForceLoop, GammaBound, InnerModel, linearise};

/// The path's points are projected onto the surface from this far outside it along the force
/// axis, m (farther than any surface's relief).
pub const PROJECT_FROM_M: f64 = 10.0;

/// Poses along the path that the analysis linearises at.
pub const ANALYSIS_POSES: usize = 11;

/// Stability facts of a scenario with its parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StabilitySummary {
    /// Control period lambda, s.
    pub dt_secs: f64,
    /// Force-axis target inertia and damping.
    pub m: f64,
    /// Force-axis damping.
    pub b: f64,
    /// The per-sample integral gain (0 when none).
    pub gamma: f64,
    /// Continuous-time bound on gamma, `lambda b / m`.
    pub gamma_bound_continuous: f64,
    /// The small-signal bound over the stiffness schedule and the stops along the path: the
    /// whole loop linearised standing in contact (the one rule, [`GammaBound`]). None with the
    /// conventional law, or where the loop could not be settled (`small_signal_error`).
    pub gamma_bound: Option<GammaBound>,
    /// Every case of the small-signal analysis (stiffness x stop along the path).
    pub small_signal: Vec<LoopCase>,
    /// Why there is no small-signal bound, where there is none.
    pub small_signal_error: Option<String>,
    /// The large-signal (bouncing) boundary of the scenario's own approach.
    pub bouncing: Option<BouncingBound>,
    /// The range of TDE alpha (lower, upper) over which the whole loop linearised standing in
    /// contact at the start stays stable at the parameters' gamma (None: not TDE, or unstable
    /// at its own alpha); unlike `2 lambda_min(D)` it accounts for computation delay, filters,
    /// the force loop and the contact.
    pub alpha_range_small_signal: Option<(f64, f64)>,
    /// The force-axis model's discrete bound over the stiffness schedule at its worst pose
    /// (explanatory; optimistic: see the module docs).
    pub force_axis_model_bound: Option<GammaBound>,
    /// Per environment stiffness of the schedule at the worst pose: (k_e, discrete bound on
    /// gamma, discrete spectral radius at the scenario's gamma).
    pub per_stiffness: Vec<StiffnessCase>,
    /// TDE alpha (None with computed torque).
    pub alpha: Option<f64>,
    /// The smallest 2 lambda_min of the true inertia along the path (TDE's bound on alpha).
    pub alpha_bound_at_start: f64,
    /// Effective inertia along the force axis at the worst pose, `1 / (u^T J D^-1 J^T u)`, kg.
    pub effective_inertia_kg: f64,
    /// TDE's alpha seen along the force axis, `alpha |J^-1 u|^2`, kg (None with computed torque).
    pub alpha_task_kg: Option<f64>,
    /// The inner-loop model used for the discrete bounds.
    pub inner_model: InnerModel,
    /// Joint speeds of the path motion at the analysed pose, rad/s (for the friction
    /// linearisation).
    pub joint_path_speed_rad_per_s: Vec<f64>,
    /// Where along the path this (worst) pose lies, m from the start.
    pub path_position_m: f64,
    /// The analysis at every sampled pose along the path.
    pub along_path: Vec<PathSample>,
    /// Whether the plant's Coulomb friction differs by direction on a joint (inside a ramp):
    /// the small-signal bound then depends on which way each standing joint creeps, and it read
    /// 23-37 % above the loop's own boundary on the flat-table experiment (docs/integral-gain.md).
    pub friction_direction_dependent: bool,
}

/// The largest gamma whose approach does not bounce.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BouncingBound {
    /// The largest gamma whose approach keeps contact after impact (None: it bounces even as
    /// gamma -> 0; infinite: not within 64 x the continuous bound).
    pub gamma_max: Option<f64>,
    /// How long each probe looks for first contact, s (it then watches [`super::small_signal::IMPACT_WINDOW_S`]).
    pub window_s: f64,
}

/// How long a bouncing probe runs: the scenario's duration, at most 3 s.
pub const BOUNCING_WINDOW_MAX_S: f64 = 3.0;

/// The full analysis: the force-axis model along the path, the whole loop's small-signal bound
/// and the bouncing boundary. Simulates: tens of milliseconds to a second, depending on the
/// scenario.
pub fn stability_summary(model: &SimModel, params: &Params) -> StabilitySummary {
    stability_summary_cached(model, params, None)
}

/// [`stability_summary`], its costly gamma-independent parts (the settled cases and their
/// bounds, the bouncing boundary) taken from `cache` where it holds them
/// ([`small_signal::BoundCache`]: the GUI's panel, as the user drags a slider).
pub fn stability_summary_cached(
    model: &SimModel,
    params: &Params,
    cache: Option<&small_signal::BoundCache>,
) -> StabilitySummary {
    let mut s = PathAnalysis::new(model, params).summary(model, params);
    if !matches!(params.control.law, ForceLaw::Proposed { .. }) {
        s.small_signal_error = Some("the conventional law has no integral gain to bound".into());
        return s;
    }
    let stiffnesses = params.stiffness_values();
    match small_signal::loop_cases_cached(model, params, &stiffnesses, small_signal::PATH_STOPS, cache) {
        Ok(cases) => {
            s.gamma_bound = GammaBound::over(cases.iter().map(|c| (c.stiffness_n_per_m, c.gamma_max)));
            s.small_signal = cases;
        }
        Err(e) => {
            s.small_signal_error = Some(format!(
                "the loop could not be settled in contact: at t = {:.4} s {}",
                e.time_s, e.what
            ));
        }
    }
    s.alpha_range_small_signal = small_signal::linear_alpha_range(model, params).ok().flatten();
    let window_s = model.loaded.scenario.duration_s.min(BOUNCING_WINDOW_MAX_S);
    let bouncing = || small_signal::bouncing_gamma_bound(model, params, window_s);
    let bouncing = match cache {
        Some(c) => c.bouncing(small_signal::bouncing_key(params, window_s), bouncing),
        None => bouncing(),
    };
    s.bouncing = bouncing.ok().map(|gamma_max| BouncingBound { gamma_max, window_s });
    s
}

/// The force loop at one pose along the path.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathSample {
    /// Distance along the path, m.
    pub path_position_m: f64,
    /// Smallest discrete gamma bound over the stiffness schedule (None: unstable without it).
    pub gamma_bound_discrete: Option<f64>,
    /// 2 lambda_min of the true inertia, kg m^2.
    pub alpha_bound: f64,
    /// Linearised joint friction along the force axis, N s/m.
    pub friction_damping_n_s_per_m: f64,
}

/// The discrete force loop at one environment stiffness.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StiffnessCase {
    /// k_e, N/m.
    pub stiffness_n_per_m: f64,
    /// Discrete bound on gamma (None: unstable even without the integral).
    pub gamma_bound_discrete: Option<f64>,
    /// Spectral radius of the discrete loop at the scenario's gamma.
    pub spectral_radius: f64,
    /// Continuous characteristic polynomial m s^3 + b s^2 + k_e s + k_e gamma / lambda.
    pub continuous_polynomial: [f64; 4],
    /// Its roots, 1/s.
    #[serde(serialize_with = "crate::stability::serialize_complex_list")]
    pub continuous_poles: Vec<crate::stability::Complex>,
}

/// Poses along the desired path with the ball centre touching the true surface, by IK from
/// `seed`: (distance along the path m, joint angles). Stops early if IK fails.
pub fn path_poses(model: &SimModel, path: &PathPlan, seed: &JointArray, samples: usize) -> Vec<(f64, JointArray)> {
    let frame = &model.controller.frame;
    let tool = model.tool();
    let plant_model = &model.plant.model;
    let n = plant_model.dof();
    let mut ws = crate::dynamics::DynamicsWorkspace::new(plant_model);
    let mut q = *seed;
    let mut out = Vec::new();
    crate::dynamics::forward_kinematics(plant_model, &mut ws, &q);
    let orientation = ws.world_from_body[tool.body].rotation;
    let count = samples.max(2);
    for k in 0..count {
        let s = path.length_m * k as f64 / (count - 1) as f64;
        let nominal = frame.world_from_task * DVec3::new(0.0, frame.lateral_m, path.start_m + s);
        // A point well outside the surface along the force axis, projected onto it.
        let on_surface = model
            .environment
            .surface
            .surface_point_under(nominal + frame.world_from_task.x_axis * PROJECT_FROM_M);
        let target = on_surface - frame.world_from_task.x_axis * model.environment.tool_radius_m;
        match crate::ik::solve(
            plant_model,
            tool.body,
            tool.ball_centre_in_body,
            target,
            Some(orientation),
            &q[..n],
        ) {
            Ok(sol) => {
                q = sol;
                out.push((s, q));
            }
            Err(_) => break,
        }
    }
    out
}

/// The arm linearised at poses along the scenario's path (from its start pose).
#[derive(Clone, Debug)]
pub struct PathAnalysis {
    /// (distance along the path m, the linearisation there).
    pub poses: Vec<(f64, ForceAxisLinearisation)>,
}

impl PathAnalysis {
    /// Linearises at [`ANALYSIS_POSES`] poses along the path (at the start pose alone when IK
    /// finds none). The friction linearisation depends on the path speed in `params`.
    pub fn new(model: &SimModel, params: &Params) -> Self {
        let mut poses = path_poses(model, &model.path, &model.q0, ANALYSIS_POSES);
        if poses.is_empty() {
            poses.push((0.0, model.q0));
        }
        let u = model.controller.frame.world_from_task.x_axis;
        let path_velocity = path_direction(model, u) * params.control.path_speed_m_per_s;
        let task_space = model.controller.task_space;
        let poses = poses
            .into_iter()
            .map(|(s, q)| {
                (
                    s,
                    linearise(&model.plant, task_space, model.tool(), &q, u, path_velocity),
                )
            })
            .collect();
        Self { poses }
    }

    fn force_loop(model: &SimModel, params: &Params, inner: InnerModel, k_e: f64) -> ForceLoop {
        let g = &params.control.gains.force;
        ForceLoop {
            m: g.m,
            b: g.b,
            stiffness_n_per_m: k_e,
            gamma: params.control.gamma(),
            dt_secs: model.controller.dt_secs,
            inner,
        }
    }

    /// The discrete gamma bound over `stiffnesses` at the worst pose (None: no stiffness).
    pub fn gamma_bound(&self, model: &SimModel, params: &Params, stiffnesses: &[f64]) -> Option<GammaBound> {
        let alpha = params.control.alpha();
        GammaBound::over(self.poses.iter().flat_map(|(_, lin)| {
            let inner = lin.inner_model(alpha);
            stiffnesses
                .iter()
                .map(move |&k| (k, Self::force_loop(model, params, inner, k).discrete_gamma_bound()))
        }))
    }

    /// The largest spectral radius of the discrete force-axis loop with integral gain `gamma`
    /// (the parameters' other values) over every pose and stiffness: below 1 exactly when
    /// `gamma` is below the bound of [`Self::gamma_bound`], found without its bisection, one
    /// spectral radius per case (what a tuner's margin check needs: is gamma / margin still
    /// stable, and by how much not).
    pub fn spectral_radius_at_gamma(&self, model: &SimModel, params: &Params, stiffnesses: &[f64], gamma: f64) -> f64 {
        let alpha = params.control.alpha();
        let mut worst = 0.0_f64;
        for (_, lin) in &self.poses {
            let inner = lin.inner_model(alpha);
            for &k in stiffnesses {
                let fl = crate::stability::ForceLoop {
                    gamma,
                    ..Self::force_loop(model, params, inner, k)
                };
                worst = worst.max(fl.spectral_radius());
            }
        }
        worst
    }

    /// The force-axis model's summary over the parameters' stiffness schedule (the
    /// small-signal and bouncing parts empty: [`stability_summary`] adds them).
    pub fn summary(&self, model: &SimModel, params: &Params) -> StabilitySummary {
        let stiffnesses = params.stiffness_values();
        let alpha = params.control.alpha();
        let g = &params.control.gains.force;
        let dt = model.controller.dt_secs;
        let mut along = Vec::new();
        // (limit, pose index, cases, bound) of the worst pose so far.
        let mut worst: Option<(f64, usize, Vec<StiffnessCase>, Option<GammaBound>)> = None;
        for (i, (s, lin)) in self.poses.iter().enumerate() {
            let inner = lin.inner_model(alpha);
            let cases: Vec<StiffnessCase> = stiffnesses
                .iter()
                .map(|&k_e| {
                    let fl = Self::force_loop(model, params, inner, k_e);
                    StiffnessCase {
                        stiffness_n_per_m: k_e,
                        gamma_bound_discrete: fl.discrete_gamma_bound(),
                        spectral_radius: fl.spectral_radius(),
                        continuous_polynomial: fl.continuous_polynomial(),
                        continuous_poles: crate::stability::polynomial_roots(&fl.continuous_polynomial()),
                    }
                })
                .collect();
            let bound = GammaBound::over(cases.iter().map(|c| (c.stiffness_n_per_m, c.gamma_bound_discrete)));
            along.push(PathSample {
                path_position_m: *s,
                gamma_bound_discrete: bound.and_then(|b| b.gamma_max()),
                alpha_bound: lin.alpha_bound,
                friction_damping_n_s_per_m: lin.friction_damping_n_s_per_m,
            });
            let limit = bound.map_or(f64::INFINITY, |b| b.limit());
            if worst.as_ref().is_none_or(|w| limit < w.0) {
                worst = Some((limit, i, cases, bound));
            }
        }
        let (_, wi, per_stiffness, gamma_bound) = worst.unwrap_or((f64::INFINITY, 0, Vec::new(), None));
        let (path_position_m, lin) = match self.poses.get(wi) {
            Some((s, lin)) => (*s, Some(lin)),
            None => (0.0, None),
        };
        let inner = lin.map_or(InnerModel::Ideal, |l| l.inner_model(alpha));
        StabilitySummary {
            dt_secs: dt,
            m: g.m,
            b: g.b,
            gamma: params.control.gamma(),
            gamma_bound_continuous: dt * g.b / g.m,
            gamma_bound: None,
            small_signal: Vec::new(),
            small_signal_error: None,
            bouncing: None,
            alpha_range_small_signal: None,
            force_axis_model_bound: gamma_bound,
            per_stiffness,
            alpha,
            alpha_bound_at_start: along.iter().map(|p| p.alpha_bound).fold(f64::INFINITY, f64::min),
            effective_inertia_kg: lin.map_or(f64::NAN, |l| l.effective_inertia_kg),
            alpha_task_kg: alpha.zip(lin).map(|(a, l)| a * l.task_inverse_norm2),
            inner_model: inner,
            joint_path_speed_rad_per_s: lin.map_or_else(Vec::new, |l| l.joint_path_speed_rad_per_s.clone()),
            path_position_m,
            along_path: along,
            friction_direction_dependent: small_signal::BoundMethod::for_model(model)
                == small_signal::BoundMethod::SimulatedProbe,
        }
    }
}

/// The path direction in the world: the placement's, made normal to the force axis `u`.
fn path_direction(model: &SimModel, u: DVec3) -> DVec3 {
    let d = DVec3::from_array(model.loaded.scenario.environment.placement.path_direction);
    (d - u * d.dot(u)).normalize_or_zero()
}

/// The most likely reason for a divergence, from a quick stability analysis: the force-axis
/// model and the small-signal bound at the start of the path only (milliseconds to tens of
/// them, so that a sweep with many diverged runs or the GUI does not wait for the full
/// analysis; `forcelab stability` adds the stops along the path and the bouncing boundary).
pub fn likely_cause(model: &SimModel, params: &Params) -> String {
    let st = PathAnalysis::new(model, params).summary(model, params);
    // The inner loop first: a TDE loop that is unstable on its own makes every force-loop
    // bound moot.
    if let Some(alpha) = st.alpha
        && alpha >= st.alpha_bound_at_start
    {
        let elastic = if model.plant.compliance.is_some() {
            " (with elastic joints: their drives' inertia, which TDE alone pushes above the joints' resonance)"
        } else {
            ""
        };
        return format!(
            "the TDE constant alpha = {alpha} is above 2 lambda_min(D) = {:.4} kg m^2 of the true arm{elastic}",
            st.alpha_bound_at_start
        );
    }
    if let ForceLaw::Proposed { gamma } = params.control.law {
        let cases = small_signal::loop_cases(model, params, &params.stiffness_values(), 1);
        // A loop that cannot even stand in contact with a small gamma: the integral is not the
        // cause, the inner loop (or the contact) is.
        if let Err(e) = &cases
            && !e.what.starts_with(small_signal::NOT_SETTLED)
        {
            let inner = match params.control.inner_loop {
                crate::control::InnerLoop::Tde { alpha } => format!(
                    "TDE's alpha = {alpha:.5} kg m^2, inside its 2 lambda_min(D) bound, is still unstable in this loop: try another alpha (`forcelab stability` looks for its stable range) or the nominal-model TDE"
                ),
                _ => "look at the inner loop's model of the arm and at the contact's stiffness".to_string(),
            };
            return format!(
                "the loop diverges even standing in contact at the start of the path with gamma at most {} (the settling run stopped at t = {:.4} s: {}); {inner}",
                small_signal::SETTLE_GAMMA,
                e.time_s,
                e.what
            );
        }
        let start = cases
            .ok()
            .and_then(|cases| GammaBound::over(cases.iter().map(|c| (c.stiffness_n_per_m, c.gamma_max))));
        // The small-signal bound where the loop could be settled, else the force-axis model's.
        match start.or(st.force_axis_model_bound) {
            Some(GammaBound::UnstableWithoutIntegral { stiffness_n_per_m }) => {
                return format!(
                    "the force loop with this inner loop is unstable at k_e = {stiffness_n_per_m} N/m even without the integral (docs/integral-gain.md)"
                );
            }
            Some(GammaBound::Bounded {
                gamma_max,
                stiffness_n_per_m,
            }) if gamma > 0.0 && gamma >= gamma_max => {
                return format!(
                    "gamma = {gamma} is above the force loop's stability bound {gamma_max:.4} at k_e = {stiffness_n_per_m} N/m (docs/integral-gain.md)"
                );
            }
            _ => {}
        }
    }
    "none of the quickly checked bounds is violated (the small-signal bound at the start of the path, the TDE bound on alpha); `forcelab stability` adds the bouncing boundary, the stops along the path and the alpha range with delay and filters"
        .into()
}
