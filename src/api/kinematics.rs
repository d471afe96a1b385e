//! `POST /v1/kinematics/forward` and `/jacobian`: stateless, for any model.

use axum::Json;
use nalgebra::Matrix6;

use super::error::{AppError, Problem};
use super::extract::ApiJson;
use super::wire::{ForwardView, JacobianView, KinematicsBody, PoseView, all_finite};
use crate::kinematics::{Joints, forward_and_jacobian};
use crate::model::{RobotModel, known_model_names};
use crate::session::SessionError;

/// The model and joints a kinematics request names, checked: both faces call this.
pub fn resolve(model: &str, joints: &[f64; 6]) -> Result<(RobotModel, Joints), SessionError> {
    let found = RobotModel::named(model).map_err(|_| {
        SessionError::invalid(
            "model",
            format!("unknown model `{model}`; known models: {}", known_model_names().join(", ")),
        )
    })?;
    if !all_finite(joints) {
        return Err(SessionError::invalid("joints", "must be six finite joint angles in radians"));
    }
    Ok((found, Joints::from(*joints)))
}

/// The Jacobian at `q` and its singular values, largest first.
pub fn jacobian_and_singular_values(model: &RobotModel, q: &Joints) -> (Matrix6<f64>, [f64; 6]) {
    let (_, j) = forward_and_jacobian(model, q);
    let mut sv: [f64; 6] = j.singular_values().into();
    sv.sort_by(|a, b| b.total_cmp(a));
    (j, sv)
}

/// Forward kinematics of the effector point O7.
#[utoipa::path(post, path = "/v1/kinematics/forward", tag = "kinematics",
    request_body = KinematicsBody,
    responses(
        (status = 200, description = "The pose", body = ForwardView),
        (status = 422, description = "Unknown model or bad joints", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn forward(ApiJson(body): ApiJson<KinematicsBody>) -> Result<Json<ForwardView>, AppError> {
    let (model, q) = resolve(&body.model, &body.joints)?;
    let (pose, _) = forward_and_jacobian(&model, &q);
    Ok(Json(ForwardView { model: body.model, joints: body.joints, pose: PoseView::from(&pose) }))
}

/// The 6×6 Jacobian at the effector point (rows `vx vy vz wx wy wz`, base frame).
#[utoipa::path(post, path = "/v1/kinematics/jacobian", tag = "kinematics",
    request_body = KinematicsBody,
    responses(
        (status = 200, description = "The Jacobian", body = JacobianView),
        (status = 422, description = "Unknown model or bad joints", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn jacobian(ApiJson(body): ApiJson<KinematicsBody>) -> Result<Json<JacobianView>, AppError> {
    let (model, q) = resolve(&body.model, &body.joints)?;
    let (j, sv) = jacobian_and_singular_values(&model, &q);
    Ok(Json(JacobianView {
        model: body.model,
        joints: body.joints,
        jacobian: std::array::from_fn(|r| std::array::from_fn(|c| j[(r, c)])),
        singular_values: sv,
    }))
}
