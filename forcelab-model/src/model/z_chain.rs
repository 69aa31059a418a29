//! The layout of an axis-aligned chain (`RobotModel::z_chain`): each body re-expressed in a frame
//! whose z axis is its joint axis, the joint placements as signed permutations, derived once
//! when the model is built. The mass-matrix pass that uses it is `dynamics/crba_z.rs`; the
//! layout lives with the model so that the model does not import the algorithms.

use glam::DVec3;

use crate::model::RobotModel;

/// A rotation that maps the coordinate axes onto coordinate axes: row k of its matrix holds
/// its one nonzero entry, `sign[k]`, in column `axis[k]`, so `(R v)[k] = sign[k] v[axis[k]]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SignedPerm {
    pub(crate) axis: [usize; 3],
    pub(crate) sign: [f64; 3],
}

/// The 24 such rotations (determinant +1); index 0 is the identity.
pub(crate) const PERMS: [SignedPerm; 24] = build_perms();

pub(crate) const fn build_perms() -> [SignedPerm; 24] {
    let orders = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let parity = [1.0, -1.0, -1.0, 1.0, 1.0, -1.0];
    let mut out = [SignedPerm {
        axis: [0, 1, 2],
        sign: [1.0; 3],
    }; 24];
    let (mut k, mut p) = (0, 0);
    while p < 6 {
        let mut bits = 0;
        while bits < 8 {
            let sign = [
                if bits & 1 != 0 { -1.0 } else { 1.0 },
                if bits & 2 != 0 { -1.0 } else { 1.0 },
                if bits & 4 != 0 { -1.0 } else { 1.0 },
            ];
            if parity[p] * sign[0] * sign[1] * sign[2] > 0.0 {
                out[k] = SignedPerm { axis: orders[p], sign };
                k += 1;
            }
            bits += 1;
        }
        p += 1;
    }
    out
}

impl SignedPerm {
    pub(crate) fn matrix(&self) -> glam::DMat3 {
        let mut cols = [DVec3::ZERO; 3];
        for k in 0..3 {
            cols[self.axis[k]][k] = self.sign[k];
        }
        glam::DMat3::from_cols(cols[0], cols[1], cols[2])
    }

    /// The index in [`PERMS`] of the signed permutation within `tol` of `r`, if any.
    pub(crate) fn index_near(r: &glam::DMat3, tol: f64) -> Option<u8> {
        PERMS
            .iter()
            .position(|p| max_abs(&(p.matrix() - *r)) <= tol)
            .map(|i| i as u8)
    }
}

pub(crate) fn max_abs(m: &glam::DMat3) -> f64 {
    m.to_cols_array().iter().fold(0.0, |a, e| a.max(e.abs()))
}

/// One body of a [`ZChain`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ZJoint {
    /// `P_i`: the parent z-frame from this joint's frame before its rotation (index into PERMS;
    /// unused for the first body, whose parent is the base).
    pub(crate) parent_perm: u8,
    /// `t_i`: this body's origin in its parent's z-frame, m.
    pub(crate) origin_in_parent: [f64; 3],
    /// The body's own inertia in its z-frame (from `RobotModel::bodies` when the chain was derived).
    pub(crate) own: ZBody,
}

/// The structure [`crba_z_pass`] needs, derived once from the model's joint placements.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ZChain {
    pub(crate) joints: Vec<ZJoint>,
}

/// How far (in matrix entries) a placement may be from a signed permutation and still be one:
/// an `rpy` of 1.5707963267948966 leaves cosines of 6e-17; a hand-rounded 1.5708 (4e-6) is not
/// one, and that model takes the general pass.
pub(crate) const SNAP_TOL: f64 = 1e-12;

impl ZChain {
    /// The chain's structure, or `None` when the model is not such a chain (a tree, a coupled
    /// or prismatic joint, an oblique axis or placement): those take the general CRBA.
    pub(crate) fn of(model: &RobotModel) -> Option<Self> {
        if !model.serial || model.tree.is_empty() {
            return None;
        }
        let mut joints = Vec::with_capacity(model.tree.len());
        // Q of the previous body (the base: identity).
        let mut q_parent = glam::DMat3::IDENTITY;
        for t in &model.tree {
            if t.prismatic {
                return None;
            }
            // Q with Q z = axis: the axis must be a coordinate axis.
            let q_body = PERMS
                .iter()
                .map(SignedPerm::matrix)
                .find(|m| (m.z_axis - t.axis).abs().max_element() <= SNAP_TOL)?;
            let p = q_parent.transpose() * t.parent_from_joint.rotation * q_body;
            let parent_perm = SignedPerm::index_near(&p, SNAP_TOL)?;
            let body_to_z = SignedPerm::index_near(&q_body.transpose(), SNAP_TOL)?;
            joints.push(ZJoint {
                parent_perm,
                origin_in_parent: (q_parent.transpose() * t.parent_from_joint.translation).to_array(),
                own: z_frame_inertia(model, joints.len(), body_to_z),
            });
            q_parent = q_body;
        }
        Some(Self { joints })
    }
}

/// A rigid body or composite in a z-frame: mass, first moment `h = m c`, and the symmetric
/// rotational inertia about the frame origin as [xx, yy, zz, xy, xz, yz].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ZBody {
    pub(crate) mass_kg: f64,
    pub(crate) h: [f64; 3],
    pub(crate) i: [f64; 6],
}

/// Index into ZBody::i of entry (a, b).
pub(crate) const fn sym(a: usize, b: usize) -> usize {
    const IDX: [[usize; 3]; 3] = [[0, 3, 4], [3, 1, 5], [4, 5, 2]];
    IDX[a][b]
}

#[inline(always)]
pub(crate) fn perm_vec<const P: usize>(v: [f64; 3]) -> [f64; 3] {
    let p = PERMS[P];
    [
        p.sign[0] * v[p.axis[0]],
        p.sign[1] * v[p.axis[1]],
        p.sign[2] * v[p.axis[2]],
    ]
}

/// Entry (k, l) of `R I R^T` for the signed permutation P.
#[inline(always)]
pub(crate) fn perm_entry<const P: usize>(i: &[f64; 6], k: usize, l: usize) -> f64 {
    let p = PERMS[P];
    p.sign[k] * p.sign[l] * i[sym(p.axis[k], p.axis[l])]
}

#[inline(always)]
pub(crate) fn perm_body<const P: usize>(b: ZBody) -> ZBody {
    let i = &b.i;
    ZBody {
        mass_kg: b.mass_kg,
        h: perm_vec::<P>(b.h),
        i: [
            perm_entry::<P>(i, 0, 0),
            perm_entry::<P>(i, 1, 1),
            perm_entry::<P>(i, 2, 2),
            perm_entry::<P>(i, 0, 1),
            perm_entry::<P>(i, 0, 2),
            perm_entry::<P>(i, 1, 2),
        ],
    }
}

/// `f::<P>(arg)` for the signed permutation with run-time index `id`: each arm is a fixed
/// exchange of registers, so the 24 copies cost no arithmetic.
macro_rules! with_perm {
    ($id:expr, $f:ident, $arg:expr) => {
        match $id {
            0 => $f::<0>($arg),
            1 => $f::<1>($arg),
            2 => $f::<2>($arg),
            3 => $f::<3>($arg),
            4 => $f::<4>($arg),
            5 => $f::<5>($arg),
            6 => $f::<6>($arg),
            7 => $f::<7>($arg),
            8 => $f::<8>($arg),
            9 => $f::<9>($arg),
            10 => $f::<10>($arg),
            11 => $f::<11>($arg),
            12 => $f::<12>($arg),
            13 => $f::<13>($arg),
            14 => $f::<14>($arg),
            15 => $f::<15>($arg),
            16 => $f::<16>($arg),
            17 => $f::<17>($arg),
            18 => $f::<18>($arg),
            19 => $f::<19>($arg),
            20 => $f::<20>($arg),
            21 => $f::<21>($arg),
            22 => $f::<22>($arg),
            23 => $f::<23>($arg),
            // ZChain::of stores only indices of PERMS (24 entries).
            _ => unreachable!("signed permutation index out of range"),
        }
    };
}
pub(crate) use with_perm;

/// Body `b`'s inertia in its z-frame (`body_to_z` = Q^T), from `model.bodies`.
pub(crate) fn z_frame_inertia(model: &RobotModel, b: usize, body_to_z: u8) -> ZBody {
    let r = &model.bodies[b];
    let i = r.inertia_about_origin();
    let h = r.com * r.mass_kg;
    let own = ZBody {
        mass_kg: r.mass_kg,
        h: h.to_array(),
        i: [i.x_axis.x, i.y_axis.y, i.z_axis.z, i.y_axis.x, i.z_axis.x, i.z_axis.y],
    };
    with_perm!(body_to_z, perm_body, own)
}
