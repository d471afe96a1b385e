//! The seed's control law (§3.1, §3.3, §3.4): trajectory generator, errors, controller.
//!
//! Pure and allocation-free: [`CartesianController::step`] takes the measured joints and the
//! time since the move started and returns the joint-velocity command. Time is owned by the
//! caller (the session, or `simulate`).

pub mod axis_angle;
pub mod conditioning;
pub mod controller;
pub mod joint_trajectory;
pub mod quintic;
pub mod target;
pub mod tracking_error;
pub mod trajectory;

pub use axis_angle::AxisAngle;
pub use conditioning::SmallestSingularValue;
pub use controller::{CartesianController, ControlError, ControlStep, Gains, damped_least_squares};
pub use joint_trajectory::{JointSample, JointTrajectory};
pub use quintic::{QuinticScaling, Scaling};
pub use target::{PoseError, rotation_from_matrix, rotation_from_quaternion, rotation_from_vector};
pub use tracking_error::TrackingError;
pub use trajectory::{CartesianTrajectory, DesiredPose};
