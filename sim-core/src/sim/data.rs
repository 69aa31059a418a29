//! [`SimData`]: what a run mutates: the true plant state, the controller's memory, the force
//! sensor's noise stream and filter, the scratch workspaces and the trace. A branch or a
//! lockstep comparison clones this (and its [`super::Params`]), never the model.

use super::model::SimModel;
use crate::contact::{ContactResult, ForceSensor, MeshPatch};
use crate::control::{ControlStep, ControllerState};
use crate::dynamics::DynamicsWorkspace;
use crate::plant::PlantState;
use crate::trace::Trace;

/// The mutable state of one run.
#[derive(Clone, Debug)]
pub struct SimData {
    /// The true state.
    pub state: PlantState,
    /// The controller's memory (and where its path is anchored).
    pub controller: ControllerState,
    /// The force sensor's noise stream and filter.
    pub(super) sensor: ForceSensor,
    /// Scratch for the plant's dynamics.
    pub(super) ws: DynamicsWorkspace,
    /// Scratch for the tool's kinematics before each control step.
    pub(super) ws_tool: DynamicsWorkspace,
    /// Control steps done.
    pub control_steps_done: u64,
    /// Everything recorded so far (kept when a run stops early).
    pub trace: Trace,
    /// The latest contact reaction.
    pub last_reaction: ContactResult,
    /// The latest controller output.
    pub last_control: ControlStep,
    /// The triangles of a mesh surface near the tool (empty on analytic surfaces).
    pub(super) contact_patch: MeshPatch,
    /// Torques computed but not yet applied (the computation delay; empty without one).
    pub(super) tau_queue: std::collections::VecDeque<crate::linalg::JointArray>,
}

impl SimData {
    /// A run at rest at the model's start pose, t = 0.
    pub fn new(model: &SimModel) -> Self {
        let n = model.dof();
        let controller = model.controller.initial_state(&model.q0[..n], model.path);
        // Until the first computed torque arrives the drives hold the one TDE starts from.
        let tau_queue = std::iter::repeat_n(controller.previous_torque(), model.hardware.compute_delay_steps).collect();
        let mut ws = DynamicsWorkspace::new(&model.plant.model);
        Self {
            state: model.plant.rest_state(&mut ws, &model.q0[..n]),
            controller,
            sensor: ForceSensor::new(model.loaded.scenario.seed),
            ws,
            ws_tool: DynamicsWorkspace::new(&model.plant.model),
            control_steps_done: 0,
            trace: Trace {
                rows: Vec::with_capacity(model.control_steps_total as usize + 1),
                dof: n,
                joint_values: Vec::with_capacity(4 * n * (model.control_steps_total as usize + 1)),
            },
            last_reaction: ContactResult::default(),
            last_control: ControlStep::default(),
            contact_patch: MeshPatch::default(),
            tau_queue,
        }
    }
}
