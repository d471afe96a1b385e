//! Why a session refused a request. Each variant has a stable `code` that the HTTP problem and
//! the gRPC status carry to the client.

use super::moves::MoveId;
use crate::motion::ControlError;

/// A refusal, with what was wrong and how to fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// A field is missing, non-finite, out of range or not a rotation.
    #[error("{field}: {problem}")]
    InvalidRequest {
        /// Path of the field (`target.rotation`, `duration`, …).
        field: String,
        /// What is wrong with it and what would be right.
        problem: String,
    },
    /// The arm cannot get there.
    #[error("{detail}")]
    UnreachableTarget {
        /// What the check found.
        detail: String,
    },
    /// A joint would leave its position range.
    #[error(
        "joint {joint} would reach {value:.4} rad at t = {time:.3} s, past its {bound} limit of {limit:.4} rad; \
         choose a target that keeps it inside [{min:.4}, {max:.4}] rad"
    )]
    JointLimit {
        /// Joint number, 1 (base) to 6 (wrist 3).
        joint: usize,
        /// `lower` or `upper`.
        bound: &'static str,
        /// The limit crossed (rad).
        limit: f64,
        /// The value it would reach (rad).
        value: f64,
        /// When, in the move (s).
        time: f64,
        /// The joint's range (rad).
        min: f64,
        /// The joint's range (rad).
        max: f64,
    },
    /// A joint would move faster than its speed limit.
    #[error(
        "joint {joint} would need {peak:.3} rad/s at t = {time:.3} s, above its limit of {limit:.3} rad/s; {}",
        match shortest_duration {
            Some(d) => format!("the shortest duration that respects every speed limit is {d:.2} s"),
            None => "no duration up to the maximum fixes it (the path runs through a singularity); \
                     go around it with a joint move or another target".to_owned(),
        }
    )]
    JointSpeedLimit {
        /// Joint number, 1 (base) to 6 (wrist 3).
        joint: usize,
        /// Peak speed it would need (rad/s).
        peak: f64,
        /// Its limit (rad/s).
        limit: f64,
        /// When the peak comes (s).
        time: f64,
        /// A duration at which the dry run stays under every speed limit (s), if one exists.
        shortest_duration: Option<f64>,
    },
    /// Another move is running.
    #[error(
        "move {active} is still running; wait for it to end, stop it, or send \"preempt\": true to replace it"
    )]
    Busy {
        /// The running move.
        active: MoveId,
    },
    /// A Servo stream is commanding the arm.
    #[error("a Servo stream is commanding the arm; end that stream (or stop the robot) first")]
    Servoing,
    /// No such move.
    #[error("robot {robot} has no move {id} (it keeps the last {kept} moves)")]
    MoveNotFound {
        /// Robot id.
        robot: String,
        /// Move id asked for.
        id: MoveId,
        /// How many moves are remembered.
        kept: usize,
    },
    /// The backend lost the arm or the arm faulted.
    #[error("the robot is in fault: {reason}")]
    BackendFault {
        /// What happened.
        reason: String,
    },
    /// A fault could not be cleared: the arm still cannot be commanded.
    #[error("the fault is not cleared: {reason}")]
    FaultNotCleared {
        /// What still prevents it, and what to do.
        reason: String,
    },
    /// Too many move submissions.
    #[error("more than {per_second} moves (or dry runs) a second were submitted; wait and send it again")]
    RateLimited {
        /// The limit.
        per_second: u32,
    },
    /// The controller could not follow the planned move.
    #[error("the controller cannot follow this move: {0}")]
    Control(#[from] ControlError),
    /// The session is shutting down.
    #[error("the robot session has shut down")]
    ShutDown,
}

impl SessionError {
    /// The stable code clients match on.
    pub fn code(&self) -> &'static str {
        match self {
            Self::InvalidRequest { .. } => "invalid_request",
            Self::UnreachableTarget { .. } | Self::Control(_) => "unreachable_target",
            Self::JointLimit { .. } => "joint_limit",
            Self::JointSpeedLimit { .. } => "joint_speed_limit",
            Self::Busy { .. } | Self::Servoing => "busy",
            Self::MoveNotFound { .. } => "not_found",
            Self::BackendFault { .. } => "backend_fault",
            Self::FaultNotCleared { .. } => "fault_not_cleared",
            Self::RateLimited { .. } => "rate_limited",
            Self::ShutDown => "unavailable",
        }
    }

    /// Shorthand for [`SessionError::InvalidRequest`].
    pub fn invalid(field: impl Into<String>, problem: impl Into<String>) -> Self {
        Self::InvalidRequest { field: field.into(), problem: problem.into() }
    }
}
