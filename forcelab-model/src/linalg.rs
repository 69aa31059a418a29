//! Joint-space linear algebra: fixed-capacity vectors ([`JointArray`]) and square matrices
//! ([`JointMatrix`]) of at most [`MAX_DOF`] joints, stored inline (no heap), with an in-place
//! Cholesky factorisation.
//!
//! Why not a crate: every call sits in the 10 kHz physics loop; the arms have 3 to about 30
//! joints, and plain loops over exactly `n` entries with no dimension dispatch are both faster
//! than a general dynamic matrix and far cheaper to compile than pulling nalgebra into the
//! headless core. Storage is inline with a constant row stride, so that indexing compiles to
//! the same code whatever `n` is; only the `n x n` block is ever touched. A 32 x 32 matrix is
//! 8 KiB: the matrix is `Clone` but not `Copy`, it is made once per workspace (clearing it
//! costs a few hundred nanoseconds), and nothing in the hot loop creates or copies one. The
//! types are deliberately tiny: what the algorithms need.

/// The most independent joint coordinates a [`crate::RobotModel`] may have.
pub const MAX_DOF: usize = 32;

/// A joint-space vector with room for [`MAX_DOF`] entries; only the first `n` are used.
pub type JointArray = [f64; MAX_DOF];

/// A square `n x n` joint-space matrix (`n <= MAX_DOF`), row-major and packed (row stride `n`,
/// so a 6 x 6 matrix occupies the first 288 bytes, as compact as a 6 x 6 array). Create it once
/// and reuse it; nothing in the hot loop makes or copies one.
#[derive(Clone, Debug)]
pub struct JointMatrix {
    n: usize,
    data: [f64; MAX_DOF * MAX_DOF],
}

impl PartialEq for JointMatrix {
    /// Equal dimension and equal `n x n` blocks (what lies beyond is scratch).
    fn eq(&self, other: &Self) -> bool {
        self.n == other.n && (0..self.n).all(|r| self.row(r) == other.row(r))
    }
}

/// The matrix was not positive definite: pivot `index` was `value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotPositiveDefinite {
    /// The failing pivot's row.
    pub index: usize,
    /// The pivot's value before the square root.
    pub value: f64,
}

impl JointMatrix {
    /// The `n x n` zero matrix. `n` is clamped to [`MAX_DOF`].
    pub fn zeros(n: usize) -> Self {
        Self {
            n: n.min(MAX_DOF),
            data: [0.0; MAX_DOF * MAX_DOF],
        }
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Sets the dimension without clearing (for algorithms that then write every entry; the
    /// packing changes with `n`, so the old entries are scrambled).
    pub fn set_dim(&mut self, n: usize) {
        self.n = n.min(MAX_DOF);
    }

    /// Sets the `n x n` block to zero.
    pub fn clear(&mut self) {
        self.data[..self.n * self.n].fill(0.0);
    }

    /// Copies the lower triangle (diagonal included) of `other`'s n x n block, and its size.
    pub(crate) fn copy_lower_from(&mut self, other: &Self) {
        let n = other.n;
        self.n = n;
        // Element by element: for a few joints a slice copy would be a call to memmove per row.
        for r in 0..n {
            for c in 0..=r {
                self.data[r * n + c] = other.data[r * n + c];
            }
        }
    }

    /// Entry (row, col).
    #[inline]
    pub fn get(&self, row: usize, col: usize) -> f64 {
        self.data[row * self.n + col]
    }

    /// Sets entry (row, col).
    #[inline]
    pub fn set(&mut self, row: usize, col: usize, value: f64) {
        self.data[row * self.n + col] = value;
    }

    /// Sets entry (row, col) of a matrix whose dimension the caller knows is `n` (lets a
    /// specialised loop index with a constant).
    #[inline(always)]
    pub(crate) fn set_known_dim(&mut self, n: usize, row: usize, col: usize, value: f64) {
        debug_assert_eq!(n, self.n);
        self.data[row * n + col] = value;
    }

    /// Adds to entry (row, col).
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        self.data[row * self.n + col] += value;
    }

    /// Row `r` as a slice.
    #[inline]
    pub fn row(&self, r: usize) -> &[f64] {
        &self.data[r * self.n..(r + 1) * self.n]
    }

    /// Rows as vectors (for printing and JSON).
    pub fn to_rows(&self) -> Vec<Vec<f64>> {
        (0..self.n).map(|r| self.row(r).to_vec()).collect()
    }

    /// `y = A x` for the first `n` entries.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        for r in 0..n {
            y[r] = (0..n).map(|c| self.data[r * n + c] * x[c]).sum();
        }
    }

    /// Largest |a_ij - a_ji|.
    pub fn asymmetry(&self) -> f64 {
        let mut worst: f64 = 0.0;
        let n = self.n;
        for r in 0..n {
            for c in 0..r {
                worst = worst.max((self.data[r * n + c] - self.data[c * n + r]).abs());
            }
        }
        worst
    }

    /// Cholesky factorisation `A = L L^T` of the symmetric matrix (only the lower triangle is
    /// read). On success `self` holds L in its lower triangle.
    pub fn cholesky_in_place(&mut self) -> Result<(), NotPositiveDefinite> {
        // The common sizes get a copy with n a constant (unrolled, no bounds checks); the
        // arithmetic is the same in every copy.
        match self.n {
            3 => cholesky_impl(&mut self.data, 3),
            6 => cholesky_impl(&mut self.data, 6),
            7 => cholesky_impl(&mut self.data, 7),
            n => cholesky_impl(&mut self.data, n),
        }
    }

    /// Solves `L L^T x = b` in place (`x` holds b on entry), with `self` a factor from
    /// [`Self::cholesky_in_place`].
    pub fn cholesky_solve_in_place(&self, x: &mut [f64]) {
        match self.n {
            3 => cholesky_solve_impl(&self.data, 3, x),
            6 => cholesky_solve_impl(&self.data, 6, x),
            7 => cholesky_solve_impl(&self.data, 7, x),
            n => cholesky_solve_impl(&self.data, n, x),
        }
    }

    /// Solves `A x = b` in place by Gaussian elimination with partial pivoting (for the
    /// square task Jacobian). Returns the smallest pivot magnitude relative to the largest
    /// entry, a cheap conditioning indicator; `None` when the matrix is singular. Allocates a
    /// copy; the hot loop uses [`Self::lu_solve_in_place`].
    pub fn solve_in_place(&self, x: &mut [f64]) -> Option<f64> {
        self.clone().lu_solve_in_place(x)
    }

    /// [`Self::solve_in_place`] that overwrites the matrix with its elimination (no allocation).
    pub fn lu_solve_in_place(&mut self, x: &mut [f64]) -> Option<f64> {
        self.lu_solve_with_det(x).map(|(smallest, _)| smallest)
    }

    /// [`Self::lu_solve_in_place`] that also returns `|det A|`, the product of the pivots (for a
    /// square task Jacobian: the manipulability `sqrt(det(J J^T))`).
    pub fn lu_solve_with_det(&mut self, x: &mut [f64]) -> Option<(f64, f64)> {
        let n = self.n;
        let a = &mut self.data;
        let scale = a[..n * n].iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        // The common arm sizes get a copy with n a constant, unrolled (the same arithmetic).
        let a = &mut a[..n * n];
        let x = &mut x[..n];
        let smallest = match n {
            3 => lu_eliminate(a, x, 3, scale),
            6 => lu_eliminate(a, x, 6, scale),
            7 => lu_eliminate(a, x, 7, scale),
            n => lu_eliminate(a, x, n, scale),
        }?;
        let abs_det = (0..n).map(|i| a[i * n + i].abs()).product();
        Some((smallest, abs_det))
    }

    /// Eigenvalues of the symmetric matrix by cyclic Jacobi rotations, ascending. For analysis
    /// (smallest inertia eigenvalue for the TDE bound), not for the hot loop.
    pub fn symmetric_eigenvalues(&self) -> Vec<f64> {
        let n = self.n;
        let mut a = self.data;
        for _sweep in 0..100 {
            let mut off = 0.0;
            for p in 0..n {
                for q in (p + 1)..n {
                    off += a[p * n + q] * a[p * n + q];
                }
            }
            if off < 1e-30 {
                break;
            }
            for p in 0..n {
                for q in (p + 1)..n {
                    if a[p * n + q].abs() < 1e-300 {
                        continue;
                    }
                    let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * a[p * n + q]);
                    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                    let t = if theta == 0.0 { 1.0 } else { t };
                    let c = 1.0 / (t * t + 1.0).sqrt();
                    let s = t * c;
                    for k in 0..n {
                        let akp = a[k * n + p];
                        let akq = a[k * n + q];
                        a[k * n + p] = c * akp - s * akq;
                        a[k * n + q] = s * akp + c * akq;
                    }
                    for k in 0..n {
                        let apk = a[p * n + k];
                        let aqk = a[q * n + k];
                        a[p * n + k] = c * apk - s * aqk;
                        a[q * n + k] = s * apk + c * aqk;
                    }
                }
            }
        }
        let mut eig: Vec<f64> = (0..n).map(|i| a[i * n + i]).collect();
        eig.sort_by(f64::total_cmp);
        eig
    }
}

/// [`JointMatrix::cholesky_in_place`] on packed `n x n` storage.
#[inline(always)]
fn cholesky_impl(data: &mut [f64; MAX_DOF * MAX_DOF], n: usize) -> Result<(), NotPositiveDefinite> {
    for j in 0..n {
        let mut d = data[j * n + j];
        for k in 0..j {
            d -= data[j * n + k] * data[j * n + k];
        }
        // `d > 0.0` is false for NaN too, so a NaN pivot fails here as well.
        if d.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return Err(NotPositiveDefinite { index: j, value: d });
        }
        let l_jj = d.sqrt();
        data[j * n + j] = l_jj;
        let inv = 1.0 / l_jj;
        for i in (j + 1)..n {
            let mut s = data[i * n + j];
            for k in 0..j {
                s -= data[i * n + k] * data[j * n + k];
            }
            data[i * n + j] = s * inv;
        }
    }
    Ok(())
}

/// [`JointMatrix::cholesky_solve_in_place`] on packed `n x n` storage.
#[inline(always)]
fn cholesky_solve_impl(data: &[f64; MAX_DOF * MAX_DOF], n: usize, x: &mut [f64]) {
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= data[i * n + k] * x[k];
        }
        x[i] = s / data[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= data[k * n + i] * x[k];
        }
        x[i] = s / data[i * n + i];
    }
}

/// Gaussian elimination with partial pivoting of the row-major `n x n` matrix `a`, applied to
/// `x`, then back substitution: `x` becomes `a^-1 x` and `a` its upper triangle. Returns the
/// smallest pivot over `scale` (None below 1e-14). Row slices instead of indexing into the
/// whole array: the same operations in the same order (so the same bits) without a bounds check
/// per element (the controller's step spent a third of its time here on a 6-joint arm).
#[inline(always)]
fn lu_eliminate(a: &mut [f64], x: &mut [f64], n: usize, scale: f64) -> Option<f64> {
    let mut smallest = f64::INFINITY;
    for col in 0..n {
        // The largest |a| in the column; on a tie the last, as `Iterator::max_by` chose.
        let mut pivot = col;
        let mut largest = a[col * n + col].abs();
        for i in col + 1..n {
            let v = a[i * n + col].abs();
            if v.total_cmp(&largest) != std::cmp::Ordering::Less {
                pivot = i;
                largest = v;
            }
        }
        let p = a[pivot * n + col];
        if p.abs() <= 1e-14 * scale {
            return None;
        }
        smallest = smallest.min(p.abs() / scale);
        if pivot != col {
            let (upper, lower) = a.split_at_mut(pivot * n);
            upper[col * n..col * n + n].swap_with_slice(&mut lower[..n]);
            x.swap(col, pivot);
        }
        let (upper, lower) = a.split_at_mut((col + 1) * n);
        let pivot_row = &upper[col * n + col..col * n + n];
        let diagonal = pivot_row[0];
        let x_col = x[col];
        for (k, row) in lower.chunks_exact_mut(n).enumerate() {
            let f = row[col] / diagonal;
            for (v, p) in row[col..].iter_mut().zip(pivot_row) {
                *v -= f * p;
            }
            x[col + 1 + k] -= f * x_col;
        }
    }
    for r in (0..n).rev() {
        let row = &a[r * n..r * n + n];
        let mut s = x[r];
        for (v, xc) in row[r + 1..].iter().zip(&x[r + 1..]) {
            s -= v * xc;
        }
        x[r] = s / row[r];
    }
    Some(smallest)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd3() -> JointMatrix {
        let mut m = JointMatrix::zeros(3);
        let rows = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        for r in 0..3 {
            for c in 0..3 {
                m.set(r, c, rows[r][c]);
            }
        }
        m
    }

    #[test]
    fn cholesky_solves_a_known_system() {
        let a = spd3();
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        a.mul_vec(&x_true, &mut b);
        let mut l = a.clone();
        l.cholesky_in_place().unwrap();
        l.cholesky_solve_in_place(&mut b);
        for i in 0..3 {
            assert!((b[i] - x_true[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn cholesky_rejects_indefinite_and_nan() {
        let mut a = spd3();
        a.set(2, 2, -1.0);
        assert_eq!(a.cholesky_in_place().unwrap_err().index, 2);
        let mut b = spd3();
        b.set(0, 0, f64::NAN);
        assert!(b.cholesky_in_place().is_err());
    }

    #[test]
    fn lu_solves_a_non_symmetric_system_and_flags_singular() {
        let mut a = JointMatrix::zeros(3);
        let rows = [[0.0, 2.0, 1.0], [1.0, -1.0, 0.0], [3.0, 0.5, -2.0]];
        for r in 0..3 {
            for c in 0..3 {
                a.set(r, c, rows[r][c]);
            }
        }
        let x_true = [0.5, -1.5, 2.0];
        let mut b = [0.0; 3];
        a.mul_vec(&x_true, &mut b);
        assert!(a.solve_in_place(&mut b).is_some());
        for i in 0..3 {
            assert!((b[i] - x_true[i]).abs() < 1e-14);
        }
        let mut s = JointMatrix::zeros(2);
        s.set(0, 0, 1.0);
        s.set(0, 1, 2.0);
        s.set(1, 0, 2.0);
        s.set(1, 1, 4.0);
        assert!(s.solve_in_place(&mut [1.0, 2.0]).is_none());
    }

    /// Every size the elimination is specialised for (3, 6, 7) and two it is not (2, 9): the LU
    /// solution of a random non-symmetric system leaves a residual at rounding level, equals
    /// Cholesky's on an SPD one, and its |det| is the 2x2 formula's.
    #[test]
    fn lu_against_residuals_and_cholesky_at_every_size() {
        let mut rng = crate::rng::SplitMix64::new(7);
        let mut uniform = move || 2.0 * rng.next_f64() - 1.0;
        for n in [2usize, 3, 6, 7, 9] {
            for _ in 0..20 {
                let mut a = JointMatrix::zeros(n);
                for r in 0..n {
                    for c in 0..n {
                        a.set(r, c, uniform());
                    }
                }
                let b: Vec<f64> = (0..n).map(|_| uniform()).collect();
                let mut x = b.clone();
                let (smallest, abs_det) = a.clone().lu_solve_with_det(&mut x).unwrap();
                assert!(smallest > 0.0 && abs_det > 0.0);
                for r in 0..n {
                    let ax: f64 = (0..n).map(|c| a.get(r, c) * x[c]).sum();
                    assert!((ax - b[r]).abs() < 1e-10, "n = {n}, row {r}: {ax} vs {}", b[r]);
                }
                if n == 2 {
                    let det = a.get(0, 0) * a.get(1, 1) - a.get(0, 1) * a.get(1, 0);
                    assert!((abs_det - det.abs()).abs() < 1e-14);
                }
                // A^T A + I is SPD: Cholesky and LU agree.
                let mut spd = JointMatrix::zeros(n);
                for r in 0..n {
                    for c in 0..n {
                        let v: f64 = (0..n).map(|k| a.get(k, r) * a.get(k, c)).sum();
                        spd.set(r, c, v + if r == c { 1.0 } else { 0.0 });
                    }
                }
                let mut by_lu = b.clone();
                spd.clone().lu_solve_in_place(&mut by_lu).unwrap();
                let mut chol = spd.clone();
                chol.cholesky_in_place().unwrap();
                let mut by_chol = b.clone();
                chol.cholesky_solve_in_place(&mut by_chol);
                for k in 0..n {
                    assert!(
                        (by_lu[k] - by_chol[k]).abs() < 1e-10,
                        "n = {n}: {by_lu:?} vs {by_chol:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn jacobi_eigenvalues_of_a_diagonalisable_matrix() {
        // [[2,1],[1,2]] has eigenvalues 1 and 3.
        let mut m = JointMatrix::zeros(2);
        m.set(0, 0, 2.0);
        m.set(1, 1, 2.0);
        m.set(0, 1, 1.0);
        m.set(1, 0, 1.0);
        let e = m.symmetric_eigenvalues();
        assert!((e[0] - 1.0).abs() < 1e-12 && (e[1] - 3.0).abs() < 1e-12);
        let e3 = spd3().symmetric_eigenvalues();
        let trace: f64 = e3.iter().sum();
        assert!((trace - 9.0).abs() < 1e-12);
    }
}
