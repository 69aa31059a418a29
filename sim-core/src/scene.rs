//! Plain scene snapshots for whoever draws a simulation (the wgpu renderer, the Rerun export):
//! what does not change during a run ([`SceneStatic`]: the arm's visual shapes, the surface
//! mesh, the tool radius) apart from what does ([`SceneFrame`]: link poses, the tip, the contact
//! and its forces). No GPU or UI types: the renderer turns these into GPU data.

use glam::DVec3;

use crate::contact::SurfaceMesh;
use crate::description::Shape;
use crate::dynamics::{DynamicsWorkspace, forward_kinematics};
use crate::model::RobotModel;
use crate::sim::{SimModel, Simulation};
use crate::spatial::Iso;

/// One visual primitive of the arm.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneVisual {
    /// The body it moves with (`None`: the fixed base).
    pub body: Option<usize>,
    /// Pose of the shape in its body's frame.
    pub body_from_visual: Iso,
    /// The primitive.
    pub shape: Shape,
    /// Linear RGBA colour, 0..1.
    pub rgba: [f32; 4],
    /// Whether the URDF gave the colour (else a mesh's own part colours are used).
    pub rgba_from_urdf: bool,
}

/// What stays constant during a run.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneStatic {
    /// The arm's visuals, URDF order.
    pub visuals: Vec<SceneVisual>,
    /// Number of moving bodies (length of [`SceneFrame::world_from_body`]).
    pub bodies: usize,
    /// The surface, world frame.
    pub surface: SurfaceMesh,
    /// Radius of the tool's ball tip, m.
    pub tool_radius_m: f64,
    /// The intended path of the ball's centre on the part (a surface path; empty for the
    /// straight path), world frame, m, at most [`PLANNED_PATH_POINTS`] points.
    pub planned_path_world: Vec<DVec3>,
}

/// The most points [`SceneStatic::planned_path_world`] keeps.
pub const PLANNED_PATH_POINTS: usize = 4000;

/// The contact of one frame, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneContact {
    /// A contact point on the surface, m.
    pub point_world_m: DVec3,
    /// The true contact force on the robot, N (what the wrist sensor reads before its noise
    /// and filter; the controller's reading is in the trace).
    pub force_measured_world_n: DVec3,
    /// Desired force on the robot, N (along the task's force axis).
    pub force_desired_world_n: DVec3,
}

/// What changes from frame to frame.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFrame {
    /// Simulated time, s.
    pub time_s: f64,
    /// Pose of every moving body.
    pub world_from_body: Vec<Iso>,
    /// The tool ball's centre, m.
    pub tip_world_m: DVec3,
    /// The contact, when touching.
    pub contact: Option<SceneContact>,
    /// The true normal contact force, N (0 when not touching).
    pub force_n: f64,
    /// The desired force, N.
    pub force_desired_n: f64,
}

/// Radius of the dot drawn at the contact point, m (the renderer's and the recording's).
pub const CONTACT_DOT_RADIUS_M: f64 = 0.006;

/// Poses per simulated second that the GUI's history, the tip path and the recording keep.
pub const VISUAL_RATE_HZ: f64 = 60.0;

/// Seconds of tip path drawn behind the tool in renders and the GUI.
pub const TIP_PATH_SECONDS: f64 = 2.0;

/// Surface mesh resolution used for drawing, samples per metre.
pub const SURFACE_SAMPLES_PER_M: f64 = 2000.0;

impl SimModel {
    /// The constant part of the scene (tessellates the surface: call it once per scene).
    pub fn scene_static(&self) -> SceneStatic {
        let planned_path_world = self.controller.surface_path.as_ref().map_or_else(Vec::new, |p| {
            let stride = p.samples.len().div_ceil(PLANNED_PATH_POINTS).max(1);
            let mut points: Vec<DVec3> = p.samples.iter().step_by(stride).map(|s| s.centre).collect();
            if let Some(last) = p.samples.last()
                && points.last() != Some(&last.centre)
            {
                points.push(last.centre);
            }
            points
        });
        SceneStatic {
            surface: self.environment.surface.mesh(SURFACE_SAMPLES_PER_M),
            tool_radius_m: self.environment.tool_radius_m,
            planned_path_world,
            ..arm_scene(&self.plant.model)
        }
    }
}

/// The scene of an arm alone (no surface, no tool): what `forcelab model render` draws.
pub fn arm_scene(model: &RobotModel) -> SceneStatic {
    SceneStatic {
        visuals: model
            .visuals
            .iter()
            .map(|v| SceneVisual {
                body: v.body,
                body_from_visual: v.body_from_visual,
                shape: v.visual.shape.clone(),
                rgba: v.visual.rgba,
                rgba_from_urdf: v.visual.rgba_from_urdf,
            })
            .collect(),
        bodies: model.body_count(),
        surface: SurfaceMesh::default(),
        tool_radius_m: 0.0,
        planned_path_world: Vec::new(),
    }
}

/// The arm at joint values `q` (no contact), for [`arm_scene`].
pub fn arm_frame(model: &RobotModel, q: &[f64]) -> SceneFrame {
    let mut ws = DynamicsWorkspace::new(model);
    forward_kinematics(model, &mut ws, q);
    SceneFrame {
        time_s: 0.0,
        world_from_body: ws.world_from_body.clone(),
        tip_world_m: ws.world_from_body.last().map_or(DVec3::ZERO, |x| x.translation),
        contact: None,
        force_n: 0.0,
        force_desired_n: 0.0,
    }
}

impl Simulation {
    /// The constant part of the scene, from the model.
    pub fn scene_static(&self) -> SceneStatic {
        self.model.scene_static()
    }

    /// The current frame: forward kinematics of the true state, the tip, and the contact with
    /// the measured and desired forces.
    pub fn scene_frame(&self) -> SceneFrame {
        let model = &self.model.plant.model;
        let tool = self.model.tool();
        let mut ws = DynamicsWorkspace::new(model);
        forward_kinematics(model, &mut ws, &self.data.state.q[..model.dof()]);
        let tip = ws.world_from_body[tool.body].transform_point(tool.ball_centre_in_body);
        let reaction = &self.data.last_reaction;
        // The frame and desired force of the last control step (they move along a surface path).
        let last = &self.data.last_control;
        let (force_axis, force_desired_n) = if self.data.control_steps_done > 0 {
            (last.world_from_task.x_axis, last.force_desired_n)
        } else {
            (
                self.model.controller.frame.world_from_task.x_axis,
                self.params.control.force_desired_n,
            )
        };
        let contact = reaction.contacts.iter().next().map(|c| SceneContact {
            point_world_m: c.point_world,
            force_measured_world_n: reaction.force_on_robot_world,
            force_desired_world_n: -force_axis * force_desired_n,
        });
        SceneFrame {
            time_s: self.data.state.time_s,
            world_from_body: ws.world_from_body.clone(),
            tip_world_m: tip,
            contact,
            force_n: reaction.normal_force_n,
            force_desired_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::load_str;

    fn crack() -> Simulation {
        let text = include_str!("../../assets/scenarios/paper-crack-integral.toml");
        Simulation::new(load_str(text, "paper-crack-integral.toml", std::path::Path::new(".")).unwrap()).unwrap()
    }

    #[test]
    fn frame_tip_matches_the_trace_and_contact_appears() {
        let mut sim = crack();
        let stat = sim.scene_static();
        assert_eq!(stat.bodies, 3);
        assert!(!stat.visuals.is_empty());
        assert!(stat.surface.triangles.len() > 10);
        let f0 = sim.scene_frame();
        assert_eq!(f0.world_from_body.len(), 3);
        assert!(f0.contact.is_none(), "starts in free space");
        while sim.time_s() < 1.0 {
            sim.step().unwrap();
        }
        let f1 = sim.scene_frame();
        let c = f1.contact.expect("in contact at 1 s");
        // Pushing into a wall: the reaction on the robot and the desired force point the same way.
        assert!(c.force_measured_world_n.dot(c.force_desired_world_n) > 0.0);
        // The contact point lies one tool radius from the ball centre.
        let d = (c.point_world_m - f1.tip_world_m).length();
        assert!((d - stat.tool_radius_m).abs() < 2e-3, "{d}");
        assert!((f1.tip_world_m - f0.tip_world_m).length() > 1e-3);
    }
}
