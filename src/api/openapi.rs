//! The OpenAPI document, generated from the handlers and wire types (utoipa). The committed
//! copy in `openapi/openapi.json` is checked against it by `tests/openapi.rs`.

use utoipa::OpenApi;

use super::error::Problem;
use super::wire::*;
use super::{kinematics, meta, moves, robots, streams};
use crate::motion::Gains;
use crate::motion::target::{PoseInput, QuaternionInput};
use crate::session::prediction::PathPoint;
use crate::session::{Mode, MoveKind, MovePhase, Tolerance};

#[derive(OpenApi)]
#[openapi(
    info(
        title = "urmotion",
        description = "A motion service for Universal Robots arms: the seed's Cartesian control loop over HTTP. \
                       SI units throughout (m, rad, s). Errors are application/problem+json with a stable `code`."
    ),
    paths(
        meta::health, robots::list_robots, robots::get_state, robots::clear_fault,
        moves::post_move, moves::get_move, moves::post_joint_move, moves::stop,
        streams::events, streams::ws,
        kinematics::forward, kinematics::jacobian,
        meta::metrics, meta::openapi,
    ),
    components(schemas(
        Problem, PoseInput, QuaternionInput, PoseView, MoveBody, JointMoveBody, MoveView, MoveTargetView, MoveOrPrediction,
        StateView, JointsView, ErrorsView, CurrentMoveView, RobotView, MdhView, PredictionView, PathPoint,
        KinematicsBody, ForwardView, JacobianView, StopView, HealthView, Gains, Tolerance, Mode, MovePhase, MoveKind,
    )),
    tags(
        (name = "robots", description = "The robots and their state"),
        (name = "moves", description = "Moves, joint moves and stop"),
        (name = "streams", description = "Live state and lifecycle events"),
        (name = "kinematics", description = "Stateless kinematics of any model"),
        (name = "service", description = "Health, metrics, this document"),
    )
)]
struct ApiDoc;

/// The document as pretty JSON (what `/openapi.json` serves and `openapi/openapi.json` holds).
pub fn document() -> String {
    let mut text = ApiDoc::openapi().to_pretty_json().unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    text.push('\n');
    text
}
