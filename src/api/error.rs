//! Errors at the HTTP edge: every failure becomes `application/problem+json` (RFC 9457) with a
//! stable `code`, including the framework's own rejections (bad JSON, oversized bodies,
//! unknown routes).

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

use crate::session::SessionError;

/// An RFC 9457 problem document.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[schema(example = json!({
    "type": "urn:urmotion:problem:busy", "title": "A move is running", "status": 409,
    "detail": "move 3 is still running; wait for it to end, stop it, or send \"preempt\": true to replace it",
    "code": "busy", "active_move": 3
}))]
pub struct Problem {
    /// `urn:urmotion:problem:<code>`.
    #[serde(rename = "type")]
    pub kind: String,
    /// A short summary of the problem type.
    pub title: String,
    /// The HTTP status.
    pub status: u16,
    /// What was wrong and how to fix it.
    pub detail: String,
    /// Stable machine-readable code.
    pub code: String,
    /// The offending field, for `invalid_request`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// The joint (1–6), for `joint_limit` and `joint_speed_limit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint: Option<usize>,
    /// The shortest duration that respects the speed limits (s), for `joint_speed_limit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shortest_duration: Option<f64>,
    /// The running move, for `busy`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub active_move: Option<u64>,
}

impl Problem {
    /// A problem with no extension fields.
    pub fn new(status: StatusCode, code: &str, title: &str, detail: impl Into<String>) -> Self {
        Self {
            kind: format!("urn:urmotion:problem:{code}"),
            title: title.to_owned(),
            status: status.as_u16(),
            detail: detail.into(),
            code: code.to_owned(),
            field: None,
            joint: None,
            shortest_duration: None,
            active_move: None,
        }
    }

    /// The problem of a session refusal.
    pub fn from_session(e: &SessionError) -> Self {
        let (status, title) = match e {
            SessionError::InvalidRequest { .. } => (StatusCode::UNPROCESSABLE_ENTITY, "Invalid request"),
            SessionError::UnreachableTarget { .. } | SessionError::Control(_) => {
                (StatusCode::UNPROCESSABLE_ENTITY, "The arm cannot reach the target")
            }
            SessionError::JointLimit { .. } => {
                (StatusCode::UNPROCESSABLE_ENTITY, "A joint would leave its range")
            }
            SessionError::JointSpeedLimit { .. } => {
                (StatusCode::UNPROCESSABLE_ENTITY, "A joint would exceed its speed limit")
            }
            SessionError::Busy { .. } => (StatusCode::CONFLICT, "A move is running"),
            SessionError::Servoing => (StatusCode::CONFLICT, "A Servo stream is commanding the arm"),
            SessionError::MoveNotFound { .. } => (StatusCode::NOT_FOUND, "No such move"),
            SessionError::BackendFault { .. } => (StatusCode::SERVICE_UNAVAILABLE, "The robot is in fault"),
            SessionError::FaultNotCleared { .. } => (StatusCode::CONFLICT, "The fault is not cleared"),
            SessionError::RateLimited { .. } => (StatusCode::TOO_MANY_REQUESTS, "Too many moves"),
            SessionError::ShutDown => (StatusCode::SERVICE_UNAVAILABLE, "The robot session has shut down"),
        };
        let mut p = Self::new(status, e.code(), title, e.to_string());
        match e {
            SessionError::InvalidRequest { field, .. } => p.field = Some(field.clone()),
            SessionError::JointLimit { joint, .. } => p.joint = Some(*joint),
            SessionError::JointSpeedLimit { joint, shortest_duration, .. } => {
                p.joint = Some(*joint);
                p.shortest_duration = *shortest_duration;
            }
            SessionError::Busy { active } => p.active_move = Some(*active),
            _ => {}
        }
        p
    }
}

/// Every way an HTTP request can fail.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// The session refused.
    #[error(transparent)]
    Session(#[from] SessionError),
    /// No robot of that id.
    #[error("no robot `{id}`; robots: {known}")]
    UnknownRobot {
        /// Asked for.
        id: String,
        /// What exists, comma-separated.
        known: String,
    },
    /// A request body or query that does not parse.
    #[error("{detail}")]
    BadRequest {
        /// What is wrong.
        detail: String,
        /// The field, when known.
        field: Option<String>,
        /// `400` for malformed JSON, `415` for a wrong content type, `422` for wrong fields.
        status: StatusCode,
    },
    /// The body is over the limit.
    #[error("the request body is larger than the {limit} byte limit")]
    PayloadTooLarge {
        /// The limit (bytes).
        limit: usize,
    },
    /// No such route.
    #[error("no route {path}; the API is under /v1 (see /openapi.json)")]
    NoRoute {
        /// The path asked for.
        path: String,
    },
    /// A client holds too many streams.
    #[error("this client already holds {limit} state streams; close one (or share one) first")]
    TooManyStreams {
        /// The limit.
        limit: usize,
    },
    /// No valid bearer token.
    #[error(transparent)]
    Unauthorized(#[from] super::auth::AuthError),
    /// Something that should not happen.
    #[error("internal error: {0}")]
    Internal(String),
}

impl AppError {
    /// The problem document of this error.
    pub fn problem(&self) -> Problem {
        match self {
            Self::Session(e) => Problem::from_session(e),
            Self::UnknownRobot { .. } => {
                Problem::new(StatusCode::NOT_FOUND, "not_found", "No such robot", self.to_string())
            }
            Self::BadRequest { field, status, .. } => {
                let title = match *status {
                    StatusCode::BAD_REQUEST => "Malformed request",
                    StatusCode::UNSUPPORTED_MEDIA_TYPE => "Unsupported media type",
                    _ => "Invalid request",
                };
                let code = if *status == StatusCode::UNSUPPORTED_MEDIA_TYPE {
                    "unsupported_media_type"
                } else {
                    "invalid_request"
                };
                let mut p = Problem::new(*status, code, title, self.to_string());
                p.field = field.clone();
                p
            }
            Self::PayloadTooLarge { .. } => Problem::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                "payload_too_large",
                "Request body too large",
                self.to_string(),
            ),
            Self::NoRoute { .. } => {
                Problem::new(StatusCode::NOT_FOUND, "not_found", "No such route", self.to_string())
            }
            Self::TooManyStreams { .. } => Problem::new(
                StatusCode::TOO_MANY_REQUESTS,
                "too_many_streams",
                "Too many streams",
                self.to_string(),
            ),
            Self::Unauthorized(_) => {
                Problem::new(StatusCode::UNAUTHORIZED, "unauthorized", "Unauthorized", self.to_string())
            }
            Self::Internal(_) => Problem::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                "Internal error",
                self.to_string(),
            ),
        }
    }
}

/// Writes a problem document with its status and content type.
pub fn problem_response(problem: &Problem) -> Response {
    let status = StatusCode::from_u16(problem.status).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    let body = serde_json::to_vec(problem).unwrap_or_default();
    let mut response = (status, body).into_response();
    response.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/problem+json"));
    response
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        if let Self::Internal(message) = &self {
            tracing::error!(%message, "internal error");
        }
        let mut response = problem_response(&self.problem());
        if matches!(self, Self::Unauthorized(_)) {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer realm=\"urmotion\""));
        }
        response
    }
}
