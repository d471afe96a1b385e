//! Quintic moves in joint space (`joint_moves`): `q_d = q_i + r(t)·(q_f − q_i)`, tracked with
//! the same proportional feedback as the Cartesian law, `q̇ = q̇_d + Kp·(q_d − q)`.

use super::quintic::QuinticScaling;
use crate::kinematics::Joints;

/// A joint-space quintic from `start` to `target` over `duration` seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTrajectory {
    start: Joints,
    target: Joints,
    scaling: QuinticScaling,
}

/// The desired joints at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample {
    /// `q_d` (rad).
    pub position: Joints,
    /// `q̇_d` (rad/s).
    pub velocity: Joints,
}

impl JointTrajectory {
    /// From `start` to `target` in `duration` seconds (`duration > 0`).
    pub fn new(start: Joints, target: Joints, duration: f64) -> Self {
        Self { start, target, scaling: QuinticScaling::new(duration) }
    }

    /// The joints the move starts from.
    pub fn start(&self) -> &Joints {
        &self.start
    }

    /// The joints the move ends at.
    pub fn target(&self) -> &Joints {
        &self.target
    }

    /// `t_f` (s).
    pub fn duration(&self) -> f64 {
        self.scaling.duration()
    }

    /// Desired joints `t` seconds after the start; held at the target after `t_f`.
    pub fn sample(&self, t: f64) -> JointSample {
        let s = self.scaling.sample(t);
        let delta = self.target - self.start;
        JointSample { position: self.start + delta * s.r, velocity: delta * s.r_dot }
    }

    /// Peak speed of each joint over the move, `15/8·|Δq|/t_f` (rad/s).
    pub fn peak_speeds(&self) -> Joints {
        (self.target - self.start).abs() * self.scaling.peak_rate()
    }

    /// Tracking command: `q̇ = q̇_d + kp·(q_d − q)`.
    pub fn command(&self, q: &Joints, t: f64, kp: f64) -> (JointSample, Joints) {
        let desired = self.sample(t);
        let qdot = desired.velocity + (desired.position - q) * kp;
        (desired, qdot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_on_target_at_rest_and_peaks_mid_way() {
        let a = Joints::new(0.0, -1.0, 1.0, 0.0, 0.5, 0.0);
        let b = Joints::new(1.0, -0.5, 1.0, -1.0, 0.5, 2.0);
        let traj = JointTrajectory::new(a, b, 2.0);
        assert_eq!(traj.sample(0.0).position, a);
        assert_eq!(traj.sample(2.0).position, b);
        assert_eq!(traj.sample(2.5).velocity, Joints::zeros());
        let mid = traj.sample(1.0).velocity.abs();
        assert!((mid - traj.peak_speeds()).norm() < 1e-12);
        let (_, at_target) = traj.command(&b, 3.0, 1.5);
        assert_eq!(at_target, Joints::zeros());
    }
}
