//! Extractors whose rejections are problem+json: JSON bodies (with the path of the bad field),
//! queries and path parameters.

use axum::extract::rejection::BytesRejection;
use axum::extract::{FromRequest, FromRequestParts, Path, Query, Request};
use axum::http::StatusCode;
use axum::http::request::Parts;
use bytes::Bytes;
use serde::de::DeserializeOwned;

use super::error::AppError;

/// The body limit (bytes); `DefaultBodyLimit` is set to this in [`super::app`].
pub const BODY_LIMIT: usize = 1 << 20;

/// A JSON body. Malformed JSON is 400, a wrong field 422 naming the field, too large 413.
#[derive(Debug, Clone, Copy)]
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = AppError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        let bytes = Bytes::from_request(req, state).await.map_err(|rejection| match rejection {
            BytesRejection::FailedToBufferBody(e) if e.status() == StatusCode::PAYLOAD_TOO_LARGE => {
                AppError::PayloadTooLarge { limit: BODY_LIMIT }
            }
            other => AppError::BadRequest {
                detail: other.body_text(),
                field: None,
                status: StatusCode::BAD_REQUEST,
            },
        })?;
        parse_json(&bytes).map(ApiJson)
    }
}

/// Parses a JSON body, naming the field that is wrong.
pub fn parse_json<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, AppError> {
    if bytes.iter().all(u8::is_ascii_whitespace) {
        return Err(AppError::BadRequest {
            detail: "the request body is empty; send a JSON object (Content-Type: application/json)".into(),
            field: None,
            status: StatusCode::BAD_REQUEST,
        });
    }
    let deserializer = &mut serde_json::Deserializer::from_slice(bytes);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        // serde_json reports an array longer than a fixed-size field as "trailing characters",
        // a syntax error; if the body is valid JSON, read it again as a value to name the field.
        if inner.classify() == serde_json::error::Category::Syntax {
            if let Ok(value) = serde_json::from_slice::<serde_json::Value>(bytes) {
                if let Err(e) = serde_path_to_error::deserialize::<_, T>(value) {
                    let field = e.path().to_string();
                    let field = if field == "." { "body".to_owned() } else { field };
                    return AppError::BadRequest {
                        detail: format!("{field}: {}", e.into_inner()),
                        field: Some(field),
                        status: StatusCode::UNPROCESSABLE_ENTITY,
                    };
                }
            }
        }
        match inner.classify() {
            serde_json::error::Category::Syntax
            | serde_json::error::Category::Eof
            | serde_json::error::Category::Io => AppError::BadRequest {
                detail: format!("the body is not valid JSON: {inner}"),
                field: None,
                status: StatusCode::BAD_REQUEST,
            },
            serde_json::error::Category::Data => {
                let field = if path == "." { "body".to_owned() } else { path };
                AppError::BadRequest {
                    detail: format!("{field}: {inner}"),
                    field: Some(field),
                    status: StatusCode::UNPROCESSABLE_ENTITY,
                }
            }
        }
    })
}

/// A query string, rejected as problem+json.
#[derive(Debug, Clone, Copy)]
pub struct ApiQuery<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiQuery<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, _state: &S) -> Result<Self, Self::Rejection> {
        Query::<T>::try_from_uri(&parts.uri).map(|Query(q)| ApiQuery(q)).map_err(|e| AppError::BadRequest {
            detail: format!("query: {}", e.body_text()),
            field: Some("query".into()),
            status: StatusCode::UNPROCESSABLE_ENTITY,
        })
    }
}

/// Path parameters, rejected as problem+json.
#[derive(Debug, Clone)]
pub struct ApiPath<T>(pub T);

impl<S, T> FromRequestParts<S> for ApiPath<T>
where
    T: DeserializeOwned + Send,
    S: Send + Sync,
{
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Self::Rejection> {
        Path::<T>::from_request_parts(parts, state).await.map(|Path(p)| ApiPath(p)).map_err(|e| {
            AppError::BadRequest {
                detail: format!("path: {}", e.body_text()),
                field: Some("path".into()),
                status: StatusCode::BAD_REQUEST,
            }
        })
    }
}

/// The robot named by the `{id}` path parameter: looked up before the body is read, so an
/// unknown robot is a 404 whatever the body says.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Robot id.
    pub id: String,
    /// Its session.
    pub session: crate::session::Session,
}

impl FromRequestParts<super::AppState> for Robot {
    type Rejection = AppError;

    async fn from_request_parts(parts: &mut Parts, state: &super::AppState) -> Result<Self, Self::Rejection> {
        #[derive(serde::Deserialize)]
        struct Id {
            id: String,
        }
        let ApiPath(Id { id }) = ApiPath::<Id>::from_request_parts(parts, state).await?;
        let session = state.robot(&id)?;
        Ok(Self { id, session })
    }
}
