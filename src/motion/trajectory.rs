//! The Cartesian trajectory generator (the seed's §3.1).
//!
//! `x_d = x_i + r·(x_f − x_i)`, `ẋ_d = ṙ·(x_f − x_i)`, `R_d = R_i·rot(u, r·θ)`,
//! `ω_d = R_i·(ṙ·θ·u)`, with `(θ, u)` the axis-angle of `R_iᵀ·R_f`.

use nalgebra::{Rotation3, Vector3};

use super::axis_angle::AxisAngle;
use super::quintic::QuinticScaling;
use crate::kinematics::EffectorPose;

/// The desired effector state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredPose {
    /// `x_d` (m).
    pub position: Vector3<f64>,
    /// `ẋ_d` (m/s).
    pub velocity: Vector3<f64>,
    /// `R_d`.
    pub rotation: Rotation3<f64>,
    /// `ω_d`, base frame (rad/s).
    pub angular_velocity: Vector3<f64>,
}

/// A straight-line, quintic-timed move of the effector from one pose to another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CartesianTrajectory {
    start: EffectorPose,
    target: EffectorPose,
    displacement: Vector3<f64>,
    rotation: AxisAngle,
    scaling: QuinticScaling,
}

impl CartesianTrajectory {
    /// From `start` to `target` in `duration` seconds (`duration > 0`).
    pub fn new(start: EffectorPose, target: EffectorPose, duration: f64) -> Self {
        Self {
            start,
            target,
            displacement: target.position - start.position,
            rotation: AxisAngle::between(&start.rotation, &target.rotation),
            scaling: QuinticScaling::new(duration),
        }
    }

    /// The pose the move starts from.
    pub fn start(&self) -> &EffectorPose {
        &self.start
    }

    /// The pose the move ends at.
    pub fn target(&self) -> &EffectorPose {
        &self.target
    }

    /// `t_f` (s).
    pub fn duration(&self) -> f64 {
        self.scaling.duration()
    }

    /// The axis-angle `(u, θ)` of `R_iᵀ·R_f`.
    pub fn rotation(&self) -> &AxisAngle {
        &self.rotation
    }

    /// The desired pose and twist `t` seconds after the start; held at the target after `t_f`.
    pub fn sample(&self, t: f64) -> DesiredPose {
        let s = self.scaling.sample(t);
        let r_init = self.start.rotation.matrix();
        DesiredPose {
            position: self.start.position + self.displacement * s.r,
            velocity: self.displacement * s.r_dot,
            rotation: Rotation3::from_matrix_unchecked(r_init * self.rotation.scaled_rotation(s.r)),
            angular_velocity: r_init * (self.rotation.axis.into_inner() * (s.r_dot * self.rotation.angle)),
        }
    }
}
