//! `GET`/`PUT /v1/robots/{id}/scene`, `POST …/scene/objects`, `DELETE …/scene/objects/{name}`
//! and `POST …/scene/check` (docs/collision.md). Thin: the scene is checked by
//! `collision::Scene`, held and swapped by the session under its one lock.

use axum::Json;
use axum::extract::State;
use axum::http::StatusCode;

use super::AppState;
use super::error::{AppError, Problem};
use super::extract::{ApiJson, ApiPath, Robot};
use super::wire::{CheckInput, CheckView, ObjectInput, ObjectView, SceneInput, SceneView};
use crate::kinematics::Joints;
use crate::session::SessionError;

/// The scene every move of the robot is checked against.
#[utoipa::path(get, path = "/v1/robots/{id}/scene", tag = "scene",
    params(("id" = String, Path, description = "Robot id")),
    responses(
        (status = 200, description = "The scene in force", body = SceneView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn get_scene(Robot { session, .. }: Robot) -> Json<SceneView> {
    let (scene, generation) = session.scene();
    Json(SceneView::new(&scene, generation))
}

/// Replaces the scene (objects, padding, allowed pairs). A move in its preflight is refused
/// `busy` (scene changed) and may be sent again; a running move is not stopped.
#[utoipa::path(put, path = "/v1/robots/{id}/scene", tag = "scene",
    params(("id" = String, Path, description = "Robot id")),
    request_body = SceneInput,
    responses(
        (status = 200, description = "Set; the scene in force", body = SceneView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A field is wrong (named in `field`); nothing changed", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn put_scene(
    Robot { session, .. }: Robot,
    ApiJson(body): ApiJson<SceneInput>,
) -> Result<Json<SceneView>, AppError> {
    let scene = body.to_scene()?;
    let (scene, generation) = session.update_scene(|_| Ok(scene))?;
    Ok(Json(SceneView::new(&scene, generation)))
}

/// Adds one object; a name already in the scene is refused.
#[utoipa::path(post, path = "/v1/robots/{id}/scene/objects", tag = "scene",
    params(("id" = String, Path, description = "Robot id")),
    request_body = ObjectInput,
    responses(
        (status = 201, description = "Added; the object as held", body = ObjectView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "A field is wrong, or the name is taken; nothing changed", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn post_object(
    Robot { session, .. }: Robot,
    ApiJson(body): ApiJson<ObjectInput>,
) -> Result<(StatusCode, Json<ObjectView>), AppError> {
    let object = body.to_object("object")?;
    let name = object.name.clone();
    let (scene, _) = session.update_scene(|scene| Ok(scene.with_object(object)?))?;
    let view = scene.objects().iter().find(|o| o.name == name.trim()).map(ObjectView::new);
    view.map(|v| (StatusCode::CREATED, Json(v)))
        .ok_or_else(|| AppError::Internal("the added object is missing".into()))
}

/// Removes one object (and the allowed pairs naming it).
#[utoipa::path(delete, path = "/v1/robots/{id}/scene/objects/{name}", tag = "scene",
    params(("id" = String, Path, description = "Robot id"), ("name" = String, Path, description = "Object name")),
    responses(
        (status = 200, description = "Removed; the scene in force", body = SceneView),
        (status = 404, description = "No such robot or object", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn delete_object(
    State(state): State<AppState>,
    ApiPath((id, name)): ApiPath<(String, String)>,
) -> Result<Json<SceneView>, AppError> {
    let (scene, generation) = state.robot(&id)?.remove_object(&name)?;
    Ok(Json(SceneView::new(&scene, generation)))
}

/// The arm and the scene at some joints (the arm's own when absent): whether anything is
/// closer than `padding`, the clearance, the closest pair and every shape, in the base frame.
/// Changes nothing.
#[utoipa::path(post, path = "/v1/robots/{id}/scene/check", tag = "scene",
    params(("id" = String, Path, description = "Robot id")),
    request_body = CheckInput,
    responses(
        (status = 200, description = "The check", body = CheckView),
        (status = 404, description = "No such robot", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Joints not finite", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn check_scene(
    Robot { session, .. }: Robot,
    ApiJson(body): ApiJson<CheckInput>,
) -> Result<Json<CheckView>, AppError> {
    if let Some(q) = body.joints {
        if !q.iter().all(|x| x.is_finite()) {
            return Err(SessionError::invalid("joints", "must be six finite numbers (rad)").into());
        }
    }
    let (world, posture, closest) = session.check_scene(body.joints.map(Joints::from));
    let joints = body.joints.unwrap_or_else(|| session.state().joints.into());
    Ok(Json(CheckView::new(&world, &posture, &closest, joints)))
}
