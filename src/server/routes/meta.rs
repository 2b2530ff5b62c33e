//! `GET /healthz`, `GET /metrics`, `GET /openapi.json`, and the JSON answers
//! for unknown routes and wrong methods.

use std::sync::Arc;

use axum::extract::State;
use axum::http::{HeaderValue, StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};

use crate::server::error::{ApiError, ErrorCode};
use crate::server::state::AppState;

/// The OpenAPI 3.1 description of every route, kept next to the handlers.
pub const OPENAPI_JSON: &str = include_str!("../openapi.json");

/// Liveness: 200 with the version once the listener is up.
pub async fn healthz() -> Response {
    let body = format!("{{\"status\":\"ok\",\"version\":\"{}\"}}", env!("CARGO_PKG_VERSION"));
    with_type(body, "application/json")
}

/// Prometheus text exposition.
pub async fn metrics(State(app): State<Arc<AppState>>) -> Response {
    with_type(app.prometheus.render(), "text/plain; version=0.0.4; charset=utf-8")
}

/// The OpenAPI document.
pub async fn openapi() -> Response {
    with_type(OPENAPI_JSON.to_string(), "application/json")
}

/// 404 in the error shape.
pub async fn not_found(uri: Uri) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        ErrorCode::NotFound,
        format!("no route {}; see GET /openapi.json", uri.path()),
    )
}

/// 405 in the error shape.
pub async fn method_not_allowed(uri: Uri) -> ApiError {
    ApiError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        ErrorCode::MethodNotAllowed,
        format!("wrong method for {}; see GET /openapi.json", uri.path()),
    )
}

fn with_type(body: String, content_type: &'static str) -> Response {
    let mut response = (StatusCode::OK, body).into_response();
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
    response
}
