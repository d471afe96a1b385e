//! The request file of `urmotion simulate`, parsed and checked field by field.

use nalgebra::{Rotation3, Vector3};
use serde::Deserialize;

use crate::api::wire::{Gains as GainsInput, PoseInput, Tolerance as ToleranceInput, move_options};
use crate::kinematics::Joints;
use crate::model::{RobotModel, known_model_names};
use crate::motion::Gains;
use crate::motion::target::FieldError;
use crate::session::validate::validate_move;
use crate::session::{MoveRequest, MoveTarget, SessionError, Timing, Tolerance};

/// Most ticks one simulation may run (memory for the trace and the figures stays bounded).
pub const MAX_TICKS: usize = 2_000_000;
/// Largest integration step accepted (s): the explicit-Euler loop needs `Kp·dt ≪ 1`.
pub const MAX_DT: f64 = 0.1;

/// A request that cannot be run: the field and what is wrong with it.
pub type RequestError = FieldError;

/// The target of a simulation: a pose, `rotation: None` keeping the start orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// Effector position (m).
    pub position: Vector3<f64>,
    /// Effector orientation, if the request gave one.
    pub rotation: Option<Rotation3<f64>>,
}

fn default_model() -> String {
    "ur10".to_owned()
}

fn default_settle() -> f64 {
    1.0
}

/// The request file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationInput {
    /// Model name (default `ur10`).
    #[serde(default = "default_model")]
    pub model: String,
    /// Start joints (rad); default the model's home pose.
    pub initial_joints: Option<[f64; 6]>,
    /// The TCP, UR's `[x, y, z, rx, ry, rz]` from the flange (m, rad); default the flange.
    pub tcp: Option<[f64; 6]>,
    /// Where the TCP goes (or by how much, `relative`, from where it starts).
    pub target: PoseInput,
    /// `t_f` (s).
    pub duration: f64,
    /// Time held at the target after `t_f` (s), default 1.
    #[serde(default = "default_settle")]
    pub settle: f64,
    /// Integration step (s), default the model's controller cycle.
    pub dt: Option<f64>,
    /// Controller gains, default the seed's (the session's defaults).
    #[serde(default)]
    pub gains: GainsInput,
    /// The scene the move is checked against, as `PUT …/scene` takes it; default serve's, the
    /// floor (docs/collision.md).
    pub scene: Option<crate::api::wire::SceneInput>,
}

/// A checked simulation request.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationRequest {
    /// The robot model.
    pub model: RobotModel,
    /// Start joints (rad).
    pub initial_joints: Joints,
    /// Target pose.
    pub target: Target,
    /// `t_f` (s).
    pub duration: f64,
    /// Hold time after `t_f` (s).
    pub settle: f64,
    /// Integration step (s).
    pub dt: f64,
    /// Controller gains.
    pub gains: Gains,
    /// The scene it is checked against.
    pub scene: std::sync::Arc<crate::collision::Scene>,
}

impl SimulationRequest {
    /// Parses and checks a request file's JSON text.
    pub fn from_json(text: &str) -> Result<Self, RequestError> {
        let deserializer = &mut serde_json::Deserializer::from_str(text);
        let input: SimulationInput = serde_path_to_error::deserialize(deserializer).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." { "request".to_owned() } else { path };
            FieldError::new(field, e.into_inner().to_string())
        })?;
        input.validate()
    }

    /// The move as the session runs it: target, duration, gains, with `settle` as the settle
    /// timeout and the session's default tolerance.
    pub fn move_request(&self) -> MoveRequest {
        MoveRequest {
            target: MoveTarget::Pose { position: self.target.position, rotation: self.target.rotation },
            timing: Timing::Duration(self.duration),
            gains: self.gains,
            tolerance: Tolerance::of_model(&self.model),
            settle_timeout: self.settle,
            avoid_collisions: None,
        }
    }

    /// The checks `serve` makes before any preflight (the one validator, with this run's
    /// step): `Err` says what serve would refuse, in serve's words.
    pub fn check(&self) -> Result<(), SessionError> {
        let request = self.move_request();
        validate_move(&self.model, &request, self.dt)?;
        // And the scene, with serve's continuous check along the same rollout.
        let world = self.world();
        let prediction = crate::session::prediction::predict_in(
            &self.model,
            Some(&world),
            &request,
            &self.initial_joints,
            self.dt,
        )?;
        match prediction.collision.as_ref().and_then(|c| c.refusal()) {
            Some(refusal) => Err(refusal),
            None => Ok(()),
        }
    }

    /// The arm and this run's scene, compiled.
    pub fn world(&self) -> crate::collision::CollisionWorld {
        crate::collision::CollisionWorld::new(&self.model, &self.scene)
    }

    /// Number of ticks: `round((duration + settle) / dt)`.
    pub fn ticks(&self) -> usize {
        tick_count(self.duration, self.settle, self.dt)
    }
}

fn tick_count(duration: f64, settle: f64, dt: f64) -> usize {
    // Bounded by MAX_TICKS before any caller gets here, so the cast cannot truncate.
    ((duration + settle) / dt).round() as usize
}

fn positive(field: &str, value: f64, what: &str) -> Result<f64, RequestError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(FieldError::new(field, format!("must be a finite number above 0 ({what}), got {value}")))
    }
}

fn non_negative(field: &str, value: f64, what: &str) -> Result<f64, RequestError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(FieldError::new(field, format!("must be a finite number ≥ 0 ({what}), got {value}")))
    }
}

impl SimulationInput {
    /// Checks every field against the model.
    pub fn validate(&self) -> Result<SimulationRequest, RequestError> {
        let model = RobotModel::named(&self.model).map_err(|_| {
            FieldError::new(
                "model",
                format!("unknown model `{}`; known models: {}", self.model, known_model_names().join(", ")),
            )
        })?;
        let model = match self.tcp {
            None => model,
            Some(tcp) => model
                .with_tool(crate::model::Tool::new(tcp).map_err(|e| FieldError::new("tcp", e.to_string()))?),
        };
        let initial_joints = match self.initial_joints {
            Some(q) if q.iter().all(|x| x.is_finite()) => Joints::from(q),
            Some(_) => {
                return Err(FieldError::new("initial_joints", "must be six finite joint angles in radians"));
            }
            None => Joints::from(model.home()),
        };
        // A relative target is an offset from the TCP at the start, as over the faces.
        let goal = self.target.to_goal("target")?;
        let start = crate::kinematics::forward(&model, &initial_joints);
        let (position, rotation) = crate::session::goal::resolve_pose(&goal, &start)
            .map_err(|e| FieldError::new("target", e.to_string()))?;
        let target = Target { position, rotation };
        let duration = positive("duration", self.duration, "t_f in seconds")?;
        let settle = non_negative("settle", self.settle, "seconds held at the target")?;
        let dt = positive("dt", self.dt.unwrap_or(model.cycle().period_s()), "integration step in seconds")?;
        if dt > MAX_DT {
            return Err(FieldError::new(
                "dt",
                format!("{dt} s is too coarse for the control loop; use at most {MAX_DT} s"),
            ));
        }
        // The session's defaults; the ranges are serve's validator's (`check`).
        let gains = move_options(&self.gains, &ToleranceInput::default(), None).gains();
        non_negative("gains.kp", gains.kp, "position gain")?;
        non_negative("gains.ko", gains.ko, "orientation gain")?;
        non_negative("gains.damping", gains.damping, "least-squares damping")?;
        let ticks = (duration + settle) / dt;
        if ticks.round() < 1.0 || ticks.round() > MAX_TICKS as f64 {
            return Err(FieldError::new(
                "dt",
                format!(
                    "(duration + settle) / dt = {ticks:.0} ticks; a simulation runs between 1 and {MAX_TICKS} ticks, \
                     so change dt or the duration"
                ),
            ));
        }
        let scene = match &self.scene {
            None => crate::collision::Scene::default(),
            Some(scene) => scene.to_scene().map_err(|e| match e {
                SessionError::InvalidRequest { field, problem } => {
                    FieldError::new(format!("scene.{field}"), problem)
                }
                other => FieldError::new("scene", other.to_string()),
            })?,
        };
        let scene = std::sync::Arc::new(scene);
        Ok(SimulationRequest { model, initial_joints, target, duration, settle, dt, gains, scene })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error_of(json: &str) -> RequestError {
        SimulationRequest::from_json(json).unwrap_err()
    }

    #[test]
    fn defaults_fill_in() {
        let r = SimulationRequest::from_json(r#"{"target": {"position": [-0.5, -0.2, 0.6]}, "duration": 2}"#)
            .unwrap();
        assert_eq!(r.model.name(), "ur10");
        assert_eq!(r.dt, 0.008);
        assert_eq!(r.settle, 1.0);
        assert_eq!(r.gains, Gains::default());
        assert_eq!(r.initial_joints, Joints::from(r.model.home()));
        assert_eq!(r.target.rotation, None);
        assert_eq!(r.ticks(), 375);
    }

    #[test]
    fn every_error_names_its_field() {
        let cases = [
            (r#"{"target": {"position": [1, 2]}, "duration": 2}"#, "target.position"),
            (r#"{"target": {"position": [0, 0, 1]}, "duration": -1}"#, "duration"),
            (r#"{"target": {"position": [0, 0, 1]}, "duration": 1, "dt": 0}"#, "dt"),
            (r#"{"target": {"position": [0, 0, 1]}, "duration": 1, "model": "ur11"}"#, "model"),
            (r#"{"target": {"position": [0, 0, 1]}, "duration": 1, "gains": {"kp": -1}}"#, "gains.kp"),
            (r#"{"target": {"position": [0, 0, 1]}, "duration": 1, "gains": {"kq": 1}}"#, "gains.kq"),
            (
                r#"{"target": {"position": [0, 0, 1], "quaternion": {"w": 2, "x": 0, "y": 0, "z": 0}}, "duration": 1}"#,
                "target.quaternion",
            ),
            (
                r#"{"target": {"position": [0, 0, 1], "rotation": [[1,0,0],[0,1,0],[0,0,-1]]}, "duration": 1}"#,
                "target.rotation",
            ),
            (
                r#"{"target": {"position": [0, 0, 1], "rotation_vector": [0,0,1], "quaternion": {"w": 1, "x": 0, "y": 0, "z": 0}}, "duration": 1}"#,
                "target",
            ),
            (
                r#"{"target": {"position": [0, 0, 1]}, "duration": 1, "initial_joints": [0, 0, 0]}"#,
                "initial_joints",
            ),
            (r#"{"duration": 1}"#, "request"),
            (r#"{"target": {"position": [0, 0, 1]}, "duration": 1e9, "dt": 0.001}"#, "dt"),
        ];
        for (json, field) in cases {
            let e = error_of(json);
            assert_eq!(e.field, field, "{json}: {e}");
            assert!(!e.problem.is_empty());
        }
        assert!(
            error_of(r#"{"target": {"position": [0, 0, 1]}, "duration": 1, "model": "ur11"}"#)
                .problem
                .contains("ur10e")
        );
        assert!(error_of(r#"{"duration": 1}"#).problem.contains("target"));
    }
}
