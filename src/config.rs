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

pub use crate::backend::BackendSpec;
use crate::metrics::Metrics;
use crate::model::RobotModel;
use crate::session::safety::SafetyConfig;
use crate::session::{Session, SessionConfig};

/// A configuration problem, with what to change.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

fn default_backend() -> String {
    "sim".into()
}

/// One `[[robot]]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot id in URLs.
    pub id: String,
    /// Model name; default `ur10` (`ur10-coppeliasim` on a CoppeliaSim backend).
    pub model: Option<String>,
    /// `sim`, `coppeliasim://HOST:PORT`, `rtde://HOST`.
    #[serde(default = "default_backend")]
    pub backend: String,
    /// Control rate (Hz); default the model's controller cycle.
    pub rate: Option<f64>,
    /// Start joints of a simulated arm (rad); default the model's home pose.
    pub initial_joints: Option<[f64; 6]>,
    /// A move aborts when `|e_p|` exceeds this (m); default 0.03.
    pub max_position_error: Option<f64>,
    /// A move aborts when `|e_o|` exceeds this (rad); default 0.15.
    pub max_orientation_error: Option<f64>,
    /// Move submissions accepted per second; default 20.
    pub max_moves_per_second: Option<u32>,
    /// Run the control loop under SCHED_FIFO at this priority (1–99), if the OS allows it.
    pub rt_priority: Option<u8>,
}

impl RobotConfig {
    /// The safety bounds of this robot.
    pub fn safety(&self) -> SafetyConfig {
        let default = SafetyConfig::default();
        SafetyConfig {
            max_position_error: self.max_position_error.unwrap_or(default.max_position_error),
            max_orientation_error: self.max_orientation_error.unwrap_or(default.max_orientation_error),
            max_moves_per_second: self.max_moves_per_second.unwrap_or(default.max_moves_per_second).max(1),
        }
    }
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileConfig {
    /// HTTP listen address.
    pub http: Option<String>,
    /// gRPC listen address.
    pub grpc: Option<String>,
    /// Bearer tokens accepted on calls that change state (none: open).
    #[serde(default)]
    pub tokens: Vec<String>,
    /// Whether read-only calls need a token too.
    #[serde(default)]
    pub protect_reads: bool,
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
    // One preflight pool for every robot: it bounds the CPU that preflights take from the
    // control loops, whichever robot they are for.
    let preflight = crate::session::preflight::PreflightPool::for_this_machine();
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
        let spec = BackendSpec::parse(&robot.backend)
            .map_err(|e| ConfigError(format!("robot `{}`: {e}", robot.id)))?;
        let model_name = robot.model.as_deref().unwrap_or(spec.default_model());
        let model =
            RobotModel::named(model_name).map_err(|e| ConfigError(format!("robot `{}`: {e}", robot.id)))?;
        for (name, bound) in [
            ("max_position_error", robot.max_position_error),
            ("max_orientation_error", robot.max_orientation_error),
        ] {
            if bound.is_some_and(|b| !(b.is_finite() && b > 0.0)) {
                return Err(ConfigError(format!("robot `{}`: {name} must be a positive number", robot.id)));
            }
        }
        if let Some(rate) = robot.rate {
            if !(rate.is_finite() && (1.0..=2000.0).contains(&rate)) {
                return Err(ConfigError(format!(
                    "robot `{}`: rate {rate} Hz is outside 1..2000 Hz",
                    robot.id
                )));
            }
        }
        let (backend, rate) = crate::backend::connect(&spec, &model, robot.rate, robot.initial_joints)
            .map_err(|e| ConfigError(format!("robot `{}`: {e}", robot.id)))?;
        let config = SessionConfig {
            id: robot.id.clone(),
            model,
            rate_hz: rate,
            time_scale,
            safety: robot.safety(),
            rt_priority: robot.rt_priority,
            preflight: preflight.clone(),
            preflight_hook: None,
        };
        let session = Session::spawn(config, backend, metrics.clone())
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
        assert_eq!(config.robots[0].model, None);
        assert_eq!(
            BackendSpec::parse("coppeliasim://127.0.0.1:23000").unwrap().default_model(),
            "ur10-coppeliasim"
        );
        assert!(FileConfig::parse("[[robot]]\nid = \"a\"\ncolour = 1\n").unwrap_err().0.contains("colour"));
        assert!(FileConfig::parse("http = \"x\"\n").unwrap_err().0.contains("[[robot]]"));
        assert!(
            matches!(BackendSpec::parse("rtde://10.0.0.2"), Ok(BackendSpec::Rtde(a)) if a.rtde_port == 30004)
        );
        assert!(BackendSpec::parse("rtde://10.0.0.2?nope=1").unwrap_err().contains("unknown setting"));
        assert_eq!(BackendSpec::parse("sim"), Ok(BackendSpec::Sim));
    }
}
