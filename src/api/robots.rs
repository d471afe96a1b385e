//! `GET /v1/robots`, `GET /v1/robots/{id}/state`, `POST /v1/robots/{id}/clear_fault`,
//! `PUT /v1/robots/{id}/tcp` and `/payload`.

use axum::Json;
use axum::extract::State;

use super::AppState;
use super::error::{AppError, Problem};
use super::extract::{ApiJson, ApiPath, Robot};
use super::wire::{PayloadBody, RobotView, StateView, TcpBody};
use crate::model::{Payload, Tool};
use crate::session::{Session, SessionError};

/// Every robot the service holds.
#[utoipa::path(get, path = "/v1/robots", tag = "robots",
    responses((status = 200, description = "The robots", body = Vec<RobotView>)))]
pub async fn list_robots(State(state): State<AppState>) -> Json<Vec<RobotView>> {
    Json(state.robots().map(|(id, session)| RobotView::new(id, session)).collect())
}

/// The tool, checked: what both faces set.
pub fn tool_of(tcp: &[f64; 6]) -> Result<Tool, SessionError> {
    Tool::new(*tcp).map_err(|e| SessionError::invalid(e.field(), e.to_string()))
}

/// The payload, checked against the robot's rated payload: what both faces set.
pub fn payload_of(session: &Session, mass: f64, cog: Option<[f64; 3]>) -> Result<Payload, SessionError> {
    let model = session.model();
    Payload::new(mass, cog.unwrap_or_default(), model.spec().rated_payload_kg, model.name())
        .map_err(|e| SessionError::invalid(e.field(), e.to_string()))
}

/// Sets the robot's TCP: from then on every pose (state, targets, errors, dry runs) is the
/// TCP's. The arm must be idle (`409 busy` otherwise); over RTDE the controller's program is
/// restarted with `set_tcp`, so the controller's `actual_TCP_pose` agrees.
#[utoipa::path(put, path = "/v1/robots/{id}/tcp", tag = "robots",
    params(("id" = String, Path, description = "Robot id")),
    request_body = TcpBody,
    responses(
        (status = 200, description = "Set; the robot as it is now", body = RobotView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The arm is moving or servoing (`busy`)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Not a TCP", body = Problem, content_type = "application/problem+json"),
        (status = 503, description = "In fault, or the backend refused it", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn put_tcp(
    Robot { id, session }: Robot,
    ApiJson(body): ApiJson<TcpBody>,
) -> Result<Json<RobotView>, AppError> {
    session.set_tooling(Some(tool_of(&body.tcp)?), None).await?;
    Ok(Json(RobotView::new(&id, &session)))
}

/// Sets the payload (mass and centre of gravity), sent to the controller (`set_payload`).
#[utoipa::path(put, path = "/v1/robots/{id}/payload", tag = "robots",
    params(("id" = String, Path, description = "Robot id")),
    request_body = PayloadBody,
    responses(
        (status = 200, description = "Set; the robot as it is now", body = RobotView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "The arm is moving or servoing (`busy`)", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Negative, beyond the rated payload, or not finite", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn put_payload(
    Robot { id, session }: Robot,
    ApiJson(body): ApiJson<PayloadBody>,
) -> Result<Json<RobotView>, AppError> {
    session.set_tooling(None, Some(payload_of(&session, body.mass, body.cog)?)).await?;
    Ok(Json(RobotView::new(&id, &session)))
}

/// The latest state sample of a robot.
#[utoipa::path(get, path = "/v1/robots/{id}/state", tag = "robots",
    params(("id" = String, Path, description = "Robot id")),
    responses(
        (status = 200, description = "The latest sample", body = StateView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_state(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Json<StateView>, AppError> {
    let session = state.robot(&id)?;
    Ok(Json(StateView::new(&id, &session.state())))
}

/// Leaves `fault` once the arm can be commanded again: the backend reconnects if needed and
/// (RTDE) sends its controller program again. Not in fault: nothing to do, the state is
/// returned. Otherwise `409 fault_not_cleared` says what still prevents it (a protective stop,
/// power off, …) and nothing moves.
#[utoipa::path(post, path = "/v1/robots/{id}/clear_fault", tag = "robots",
    params(("id" = String, Path, description = "Robot id")),
    responses(
        (status = 200, description = "Not in fault (any more); the latest sample", body = StateView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Still in fault, with the reason", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn clear_fault(Robot { id, session }: Robot) -> Result<Json<StateView>, AppError> {
    session.clear_fault().await?;
    Ok(Json(StateView::new(&id, &session.state())))
}
