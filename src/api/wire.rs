//! The JSON shapes of the HTTP API (and, field for field, of the gRPC messages).
//!
//! Requests are parsed here and converted to the session's domain types; responses are built
//! from domain types. Poses in requests take one orientation form; responses give all three.

use nalgebra::{Rotation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use crate::kinematics::{EffectorPose, Joints};
use crate::motion::Gains;
use crate::motion::target::{FieldError, PoseInput, QuaternionInput};
use crate::session::moves::DEFAULT_SETTLE_TIMEOUT;
use crate::session::{
    Mode, MoveKind, MovePhase, MoveRequest, MoveStatus, MoveTarget, Prediction, SessionError, StateSample,
    Tolerance,
};

fn matrix_rows(r: &Rotation3<f64>) -> [[f64; 3]; 3] {
    let m = r.matrix();
    [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)]))
}

/// A pose in every form: position, rotation matrix, quaternion, rotation vector.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct PoseView {
    /// `[x, y, z]` of the effector point O7, base frame (m).
    pub position: [f64; 3],
    /// 3×3 rotation, row-major.
    pub rotation: [[f64; 3]; 3],
    /// Unit quaternion `{w, x, y, z}`.
    pub quaternion: QuaternionInput,
    /// UR rotation vector `θ·u` (rad).
    pub rotation_vector: [f64; 3],
}

impl From<&EffectorPose> for PoseView {
    fn from(pose: &EffectorPose) -> Self {
        let q = UnitQuaternion::from_rotation_matrix(&pose.rotation);
        Self {
            position: pose.position.into(),
            rotation: matrix_rows(&pose.rotation),
            quaternion: QuaternionInput { w: q.w, x: q.i, y: q.j, z: q.k },
            // Not nalgebra's `scaled_axis`, which returns zero for rotations of exactly π (the
            // UR home pose is one); the seed-derived axis-angle handles them.
            rotation_vector: crate::motion::AxisAngle::of_rotation(pose.rotation.matrix())
                .rotation_vector()
                .into(),
        }
    }
}

/// `settle_timeout` when a move body leaves it out (s).
fn default_settle_timeout() -> f64 {
    DEFAULT_SETTLE_TIMEOUT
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
    #[serde(default = "default_settle_timeout")]
    #[schema(minimum = 0.0, maximum = 60.0)]
    pub settle_timeout: f64,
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
    #[schema(schema_with = super::schema::joint_targets)]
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
    #[serde(default = "default_settle_timeout")]
    #[schema(minimum = 0.0, maximum = 60.0)]
    pub settle_timeout: f64,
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
        Ok(MoveRequest {
            target: MoveTarget::Pose { position, rotation },
            duration: self.duration,
            gains: self.gains,
            tolerance: self.tolerance,
            settle_timeout: self.settle_timeout,
        })
    }
}

impl JointMoveBody {
    /// The domain request.
    pub fn to_request(&self) -> MoveRequest {
        MoveRequest {
            target: MoveTarget::Joints(Joints::from(self.joints)),
            duration: self.duration,
            gains: self.gains,
            tolerance: self.tolerance,
            settle_timeout: self.settle_timeout,
        }
    }
}

/// What a move goes to, as the API reports it.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct MoveTargetView {
    /// Target position (m), Cartesian moves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// Target rotation, row-major, when the request gave one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Target joints (rad), joint moves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joints: Option<[f64; 6]>,
}

/// A move and where it is in its lifecycle.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct MoveView {
    /// Move id.
    pub id: u64,
    /// Robot id.
    pub robot: String,
    /// `cartesian` or `joint`.
    pub kind: MoveKind,
    /// `accepted`, `running`, `settling`, `succeeded`, `failed`, `stopped`, `preempted`.
    pub phase: MovePhase,
    /// Whether it has ended.
    pub ended: bool,
    /// Its target.
    pub target: MoveTargetView,
    /// `t_f` (s).
    pub duration: f64,
    /// Session time it was accepted (s).
    pub accepted_at: f64,
    /// Session time it started (s).
    pub started_at: Option<f64>,
    /// Session time it ended (s).
    pub ended_at: Option<f64>,
    /// Final position error (m).
    pub final_position_error: Option<f64>,
    /// Final orientation error, the angle between actual and target (rad).
    pub final_orientation_error: Option<f64>,
    /// Final largest joint error (rad), joint moves.
    pub final_joint_error: Option<f64>,
    /// Why it failed, was stopped or preempted.
    pub reason: Option<String>,
    /// `/v1/robots/{id}/moves/{move_id}`.
    pub href: String,
}

impl MoveView {
    /// The view of a move of robot `robot`.
    pub fn new(robot: &str, status: &MoveStatus) -> Self {
        let target = match status.request.target {
            MoveTarget::Pose { position, rotation } => MoveTargetView {
                position: Some(position.into()),
                rotation: rotation.as_ref().map(matrix_rows),
                joints: None,
            },
            MoveTarget::Joints(q) => {
                MoveTargetView { position: None, rotation: None, joints: Some(q.into()) }
            }
        };
        Self {
            id: status.id,
            robot: robot.to_owned(),
            kind: status.kind,
            phase: status.phase,
            ended: status.phase.is_terminal(),
            target,
            duration: status.request.duration,
            accepted_at: status.accepted_at,
            started_at: status.started_at,
            ended_at: status.ended_at,
            final_position_error: status.final_position_error,
            final_orientation_error: status.final_orientation_error,
            final_joint_error: status.final_joint_error,
            reason: status.reason.clone(),
            href: format!("/v1/robots/{robot}/moves/{}", status.id),
        }
    }
}

/// Joint positions and velocities.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct JointsView {
    /// Measured positions (rad).
    pub position: [f64; 6],
    /// Measured velocities (rad/s).
    pub velocity: [f64; 6],
    /// Commanded velocities this tick (rad/s).
    pub commanded_velocity: [f64; 6],
    /// Commanded positions this tick, `q + q̇·dt` (rad).
    pub commanded_position: [f64; 6],
}

/// Tracking errors of the current tick.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ErrorsView {
    /// `|e_p|` (m).
    pub position: f64,
    /// `|e_o|`.
    pub orientation: f64,
}

/// The move being executed.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct CurrentMoveView {
    /// Move id.
    pub id: u64,
    /// Its phase.
    pub phase: MovePhase,
}

/// One state sample.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StateView {
    /// Robot id.
    pub robot: String,
    /// Session time (s).
    pub time: f64,
    /// Tick number.
    pub tick: u64,
    /// `idle`, `moving`, `stopping`, `fault`.
    pub mode: Mode,
    /// Joints.
    pub joints: JointsView,
    /// Effector pose at the measured joints.
    pub pose: PoseView,
    /// Desired effector pose, during a move.
    pub desired: Option<PoseView>,
    /// Tracking errors.
    pub errors: ErrorsView,
    /// The move being executed.
    pub current_move: Option<CurrentMoveView>,
    /// Measured wall-clock loop period of this tick (s).
    pub loop_period: f64,
    /// Why the session is in fault.
    pub fault: Option<String>,
    /// This tick's command was scaled down or a joint held to respect the joint limits.
    pub clamped: bool,
    /// The arm's own clock when it was read (s): CoppeliaSim's simulation time, the UR
    /// controller's timestamp; null for the built-in simulated arm.
    pub backend_time: Option<f64>,
}

impl StateView {
    /// The view of a sample of robot `robot`.
    pub fn new(robot: &str, s: &StateSample) -> Self {
        Self {
            robot: robot.to_owned(),
            time: s.time,
            tick: s.tick,
            mode: s.mode,
            joints: JointsView {
                position: s.joints.into(),
                velocity: s.joint_velocities.into(),
                commanded_velocity: s.commanded_velocities.into(),
                commanded_position: s.commanded_joints.into(),
            },
            pose: PoseView::from(&s.pose),
            desired: s.desired.as_ref().map(PoseView::from),
            errors: ErrorsView { position: s.position_error, orientation: s.orientation_error },
            current_move: s.current_move.map(|(id, phase)| CurrentMoveView { id, phase }),
            loop_period: s.loop_period,
            fault: s.fault.as_deref().map(str::to_owned),
            clamped: s.clamped,
            backend_time: s.backend_time,
        }
    }
}

/// One robot of the service.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct RobotView {
    /// Robot id.
    pub id: String,
    /// Model name.
    pub model: String,
    /// Backend kind (`sim`, `coppeliasim`, `rtde`).
    pub backend: String,
    /// Control rate (Hz).
    pub rate_hz: f64,
    /// Current mode.
    pub mode: Mode,
    /// Joint speed limits (rad/s).
    pub speed_limits: [f64; 6],
    /// Joint position limits, lower (rad).
    pub position_min: [f64; 6],
    /// Joint position limits, upper (rad).
    pub position_max: [f64; 6],
    /// The model's modified-DH table, for clients that draw the arm.
    pub mdh: MdhView,
    /// `/v1/robots/{id}/state`.
    pub href: String,
}

/// A modified-DH table (Craig): `T_j = Rx(α_{j−1})·Tx(a_{j−1})·Rz(q_j + θ_offset_j)·Tz(r_j)`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct MdhView {
    /// `α_{j−1}` (rad).
    pub alpha_prev: [f64; 6],
    /// `a_{j−1}` (m).
    pub a_prev: [f64; 6],
    /// `r_j` (m).
    pub r: [f64; 6],
    /// `θ_offset_j` (rad).
    pub theta_offset: [f64; 6],
    /// `r7`: the effector point along `z6` (m).
    pub effector_offset: f64,
}

impl From<&crate::model::MdhTable> for MdhView {
    fn from(t: &crate::model::MdhTable) -> Self {
        Self {
            alpha_prev: t.joints.map(|j| j.alpha_prev),
            a_prev: t.joints.map(|j| j.a_prev),
            r: t.joints.map(|j| j.r),
            theta_offset: t.joints.map(|j| j.theta_offset),
            effector_offset: t.effector_offset,
        }
    }
}

/// The dry run of a move.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct PredictionView {
    /// Whether the move would be accepted.
    pub ok: bool,
    /// Why not, when it would be refused (the problem a real submission would get).
    pub problem: Option<super::error::Problem>,
    /// `t_f` (s).
    pub duration: f64,
    /// Step (s).
    pub dt: f64,
    /// Ticks rolled out.
    pub ticks: usize,
    /// Decimated path (at most 200 points).
    pub path: Vec<crate::session::prediction::PathPoint>,
    /// Peak `|q̇|` per joint (rad/s).
    pub peak_joint_speed: [f64; 6],
    /// Speed limits (rad/s).
    pub speed_limit: [f64; 6],
    /// `limit − peak` per joint (rad/s); negative where broken.
    pub speed_margin: [f64; 6],
    /// Smallest distance to a position limit per joint over the path (rad).
    pub position_margin: [f64; 6],
    /// Smallest singular value of `J` along the path.
    pub min_singular_value: f64,
    /// When the move is predicted on target (s).
    pub arrival_time: Option<f64>,
    /// Predicted final position error (m).
    pub final_position_error: f64,
    /// Predicted final orientation error (rad).
    pub final_orientation_error: f64,
    /// Predicted final largest joint error (rad), joint moves.
    pub final_joint_error: Option<f64>,
}

impl PredictionView {
    /// The view of a prediction and its verdict.
    pub fn new(p: &Prediction, verdict: Result<(), SessionError>, model: &crate::model::RobotModel) -> Self {
        Self {
            ok: verdict.is_ok(),
            problem: verdict.err().map(|e| super::error::Problem::from_session(&e)),
            duration: p.duration,
            dt: p.dt,
            ticks: p.ticks,
            path: p.path.clone(),
            peak_joint_speed: p.peak_joint_speed,
            speed_limit: p.speed_limit,
            speed_margin: p.speed_margin(),
            position_margin: p.position_margin(model),
            min_singular_value: p.min_singular_value,
            arrival_time: p.arrival_time,
            final_position_error: p.final_position_error,
            final_orientation_error: p.final_orientation_error,
            final_joint_error: p.final_joint_error,
        }
    }
}

/// `POST /v1/kinematics/forward` and `/jacobian`.
#[derive(Debug, Clone, PartialEq, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"model": "ur10", "joints": [0.0, -1.2, 1.4, -1.8, -1.5, 0.3]}))]
pub struct KinematicsBody {
    /// Model name (default `ur10`).
    #[serde(default = "default_model")]
    #[schema(schema_with = super::schema::model_name)]
    pub model: String,
    /// Joints (rad).
    #[schema(min_items = 6, max_items = 6)]
    pub joints: [f64; 6],
}

fn default_model() -> String {
    "ur10".to_owned()
}

/// Forward kinematics of the effector point.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ForwardView {
    /// Model used.
    pub model: String,
    /// Joints (rad).
    pub joints: [f64; 6],
    /// The effector pose.
    pub pose: PoseView,
}

/// The Jacobian at the effector point.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct JacobianView {
    /// Model used.
    pub model: String,
    /// Joints (rad).
    pub joints: [f64; 6],
    /// 6×6, rows `vx vy vz wx wy wz` (base frame), column j is joint j.
    pub jacobian: [[f64; 6]; 6],
    /// Singular values, largest first.
    pub singular_values: [f64; 6],
}

/// The answer to a stop.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct StopView {
    /// Robot id.
    pub robot: String,
    /// The move being stopped, if one was running.
    pub stopped_move: Option<u64>,
    /// The arm is at rest within this time (s).
    pub rest_within: f64,
}

/// `GET /v1/health`.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct HealthView {
    /// `ok`.
    pub status: String,
    /// urmotion version.
    pub version: String,
    /// Robot ids served.
    pub robots: Vec<String>,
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

/// The `200` answer of a move submission: the ended move (`?wait=true`) or the dry run
/// (`"dry_run": true`).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum MoveOrPrediction {
    /// The ended move.
    Move(MoveView),
    /// The prediction.
    Prediction(PredictionView),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward;
    use crate::model::RobotModel;

    #[test]
    fn every_orientation_form_is_right_at_the_180_degree_home_pose() {
        let model = RobotModel::ur10();
        let pose = forward(&model, &Joints::from(model.home()));
        let view = PoseView::from(&pose);
        let rv = nalgebra::Vector3::from(view.rotation_vector);
        assert!((rv.norm() - std::f64::consts::PI).abs() < 1e-9, "{rv}");
        let back = Rotation3::new(rv);
        assert!((back.matrix() - pose.rotation.matrix()).norm() < 1e-9);
        let q = view.quaternion;
        let from_q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z));
        assert!((from_q.to_rotation_matrix().matrix() - pose.rotation.matrix()).norm() < 1e-12);
    }
}
