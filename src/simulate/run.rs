//! One move on the simulated arm, tick by tick, in the order of `../shared/reference/README.md`.

use nalgebra::Vector3;

use super::request::SimulationRequest;
use crate::backend::sim::SimulatedArm;
use crate::backend::{Backend, BackendError, CommandMode};
use crate::kinematics::{EffectorPose, Joints, forward};
use crate::motion::{CartesianController, CartesianTrajectory, ControlError};

/// One tick of the trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceRow {
    /// Tick number `n`.
    pub tick: usize,
    /// `t = n·dt` (s).
    pub t: f64,
    /// Measured joints `q_n` (rad).
    pub q: Joints,
    /// Commanded joint velocities `q̇_n` (rad/s).
    pub qdot: Joints,
    /// Effector position at `q_n` (m).
    pub actual: Vector3<f64>,
    /// Desired effector position `x_d(t)` (m).
    pub desired: Vector3<f64>,
    /// `|e_p|` (m).
    pub position_error: f64,
    /// `|e_o|`.
    pub orientation_error: f64,
}

impl TraceRow {
    /// The joint positions commanded this tick, `q_n + q̇_n·dt`, as a position-commanded arm
    /// receives them.
    pub fn commanded(&self, dt: f64) -> Joints {
        self.q + self.qdot * dt
    }
}

/// A finished simulation.
#[derive(Debug, Clone, PartialEq)]
pub struct Simulation {
    /// The request it ran.
    pub request: SimulationRequest,
    /// The trajectory it followed.
    pub trajectory: CartesianTrajectory,
    /// One row a tick.
    pub trace: Vec<TraceRow>,
    /// Joints after the last tick, `q_N` (rad).
    pub final_joints: Joints,
    /// Effector pose at `q_N`.
    pub final_pose: EffectorPose,
}

/// Why a simulation stopped early.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    /// The controller could not produce a command.
    #[error("tick {tick} (t = {t:.4} s): {source}")]
    Control {
        /// Tick number.
        tick: usize,
        /// Time (s).
        t: f64,
        /// Cause.
        source: ControlError,
    },
    /// The simulated arm refused a command.
    #[error("tick {tick}: {source}")]
    Backend {
        /// Tick number.
        tick: usize,
        /// Cause.
        source: BackendError,
    },
}

/// Runs the request with the arm commanded in `mode` (both give the same motion).
pub fn run(request: &SimulationRequest, mode: CommandMode) -> Result<Simulation, SimulationError> {
    let model = request.model;
    let start = forward(&model, &request.initial_joints);
    let target = EffectorPose {
        position: request.target.position,
        rotation: request.target.rotation.unwrap_or(start.rotation),
    };
    let trajectory = CartesianTrajectory::new(start, target, request.duration);
    let controller = CartesianController::new(model, trajectory, request.gains);
    let mut arm = SimulatedArm::new(request.initial_joints, request.dt, mode);
    let ticks = request.ticks();
    let mut trace = Vec::with_capacity(ticks);
    let backend_error = |tick| move |source| SimulationError::Backend { tick, source };
    for tick in 0..ticks {
        let t = tick as f64 * request.dt;
        let q = arm.read().map_err(backend_error(tick))?.position;
        let step = controller.step(&q, t).map_err(|source| SimulationError::Control { tick, t, source })?;
        trace.push(TraceRow {
            tick,
            t,
            q,
            qdot: step.joint_velocity,
            actual: step.actual.position,
            desired: step.desired.position,
            position_error: step.error.position_norm(),
            orientation_error: step.error.orientation_norm(),
        });
        arm.command(&mode.command(&q, &step.joint_velocity, request.dt)).map_err(backend_error(tick))?;
    }
    let final_joints = arm.read().map_err(backend_error(ticks))?.position;
    Ok(Simulation {
        request: *request,
        trajectory,
        trace,
        final_joints,
        final_pose: forward(&model, &final_joints),
    })
}
