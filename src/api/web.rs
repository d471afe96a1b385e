//! The dashboard's files, embedded at build time from `clients/web` (see `build.rs`).

use axum::extract::Path;
use axum::http::{HeaderValue, header};
use axum::response::{Html, IntoResponse, Response};

include!(concat!(env!("OUT_DIR"), "/web_assets.rs"));

fn content_type(path: &str) -> &'static str {
    match path.rsplit('.').next() {
        Some("html") => "text/html; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("json") => "application/json",
        _ => "application/octet-stream",
    }
}

fn asset(path: &str) -> Option<&'static [u8]> {
    WEB_ASSETS.iter().find(|(p, _)| *p == path).map(|(_, bytes)| *bytes)
}

/// `/`: the dashboard, or a page that says how to build it.
pub async fn index() -> Response {
    match asset("/index.html") {
        Some(bytes) => ([(header::CONTENT_TYPE, "text/html; charset=utf-8")], bytes).into_response(),
        None => Html(format!(
            include_str!("dashboard_missing.html"),
            reason = WEB_MISSING.unwrap_or("no assets were embedded")
        ))
        .into_response(),
    }
}

/// `/assets/{*path}`: the bundled scripts and styles (content-hashed names: cached for good).
pub async fn assets(Path(path): Path<String>) -> Response {
    let url = format!("/assets/{path}");
    match asset(&url) {
        Some(bytes) => {
            let mut response = ([(header::CONTENT_TYPE, content_type(&url))], bytes).into_response();
            response.headers_mut().insert(
                header::CACHE_CONTROL,
                HeaderValue::from_static("public, max-age=31536000, immutable"),
            );
            response
        }
        None => super::error::AppError::NoRoute { path: url }.into_response(),
    }
}

/// Whether the dashboard is embedded.
pub fn available() -> bool {
    WEB_MISSING.is_none() && asset("/index.html").is_some()
}
