//! Forward kinematics: `world_from_body` for every body, and the pose of any URDF link.

use crate::dynamics::DynamicsWorkspace;
use crate::dynamics::crba_z::JointTrig;
use crate::model::RobotModel;
use crate::spatial::Iso;

/// Fills `ws.world_from_body` (and `ws.parent_from_body`) for joint angles `q`.
pub fn forward_kinematics(model: &RobotModel, ws: &mut DynamicsWorkspace, q: &[f64]) {
    update_transforms(model, ws, q, true);
}

/// Computes `ws.parent_from_body` for `q`, and `ws.world_from_body` too when `world` is set:
/// the one place the joint rotations (and their sines and cosines) are evaluated, so that an
/// algorithm combining RNEA and CRBA pays for them once.
#[inline]
pub(crate) fn update_transforms(model: &RobotModel, ws: &mut DynamicsWorkspace, q: &[f64], world: bool) {
    if model.serial {
        // The common chain lengths get a copy with n a constant (same arithmetic).
        match model.dof() {
            3 => transforms_chain(model, ws, 3, q, world),
            6 => transforms_chain(model, ws, 6, q, world),
            7 => transforms_chain(model, ws, 7, q, world),
            n => transforms_chain(model, ws, n, q, world),
        }
        return;
    }
    for b in 0..model.body_count() {
        let parent_from_body = model.parent_from_body(b, model.body_q(b, q));
        ws.parent_from_body[b] = parent_from_body;
        if world {
            ws.world_from_body[b] = match model.tree[b].parent {
                Some(p) => ws.world_from_body[p].mul(&parent_from_body),
                None => parent_from_body,
            };
        }
    }
}

/// A chain: the parent's world pose carried in registers.
#[inline(always)]
fn transforms_chain(model: &RobotModel, ws: &mut DynamicsWorkspace, n: usize, q: &[f64], world: bool) {
    let parent_from = &mut ws.parent_from_body[..n];
    let world_from = &mut ws.world_from_body[..n];
    let trig = &mut ws.joint_trig[..n];
    let mut world_from_parent = Iso::IDENTITY;
    for i in 0..n {
        let parent_from_body = if model.tree[i].prismatic {
            model.parent_from_body(i, q[i])
        } else {
            let (s, c) = crate::trig::sin_cos(q[i]);
            trig[i] = JointTrig::new(s, c);
            model.revolute_parent_from_body(i, s, c)
        };
        parent_from[i] = parent_from_body;
        if world {
            world_from_parent = world_from_parent.mul(&parent_from_body);
            world_from[i] = world_from_parent;
        }
    }
}

/// `world_from_link` of URDF link `link` (index into `model.links`), after
/// [`forward_kinematics`].
pub fn link_pose(model: &RobotModel, ws: &DynamicsWorkspace, link: usize) -> Iso {
    let l = &model.links[link];
    match l.body {
        Some(b) => ws.world_from_body[b].mul(&l.body_from_link),
        None => l.body_from_link,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::test_support::{dh_world_from_frame, puma, random_states};

    /// The URDF regrouping is exact: every DH frame i (i = 1..6) computed straight from the DH
    /// table equals the URDF model's pose of frame i, which is link (i) turned back by nothing:
    /// DH frame i = URDF link i * C_i, and DH frame 6 is the flange.
    #[test]
    fn urdf_matches_an_independent_dh_product_at_random_states() {
        let model = puma(true);
        let mut ws = DynamicsWorkspace::new(&model);
        let flange = model.links.iter().position(|l| l.name == "tool_flange").unwrap();
        for s in random_states(&model, 200, 7) {
            forward_kinematics(&model, &mut ws, &s.q);
            let frames = dh_world_from_frame(&s.q);
            // URDF link i+1 origin = DH frame i origin (the joint axis of joint i+1 is z_i).
            for i in 0..6 {
                let ours = ws.world_from_body[i];
                let dh = frames[i];
                assert!(
                    (ours.translation - dh.translation).length() < 1e-12,
                    "origin of link {}",
                    i + 1
                );
                // Same z axis (the joint axis); x differs by the joint rotation q_i+1.
                assert!((ours.rotation.z_axis - dh.rotation.z_axis).length() < 1e-12);
            }
            let tool = link_pose(&model, &ws, flange);
            let dh6 = frames[6];
            assert!((tool.translation - dh6.translation).length() < 1e-12);
            assert!(
                (tool.rotation - dh6.rotation)
                    .abs()
                    .to_cols_array()
                    .iter()
                    .all(|e| *e < 1e-12)
            );
        }
    }
}
