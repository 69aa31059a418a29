//! The contact's equation-error fit: the measured force against the penetration and its rate
//! computed from the measured joint angles through the arm's kinematics, no simulation.
//!
//! Per sample, the prior's surface gives the ball's signed depth `d` (the surface's normal
//! distance inside the ball) and its rate `d' = -n . v`. With the true surface `delta` further
//! out along its normal, a contact law `F_n = k (d + delta) + c d'` and a sensor bias `b` fixed
//! in the sensor's axes `R`, the measured force `F` (world axes) reads
//! - in contact, along the normal: `n . F = k d + (k delta) + c d' + n . R b`, and on a flat
//!   part tilted by small angles `theta_x`, `theta_y` (its normal turned towards the prior
//!   surface's x and y axes) `- (k theta_x) x - (k theta_y) y` more, where `(x, y)` is the ball's
//!   centre in the prior surface's axes;
//! - in contact, along each tangent `t`: `t . F = -mu F_n (t . s) + t . R b` (s: the ramped
//!   sliding direction);
//! - away from the surface: `F = R b` (three rows).
//!
//! That is linear in `(k, k delta, c, mu, b, k theta)`: robust least squares ([`super::lsq`]).
//! (The tilt's share of the tangential rows, `theta F_n`, is second to the friction's and left
//! out: a tilt of 1 mrad moves `mu` by about 0.001.) The
//! sensor's delay is the shift of the force against the kinematics that makes the residual
//! smallest (a search over whole samples on a subset of the rows, refined by a parabola).

use glam::{DMat3, DVec3};

use super::lsq::{Rows, Solution};
use crate::dynamics::{DynamicsWorkspace, forward_kinematics, frame_jacobian};
use crate::linalg::MAX_DOF;
use crate::measured::{MeasuredLog, WrenchFrame};
use crate::sim::SimModel;

/// The unknowns' order in the rows.
pub const UNKNOWNS: [&str; 9] = [
    "k", "k_delta", "damping", "mu", "bias_x", "bias_y", "bias_z", "k_tilt_x", "k_tilt_y",
];
/// How many unknowns the contact stage has.
pub const P: usize = UNKNOWNS.len();

/// How samples are told apart and the rates made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactFitOptions {
    /// A sample whose force along the normal exceeds this is in contact, N.
    pub contact_force_n: f64,
    /// A sample whose force magnitude is under this is away from the surface, N.
    pub free_force_n: f64,
    /// The largest sensor delay searched, s.
    pub max_delay_s: f64,
    /// The zero-phase low-pass on the joint angles before they are differentiated, Hz.
    pub rate_cutoff_hz: f64,
    /// The delay search uses at most this many samples (evenly strided).
    pub search_samples: usize,
}

impl Default for ContactFitOptions {
    fn default() -> Self {
        Self {
            contact_force_n: 2.0,
            free_force_n: 1.0,
            max_delay_s: 0.02,
            rate_cutoff_hz: 200.0,
            search_samples: 20_000,
        }
    }
}

/// What each sample's kinematics say, in world axes.
pub struct Kinematics {
    /// The ball's signed depth in the prior's surface, m (NaN where the surface has no point).
    pub depth_m: Vec<f64>,
    /// Its rate, m/s.
    pub depth_rate_m_per_s: Vec<f64>,
    /// The surface's outward normal under the ball.
    pub normal: Vec<DVec3>,
    /// The ball's velocity, m/s.
    pub velocity: Vec<DVec3>,
    /// The sensor's axes.
    pub world_from_sensor: Vec<DMat3>,
    /// The measured force on the tool in world axes, N.
    pub force_world_n: Vec<DVec3>,
    /// The ball's centre, m.
    pub centre: Vec<DVec3>,
    /// The tilt's levers: the ball's centre (x, y) in the prior surface's axes on a flat part,
    /// m; zero on other surfaces (whose tilt is not fitted).
    pub tilt_lever_m: Vec<[f64; 2]>,
    /// Whether the prior's surface is flat (the tilt is fitted).
    pub flat: bool,
}

/// The contact stage's answer.
pub struct ContactFit {
    /// The robust solution in [`UNKNOWNS`]' order.
    pub solution: Solution,
    /// The force's shift against the kinematics, s (whole samples; the parabola's refinement
    /// in `delay_s`).
    pub shift_samples: usize,
    /// The delay, s, refined between samples.
    pub delay_s: f64,
    /// Its standard deviation from the cost's curvature, s (NaN when the cost is flat).
    pub delay_std_s: f64,
    /// Samples in contact, away from the surface, and sliding (in contact and moving along it
    /// faster than the friction's smoothing speed).
    pub counts: SampleCounts,
    /// The delay search's cost per row at each shift.
    pub search: Vec<(f64, f64)>,
    /// The values held in the final solution ([`Setup::held`] and the bounds).
    pub held: [Option<f64>; P],
    /// Unknowns held at their bound 0: (index, the free fit's value, its std).
    pub at_bound: Vec<(usize, f64, f64)>,
    /// Whether the prior's surface is flat (the tilt is fitted).
    pub flat: bool,
    /// Where the tilt's levers are taken from (the contact points' centre in the prior
    /// surface's x and y), m: the solution's offset is the offset there.
    pub lever_centre_m: [f64; 2],
}

/// How many samples of each kind the rows came from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampleCounts {
    /// In contact.
    pub contact: usize,
    /// Away from the surface.
    pub free: usize,
    /// In contact and sliding.
    pub sliding: usize,
}

/// The kinematics of every sample of `log` through `model`'s arm, tool and prior surface;
/// `rates` are the joint rates per joint then sample.
pub fn kinematics(model: &SimModel, log: &MeasuredLog, rates: &[Vec<f64>]) -> Result<Kinematics, String> {
    let arm = &model.plant.model;
    let tool = model.tool();
    let surface = &model.environment.surface;
    let radius = model.environment.tool_radius_m;
    let link = match &log.wrench_frame {
        WrenchFrame::Base => None,
        WrenchFrame::Link(name) => Some(arm.link(name).ok_or_else(|| {
            let links: Vec<&str> = arm.links.iter().map(|l| l.name.as_str()).collect();
            format!(
                "--wrench-frame {name}: the URDF has no link `{name}`; its links are {}",
                links.join(", ")
            )
        })?),
    };
    let n = arm.dof();
    let mut ws = DynamicsWorkspace::new(arm);
    let (mut q, mut qd) = ([0.0; MAX_DOF], [0.0; MAX_DOF]);
    let samples = log.len();
    let mut out = Kinematics {
        depth_m: Vec::with_capacity(samples),
        depth_rate_m_per_s: Vec::with_capacity(samples),
        normal: Vec::with_capacity(samples),
        velocity: Vec::with_capacity(samples),
        world_from_sensor: Vec::with_capacity(samples),
        force_world_n: Vec::with_capacity(samples),
        centre: Vec::with_capacity(samples),
        tilt_lever_m: Vec::with_capacity(samples),
        flat: matches!(surface.kind, crate::contact::SurfaceKind::Flat),
    };
    let flat = out.flat;
    for k in 0..samples {
        log.q_at(k, &mut q[..n]);
        for (j, column) in rates.iter().enumerate().take(n) {
            qd[j] = column[k];
        }
        forward_kinematics(arm, &mut ws, &q[..n]);
        let body = ws.world_from_body[tool.body];
        let centre = body.transform_point(tool.ball_centre_in_body);
        let (velocity, _) = frame_jacobian(arm, &ws, tool.body, tool.ball_centre_in_body).velocity(&qd, n);
        let local = surface.world_to_local(centre);
        let (depth, normal) = match surface.point_over(local.x, local.y) {
            Some((point, normal_local)) => (
                radius - (local - point).dot(normal_local),
                surface.world_from_surface.rotation * normal_local,
            ),
            None => (f64::NAN, surface.nominal_normal_world()),
        };
        let force = DVec3::new(log.force_n[0][k], log.force_n[1][k], log.force_n[2][k]);
        let force_world = match link {
            None => force,
            Some(l) => {
                let world_from_link = match l.body {
                    Some(b) => ws.world_from_body[b].rotation * l.body_from_link.rotation,
                    None => l.body_from_link.rotation,
                };
                world_from_link * force
            }
        };
        out.depth_m.push(depth);
        out.depth_rate_m_per_s.push(-normal.dot(velocity));
        out.normal.push(normal);
        out.velocity.push(velocity);
        out.world_from_sensor.push(body.rotation * tool.body_from_sensor);
        out.force_world_n.push(force_world);
        out.centre.push(centre);
        out.tilt_lever_m.push(if flat { [local.x, local.y] } else { [0.0; 2] });
    }
    Ok(out)
}

/// The rows of the contact's equations with the force `shift` samples after the kinematics,
/// every `stride`-th sample; `smoothing_m_per_s` is the prior's friction ramp. The tilt's
/// levers are taken from `lever_centre_m` (the contact points' centre), so that the tilt is
/// independent of the offset, which is then the offset there.
fn rows(
    kin: &Kinematics,
    setup: &Setup,
    lever_centre_m: [f64; 2],
    shift: usize,
    stride: usize,
) -> (Rows, SampleCounts) {
    let (options, smoothing_m_per_s) = (&setup.options, setup.smoothing_m_per_s);
    let mut rows = HeldRows {
        rows: Rows::new(UNKNOWNS.len()),
        held: &setup.held,
    };
    let mut counts = SampleCounts::default();
    let samples = kin.depth_m.len();
    for k in (0..samples.saturating_sub(shift)).step_by(stride.max(1)) {
        let (d, n) = (kin.depth_m[k], kin.normal[k]);
        if !d.is_finite() {
            continue;
        }
        let f = kin.force_world_n[k + shift];
        let r = kin.world_from_sensor[k + shift];
        let bias = |axis: DVec3| {
            let c = r.transpose() * axis;
            [c.x, c.y, c.z]
        };
        let f_n = n.dot(f);
        if f.length() < options.free_force_n {
            counts.free += 1;
            for axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                let b = bias(axis);
                rows.push(&[0.0, 0.0, 0.0, 0.0, b[0], b[1], b[2], 0.0, 0.0], axis.dot(f));
            }
        } else if f_n > options.contact_force_n {
            counts.contact += 1;
            let b = bias(n);
            let [x, y] = kin.tilt_lever_m[k];
            let (x, y) = (x - lever_centre_m[0], y - lever_centre_m[1]);
            rows.push(&[d, 1.0, kin.depth_rate_m_per_s[k], 0.0, b[0], b[1], b[2], -x, -y], f_n);
            let v = kin.velocity[k];
            let v_t = v - n * n.dot(v);
            let speed = v_t.length();
            let slide = if speed > 0.0 {
                v_t / speed * (speed / smoothing_m_per_s).min(1.0)
            } else {
                DVec3::ZERO
            };
            if speed > smoothing_m_per_s {
                counts.sliding += 1;
            }
            let t1 = n.any_orthonormal_vector();
            for t in [t1, n.cross(t1)] {
                let b = bias(t);
                rows.push(
                    &[0.0, 0.0, 0.0, -f_n * t.dot(slide), b[0], b[1], b[2], 0.0, 0.0],
                    t.dot(f),
                );
            }
        }
    }
    (rows.rows, counts)
}

/// What the fit holds fixed and how it tells samples apart.
pub struct Setup {
    /// The thresholds and the search.
    pub options: ContactFitOptions,
    /// The prior's friction ramp, m/s.
    pub smoothing_m_per_s: f64,
    /// Values held instead of fitted, in [`UNKNOWNS`]' order; index 1 holds the offset
    /// `delta` (m), not `k delta`, and 7 and 8 the tilts (rad), not `k theta`.
    pub held: [Option<f64>; P],
}

/// Rows with the held unknowns moved to the measured side.
struct HeldRows<'a> {
    rows: Rows,
    held: &'a [Option<f64>; P],
}

impl HeldRows<'_> {
    fn push(&mut self, a: &[f64; P], y: f64) {
        let (mut a, mut y) = (*a, y);
        for j in [1, 7, 8] {
            if let Some(v) = self.held[j] {
                // k (d + delta - theta x): a held offset's or tilt's column folds into the
                // stiffness's regressor.
                a[0] += v * a[j];
                a[j] = 0.0;
            }
        }
        for j in [0, 2, 3, 4, 5, 6] {
            if let Some(v) = self.held[j] {
                y -= a[j] * v;
                a[j] = 0.0;
            }
        }
        self.rows.push(&a, y);
    }
}

/// Fits the contact: searches the delay on a subset, then solves all rows at the best shift.
/// A damping or friction coefficient the free fit makes negative is held at its bound 0 and
/// the rest fitted again (reported in `at_bound`).
pub fn fit(kin: &Kinematics, period_s: f64, setup: &Setup) -> Result<ContactFit, String> {
    let options = &setup.options;
    let samples = kin.depth_m.len();
    let max_shift = ((options.max_delay_s / period_s).round() as usize).min(samples / 4);
    let stride = samples.div_ceil(options.search_samples.max(1)).max(1);
    let centre = lever_centre(kin, options.contact_force_n);
    let mut search = Vec::with_capacity(max_shift + 1);
    for shift in 0..=max_shift {
        let (r, _) = rows(kin, setup, centre, shift, stride);
        if let Some(s) = r.solve(4) {
            search.push((shift as f64 * period_s, s.cost / s.rows as f64));
        }
    }
    let best = (0..search.len())
        .min_by(|&a, &b| search[a].1.total_cmp(&search[b].1))
        .ok_or("no sample is in contact with the surface and none is away from it: nothing to fit")?;
    let (rows_all, counts) = rows(kin, setup, centre, best, 1);
    let mut solution = rows_all
        .solve_correlated(8)
        .ok_or("fewer usable samples than unknowns")?;
    let mut at_bound = Vec::new();
    let mut held = setup.held;
    for j in [2, 3] {
        if held[j].is_none() && solution.determined[j] && solution.x[j] < 0.0 {
            at_bound.push((j, solution.x[j], solution.covariance[j * P + j].sqrt()));
            held[j] = Some(0.0);
        }
    }
    if !at_bound.is_empty() {
        let bounded = Setup { held, ..*setup };
        let (r, _) = rows(kin, &bounded, centre, best, 1);
        solution = r.solve_correlated(8).ok_or("fewer usable samples than unknowns")?;
    }
    let (delay_s, delay_std_s) = refine_delay(&search, best, period_s, solution.sigma, solution.rows);
    Ok(ContactFit {
        solution,
        shift_samples: best,
        delay_s,
        delay_std_s,
        counts,
        search,
        held,
        at_bound,
        flat: kin.flat,
        lever_centre_m: centre,
    })
}

/// The mean tilt lever over the samples pressed on the surface (the measured force along the
/// normal over `contact_force_n`, no shift); zero without any.
fn lever_centre(kin: &Kinematics, contact_force_n: f64) -> [f64; 2] {
    let (mut sum, mut count) = ([0.0; 2], 0usize);
    for k in 0..kin.depth_m.len() {
        if kin.depth_m[k].is_finite() && kin.normal[k].dot(kin.force_world_n[k]) > contact_force_n {
            sum[0] += kin.tilt_lever_m[k][0];
            sum[1] += kin.tilt_lever_m[k][1];
            count += 1;
        }
    }
    if count == 0 {
        [0.0; 2]
    } else {
        [sum[0] / count as f64, sum[1] / count as f64]
    }
}

/// The minimum of the parabola through the costs around `best` (at no delay, the cost
/// mirrored about it), and the delay's standard
/// deviation where the whole log's cost (`rows` rows, each costing about the per-row cost of
/// the search) rises by one residual variance `sigma^2` (NaN on a flat or edge minimum).
fn refine_delay(search: &[(f64, f64)], best: usize, period_s: f64, sigma: f64, rows: usize) -> (f64, f64) {
    let t = search[best].0;
    if best + 1 >= search.len() {
        return (t, f64::NAN);
    }
    // No delay (the search's first shift): the cost mirrored about it, the minimum there.
    let a = if best == 0 { search[1].1 } else { search[best - 1].1 };
    let (b, c) = (search[best].1, search[best + 1].1);
    let second = a - 2.0 * b + c;
    if second.is_nan() || second <= 0.0 {
        return (t, f64::NAN);
    }
    let offset = if best == 0 {
        0.0
    } else {
        0.5 * (a - c) / second * period_s
    };
    let total_curvature = second / (period_s * period_s) * rows as f64;
    let std = if sigma > 0.0 {
        (2.0 * sigma * sigma / total_curvature).sqrt()
    } else {
        f64::NAN
    };
    (t + offset, std)
}
