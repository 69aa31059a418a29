//! CRBA for the common arm: a serial chain of revolute joints whose fixed joint rotations map
//! the coordinate axes onto coordinate axes (every DH-derived URDF, the PUMA's, and most arms'
//! `rpy` in multiples of 90 degrees), with the joint axes along coordinate axes.
//!
//! Each body is re-expressed, once at model build, in a frame whose z axis is its joint axis
//! (`Q_i`, a signed permutation), so that `parent_from_body = (P_i, t_i) Rz(q_i)` with `P_i` a
//! signed permutation. Then a composite inertia moves to its parent by a rotation about z on the
//! six entries of the symmetric inertia (8 products), an exchange of entries with sign changes
//! (no arithmetic) and the parallel-axis shift; a column `F = Ic z` needs no products at all,
//! and it moves up by a z rotation, an exchange and one cross product. Same algorithm (Walker
//! and Orin's), 0.46 of the general call's instructions on the PUMA (BENCHMARKS.md); the
//! general CRBA in `crba.rs` is the reference it is tested against, and the fallback for every
//! other model.

use crate::dynamics::DynamicsWorkspace;
use crate::model::RobotModel;
use crate::model::z_chain::{ZBody, ZChain, perm_body, perm_vec, sym, with_perm};

/// A joint's rotation: (sin q, cos q, sin 2q, cos 2q).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct JointTrig {
    s: f64,
    c: f64,
    s2: f64,
    c2: f64,
}

impl JointTrig {
    #[inline(always)]
    pub(crate) fn new(sin: f64, cos: f64) -> Self {
        Self {
            s: sin,
            c: cos,
            s2: 2.0 * sin * cos,
            c2: cos * cos - sin * sin,
        }
    }

    #[inline(always)]
    fn rotate(&self, v: [f64; 3]) -> [f64; 3] {
        [self.c * v[0] - self.s * v[1], self.s * v[0] + self.c * v[1], v[2]]
    }

    /// `Rz b Rz^T`: the xx/yy/xy block turns by 2q about its mean, (xz, yz) by q.
    #[inline(always)]
    fn rotate_body(&self, b: &ZBody) -> ZBody {
        let [xx, yy, zz, xy, xz, yz] = b.i;
        let mean = 0.5 * (xx + yy);
        let half_diff = 0.5 * (xx - yy);
        let d = self.c2 * half_diff - self.s2 * xy;
        let xy_r = self.s2 * half_diff + self.c2 * xy;
        ZBody {
            mass_kg: b.mass_kg,
            h: self.rotate(b.h),
            i: [
                mean + d,
                mean - d,
                zz,
                xy_r,
                self.c * xz - self.s * yz,
                self.s * xz + self.c * yz,
            ],
        }
    }
}

/// The parallel-axis shift of a body whose origin lies at `p` in the new frame (axes already
/// turned): `I' = I + (2 h.p + m |p|^2) 1 - (h p^T + p h^T + m p p^T)`, `h' = h + m p`.
#[inline(always)]
fn shifted(b: &ZBody, p: [f64; 3]) -> ZBody {
    let m = b.mass_kg;
    let h = b.h;
    let mp = [m * p[0], m * p[1], m * p[2]];
    // h + m p / 2 pairs both cross terms: h p^T + p h^T + m p p^T = g p^T + p g^T, g = h + m p / 2.
    let g = [h[0] + 0.5 * mp[0], h[1] + 0.5 * mp[1], h[2] + 0.5 * mp[2]];
    let diag = 2.0 * (g[0] * p[0] + g[1] * p[1] + g[2] * p[2]);
    let i = b.i;
    ZBody {
        mass_kg: m,
        h: [h[0] + mp[0], h[1] + mp[1], h[2] + mp[2]],
        i: [
            i[0] + diag - 2.0 * g[0] * p[0],
            i[1] + diag - 2.0 * g[1] * p[1],
            i[2] + diag - 2.0 * g[2] * p[2],
            i[3] - (g[0] * p[1] + p[0] * g[1]),
            i[4] - (g[0] * p[2] + p[0] * g[2]),
            i[5] - (g[1] * p[2] + p[1] * g[2]),
        ],
    }
}

#[inline(always)]
fn plus(a: &ZBody, b: &ZBody) -> ZBody {
    let mut i = a.i;
    for k in 0..6 {
        i[k] += b.i[k];
    }
    ZBody {
        mass_kg: a.mass_kg + b.mass_kg,
        h: [a.h[0] + b.h[0], a.h[1] + b.h[1], a.h[2] + b.h[2]],
        i,
    }
}

/// Fills `ws.mass_matrix` from the joint rotations in `ws.joint_trig` (set by the kinematics
/// pass, or by [`crba_z_from_angles`]); `joint_trig[0]` is not read: the first joint turns the
/// whole chain about the base's axis, which leaves M unchanged.
///
/// One sweep from the leaf to the root: at level k the composite of body k and the columns
/// `F_i = Ic_i z` of bodies i >= k (all in z-frame k) move to frame k - 1 together, so each
/// joint's rotation and exchange is dispatched once, and `M[i][k-1]` is each column's z moment
/// there.
pub(crate) fn crba_z_pass(model: &RobotModel, chain: &ZChain, ws: &mut DynamicsWorkspace) {
    // The common chain lengths get a copy with n a constant: the loops unroll and the matrix
    // indices fold (same arithmetic).
    match chain.joints.len() {
        3 => crba_z_pass_n(model, chain, ws, 3),
        6 => crba_z_pass_n(model, chain, ws, 6),
        7 => crba_z_pass_n(model, chain, ws, 7),
        n => crba_z_pass_n(model, chain, ws, n),
    }
}

/// [`crba_z_pass`] from the joint angles `q` (what [`crate::dynamics::crba`] runs): each
/// joint's sine and cosine, then the pass, in one copy per common chain length.
pub(crate) fn crba_z_from_angles(model: &RobotModel, chain: &ZChain, ws: &mut DynamicsWorkspace, q: &[f64]) {
    match chain.joints.len() {
        3 => z_from_angles_n(model, chain, ws, q, 3),
        6 => z_from_angles_n(model, chain, ws, q, 6),
        7 => z_from_angles_n(model, chain, ws, q, 7),
        n => z_from_angles_n(model, chain, ws, q, n),
    }
}

#[inline(always)]
fn z_from_angles_n(model: &RobotModel, chain: &ZChain, ws: &mut DynamicsWorkspace, q: &[f64], n: usize) {
    // Not joint 0's (the pass never reads it). From the leaf down: the sweep starts at the
    // leaf, so it can begin while the processor still evaluates the other joints' sines.
    for (trig, q_i) in ws.joint_trig[1..n].iter_mut().zip(&q[1..n]).rev() {
        let (s, c) = crate::trig::sin_cos(*q_i);
        *trig = JointTrig::new(s, c);
    }
    crba_z_pass_n(model, chain, ws, n);
}

/// [`crba_z_pass`] for a chain of `n` joints (`n == chain.joints.len()`).
#[inline(always)]
fn crba_z_pass_n(model: &RobotModel, chain: &ZChain, ws: &mut DynamicsWorkspace, n: usize) {
    let m = &mut ws.mass_matrix;
    m.set_dim(n);
    let joints = &chain.joints[..n];
    let trig = &ws.joint_trig[..n];
    let columns = &mut ws.z_columns[..n];
    let mut c = joints[n - 1].own;
    for k in (0..n).rev() {
        // c is body k's composite in its z-frame: column k starts here, F = (z x h, I z).
        columns[k] = Column {
            force: [-c.h[1], c.h[0], 0.0],
            moment: [c.i[sym(0, 2)], c.i[sym(1, 2)], c.i[2]],
        };
        m.set_known_dim(n, k, k, c.i[2] + model.armature[k]);
        if k == 0 {
            break;
        }
        if k == 1 {
            // Into the first body's frame: only the columns' z moments are left to read, and
            // the composite's zz for M[0][0].
            let level = Level {
                trig: trig[1],
                origin: joints[1].origin_in_parent,
                composite: c,
                columns: &mut columns[1..n],
            };
            let (moved_zz, _) = with_perm!(joints[1].parent_perm, up_last_level, level);
            for (i, col) in columns[1..n].iter().enumerate() {
                m.set_known_dim(n, 1 + i, 0, col.moment[2]);
                m.set_known_dim(n, 0, 1 + i, col.moment[2]);
            }
            m.set_known_dim(n, 0, 0, joints[0].own.i[2] + moved_zz + model.armature[0]);
            break;
        }
        let level = Level {
            trig: trig[k],
            origin: joints[k].origin_in_parent,
            composite: c,
            columns: &mut columns[k..n],
        };
        let (moved, _) = with_perm!(joints[k].parent_perm, up_one_level, level);
        for (i, col) in columns[k..n].iter().enumerate() {
            m.set_known_dim(n, k + i, k - 1, col.moment[2]);
            m.set_known_dim(n, k - 1, k + i, col.moment[2]);
        }
        c = plus(&joints[k - 1].own, &moved);
    }
}

/// A column of the mass matrix as a spatial force (force, moment) in some z-frame.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Column {
    force: [f64; 3],
    moment: [f64; 3],
}

/// What moves from z-frame k to k - 1 at one level of the sweep.
struct Level<'a> {
    trig: JointTrig,
    origin: [f64; 3],
    composite: ZBody,
    columns: &'a mut [Column],
}

/// A column moved to the parent z-frame of a joint whose fixed rotation is P: turned by the
/// joint, exchanged by P, its moment taken about the parent's origin (`p` from there).
#[inline(always)]
fn moved_column<const P: usize>(t: &JointTrig, p: [f64; 3], col: &Column) -> Column {
    let f = perm_vec::<P>(t.rotate(col.force));
    let mo = perm_vec::<P>(t.rotate(col.moment));
    Column {
        force: f,
        moment: [
            mo[0] + p[1] * f[2] - p[2] * f[1],
            mo[1] + p[2] * f[0] - p[0] * f[2],
            mo[2] + p[0] * f[1] - p[1] * f[0],
        ],
    }
}

/// The last level (into the first body's frame), where only z moments are left to read: each
/// column's `moment[2]` becomes its z moment in the parent frame (the rest of the column is left
/// stale, and the compiler drops its arithmetic), and the moved composite's zz is returned.
#[inline(always)]
fn up_last_level<const P: usize>(level: Level<'_>) -> (f64, ()) {
    let (t, p) = (level.trig, level.origin);
    for col in level.columns.iter_mut() {
        col.moment[2] = moved_column::<P>(&t, p, col).moment[2];
    }
    (shifted(&perm_body::<P>(t.rotate_body(&level.composite)), p).i[2], ())
}

/// One level for the joint whose fixed rotation is the signed permutation P: returns the
/// composite in the parent frame (its own body not yet added) and moves the columns in place.
#[inline(always)]
fn up_one_level<const P: usize>(level: Level<'_>) -> (ZBody, ()) {
    let (t, p) = (level.trig, level.origin);
    for col in level.columns.iter_mut() {
        *col = moved_column::<P>(&t, p, col);
    }
    (shifted(&perm_body::<P>(t.rotate_body(&level.composite)), p), ())
}

#[cfg(test)]
#[path = "crba_z_tests.rs"]
mod tests;
