//! The `urmotion` command line: clap definitions and the subcommands' edges.

pub(crate) mod fk;
pub(crate) mod serve;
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
    /// Runs the motion service: HTTP on 127.0.0.1:8080, gRPC on 127.0.0.1:50051, one robot `ur10`
    /// on the simulated arm.
    Serve {
        /// HTTP listen address (HOST:PORT). Binds to loopback unless told otherwise.
        #[arg(long)]
        http: Option<String>,
        /// gRPC listen address (HOST:PORT), default 127.0.0.1:50051.
        #[arg(long)]
        grpc: Option<String>,
        /// The arm: `sim` (the built-in simulated arm).
        #[arg(long, default_value = "sim")]
        backend: String,
        /// Robot model (see `urmotion models`).
        #[arg(long, default_value = "ur10")]
        model: String,
        /// Robot id in URLs (default: the model name).
        #[arg(long)]
        id: Option<String>,
        /// Control rate (Hz); default the model's controller cycle (125 Hz CB3, 500 Hz e-Series).
        #[arg(long)]
        rate: Option<f64>,
        /// TOML file with several robots (`[[robot]]` tables with id, model, backend, rate).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Run the control loops this many times faster than real time (testing only).
        #[arg(long, default_value_t = 1.0, hide = true)]
        time_scale: f64,
    },
    /// Prints the OpenAPI document of the HTTP API.
    Openapi,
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
