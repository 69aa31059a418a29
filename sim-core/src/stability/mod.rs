//! Stability analysis of the force loop in contact and of the TDE inner loop.
//!
//! Two models of the proposed law with the per-sample integral (see docs/integral-gain.md):
//!
//! 1. Continuous time, ideal inner loop, static wall: with `gamma_c = gamma / lambda`,
//!    `m eps''' + b eps'' + k_e eps' + k_e gamma_c eps = 0`, stable iff `gamma_c < b / m`,
//!    i.e. `gamma < lambda b / m` (independent of k_e).
//! 2. Discrete time, exactly the implemented law: force measured at each sample, velocity by a
//!    backward difference, the sum `S_k = S_{k-1} + eps_k`, the command held for one period, and
//!    the TDE inner loop as implemented: the task force `F_k = alpha_task (v_k - a_hat_{k-1}) +
//!    F_{k-1}` with `a_hat` the second difference of the measured position, acting on the arm's
//!    effective inertia d_eff along the force axis (with the linearised joint friction as a
//!    damper) pressed against the wall spring, integrated exactly over each period with F held
//!    (ZOH). State `(x_k, x'_k, x_{k-1}, x_{k-2}, S_{k-1}, F_{k-1})`, x the penetration (the
//!    ideal inner loop: `(x_k, x'_k, x_{k-1}, S_{k-1})`); stable iff every eigenvalue of the
//!    transition matrix lies inside the unit
//!    circle. The gamma bound is found by bisection on the spectral radius.

pub mod gamma_bound;
pub mod linearise;

pub use gamma_bound::GammaBound;
pub use linearise::{ForceAxisLinearisation, linearise};

use crate::linalg::JointMatrix;

/// A complex number (num-complex's).
pub use num_complex::Complex64 as Complex;

/// Serialises complex numbers as `{"re": .., "im": ..}` objects (the stability JSON's format).
pub fn serialize_complex_list<S: serde::Serializer>(list: &[Complex], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::{SerializeMap, SerializeSeq};
    struct Entry(Complex);
    impl serde::Serialize for Entry {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            let mut m = s.serialize_map(Some(2))?;
            m.serialize_entry("re", &self.0.re)?;
            m.serialize_entry("im", &self.0.im)?;
            m.end()
        }
    }
    let mut seq = s.serialize_seq(Some(list.len()))?;
    for z in list {
        seq.serialize_element(&Entry(*z))?;
    }
    seq.end()
}

/// Roots of `c[0] x^n + c[1] x^(n-1) + ... + c[n]` (c[0] != 0) by the Durand-Kerner iteration,
/// polished until the updates vanish.
pub fn polynomial_roots(coeffs: &[f64]) -> Vec<Complex> {
    let n = coeffs.len().saturating_sub(1);
    if n == 0 || coeffs[0] == 0.0 {
        return Vec::new();
    }
    let monic: Vec<f64> = coeffs.iter().map(|c| c / coeffs[0]).collect();
    // Cauchy bound on the roots' size sets the starting circle.
    let radius = 1.0 + monic[1..].iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let mut roots: Vec<Complex> = (0..n)
        .map(|k| {
            let angle = 0.4 + std::f64::consts::TAU * k as f64 / n as f64;
            Complex::new(radius * angle.cos(), radius * angle.sin())
        })
        .collect();
    let eval = |z: Complex| monic.iter().fold(Complex::new(0.0, 0.0), |acc, &c| acc * z + c);
    for _ in 0..2000 {
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let mut denom = Complex::new(1.0, 0.0);
            for j in 0..n {
                if i != j {
                    denom *= roots[i] - roots[j];
                }
            }
            if denom.norm() == 0.0 {
                denom = Complex::new(1e-300, 0.0);
            }
            let delta = eval(roots[i]) / denom;
            roots[i] -= delta;
            worst = worst.max(delta.norm() / roots[i].norm().max(1e-300));
        }
        if worst < 1e-15 {
            break;
        }
    }
    roots.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    roots
}

/// Characteristic polynomial of a square matrix (Faddeev-LeVerrier), highest power first.
pub fn characteristic_polynomial(a: &[Vec<f64>]) -> Vec<f64> {
    let n = a.len();
    let mut coeffs = vec![1.0];
    let mut m = vec![vec![0.0; n]; n]; // M_0 = 0
    let mut c_prev = 1.0;
    for k in 1..=n {
        // M_k = A M_{k-1} + c_{k-1} I ; c_k = -tr(A M_k) / k
        let mut mk = vec![vec![0.0; n]; n];
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for l in 0..n {
                    s += a[i][l] * m[l][j];
                }
                mk[i][j] = s + if i == j { c_prev } else { 0.0 };
            }
        }
        let mut tr = 0.0;
        for i in 0..n {
            for l in 0..n {
                tr += a[i][l] * mk[l][i];
            }
        }
        let ck = -tr / k as f64;
        coeffs.push(ck);
        c_prev = ck;
        m = mk;
    }
    coeffs
}

/// The spectral radius of a square matrix by Gelfand's formula, `rho = lim ||A^k||^(1/k)`, with
/// k = 2^48 by repeated squaring (each square rescaled by its largest entry, the logs of the
/// scales summed with weights 2^-j): no characteristic polynomial and no roots, so it stays
/// accurate for the 20-odd states of a whole simulated loop ([`crate::sim::small_signal`]).
pub fn spectral_radius_by_powers(a: &[Vec<f64>]) -> f64 {
    let n = a.len();
    let mut m = a.to_vec();
    let mut log_rho = 0.0;
    let mut weight = 1.0;
    let mut sq = vec![vec![0.0; n]; n];
    for _ in 0..48 {
        let scale = m.iter().flatten().fold(0.0_f64, |s, v| s.max(v.abs()));
        if scale == 0.0 {
            return 0.0;
        }
        if !scale.is_finite() {
            return f64::INFINITY;
        }
        log_rho += weight * scale.ln();
        for v in m.iter_mut().flatten() {
            *v /= scale;
        }
        for i in 0..n {
            for j in 0..n {
                sq[i][j] = (0..n).map(|l| m[i][l] * m[l][j]).sum();
            }
        }
        std::mem::swap(&mut m, &mut sq);
        weight *= 0.5;
    }
    log_rho.exp()
}

/// How the inner loop realises the commanded acceleration along the force axis.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum InnerModel {
    /// The acceleration equals the command over each period (a perfect inner loop).
    Ideal,
    /// Time-delay estimation on a mass `d_eff` pressed against the wall spring: the task force
    /// `F_k = alpha_task (v_k - a_hat_{k-1}) + F_{k-1}`, with `a_hat` the second difference of the
    /// measured position; the mass-spring is integrated exactly over each period (ZOH).
    Tde {
        /// Effective inertia of the arm along the force axis, `1 / (u^T J D^-1 J^T u)`, kg.
        effective_inertia_kg: f64,
        /// TDE's inertia estimate seen along the force axis, `alpha |J^-1 u|^2`, kg.
        alpha_task_kg: f64,
        /// The joints' friction linearised about the path motion, seen along the force axis,
        /// `sum_j c_j (J^-1 u)_j^2`, N s/m (c_j the friction slope: Coulomb ramp plus viscous
        /// where the joint's path speed lies inside the ramp, viscous alone elsewhere).
        damping_n_s_per_m: f64,
    },
}

/// The force loop's parameters in contact.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ForceLoop {
    /// Target inertia m of the force axis.
    pub m: f64,
    /// Target damping b.
    pub b: f64,
    /// Environment stiffness k_e, N/m.
    pub stiffness_n_per_m: f64,
    /// Per-sample integral gain.
    pub gamma: f64,
    /// Control period lambda, s.
    pub dt_secs: f64,
    /// The inner loop.
    pub inner: InnerModel,
}

impl ForceLoop {
    /// Continuous-time characteristic polynomial `m s^3 + b s^2 + k_e s + k_e gamma/lambda`.
    pub fn continuous_polynomial(&self) -> [f64; 4] {
        let ke = self.stiffness_n_per_m;
        [self.m, self.b, ke, ke * self.gamma / self.dt_secs]
    }

    /// The continuous-time bound on the per-sample gamma: `lambda b / m`.
    pub fn continuous_gamma_bound(&self) -> f64 {
        self.dt_secs * self.b / self.m
    }

    /// The implemented discrete loop's transition matrix (see the module docs). State:
    /// ideal inner loop `(x_k, x'_k, x_{k-1}, S_{k-1})`; TDE `(x_k, x'_k, x_{k-1}, x_{k-2},
    /// S_{k-1}, F_{k-1})`, x the penetration.
    pub fn discrete_matrix(&self) -> Vec<Vec<f64>> {
        let (m, b, ke, gamma, l) = (self.m, self.b, self.stiffness_n_per_m, self.gamma, self.dt_secs);
        // v_k = cx x_k + cxp x_{k-1} + cs S_{k-1}
        let cx = (-ke - b / l - gamma * ke) / m;
        let cxp = (b / l) / m;
        let cs = gamma / m;
        match self.inner {
            InnerModel::Ideal => {
                // x'' = v_k over the period.
                let h = 0.5 * l * l;
                vec![
                    vec![1.0 + h * cx, l, h * cxp, h * cs],
                    vec![l * cx, 1.0, l * cxp, l * cs],
                    vec![1.0, 0.0, 0.0, 0.0],
                    vec![-ke, 0.0, 0.0, 1.0],
                ]
            }
            InnerModel::Tde {
                effective_inertia_kg: d,
                alpha_task_kg: at,
                damping_n_s_per_m: c,
            } => {
                // F_k = at v_k - at/l^2 (x_k - 2 x_{k-1} + x_{k-2}) + F_{k-1}
                let f_row = [
                    at * cx - at / (l * l),
                    0.0,
                    at * cxp + 2.0 * at / (l * l),
                    -at / (l * l),
                    at * cs,
                    1.0,
                ];
                // Exact step of d x'' + c x' + ke x = F with F held: [x, x']+ = Phi [x, x'] + Gamma F.
                let (phi, gam) = zoh_second_order(d, c, ke, l);
                let mut x_row = [0.0; 6];
                let mut v_row = [0.0; 6];
                for i in 0..6 {
                    x_row[i] = gam[0] * f_row[i];
                    v_row[i] = gam[1] * f_row[i];
                }
                x_row[0] += phi[0][0];
                x_row[1] += phi[0][1];
                v_row[0] += phi[1][0];
                v_row[1] += phi[1][1];
                vec![
                    x_row.to_vec(),
                    v_row.to_vec(),
                    vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                    vec![0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
                    vec![-ke, 0.0, 0.0, 0.0, 1.0, 0.0],
                    f_row.to_vec(),
                ]
            }
        }
    }

    /// Eigenvalues of the discrete loop.
    pub fn discrete_poles(&self) -> Vec<Complex> {
        polynomial_roots(&characteristic_polynomial(&self.discrete_matrix()))
    }

    /// Largest eigenvalue modulus of the discrete loop (< 1: stable).
    pub fn spectral_radius(&self) -> f64 {
        self.discrete_poles().iter().fold(0.0, |m, z| m.max(z.norm()))
    }

    /// The largest gamma for which the discrete loop is stable, by bisection (None when even
    /// gamma -> 0 is unstable).
    pub fn discrete_gamma_bound(&self) -> Option<f64> {
        let stable = |gamma: f64| ForceLoop { gamma, ..*self }.spectral_radius() < 1.0;
        if !stable(1e-9) {
            return None;
        }
        let mut hi = 4.0 * self.continuous_gamma_bound().max(1e-6);
        while stable(hi) {
            hi *= 2.0;
            if hi > 1e6 {
                return Some(f64::INFINITY);
            }
        }
        let mut lo = 1e-9;
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if stable(mid) { lo = mid } else { hi = mid }
        }
        Some(lo)
    }
}

/// Zero-order-hold discretisation of `d x'' + c x' + k x = F` over `dt`: returns (Phi, Gamma)
/// with `[x, x'](t + dt) = Phi [x, x'](t) + Gamma F`, from the exponential of the augmented
/// 3x3 matrix (scaling and squaring with a 16-term Taylor series: exact to rounding here).
pub fn zoh_second_order(d: f64, c: f64, k: f64, dt: f64) -> ([[f64; 2]; 2], [f64; 2]) {
    let a = [[0.0, dt, 0.0], [-k / d * dt, -c / d * dt, dt / d], [0.0, 0.0, 0.0]];
    let norm = a
        .iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let squarings = if norm > 0.5 {
        (norm / 0.5).log2().ceil() as u32
    } else {
        0
    };
    let scale = 0.5_f64.powi(squarings as i32);
    let mul = |x: &[[f64; 3]; 3], y: &[[f64; 3]; 3]| {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|l| x[i][l] * y[l][j]).sum();
            }
        }
        r
    };
    let mut a_s = a;
    for row in &mut a_s {
        for v in row.iter_mut() {
            *v *= scale;
        }
    }
    let mut e = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let mut term = e;
    for n in 1..=16 {
        term = mul(&term, &a_s);
        for row in &mut term {
            for v in row.iter_mut() {
                *v /= f64::from(n);
            }
        }
        for i in 0..3 {
            for j in 0..3 {
                e[i][j] += term[i][j];
            }
        }
    }
    for _ in 0..squarings {
        e = mul(&e, &e);
    }
    ([[e[0][0], e[0][1]], [e[1][0], e[1][1]]], [e[0][2], e[1][2]])
}

/// `alpha` must lie in (0, 2 lambda_min(D)) for the TDE loop to be stable; returns
/// `2 lambda_min` of the given (true) inertia matrix.
pub fn tde_alpha_bound(true_inertia: &JointMatrix) -> f64 {
    2.0 * true_inertia.symmetric_eigenvalues().first().copied().unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_a_known_cubic() {
        // (x - 1)(x + 2)(x - 3) = x^3 - 2x^2 - 5x + 6
        let r = polynomial_roots(&[1.0, -2.0, -5.0, 6.0]);
        let re: Vec<f64> = r.iter().map(|z| z.re).collect();
        for (got, want) in re.iter().zip([-2.0, 1.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{re:?}");
        }
        // x^2 + 1: +-i
        let r = polynomial_roots(&[1.0, 0.0, 1.0]);
        assert!(r.iter().all(|z| z.re.abs() < 1e-12 && (z.im.abs() - 1.0).abs() < 1e-12));
    }

    #[test]
    fn faddeev_leverrier_matches_a_companion_matrix() {
        let a = vec![vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![-6.0, 5.0, 2.0]];
        let c = characteristic_polynomial(&a);
        assert_eq!(c.len(), 4);
        for (got, want) in c.iter().zip([1.0, -2.0, -5.0, 6.0]) {
            assert!((got - want).abs() < 1e-12, "{c:?}");
        }
    }

    /// Routh-Hurwitz on the continuous cubic agrees with its roots: just below the bound all
    /// roots are in the left half plane, just above one pair crosses.
    #[test]
    fn continuous_bound_is_where_the_roots_cross() {
        let l = ForceLoop {
            m: 1.0,
            b: 440.0,
            stiffness_n_per_m: 40_000.0,
            gamma: 0.0,
            dt_secs: 1e-3,
            inner: InnerModel::Ideal,
        };
        let bound = l.continuous_gamma_bound();
        assert!((bound - 0.44).abs() < 1e-12);
        let max_re = |gamma: f64| {
            polynomial_roots(&ForceLoop { gamma, ..l }.continuous_polynomial())
                .iter()
                .fold(f64::MIN, |m, z| m.max(z.re))
        };
        assert!(max_re(0.99 * bound) < 0.0);
        assert!(max_re(1.01 * bound) > 0.0);
    }

    /// As the period shrinks the discrete bound approaches the continuous one (the discrete
    /// model is consistent with the continuous analysis).
    #[test]
    fn discrete_bound_converges_to_the_continuous_one() {
        let base = ForceLoop {
            m: 1.0,
            b: 440.0,
            stiffness_n_per_m: 40_000.0,
            gamma: 0.0,
            dt_secs: 1e-3,
            inner: InnerModel::Ideal,
        };
        let mut ratios = Vec::new();
        for dt in [1e-3, 1e-4, 1e-5] {
            let l = ForceLoop { dt_secs: dt, ..base };
            ratios.push(l.discrete_gamma_bound().unwrap() / l.continuous_gamma_bound());
        }
        assert!((ratios[2] - 1.0).abs() < 0.02, "{ratios:?}");
        assert!((ratios[2] - 1.0).abs() < (ratios[0] - 1.0).abs());
    }
}

#[cfg(test)]
mod recurrence_tests {
    use super::*;

    /// The matrix is assembled from the same equations the controller runs: simulate the
    /// scalar loop directly (a mass on the wall spring integrated finely under the held task
    /// force, the sampled force, backward-difference velocity, second-difference acceleration,
    /// the per-sample sum and the TDE update) and compare with powers of the matrix.
    #[test]
    fn tde_matrix_reproduces_a_directly_simulated_loop() {
        let (d, at) = (2.4, 1.7);
        let c = 300.0;
        let l = ForceLoop {
            m: 1.0,
            b: 440.0,
            stiffness_n_per_m: 40_000.0,
            gamma: 0.3,
            dt_secs: 1e-3,
            inner: InnerModel::Tde {
                effective_inertia_kg: d,
                alpha_task_kg: at,
                damping_n_s_per_m: c,
            },
        };
        let a = l.discrete_matrix();
        let ke = l.stiffness_n_per_m;
        let (mut x, mut xd) = (1e-4, -0.01);
        let (mut x1, mut x2, mut s, mut f_prev) = (0.0, 0.0, 0.0, 0.0);
        let mut z = vec![x, xd, x1, x2, s, f_prev];
        for _ in 0..400 {
            let eps = -ke * x;
            s += eps;
            let v = (eps - l.b * (x - x1) / l.dt_secs + l.gamma * s) / l.m;
            let a_hat = (x - 2.0 * x1 + x2) / (l.dt_secs * l.dt_secs);
            let f = at * (v - a_hat) + f_prev;
            // 2000 RK4 substeps of d x'' = F - ke x.
            let h = l.dt_secs / 2000.0;
            let acc = |x: f64, v: f64| (f - ke * x - c * v) / d;
            let (x_old, x1_old) = (x, x1);
            for _ in 0..2000 {
                let (k1x, k1v) = (xd, acc(x, xd));
                let (k2x, k2v) = (xd + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, xd + 0.5 * h * k1v));
                let (k3x, k3v) = (xd + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, xd + 0.5 * h * k2v));
                let (k4x, k4v) = (xd + h * k3v, acc(x + h * k3x, xd + h * k3v));
                x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
                xd += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
            x2 = x1_old;
            x1 = x_old;
            f_prev = f;
            z = (0..6).map(|i| (0..6).map(|j| a[i][j] * z[j]).sum()).collect();
            let direct = [x, xd, x1, x2, s, f_prev];
            for i in 0..6 {
                assert!(
                    (z[i] - direct[i]).abs() <= 1e-7 * direct[i].abs().max(1e-6),
                    "state {i}: {} vs {}",
                    z[i],
                    direct[i]
                );
            }
        }
    }
}

#[cfg(test)]
mod decision_tests {
    use super::*;

    fn loops() -> Vec<ForceLoop> {
        let mut out = Vec::new();
        for &k_e in &[1e4, 4e4, 8e4, 2e5] {
            for &(d, at, c) in &[(2.4, 1.7, 300.0), (1.2, 2.0, 0.0), (6.0, 0.9, 1500.0)] {
                for inner in [
                    InnerModel::Ideal,
                    InnerModel::Tde {
                        effective_inertia_kg: d,
                        alpha_task_kg: at,
                        damping_n_s_per_m: c,
                    },
                ] {
                    out.push(ForceLoop {
                        m: 1.0,
                        b: 440.0,
                        stiffness_n_per_m: k_e,
                        gamma: 0.3,
                        dt_secs: 1e-3,
                        inner,
                    });
                }
            }
        }
        out
    }

    /// The root-based spectral radius agrees with the power route, and the gamma bound found
    /// by bisection on it separates stable from unstable by the power route as well.
    #[test]
    fn stability_decisions_agree_with_a_route_without_polynomial_roots() {
        let mut bounded = 0;
        for l in loops() {
            for gamma in [0.0, 0.1, 0.3, 0.6, 1.2] {
                let g = ForceLoop { gamma, ..l };
                let (roots, powers) = (g.spectral_radius(), spectral_radius_by_powers(&g.discrete_matrix()));
                assert!(
                    (roots - powers).abs() < 1e-6 * powers.max(1.0),
                    "{g:?}: roots {roots} powers {powers}"
                );
            }
            if let Some(bound) = l.discrete_gamma_bound().filter(|b| b.is_finite()) {
                let at = |gamma: f64| spectral_radius_by_powers(&ForceLoop { gamma, ..l }.discrete_matrix());
                assert!(at(bound * (1.0 - 1e-4)) < 1.0, "{l:?}: below the bound {bound}");
                assert!(at(bound * (1.0 + 1e-4)) > 1.0, "{l:?}: above the bound {bound}");
                bounded += 1;
            }
        }
        assert!(bounded >= 12, "{bounded} loops had a finite bound");
    }
}
