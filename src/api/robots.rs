//! `GET /v1/robots`, `GET /v1/robots/{id}/state`, `POST /v1/robots/{id}/clear_fault`.

use axum::Json;
use axum::extract::State;

use super::AppState;
use super::error::{AppError, Problem};
use super::extract::{ApiPath, Robot};
use super::wire::{RobotView, StateView};

/// Every robot the service holds.
#[utoipa::path(get, path = "/v1/robots", tag = "robots",
    responses((status = 200, description = "The robots", body = Vec<RobotView>)))]
pub async fn list_robots(State(state): State<AppState>) -> Json<Vec<RobotView>> {
    Json(
        state
            .robots()
            .map(|(id, session)| {
                let limits = session.model().limits();
                RobotView {
                    id: id.clone(),
                    model: session.info().model.to_owned(),
                    backend: session.info().backend.to_owned(),
                    rate_hz: session.info().rate_hz,
                    mode: session.state().mode.into(),
                    speed_limits: limits.speed_max,
                    position_min: limits.position_min,
                    position_max: limits.position_max,
                    mdh: super::wire::MdhView::from(session.model().table()),
                    href: format!("/v1/robots/{id}/state"),
                }
            })
            .collect(),
    )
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
