//! Service configuration: the robots to serve, from command-line flags or a TOML file.
//!
//! ```toml
//! http = "127.0.0.1:8080"
//! grpc = "127.0.0.1:50051"
//!
//! [[robot]]
//! id = "left"
//! model = "ur10"
//! backend = "sim"
//! rate = 125.0
//! ```

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::Deserialize;

use crate::backend::CommandMode;
use crate::backend::sim::SimulatedArm;
use crate::kinematics::Joints;
use crate::metrics::Metrics;
use crate::model::RobotModel;
use crate::session::{Session, SessionConfig};

/// A configuration problem, with what to change.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// Where a robot's arm is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BackendSpec {
    /// The built-in simulated arm.
    Sim,
}

impl BackendSpec {
    /// Parses `sim`, `coppeliasim://HOST:PORT` or `rtde://HOST`.
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        match text {
            "sim" => Ok(Self::Sim),
            t if t.starts_with("coppeliasim://") || t.starts_with("rtde://") => Err(ConfigError(format!(
                "backend `{t}`: this build drives the simulated arm only (`sim`); the CoppeliaSim and RTDE backends are not implemented yet"
            ))),
            t => Err(ConfigError(format!(
                "backend `{t}`: expected `sim`, `coppeliasim://HOST:PORT` or `rtde://HOST`"
            ))),
        }
    }
}

fn default_model() -> String {
    "ur10".into()
}

fn default_backend() -> String {
    "sim".into()
}

/// One `[[robot]]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot id in URLs.
    pub id: String,
    /// Model name.
    #[serde(default = "default_model")]
    pub model: String,
    /// `sim`, `coppeliasim://HOST:PORT`, `rtde://HOST`.
    #[serde(default = "default_backend")]
    pub backend: String,
    /// Control rate (Hz); default the model's controller cycle.
    pub rate: Option<f64>,
    /// Start joints of a simulated arm (rad); default the model's home pose.
    pub initial_joints: Option<[f64; 6]>,
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileConfig {
    /// HTTP listen address.
    pub http: Option<String>,
    /// gRPC listen address.
    pub grpc: Option<String>,
    /// The robots.
    #[serde(rename = "robot", default)]
    pub robots: Vec<RobotConfig>,
}

impl FileConfig {
    /// Parses a TOML configuration.
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let config: Self = toml::from_str(text).map_err(|e| ConfigError(format!("configuration: {e}")))?;
        if config.robots.is_empty() {
            return Err(ConfigError("configuration: no [[robot]] table; add one with at least `id`".into()));
        }
        Ok(config)
    }
}

/// Starts one session per robot.
pub fn start_sessions(
    robots: &[RobotConfig],
    metrics: &Arc<Metrics>,
    time_scale: f64,
) -> Result<BTreeMap<String, Session>, ConfigError> {
    let mut sessions = BTreeMap::new();
    for robot in robots {
        let valid_id =
            !robot.id.is_empty() && robot.id.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
        if !valid_id {
            return Err(ConfigError(format!(
                "robot id `{}`: use letters, digits, `-`, `_` or `.`",
                robot.id
            )));
        }
        if sessions.contains_key(&robot.id) {
            return Err(ConfigError(format!("robot id `{}` is used twice", robot.id)));
        }
        let model =
            RobotModel::named(&robot.model).map_err(|e| ConfigError(format!("robot `{}`: {e}", robot.id)))?;
        let rate = robot.rate.unwrap_or(model.cycle().rate_hz());
        if !(rate.is_finite() && (1.0..=2000.0).contains(&rate)) {
            return Err(ConfigError(format!("robot `{}`: rate {rate} Hz is outside 1..2000 Hz", robot.id)));
        }
        let BackendSpec::Sim = BackendSpec::parse(&robot.backend)?;
        let q0 = robot.initial_joints.unwrap_or(model.home());
        if !q0.iter().all(|q| q.is_finite()) {
            return Err(ConfigError(format!("robot `{}`: initial_joints must be finite", robot.id)));
        }
        let arm = SimulatedArm::new(Joints::from(q0), 1.0 / rate, CommandMode::Velocity);
        let config = SessionConfig { id: robot.id.clone(), model, rate_hz: rate, time_scale };
        let session = Session::spawn(config, Box::new(arm), metrics.clone())
            .map_err(|e| ConfigError(format!("robot `{}`: {e}", robot.id)))?;
        sessions.insert(robot.id.clone(), session);
    }
    Ok(sessions)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_several_robots_and_refuses_mistakes() {
        let config = FileConfig::parse(
            "http = \"127.0.0.1:9000\"\n[[robot]]\nid = \"a\"\n[[robot]]\nid = \"b\"\nmodel = \"ur5e\"\nrate = 250\n",
        )
        .unwrap();
        assert_eq!(config.robots.len(), 2);
        assert_eq!(config.robots[1].rate, Some(250.0));
        assert_eq!(config.robots[0].model, "ur10");
        assert!(FileConfig::parse("[[robot]]\nid = \"a\"\ncolour = 1\n").unwrap_err().0.contains("colour"));
        assert!(FileConfig::parse("http = \"x\"\n").unwrap_err().0.contains("[[robot]]"));
        assert!(BackendSpec::parse("rtde://10.0.0.2").unwrap_err().0.contains("not implemented"));
        assert_eq!(BackendSpec::parse("sim"), Ok(BackendSpec::Sim));
    }
}
