//! The arm behind one small trait.
//!
//! A backend reports measured joints and takes a joint command. The seed's distinction is
//! explicit: CoppeliaSim joints are position-commanded (the caller integrates `q + q̇·dt`),
//! a real UR is velocity-commanded (`speedj`), and the simulated integrator does either.
//! An `Err` from [`Backend::read`] or [`Backend::command`] means the arm cannot be trusted
//! now (disconnected, faulted); the session turns it into a fault.

pub mod sim;

use crate::kinematics::Joints;

/// How a backend wants to be commanded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandMode {
    /// Joint target positions each cycle (CoppeliaSim).
    Position,
    /// Joint velocities each cycle (a real UR, `speedj`).
    Velocity,
}

impl CommandMode {
    /// The command that realises joint velocity `qdot` for one cycle of `dt` seconds from the
    /// measured joints `q`: the velocity itself, or the seed's `q_new = q + q̇·Δt` (§3.5).
    pub fn command(self, q: &Joints, qdot: &Joints, dt: f64) -> JointCommand {
        match self {
            Self::Velocity => JointCommand::Velocity(*qdot),
            Self::Position => JointCommand::Position(q + qdot * dt),
        }
    }
}

/// One cycle's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointCommand {
    /// Joint target positions (rad).
    Position(Joints),
    /// Joint velocities (rad/s).
    Velocity(Joints),
}

impl JointCommand {
    /// The mode this command belongs to.
    pub fn mode(&self) -> CommandMode {
        match self {
            Self::Position(_) => CommandMode::Position,
            Self::Velocity(_) => CommandMode::Velocity,
        }
    }
}

/// What a backend measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// Joint positions (rad).
    pub position: Joints,
    /// Joint velocities (rad/s), when the backend measures them.
    pub velocity: Option<Joints>,
}

/// Why a backend refused a read or a command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendError {
    /// The command is of the wrong kind for this backend.
    #[error("this backend is {expected:?}-commanded, it was sent a {got:?} command")]
    WrongCommandMode {
        /// What the backend takes.
        expected: CommandMode,
        /// What it was sent.
        got: CommandMode,
    },
    /// The command holds a NaN or an infinity; nothing was sent.
    #[error("refused a non-finite joint command")]
    NonFiniteCommand,
}

/// A robot arm, real or simulated. `Send` so a session can own it on its control thread.
pub trait Backend: Send {
    /// A short name of the backend kind (`sim`, `coppeliasim`, `rtde`).
    fn kind(&self) -> &'static str;

    /// How this backend is commanded.
    fn command_mode(&self) -> CommandMode;

    /// The current joint state.
    fn read(&mut self) -> Result<JointState, BackendError>;

    /// Sends one cycle's command.
    fn command(&mut self, command: &JointCommand) -> Result<(), BackendError>;
}
