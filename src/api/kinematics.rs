//! `POST /v1/kinematics/forward`, `/jacobian` and `/inverse`: stateless, for any model and TCP.

use axum::Json;
use nalgebra::Matrix6;

use super::error::{AppError, Problem};
use super::extract::ApiJson;
use super::wire::{
    ForwardView, InverseBody, InverseView, JacobianView, KinematicsBody, PoseInput, PoseView, all_finite,
};
use crate::kinematics::{EffectorPose, IkSolutions, Joints, forward_and_jacobian, inverse as solve_inverse};
use crate::model::{RobotModel, known_model_names};
use crate::session::SessionError;

/// The model (with its TCP) a kinematics request names, checked: both faces call this.
pub fn model_with_tool(model: &str, tcp: Option<&[f64; 6]>) -> Result<RobotModel, SessionError> {
    let found = RobotModel::named(model).map_err(|_| {
        SessionError::invalid(
            "model",
            format!("unknown model `{model}`; known models: {}", known_model_names().join(", ")),
        )
    })?;
    match tcp {
        None => Ok(found),
        Some(tcp) => Ok(found.with_tool(super::robots::tool_of(tcp)?)),
    }
}

/// The model and joints a kinematics request names, checked: both faces call this.
pub fn resolve(
    model: &str,
    joints: &[f64; 6],
    tcp: Option<&[f64; 6]>,
) -> Result<(RobotModel, Joints), SessionError> {
    let found = model_with_tool(model, tcp)?;
    if !all_finite(joints) {
        return Err(SessionError::invalid("joints", "must be six finite joint angles in radians"));
    }
    Ok((found, Joints::from(*joints)))
}

/// Every IK solution of a TCP pose (no orientation given: the identity), nearest `near` first:
/// both faces call this. An unreachable pose is `unreachable_target` saying why.
pub fn inverse_kinematics(
    model: &RobotModel,
    pose: &PoseInput,
    near: Option<&[f64; 6]>,
) -> Result<IkSolutions, SessionError> {
    let (position, rotation) = pose.validate("pose")?;
    let pose = EffectorPose { position, rotation: rotation.unwrap_or_else(nalgebra::Rotation3::identity) };
    let near = match near {
        Some(q) if !all_finite(q) => {
            return Err(SessionError::invalid("near", "must be six finite joint angles in radians"));
        }
        Some(q) => Some(Joints::from(*q)),
        None => None,
    };
    solve_inverse(model, &pose, near.as_ref())
        .map_err(|e| SessionError::UnreachableTarget { detail: format!("pose: {e}") })
}

/// The Jacobian at `q` and its singular values, largest first.
pub fn jacobian_and_singular_values(model: &RobotModel, q: &Joints) -> (Matrix6<f64>, [f64; 6]) {
    let (_, j) = forward_and_jacobian(model, q);
    let mut sv: [f64; 6] = j.singular_values().into();
    sv.sort_by(|a, b| b.total_cmp(a));
    (j, sv)
}

/// Forward kinematics of the TCP (the flange, the seed's O7, when no `tcp` is given).
#[utoipa::path(post, path = "/v1/kinematics/forward", tag = "kinematics",
    request_body = KinematicsBody,
    responses(
        (status = 200, description = "The pose", body = ForwardView),
        (status = 422, description = "Unknown model or bad joints", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn forward(ApiJson(body): ApiJson<KinematicsBody>) -> Result<Json<ForwardView>, AppError> {
    let (model, q) = resolve(&body.model, &body.joints, body.tcp.as_ref())?;
    let (pose, _) = forward_and_jacobian(&model, &q);
    Ok(Json(ForwardView { model: body.model, joints: body.joints, pose: PoseView::from(&pose) }))
}

/// The 6×6 Jacobian at the TCP (rows `vx vy vz wx wy wz`, base frame).
#[utoipa::path(post, path = "/v1/kinematics/jacobian", tag = "kinematics",
    request_body = KinematicsBody,
    responses(
        (status = 200, description = "The Jacobian", body = JacobianView),
        (status = 422, description = "Unknown model or bad joints", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn jacobian(ApiJson(body): ApiJson<KinematicsBody>) -> Result<Json<JacobianView>, AppError> {
    let (model, q) = resolve(&body.model, &body.joints, body.tcp.as_ref())?;
    let (j, sv) = jacobian_and_singular_values(&model, &q);
    Ok(Json(JacobianView {
        model: body.model,
        joints: body.joints,
        jacobian: std::array::from_fn(|r| std::array::from_fn(|c| j[(r, c)])),
        singular_values: sv,
    }))
}

/// Every inverse-kinematics solution of a TCP pose, in closed form (up to 8: shoulder, elbow
/// and wrist branches), each joint in (−π, π], nearest `near` first when given. At the wrist
/// singularity (`q5 ≈ 0`) the free `q6` is `near`'s and the solution says `singularity`.
#[utoipa::path(post, path = "/v1/kinematics/inverse", tag = "kinematics",
    request_body = InverseBody,
    responses(
        (status = 200, description = "The solutions", body = InverseView),
        (status = 422, description = "Unknown model, bad pose, or unreachable (`unreachable_target`, saying why)", body = Problem, content_type = "application/problem+json"),
    ))]
pub async fn inverse(ApiJson(body): ApiJson<InverseBody>) -> Result<Json<InverseView>, AppError> {
    let model = model_with_tool(&body.model, body.tcp.as_ref())?;
    let solutions = inverse_kinematics(&model, &body.pose, body.near.as_ref())?;
    Ok(Json(InverseView::new(&body.model, &solutions, body.near.is_some())))
}
