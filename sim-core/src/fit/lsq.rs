//! Robust linear least squares for the equation-error fit: `y ~ A x` by iteratively reweighted
//! least squares with Huber's weights (a spike or a contact loss does not drag the answer), the
//! parameters' covariance from the residual and the normal matrix, and columns the data leave
//! empty or collinear reported instead of given a number. The normal equations of a long log are
//! summed over fixed blocks of rows on rayon's threads, the blocks added in order.

use rayon::prelude::*;

/// Rows per block of the normal equations' partial sums (fixed, so that the sums do not depend
/// on the threads).
const CHUNK_ROWS: usize = 16_384;

/// The rows of `y ~ A x`, accumulated one at a time (`p` unknowns).
#[derive(Clone, Debug)]
pub struct Rows {
    p: usize,
    a: Vec<f64>,
    y: Vec<f64>,
}

/// A robust least-squares answer.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// The unknowns (the prior's value, 0 here, for a column the data do not determine).
    pub x: Vec<f64>,
    /// Their covariance, `p x p` row-major (NaN rows and columns for the undetermined ones).
    pub covariance: Vec<f64>,
    /// Whether the data determine each unknown (its column is not empty nor a combination of
    /// the others).
    pub determined: Vec<bool>,
    /// The robust residual's scale (1.4826 MAD of the final residuals), in `y`'s unit.
    pub sigma: f64,
    /// The weighted RMS of the residuals, in `y`'s unit.
    pub rms: f64,
    /// Rows used.
    pub rows: usize,
    /// The robust cost `sum w r^2` (for comparing fits of the same rows).
    pub cost: f64,
    /// The residual's correlation length in rows ([`correlation_length`]; 0: white, or not
    /// looked at: [`Rows::solve`]).
    pub correlation_rows: usize,
}

impl Solution {
    /// Nothing determined: too few rows for `p = 3` unknowns (a joint that never moved).
    pub fn none() -> Self {
        Self {
            x: vec![0.0; 3],
            covariance: vec![f64::NAN; 9],
            determined: vec![false; 3],
            sigma: f64::NAN,
            rms: f64::NAN,
            rows: 0,
            cost: 0.0,
            correlation_rows: 0,
        }
    }
}

impl Rows {
    /// No rows yet, `p` unknowns.
    pub fn new(p: usize) -> Self {
        Self {
            p,
            a: Vec::new(),
            y: Vec::new(),
        }
    }

    /// Appends the row `y = a . x` (`a` has `p` entries).
    pub fn push(&mut self, a: &[f64], y: f64) {
        debug_assert_eq!(a.len(), self.p);
        self.a.extend_from_slice(a);
        self.y.push(y);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// The robust solution: Huber weights with the threshold at 1.345 times the residual's
    /// robust scale, at most `iterations` reweightings (fewer once no unknown moves by more than
    /// 1e-9 of itself). None with fewer rows than unknowns.
    pub fn solve(&self, iterations: usize) -> Option<Solution> {
        self.solve_weighted(iterations).map(|f| f.solution)
    }

    /// [`Self::solve`], with the covariance for residuals correlated along the rows' order (the
    /// rows are samples in time order, and a filtered signal's errors are alike over many
    /// samples): where the residual's autocorrelation reaches past lag 0 (see
    /// [`correlation_length`]), the sandwich `B^-1 S B^-1` with `S` from batch means, the rows
    /// cut into blocks of five correlation lengths (`B = A^T W A`); white residuals keep
    /// [`Self::solve`]'s covariance. Taking correlated rows as independent made the stds 3-5
    /// times too small on a log whose sensor has a 30 Hz low-pass; with this, 1.0-2.4 times
    /// over ten noise seeds (docs/fitting.md).
    pub fn solve_correlated(&self, iterations: usize) -> Option<Solution> {
        let Fitted {
            mut solution,
            weights: w,
            residuals: r,
            inverse,
        } = self.solve_weighted(iterations)?;
        let s = &mut solution;
        let lag = correlation_length(&r);
        s.correlation_rows = lag;
        if lag == 0 {
            return Some(solution);
        }
        let p = self.p;
        let kept: Vec<usize> = (0..p).filter(|&j| s.determined[j]).collect();
        let block = 5 * lag;
        let mut meat = vec![0.0; p * p];
        let mut g = vec![0.0; p];
        for (i, (ri, wi)) in r.iter().zip(&w).enumerate() {
            let row = &self.a[i * p..(i + 1) * p];
            for &j in &kept {
                g[j] += wi * ri * row[j];
            }
            if (i + 1) % block == 0 || i + 1 == r.len() {
                for &a in &kept {
                    for &b in &kept {
                        meat[a * p + b] += g[a] * g[b];
                    }
                }
                g.iter_mut().for_each(|v| *v = 0.0);
            }
        }
        let bread = |a: usize, b: usize| inverse[a * p + b];
        let mut out = vec![f64::NAN; p * p];
        for &a in &kept {
            for &b in &kept {
                let mut v = 0.0;
                for &c in &kept {
                    for &d in &kept {
                        v += bread(a, c) * meat[c * p + d] * bread(d, b);
                    }
                }
                out[a * p + b] = v;
            }
        }
        s.covariance = out;
        Some(solution)
    }

    /// The robust solution with its final weights, residuals and normal matrix's inverse.
    fn solve_weighted(&self, iterations: usize) -> Option<Fitted> {
        let (p, m) = (self.p, self.len());
        if m <= p {
            return None;
        }
        let mut w = vec![1.0; m];
        let mut state = self.weighted(&w)?;
        for _ in 0..iterations {
            let r = self.residuals(&state.x);
            let sigma = robust_scale(&r);
            if sigma.is_nan() || sigma <= 0.0 {
                break;
            }
            let c = 1.345 * sigma;
            for (wi, ri) in w.iter_mut().zip(&r) {
                *wi = if ri.abs() <= c { 1.0 } else { c / ri.abs() };
            }
            let next = self.weighted(&w)?;
            // Converged: no unknown moved by more than 1e-9 of its size.
            let settled = (next.x.iter().zip(&state.x)).all(|(a, b)| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()));
            state = next;
            if settled {
                break;
            }
        }
        let r = self.residuals(&state.x);
        let sigma = robust_scale(&r);
        let (mut cost, mut wsum) = (0.0, 0.0);
        for (wi, ri) in w.iter().zip(&r) {
            cost += wi * ri * ri;
            wsum += wi;
        }
        let dof = (m - state.determined.iter().filter(|d| **d).count()).max(1) as f64;
        // The covariance scales the normal matrix's inverse by the weighted residual variance.
        let variance = cost / dof * (m as f64 / wsum.max(1e-300));
        let covariance = state.inverse.iter().map(|v| v * variance).collect();
        let solution = Solution {
            x: state.x,
            covariance,
            determined: state.determined,
            sigma,
            rms: (cost / wsum.max(1e-300)).sqrt(),
            rows: m,
            cost,
            correlation_rows: 0,
        };
        Some(Fitted {
            solution,
            weights: w,
            residuals: r,
            inverse: state.inverse,
        })
    }

    fn residuals(&self, x: &[f64]) -> Vec<f64> {
        let p = self.p;
        let mut out = vec![0.0; self.len()];
        // Elementwise: the same values whatever the threads.
        out.par_chunks_mut(CHUNK_ROWS).enumerate().for_each(|(chunk, out)| {
            let start = chunk * CHUNK_ROWS;
            for (k, o) in out.iter_mut().enumerate() {
                let i = start + k;
                *o = self.y[i] - (0..p).map(|j| self.a[i * p + j] * x[j]).sum::<f64>();
            }
        });
        out
    }

    /// The weighted normal equations solved with undetermined columns left out.
    fn weighted(&self, w: &[f64]) -> Option<Weighted> {
        let p = self.p;
        // Partial sums over fixed blocks of rows, added in the blocks' order: the same sums
        // whatever the number of threads (a run is bit-identical on any machine).
        let partials: Vec<(Vec<f64>, Vec<f64>)> = (0..self.len().div_ceil(CHUNK_ROWS))
            .into_par_iter()
            .map(|chunk| {
                let mut ata = vec![0.0; p * p];
                let mut aty = vec![0.0; p];
                let rows = chunk * CHUNK_ROWS..((chunk + 1) * CHUNK_ROWS).min(self.len());
                for i in rows {
                    let (y, wi) = (self.y[i], w[i]);
                    let row = &self.a[i * p..(i + 1) * p];
                    for r in 0..p {
                        let v = wi * row[r];
                        aty[r] += v * y;
                        for c in 0..=r {
                            ata[r * p + c] += v * row[c];
                        }
                    }
                }
                (ata, aty)
            })
            .collect();
        let mut ata = vec![0.0; p * p];
        let mut aty = vec![0.0; p];
        for (a, b) in &partials {
            for (t, v) in ata.iter_mut().zip(a) {
                *t += v;
            }
            for (t, v) in aty.iter_mut().zip(b) {
                *t += v;
            }
        }
        for r in 0..p {
            for c in 0..r {
                ata[c * p + r] = ata[r * p + c];
            }
        }
        // Equilibrate, then drop columns that are empty or (nearly) a combination of those kept.
        let scale: Vec<f64> = (0..p).map(|j| ata[j * p + j].sqrt()).collect();
        let largest = scale.iter().cloned().fold(0.0, f64::max);
        let mut keep: Vec<usize> = (0..p)
            .filter(|&j| scale[j] > 1e-12 * largest && scale[j] > 0.0)
            .collect();
        loop {
            let k = keep.len();
            let mut n = vec![0.0; k * k];
            for (a, &r) in keep.iter().enumerate() {
                for (b, &c) in keep.iter().enumerate() {
                    n[a * k + b] = ata[r * p + c] / (scale[r] * scale[c]);
                }
            }
            match invert_spd(&n, k) {
                Some(inv) => {
                    let mut x = vec![0.0; p];
                    let mut inverse = vec![f64::NAN; p * p];
                    for (a, &r) in keep.iter().enumerate() {
                        for (b, &c) in keep.iter().enumerate() {
                            let v = inv[a * k + b] / (scale[r] * scale[c]);
                            inverse[r * p + c] = v;
                            x[r] += v * aty[c];
                        }
                    }
                    let mut determined = vec![false; p];
                    for &j in &keep {
                        determined[j] = true;
                    }
                    return Some(Weighted { x, inverse, determined });
                }
                None if k > 0 => {
                    // Collinear: drop the column least determined on its own (the smallest
                    // pivot of the equilibrated matrix) and try again.
                    let worst = weakest_column(&n, k);
                    keep.remove(worst);
                }
                None => return None,
            }
        }
    }
}

/// A robust solve's answer and what the correlated covariance needs of it.
struct Fitted {
    solution: Solution,
    /// The final Huber weights.
    weights: Vec<f64>,
    /// The residuals at the answer.
    residuals: Vec<f64>,
    /// `(A^T W A)^-1`, NaN on the undetermined rows and columns.
    inverse: Vec<f64>,
}

struct Weighted {
    x: Vec<f64>,
    inverse: Vec<f64>,
    determined: Vec<bool>,
}

/// The longest lag the residual's correlation is followed to, rows.
const MAX_LAG_ROWS: usize = 2000;

/// How far along the rows the residuals stay alike: the largest lag (in rows) at which their
/// autocorrelation is at least 0.05 (or four times the spread white noise shows over these
/// rows, `4 / sqrt(m)`, where that is more), scanning until 30 lags in a row fall below it (rows of
/// several kinds per sample interleave, so a lag of one row can be small where one of a whole
/// sample is not), at most [`MAX_LAG_ROWS`]. 0 for white residuals.
pub fn correlation_length(r: &[f64]) -> usize {
    let m = r.len();
    if m < 10 {
        return 0;
    }
    let mean = r.iter().sum::<f64>() / m as f64;
    let c0: f64 = r.iter().map(|v| (v - mean).powi(2)).sum();
    if c0 <= 0.0 {
        return 0;
    }
    let threshold = (4.0 / (m as f64).sqrt()).max(0.05);
    let (mut last, mut below) = (0, 0);
    for lag in 1..MAX_LAG_ROWS.min(m / 4) {
        let c: f64 = (0..m - lag).map(|i| (r[i] - mean) * (r[i + lag] - mean)).sum();
        if c / c0 >= threshold {
            last = lag;
            below = 0;
        } else {
            below += 1;
            if below >= 30 {
                break;
            }
        }
    }
    last
}

/// 1.4826 times the median absolute residual (the standard deviation for Gaussian noise).
pub fn robust_scale(r: &[f64]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    let mut a: Vec<f64> = r.iter().map(|v| v.abs()).collect();
    let mid = a.len() / 2;
    a.select_nth_unstable_by(mid, f64::total_cmp);
    1.4826 * a[mid]
}

/// The Cholesky factor `L` of a symmetric `k x k` matrix and each column's pivot (`d` before
/// its square root). A pivot at or under zero is taken as tiny so that the factorisation goes
/// on and every pivot is seen.
fn cholesky_pivots(n: &[f64], k: usize) -> (Vec<f64>, Vec<f64>) {
    let mut l = vec![0.0; k * k];
    let mut pivots = vec![0.0; k];
    for j in 0..k {
        let mut d = n[j * k + j];
        for m in 0..j {
            d -= l[j * k + m] * l[j * k + m];
        }
        pivots[j] = d;
        let ljj = d.max(1e-300).sqrt();
        l[j * k + j] = ljj;
        for i in (j + 1)..k {
            let mut v = n[i * k + j];
            for m in 0..j {
                v -= l[i * k + m] * l[j * k + m];
            }
            l[i * k + j] = v / ljj;
        }
    }
    (l, pivots)
}

/// The inverse of a symmetric positive definite `k x k` matrix by Cholesky; None when a pivot
/// falls under 1e-10 of the (unit) diagonal: the columns are collinear.
fn invert_spd(n: &[f64], k: usize) -> Option<Vec<f64>> {
    let (l, pivots) = cholesky_pivots(n, k);
    if pivots.iter().any(|d| d.is_nan() || *d <= 1e-10) {
        return None;
    }
    let mut inv = vec![0.0; k * k];
    for c in 0..k {
        // Solve L L^T x = e_c.
        let mut x = vec![0.0; k];
        for i in 0..k {
            let mut v = if i == c { 1.0 } else { 0.0 };
            for m in 0..i {
                v -= l[i * k + m] * x[m];
            }
            x[i] = v / l[i * k + i];
        }
        for i in (0..k).rev() {
            let mut v = x[i];
            for m in (i + 1)..k {
                v -= l[m * k + i] * x[m];
            }
            x[i] = v / l[i * k + i];
        }
        for i in 0..k {
            inv[i * k + c] = x[i];
        }
    }
    Some(inv)
}

/// The column whose Cholesky pivot (in the given order) is the smallest.
fn weakest_column(n: &[f64], k: usize) -> usize {
    let (_, pivots) = cholesky_pivots(n, k);
    (0..k).min_by(|&a, &b| pivots[a].total_cmp(&pivots[b])).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic noise in [-1, 1].
    fn noise(i: usize) -> f64 {
        ((i as f64 * 12.9898).sin() * 43_758.545_3).rem_euclid(1.0) * 2.0 - 1.0
    }

    #[test]
    fn a_line_with_spikes_is_found_and_its_spread_is_the_noises() {
        let mut rows = Rows::new(2);
        for i in 0..2000 {
            let t = i as f64 * 0.01;
            let spike = if i % 97 == 0 { 50.0 } else { 0.0 };
            rows.push(&[t, 1.0], 3.0 * t - 2.0 + 0.1 * noise(i) + spike);
        }
        let s = rows.solve(10).unwrap();
        assert!((s.x[0] - 3.0).abs() < 2e-3 && (s.x[1] + 2.0).abs() < 2e-2, "{:?}", s.x);
        // Uniform noise of half-width 0.1 has a median absolute value of 0.05: the robust scale
        // reads 1.4826 * 0.05 = 0.0741 (it is the standard deviation for Gaussian noise only).
        assert!((s.sigma - 0.0741).abs() < 0.01, "sigma {}", s.sigma);
        let std_slope = s.covariance[0].sqrt();
        assert!(std_slope > 0.0 && std_slope < 1e-3, "std {std_slope}");
        // Without the robust weights the spikes pull the intercept by about 0.5.
        let plain = rows.solve(0).unwrap();
        assert!((plain.x[1] + 2.0).abs() > 0.2, "{:?}", plain.x);
    }

    #[test]
    fn an_empty_or_collinear_column_is_reported_not_determined() {
        let mut rows = Rows::new(3);
        for i in 0..100 {
            let t = i as f64;
            rows.push(&[t, 0.0, 2.0 * t], 4.0 * t + noise(i) * 1e-3);
        }
        let s = rows.solve(3).unwrap();
        assert!(!s.determined[1], "the empty column");
        assert_eq!(
            s.determined.iter().filter(|d| **d).count(),
            1,
            "one of the collinear pair: {:?}",
            s.determined
        );
        assert!(s.covariance[4].is_nan());
    }

    #[test]
    fn correlated_noise_widens_the_std_to_its_spread_and_white_noise_keeps_it() {
        // A line through AR(1) noise (each error 0.9 of the one before plus a new one): over 40
        // noise draws the slope's spread is over 3 times the independent-rows std; the
        // correlated covariance reads it within 30 %, and on white noise it is the plain one.
        let fit = |phi: f64, seed: u64| {
            let mut rng = crate::rng::SplitMix64::new(seed);
            let mut e = 0.0;
            let mut rows = Rows::new(2);
            for i in 0..4000 {
                e = phi * e + rng.next_gaussian();
                let t = i as f64 * 1e-3;
                rows.push(&[t, 1.0], 2.0 * t + 0.01 * e);
            }
            (rows.solve(4).unwrap(), rows.solve_correlated(4).unwrap())
        };
        for (phi, lagged) in [(0.9, true), (0.0, false)] {
            let draws: Vec<_> = (0..40).map(|s| fit(phi, s)).collect();
            let slopes: Vec<f64> = draws.iter().map(|d| d.1.x[0]).collect();
            let mean = slopes.iter().sum::<f64>() / 40.0;
            let spread = (slopes.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 39.0).sqrt();
            let plain = draws.iter().map(|d| d.0.covariance[0].sqrt()).sum::<f64>() / 40.0;
            let correlated = draws.iter().map(|d| d.1.covariance[0].sqrt()).sum::<f64>() / 40.0;
            if lagged {
                assert!(spread > 3.0 * plain, "spread {spread}, plain {plain}");
                assert!(
                    (correlated / spread - 1.0).abs() < 0.3,
                    "spread {spread}, correlated {correlated}"
                );
                assert!(draws.iter().all(|d| d.1.correlation_rows > 5));
            } else {
                // White: no correlation found on nearly every draw (its covariance then the plain
                // one), and where a lag clears the threshold by chance the blocks read the same.
                let white = draws.iter().filter(|d| d.1.correlation_rows == 0).count();
                assert!(white >= 36, "{white} of 40");
                assert!(
                    draws
                        .iter()
                        .filter(|d| d.1.correlation_rows == 0)
                        .all(|d| d.1.covariance == d.0.covariance)
                );
                assert!(
                    (correlated / plain - 1.0).abs() < 0.1,
                    "plain {plain}, correlated {correlated}"
                );
            }
        }
    }

    #[test]
    fn the_answer_is_the_same_bits_on_one_thread_or_four() {
        let mut rows = Rows::new(3);
        for i in 0..50_000 {
            let t = i as f64 * 1e-3;
            rows.push(&[t, t.sin(), 1.0], 0.7 * t - 0.2 * t.sin() + 0.3 + 0.05 * noise(i));
        }
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| rows.solve_correlated(8).unwrap())
        };
        assert_eq!(on(1), on(4));
    }
}
