//! Forward and inverse kinematics and the Jacobian at the TCP (the seed's effector point `O7`
//! when no tool is set, §3.2).
//!
//! Pure functions on nalgebra fixed-size types: no allocation, no I/O.

pub mod forward;
pub mod inverse;
pub mod jacobian;
pub mod skew;

pub use forward::{EffectorPose, Frames, forward, forward_frames};
pub use inverse::{IkError, IkSolution, IkSolutions, inverse};
pub use jacobian::{effector_jacobian, flange_jacobian, forward_and_jacobian, jacobian};
pub use skew::skew;

/// Six joint coordinates, base to wrist 3 (rad), or six joint speeds (rad/s).
pub type Joints = nalgebra::Vector6<f64>;
