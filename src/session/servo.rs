//! Velocity streaming (Servo): what a client streams, and how a tick turns it into a safe
//! joint-velocity command.

use std::time::Duration;

use nalgebra::{Vector3, Vector6};

use super::safety::scale_to_speed_limits;
use crate::kinematics::{Joints, forward_and_jacobian};
use crate::model::RobotModel;
use crate::motion::damped_least_squares;

/// Default deadman: with no command for this long the arm is brought to rest.
pub const DEFAULT_DEADMAN: Duration = Duration::from_millis(100);
/// Longest deadman a client may ask for.
pub const MAX_DEADMAN: Duration = Duration::from_millis(1000);
/// Damping of the least-squares inverse for twists (the seed's `k`).
const TWIST_DAMPING: f64 = 0.01;

/// The frame a twist is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TwistFrame {
    /// The robot base frame.
    Base,
    /// The effector (tool) frame.
    Tool,
}

/// What a Servo client asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ServoTarget {
    /// Effector velocity: linear (m/s) and angular (rad/s).
    Twist {
        /// Linear velocity of O7.
        linear: Vector3<f64>,
        /// Angular velocity.
        angular: Vector3<f64>,
        /// Frame of both.
        frame: TwistFrame,
    },
    /// Joint velocities (rad/s).
    Joints(Joints),
}

impl ServoTarget {
    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        match self {
            Self::Twist { linear, angular, .. } => linear.iter().chain(angular.iter()).all(|v| v.is_finite()),
            Self::Joints(q) => q.iter().all(|v| v.is_finite()),
        }
    }
}

/// The command of one servo tick at joints `q`: the requested velocity, scaled down uniformly
/// (direction kept) so no joint exceeds its speed limit, and with any joint that would leave
/// its position range held. Returns the command and whether it was clamped.
pub fn servo_command(model: &RobotModel, q: &Joints, target: &ServoTarget, dt: f64) -> (Joints, bool) {
    let requested = match target {
        ServoTarget::Joints(v) => *v,
        ServoTarget::Twist { linear, angular, frame } => {
            let (pose, j) = forward_and_jacobian(model, q);
            let (v, w) = match frame {
                TwistFrame::Base => (*linear, *angular),
                TwistFrame::Tool => (pose.rotation * linear, pose.rotation * angular),
            };
            let twist = Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z);
            damped_least_squares(&j, &twist, TWIST_DAMPING).unwrap_or_else(Joints::zeros)
        }
    };
    let limits = model.limits();
    let (mut command, factor) = scale_to_speed_limits(limits, &requested);
    let mut clamped = factor < 1.0;
    for j in 0..6 {
        let next = q[j] + command[j] * dt;
        if next > limits.position_max[j] || next < limits.position_min[j] {
            command[j] = 0.0;
            clamped = true;
        }
    }
    (command, clamped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_are_scaled_down_keeping_direction() {
        let model = RobotModel::ur10();
        let q = Joints::from(model.home());
        let (cmd, clamped) =
            servo_command(&model, &q, &ServoTarget::Joints(Joints::new(4.0, 0.0, 0.0, 0.0, 0.0, 1.0)), 0.008);
        assert!(clamped);
        assert!((cmd[0] - model.limits().speed_max[0]).abs() < 1e-12);
        assert!((cmd[5] / cmd[0] - 0.25).abs() < 1e-12);
        let (cmd, clamped) =
            servo_command(&model, &q, &ServoTarget::Joints(Joints::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.0)), 0.008);
        assert!(!clamped && cmd[0] == 0.1);
    }

    #[test]
    fn a_base_twist_moves_the_effector_that_way() {
        let model = RobotModel::ur10();
        let q = Joints::from(model.home());
        let target = ServoTarget::Twist {
            linear: Vector3::new(0.05, 0.0, 0.0),
            angular: Vector3::zeros(),
            frame: TwistFrame::Base,
        };
        let (cmd, clamped) = servo_command(&model, &q, &target, 0.008);
        assert!(!clamped);
        let (_, j) = forward_and_jacobian(&model, &q);
        let v = j * cmd;
        assert!((v.x - 0.05).abs() < 1e-4 && v.y.abs() < 1e-4 && v.z.abs() < 1e-4, "{v}");
    }

    #[test]
    fn a_joint_at_its_limit_is_held() {
        let model = RobotModel::ur10();
        let mut q = Joints::from(model.home());
        q[0] = model.limits().position_max[0];
        let (cmd, clamped) =
            servo_command(&model, &q, &ServoTarget::Joints(Joints::new(0.5, 0.1, 0.0, 0.0, 0.0, 0.0)), 0.008);
        assert!(clamped && cmd[0] == 0.0 && cmd[1] == 0.1);
    }
}
