//! The damped-least-squares Cartesian controller (the seed's §3.4).
//!
//! `q̇ = J*·[ẋ_d + Kp·e_p ; L⁻¹(Lᵀ·ω_d + Ko·e_o)]`, `J* = Jᵀ(J·Jᵀ + k²·I)⁻¹`. Both inverses are
//! linear solves (Cholesky for the symmetric positive definite `J·Jᵀ + k²·I`, LU for `L`).

use nalgebra::{Matrix6, Vector6};

use super::tracking_error::TrackingError;
use super::trajectory::{CartesianTrajectory, DesiredPose};
use crate::kinematics::{EffectorPose, Joints, forward_and_jacobian};
use crate::model::RobotModel;

/// Controller gains. Defaults are the seed's: `Kp = Ko = 1.5`, `k = 0.01`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Position gain `Kp` (1/s).
    pub kp: f64,
    /// Orientation gain `Ko` (1/s).
    pub ko: f64,
    /// Damping `k` of the least-squares inverse (dimensionless, scales with `J`).
    pub damping: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Self { kp: 1.5, ko: 1.5, damping: 0.01 }
    }
}

/// Why a control step could not produce a command.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ControlError {
    /// `J·Jᵀ + k²·I` is not positive definite: only possible with zero damping at a singularity.
    #[error("the Jacobian is singular and the damping is zero; use a damping above 0")]
    SingularJacobian,
    /// `L` is singular: the orientation error is too large (near 90° about some axis) to use.
    #[error("the orientation error is too large to correct (L is singular)")]
    SingularOrientationCoupling,
    /// The command came out non-finite (non-finite joints or gains).
    #[error("the joint-velocity command is not finite")]
    NonFiniteCommand,
}

/// Everything one control tick computed: the command and what it was computed from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStep {
    /// `q̇`, the joint-velocity command (rad/s).
    pub joint_velocity: Joints,
    /// Effector pose at the measured joints.
    pub actual: EffectorPose,
    /// Trajectory sample at this tick's time.
    pub desired: DesiredPose,
    /// `e_p`, `e_o`, `L`.
    pub error: TrackingError,
    /// The Jacobian at the effector point, at the measured joints.
    pub jacobian: Matrix6<f64>,
}

/// `Jᵀ(J·Jᵀ + k²·I)⁻¹·v`, or `None` when the system is not positive definite.
pub fn damped_least_squares(j: &Matrix6<f64>, v: &Vector6<f64>, damping: f64) -> Option<Joints> {
    let a = j * j.transpose() + Matrix6::identity() * (damping * damping);
    let y = a.cholesky()?.solve(v);
    Some(j.transpose() * y)
}

/// The seed's controller following one Cartesian trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianController {
    model: RobotModel,
    trajectory: CartesianTrajectory,
    gains: Gains,
}

impl CartesianController {
    /// A controller for `trajectory` on `model`.
    pub fn new(model: RobotModel, trajectory: CartesianTrajectory, gains: Gains) -> Self {
        Self { model, trajectory, gains }
    }

    /// The trajectory being followed.
    pub fn trajectory(&self) -> &CartesianTrajectory {
        &self.trajectory
    }

    /// The gains in use.
    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// One tick: from the measured joints `q` and the time `t` since the move started (s),
    /// the joint-velocity command.
    pub fn step(&self, q: &Joints, t: f64) -> Result<ControlStep, ControlError> {
        let desired = self.trajectory.sample(t);
        let (actual, j) = forward_and_jacobian(&self.model, q);
        let error = TrackingError::new(&actual, &desired);
        let linear = desired.velocity + error.position * self.gains.kp;
        let angular_rhs =
            error.coupling.transpose() * desired.angular_velocity + error.orientation * self.gains.ko;
        let angular =
            error.coupling.lu().solve(&angular_rhs).ok_or(ControlError::SingularOrientationCoupling)?;
        let v = Vector6::new(linear.x, linear.y, linear.z, angular.x, angular.y, angular.z);
        let joint_velocity =
            damped_least_squares(&j, &v, self.gains.damping).ok_or(ControlError::SingularJacobian)?;
        if !joint_velocity.iter().all(|x| x.is_finite()) {
            return Err(ControlError::NonFiniteCommand);
        }
        Ok(ControlStep { joint_velocity, actual, desired, error, jacobian: j })
    }
}
