//! The `urmotion` command line: clap definitions and the subcommands' edges.

pub(crate) mod fk;
pub(crate) mod simulate;

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};

/// urmotion: a motion service for Universal Robots arms.
#[derive(Debug, Parser)]
#[command(name = "urmotion", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Debug, Subcommand)]
pub(crate) enum Command {
    /// Forward kinematics and Jacobian: JSON lines `[q1,…,q6]` (rad) on stdin, one JSON object a
    /// line on stdout.
    Fk {
        /// Robot model (see `urmotion models`).
        #[arg(long, default_value = "ur10")]
        model: String,
    },
    /// Runs one move offline on the simulated arm and writes trace.csv, summary.json and the
    /// seed's four figures.
    Simulate {
        /// The request file (JSON).
        #[arg(long)]
        request: PathBuf,
        /// The output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// How the simulated arm is commanded; both integrate `q + q̇·dt` and give the same run.
        #[arg(long, value_enum, default_value_t = Mode::Velocity)]
        mode: Mode,
    },
    /// Lists the robot models, their limits and controller cycle, one JSON object a line.
    Models,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum Mode {
    Velocity,
    Position,
}

impl From<Mode> for urmotion::backend::CommandMode {
    fn from(mode: Mode) -> Self {
        match mode {
            Mode::Velocity => Self::Velocity,
            Mode::Position => Self::Position,
        }
    }
}
