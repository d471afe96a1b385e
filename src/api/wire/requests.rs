//! What clients send as JSON (HTTP, and the request files of `urmotion simulate`), parsed here
//! and turned into the session's domain types. Absent fields are `None` and take the session's
//! one set of defaults ([`MoveRequest::new`]).

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::kinematics::Joints;
use crate::motion::target::{
    FieldError, rotation_from_matrix, rotation_from_quaternion, rotation_from_vector,
};
use crate::session::{MoveOptions, MoveRequest, MoveTarget, SessionError};

/// A unit quaternion `{w, x, y, z}` as JSON writes it.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct QuaternionInput {
    /// Scalar part.
    pub w: f64,
    /// `i` part.
    pub x: f64,
    /// `j` part.
    pub y: f64,
    /// `k` part.
    pub z: f64,
}

/// A target pose as JSON writes it: `position` plus at most one orientation form.
#[derive(Debug, Clone, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"position": [-0.5, -0.3, 0.6], "rotation_vector": [2.2214, 2.2214, 0.0]}))]
pub struct PoseInput {
    /// `[x, y, z]` of the effector point, base frame (m).
    #[schema(min_items = 3, max_items = 3)]
    pub position: [f64; 3],
    /// 3×3 rotation, row-major nested arrays.
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Unit quaternion.
    pub quaternion: Option<QuaternionInput>,
    /// UR rotation vector `θ·u` (rad).
    #[schema(min_items = 3, max_items = 3)]
    pub rotation_vector: Option<[f64; 3]>,
}

impl PoseInput {
    /// Checks the pose; `field` is its path for messages. `None` means no orientation given.
    pub fn validate(&self, field: &str) -> Result<(Vector3<f64>, Option<Rotation3<f64>>), FieldError> {
        if !self.position.iter().all(|x| x.is_finite()) {
            return Err(FieldError::new(
                format!("{field}.position"),
                "must be three finite numbers [x, y, z] in metres",
            ));
        }
        let given: Vec<&str> = [
            self.rotation.map(|_| "rotation"),
            self.quaternion.map(|_| "quaternion"),
            self.rotation_vector.map(|_| "rotation_vector"),
        ]
        .into_iter()
        .flatten()
        .collect();
        if given.len() > 1 {
            return Err(FieldError::new(
                field,
                format!("gives {}; give one orientation form, not several", given.join(" and ")),
            ));
        }
        let rotation = if let Some(rows) = self.rotation {
            Some(
                rotation_from_matrix(rows)
                    .map_err(|e| FieldError::new(format!("{field}.rotation"), e.to_string()))?,
            )
        } else if let Some(q) = self.quaternion {
            Some(
                rotation_from_quaternion(q.w, q.x, q.y, q.z)
                    .map_err(|e| FieldError::new(format!("{field}.quaternion"), e.to_string()))?,
            )
        } else if let Some(v) = self.rotation_vector {
            Some(
                rotation_from_vector(v)
                    .map_err(|e| FieldError::new(format!("{field}.rotation_vector"), e.to_string()))?,
            )
        } else {
            None
        };
        Ok((Vector3::from(self.position), rotation))
    }
}

/// Controller gains; an absent field takes the default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    /// Position gain `Kp` (1/s), default 1.5; at most 100 and at most 1/dt of the robot's loop.
    #[schema(exclusive_minimum = 0.0, maximum = 100.0)]
    pub kp: Option<f64>,
    /// Orientation gain `Ko` (1/s), default 1.5; the same bounds.
    #[schema(exclusive_minimum = 0.0, maximum = 100.0)]
    pub ko: Option<f64>,
    /// Damping `k` of the least-squares inverse (dimensionless, scales with `J`), default 0.01.
    #[schema(minimum = 0.0, maximum = 10.0)]
    pub damping: Option<f64>,
}

/// When a move counts as arrived; an absent field takes the default.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Largest final position error (m), default 0.2 mm.
    #[schema(exclusive_minimum = 0.0, maximum = 1.0)]
    pub position: Option<f64>,
    /// Largest final orientation error (rad), default 2 mrad.
    #[schema(exclusive_minimum = 0.0)]
    pub orientation: Option<f64>,
    /// Largest final joint error, joint moves (rad), default 1 mrad.
    #[schema(exclusive_minimum = 0.0)]
    pub joint: Option<f64>,
}

/// The options of a move as JSON gives them.
pub fn move_options(gains: &Gains, tolerance: &Tolerance, settle_timeout: Option<f64>) -> MoveOptions {
    MoveOptions {
        kp: gains.kp,
        ko: gains.ko,
        damping: gains.damping,
        position_tolerance: tolerance.position,
        orientation_tolerance: tolerance.orientation,
        joint_tolerance: tolerance.joint,
        settle_timeout,
    }
}

/// `POST /v1/robots/{id}/moves`: a straight-line move of the effector.
#[derive(Debug, Clone, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"target": {"position": [-0.5, -0.3, 0.6]}, "duration": 3.0}))]
pub struct MoveBody {
    /// Where the effector goes; no orientation keeps the current one.
    pub target: PoseInput,
    /// `t_f` (s), in (0, 600].
    #[schema(exclusive_minimum = 0.0, maximum = 600.0)]
    pub duration: f64,
    /// Controller gains (default the seed's `kp = ko = 1.5`, `damping = 0.01`).
    #[serde(default)]
    pub gains: Gains,
    /// When the move counts as arrived (defaults 0.2 mm, 2 mrad, 1 mrad).
    #[serde(default)]
    pub tolerance: Tolerance,
    /// How long it may hold the target after `t_f` before it fails (s, default 3).
    #[schema(minimum = 0.0, maximum = 60.0)]
    pub settle_timeout: Option<f64>,
    /// Replace a running move instead of getting 409.
    #[serde(default)]
    pub preempt: bool,
    /// Only predict: return the dry run and move nothing.
    #[serde(default)]
    pub dry_run: bool,
}

/// `POST /v1/robots/{id}/joint_moves`: a quintic move in joint space.
#[derive(Debug, Clone, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"joints": [0.3, -1.2, 1.3, -1.7, -1.5, 0.4], "duration": 3.0}))]
pub struct JointMoveBody {
    /// Target joints, base to wrist 3 (rad).
    #[schema(schema_with = crate::api::schema::joint_targets)]
    pub joints: [f64; 6],
    /// `t_f` (s), in (0, 600].
    #[schema(exclusive_minimum = 0.0, maximum = 600.0)]
    pub duration: f64,
    /// Gains; `kp` is the joint-error feedback gain.
    #[serde(default)]
    pub gains: Gains,
    /// When the move counts as arrived.
    #[serde(default)]
    pub tolerance: Tolerance,
    /// How long it may hold the target after `t_f` (s, default 3).
    #[schema(minimum = 0.0, maximum = 60.0)]
    pub settle_timeout: Option<f64>,
    /// Replace a running move instead of getting 409.
    #[serde(default)]
    pub preempt: bool,
    /// Only predict.
    #[serde(default)]
    pub dry_run: bool,
}

impl From<FieldError> for SessionError {
    fn from(e: FieldError) -> Self {
        SessionError::InvalidRequest { field: e.field, problem: e.problem }
    }
}

impl MoveBody {
    /// The domain request.
    pub fn to_request(&self) -> Result<MoveRequest, SessionError> {
        let (position, rotation) = self.target.validate("target")?;
        Ok(MoveRequest::new(
            MoveTarget::Pose { position, rotation },
            self.duration,
            move_options(&self.gains, &self.tolerance, self.settle_timeout),
        ))
    }
}

impl JointMoveBody {
    /// The domain request.
    pub fn to_request(&self) -> MoveRequest {
        MoveRequest::new(
            MoveTarget::Joints(Joints::from(self.joints)),
            self.duration,
            move_options(&self.gains, &self.tolerance, self.settle_timeout),
        )
    }
}

/// `POST /v1/kinematics/forward` and `/jacobian`.
#[derive(Debug, Clone, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"model": "ur10", "joints": [0.0, -1.2, 1.4, -1.8, -1.5, 0.3]}))]
pub struct KinematicsBody {
    /// Model name (default `ur10`).
    #[serde(default = "default_model")]
    #[schema(schema_with = crate::api::schema::model_name)]
    pub model: String,
    /// Joints (rad).
    #[schema(min_items = 6, max_items = 6)]
    pub joints: [f64; 6],
}

/// The model a kinematics request names when it names none (both faces).
pub const DEFAULT_KINEMATICS_MODEL: &str = "ur10";

fn default_model() -> String {
    DEFAULT_KINEMATICS_MODEL.to_owned()
}

/// Query of move submission.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct WaitQuery {
    /// Answer when the move has ended (200 with the ended move) instead of at once (202).
    #[serde(default)]
    pub wait: bool,
}

/// Query of the streams.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
pub struct RateQuery {
    /// State samples per second (default 25, at most the loop rate); lifecycle events always come.
    #[param(value_type = f64, required = false, exclusive_minimum = 0.0)]
    pub rate: Option<f64>,
}

/// `true` when nothing in `values` is NaN or infinite.
pub fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}
