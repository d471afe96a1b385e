//! A move turned into something the loop can step: the Cartesian law or a joint quintic.

use nalgebra::Matrix6;

use crate::kinematics::{EffectorPose, Joints, forward, forward_and_jacobian};
use crate::model::RobotModel;
use crate::motion::{AxisAngle, CartesianController, CartesianTrajectory, ControlError, JointTrajectory};

use super::moves::{MoveRequest, MoveTarget, Tolerance};

/// The law that drives one move.
// The controller carries its model by value (no allocation, no shared state).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Plan {
    /// The seed's Cartesian controller along a straight line.
    Cartesian(CartesianController),
    /// A joint-space quintic tracked with proportional feedback of gain `kp`.
    Joint {
        /// The joint trajectory.
        trajectory: JointTrajectory,
        /// Feedback gain (1/s).
        kp: f64,
    },
}

/// What one step of a plan computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanStep {
    /// Joint-velocity command (rad/s).
    pub qdot: Joints,
    /// Effector pose at the measured joints.
    pub actual: EffectorPose,
    /// Desired effector pose now.
    pub desired: EffectorPose,
    /// `|e_p|` (m).
    pub position_error: f64,
    /// `|e_o|` (Cartesian), or the angle between actual and desired (joint moves).
    pub orientation_error: f64,
    /// Largest `|q_d − q|` (rad); 0 for Cartesian moves.
    pub joint_error: f64,
    /// The Jacobian at the effector point, at the measured joints.
    pub jacobian: Matrix6<f64>,
}

impl Plan {
    /// The plan of `request` for an arm now at `q`.
    pub fn new(model: &RobotModel, request: &MoveRequest, q: &Joints) -> Self {
        match request.target {
            MoveTarget::Pose { position, rotation } => {
                let start = forward(model, q);
                let target = EffectorPose { position, rotation: rotation.unwrap_or(start.rotation) };
                let trajectory = CartesianTrajectory::new(start, target, request.duration);
                Self::Cartesian(CartesianController::new(*model, trajectory, request.gains))
            }
            MoveTarget::Joints(target) => Self::Joint {
                trajectory: JointTrajectory::new(*q, target, request.duration),
                kp: request.gains.kp,
            },
        }
    }

    /// The Cartesian trajectory, for a Cartesian plan.
    pub fn cartesian_trajectory(&self) -> Option<&CartesianTrajectory> {
        match self {
            Self::Cartesian(c) => Some(c.trajectory()),
            Self::Joint { .. } => None,
        }
    }

    /// `t_f` (s).
    pub fn duration(&self) -> f64 {
        match self {
            Self::Cartesian(c) => c.trajectory().duration(),
            Self::Joint { trajectory, .. } => trajectory.duration(),
        }
    }

    /// One step at measured joints `q`, `t` seconds into the move.
    pub fn step(&self, model: &RobotModel, q: &Joints, t: f64) -> Result<PlanStep, ControlError> {
        match self {
            Self::Cartesian(controller) => {
                let step = controller.step(q, t)?;
                Ok(PlanStep {
                    qdot: step.joint_velocity,
                    actual: step.actual,
                    desired: EffectorPose {
                        position: step.desired.position,
                        rotation: step.desired.rotation,
                    },
                    position_error: step.error.position_norm(),
                    orientation_error: step.error.orientation_norm(),
                    joint_error: 0.0,
                    jacobian: step.jacobian,
                })
            }
            Self::Joint { trajectory, kp } => {
                let (desired_joints, qdot) = trajectory.command(q, t, *kp);
                let (actual, jacobian) = forward_and_jacobian(model, q);
                let desired = forward(model, &desired_joints.position);
                Ok(PlanStep {
                    qdot,
                    actual,
                    desired,
                    position_error: (desired.position - actual.position).norm(),
                    orientation_error: AxisAngle::between(&actual.rotation, &desired.rotation).angle,
                    joint_error: (desired_joints.position - q).amax(),
                    jacobian,
                })
            }
        }
    }

    /// Whether a step taken after `t_f` is on target.
    pub fn arrived(&self, step: &PlanStep, tolerance: &Tolerance) -> bool {
        match self {
            Self::Cartesian(_) => {
                step.position_error <= tolerance.position && step.orientation_error <= tolerance.orientation
            }
            Self::Joint { .. } => step.joint_error <= tolerance.joint,
        }
    }

    /// Final errors against the move's target at joints `q`: position (m), orientation angle
    /// (rad), largest joint error (rad, joint moves).
    pub fn final_errors(&self, model: &RobotModel, q: &Joints) -> (f64, f64, Option<f64>) {
        let actual = forward(model, q);
        match self {
            Self::Cartesian(c) => {
                let target = c.trajectory().target();
                (
                    (target.position - actual.position).norm(),
                    AxisAngle::between(&actual.rotation, &target.rotation).angle,
                    None,
                )
            }
            Self::Joint { trajectory, .. } => {
                let target = forward(model, trajectory.target());
                (
                    (target.position - actual.position).norm(),
                    AxisAngle::between(&actual.rotation, &target.rotation).angle,
                    Some((trajectory.target() - q).amax()),
                )
            }
        }
    }
}
