//! Composite-rigid-body algorithm (Walker and Orin 1982): the joint-space mass matrix M(q),
//! rotor inertia (`model.armature`) added on the diagonal.

use glam::{DMat3, DVec3};

use crate::dynamics::DynamicsWorkspace;
use crate::dynamics::crba_z::{crba_z_from_angles, crba_z_pass};
use crate::dynamics::fk::update_transforms;
use crate::linalg::JointMatrix;
use crate::model::RobotModel;
use crate::spatial::{Iso, RigidInertia};

/// Fills `ws.mass_matrix` with M(q) and returns it.
pub fn crba<'w>(model: &RobotModel, ws: &'w mut DynamicsWorkspace, q: &[f64]) -> &'w JointMatrix {
    if let Some(chain) = &model.z_chain {
        // The z-frame pass needs each joint's sine and cosine, not the transforms.
        crba_z_from_angles(model, chain, ws, q);
        return &ws.mass_matrix;
    }
    crba_general(model, ws, q)
}

/// The general CRBA on any model (transforms, full rotations): what [`crba`] runs on a model
/// that is not a z-axis chain, and the reference the z-frame pass is tested against.
pub(crate) fn crba_general<'w>(model: &RobotModel, ws: &'w mut DynamicsWorkspace, q: &[f64]) -> &'w JointMatrix {
    update_transforms(model, ws, q, false);
    crba_general_pass(model, ws);
    &ws.mass_matrix
}

/// A composite rigid body in a body frame: mass, first mass moment `h = m c`, and rotational
/// inertia about the frame origin. This form moves between frames without divisions.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Composite {
    mass_kg: f64,
    first_moment: DVec3,
    inertia_about_origin: DMat3,
}

impl Composite {
    pub(crate) const ZERO: Self = Self {
        mass_kg: 0.0,
        first_moment: DVec3::ZERO,
        inertia_about_origin: DMat3::ZERO,
    };

    #[inline(always)]
    fn of(b: &RigidInertia) -> Self {
        Self {
            mass_kg: b.mass_kg,
            first_moment: b.com * b.mass_kg,
            inertia_about_origin: b.inertia_about_origin(),
        }
    }

    /// Expressed in the parent frame through `parent_from_child = (R, p)`:
    /// `I' = R I R^T + (2 h'.p + m |p|^2) 1 - (h' p^T + p h'^T + m p p^T)` with `h' = R h`.
    #[inline(always)]
    fn in_parent(&self, x: &Iso) -> Self {
        let (r, p) = (x.rotation, x.translation);
        let m = self.mass_kg;
        let h = r * self.first_moment;
        let i_rot = r * self.inertia_about_origin * r.transpose();
        let diag = 2.0 * h.dot(p) + m * p.length_squared();
        let mp = p * m;
        let shift = DMat3::from_cols(
            DVec3::new(diag, 0.0, 0.0) - (h * p.x + p * h.x + mp * p.x),
            DVec3::new(0.0, diag, 0.0) - (h * p.y + p * h.y + mp * p.y),
            DVec3::new(0.0, 0.0, diag) - (h * p.z + p * h.z + mp * p.z),
        );
        Self {
            mass_kg: m,
            first_moment: h + mp,
            inertia_about_origin: i_rot + shift,
        }
    }

    #[inline(always)]
    fn plus(&self, o: &Self) -> Self {
        Self {
            mass_kg: self.mass_kg + o.mass_kg,
            first_moment: self.first_moment + o.first_moment,
            inertia_about_origin: self.inertia_about_origin + o.inertia_about_origin,
        }
    }
}

/// CRBA on the transforms in `ws` (and, for an axis-aligned chain, the joint rotations
/// `ws.joint_trig` that the same kinematics pass left).
pub(crate) fn crba_pass(model: &RobotModel, ws: &mut DynamicsWorkspace) {
    match &model.z_chain {
        Some(chain) => crba_z_pass(model, chain, ws),
        None => crba_general_pass(model, ws),
    }
}

/// The general pass: composite inertias accumulate from the leaves to the root over the parent
/// array; column `b` is `F = Ic_b S_b` carried up the chain of `b`'s ancestors, each ancestor
/// `a` giving `M[coord_b][coord_a] = S_a^T F` times both coupling multipliers
/// (`M = G^T M_body G`). A serial chain without couplings writes every entry once; a tree or a
/// coupled model clears the matrix and accumulates.
fn crba_general_pass(model: &RobotModel, ws: &mut DynamicsWorkspace) {
    if model.serial {
        // The common chain lengths get a copy with n a constant (same arithmetic).
        match model.dof() {
            3 => crba_chain(model, ws, 3),
            6 => crba_chain(model, ws, 6),
            7 => crba_chain(model, ws, 7),
            n => crba_chain(model, ws, n),
        }
    } else {
        crba_tree(model, ws);
    }
}

/// `F = Ic S` for a joint: spatial force of the composite body moving with unit joint rate.
#[inline(always)]
fn unit_motion_force(prismatic: bool, s: DVec3, c: &Composite) -> (DVec3, DVec3) {
    if prismatic {
        (s * c.mass_kg, c.first_moment.cross(s))
    } else {
        (s.cross(c.first_moment), c.inertia_about_origin * s)
    }
}

/// `S^T F`: the part of a spatial force the joint feels.
#[inline(always)]
fn along(prismatic: bool, s: DVec3, force: DVec3, moment: DVec3) -> f64 {
    if prismatic { s.dot(force) } else { s.dot(moment) }
}

/// A chain without couplings: body i is coordinate i, its parent i - 1; every entry of M is
/// written once.
#[inline(always)]
fn crba_chain(model: &RobotModel, ws: &mut DynamicsWorkspace, n: usize) {
    let m = &mut ws.mass_matrix;
    m.set_dim(n);
    if n == 0 {
        return;
    }
    let composite = &mut ws.composite[..n];
    let x_parent = &ws.parent_from_body[..n];
    let (tree, bodies) = (&model.tree[..n], &model.bodies[..n]);
    composite[n - 1] = Composite::of(&bodies[n - 1]);
    for i in (0..n - 1).rev() {
        let child = composite[i + 1].in_parent(&x_parent[i + 1]);
        composite[i] = Composite::of(&bodies[i]).plus(&child);
    }
    for i in 0..n {
        let ti = &tree[i];
        let (mut force, mut moment) = unit_motion_force(ti.prismatic, ti.axis, &composite[i]);
        m.set_known_dim(n, i, i, along(ti.prismatic, ti.axis, force, moment) + model.armature[i]);
        for j in (0..i).rev() {
            let x = &x_parent[j + 1];
            force = x.rotation * force;
            moment = x.rotation * moment + x.translation.cross(force);
            let tj = &tree[j];
            let v = along(tj.prismatic, tj.axis, force, moment);
            m.set_known_dim(n, i, j, v);
            m.set_known_dim(n, j, i, v);
        }
    }
}

/// A tree or a coupled model: composites accumulate over the parent array; column `b` is
/// carried up `b`'s ancestors, each ancestor `a` adding `S_a^T F` times both coupling
/// multipliers at (coord_b, coord_a) and its mirror (`M = G^T M_body G`).
fn crba_tree(model: &RobotModel, ws: &mut DynamicsWorkspace) {
    let n = model.dof();
    let nb = model.body_count();
    for b in 0..nb {
        ws.composite[b] = Composite::of(&model.bodies[b]);
    }
    for b in (0..nb).rev() {
        if let Some(p) = model.tree[b].parent {
            let child = ws.composite[b].in_parent(&ws.parent_from_body[b]);
            ws.composite[p] = ws.composite[p].plus(&child);
        }
    }
    let m = &mut ws.mass_matrix;
    m.set_dim(n);
    m.clear();
    for b in 0..nb {
        let tb = &model.tree[b];
        let (mut force, mut moment) = unit_motion_force(tb.prismatic, tb.axis, &ws.composite[b]);
        let diag = along(tb.prismatic, tb.axis, force, moment);
        m.add(tb.coord, tb.coord, tb.multiplier * tb.multiplier * diag);
        let mut j = b;
        while let Some(a) = model.tree[j].parent {
            let x = &ws.parent_from_body[j];
            force = x.rotation * force;
            moment = x.rotation * moment + x.translation.cross(force);
            let ta = &model.tree[a];
            let w = tb.multiplier * ta.multiplier * along(ta.prismatic, ta.axis, force, moment);
            m.add(tb.coord, ta.coord, w);
            m.add(ta.coord, tb.coord, w);
            j = a;
        }
    }
    for c in 0..n {
        m.add(c, c, model.armature[c]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::{assert_close, puma, random_states};
    use crate::dynamics::{forward_kinematics, frame_jacobian};

    /// M = sum_k J_k^T [m_k I, 0; 0, I_k] J_k over the bodies' COM Jacobians: the kinetic
    /// energy definition, a third independent route to the mass matrix.
    #[test]
    fn mass_matrix_equals_sum_of_jacobian_quadratic_forms() {
        let model = puma(false);
        let mut ws = DynamicsWorkspace::new(&model);
        for s in random_states(&model, 100, 13) {
            let m = crba(&model, &mut ws, &s.q).clone();
            forward_kinematics(&model, &mut ws, &s.q);
            let mut expect = [[0.0; 6]; 6];
            for k in 0..6 {
                let b = &model.bodies[k];
                let j = frame_jacobian(&model, &ws, k, b.com);
                let r = ws.world_from_body[k].rotation;
                let iw = r * b.inertia_about_com * r.transpose();
                for a in 0..6 {
                    for c in 0..6 {
                        expect[a][c] += b.mass_kg * j.linear[a].dot(j.linear[c]) + j.angular[a].dot(iw * j.angular[c]);
                    }
                }
            }
            for a in 0..6 {
                for c in 0..6 {
                    assert_close(m.get(a, c), expect[a][c], 1e-12, "M");
                }
            }
        }
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        for rotor in [false, true] {
            let model = puma(rotor);
            let mut ws = DynamicsWorkspace::new(&model);
            for s in random_states(&model, 200, 17) {
                let m = crba(&model, &mut ws, &s.q);
                assert!(m.asymmetry() == 0.0);
                let eig = m.symmetric_eigenvalues();
                // Link 6's own Izz is 4e-5 kg m^2; the rotors add at least 0.17 to every joint.
                let floor = if rotor { 0.1 } else { 1e-5 };
                assert!(eig[0] > floor, "smallest eigenvalue {}", eig[0]);
                let mut l = m.clone();
                assert!(l.cholesky_in_place().is_ok());
            }
        }
    }
}
