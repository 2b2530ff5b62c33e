//! The HTTP handlers, one file per protocol.

pub mod meta;
pub mod openrlhf;
pub mod rewards;

use std::sync::Arc;

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

use super::body::PooledBody;
use super::error::{ApiError, ErrorCode};
use super::state::AppState;

/// Run a parse-and-score closure: inline for small bodies, on tokio's
/// blocking pool (with the closure told to use all cores) for large ones, so
/// that a 2,560-item batch never stalls the async workers. Large bodies are
/// taken in arrival order through `AppState::large_body_gate`.
pub(crate) async fn run_sized<F>(app: Arc<AppState>, body: PooledBody, work: F) -> Result<Response, ApiError>
where
    F: FnOnce(&AppState, &[u8], bool) -> Result<Response, ApiError> + Send + 'static,
{
    if body.len() >= app.parallel_min_bytes {
        // FIFO admission: one large body at a time, with all cores (see LARGE_BODIES_AT_ONCE).
        let permit = app.large_body_gate.clone().acquire_owned().await.map_err(|e| {
            ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, ErrorCode::Internal, format!("scoring gate closed: {e}"))
        })?;
        tokio::task::spawn_blocking(move || {
            let answer = work(&app, &body, true);
            drop(permit);
            answer
        })
            .await
            .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, ErrorCode::Internal, format!("scoring task failed: {e}")))?
    } else {
        work(&app, &body, false)
    }
}

/// A 200 JSON response.
pub(crate) fn json_response<T: Serialize>(value: &T) -> Result<Response, ApiError> {
    json_response_sized(value, 128)
}

/// A 200 JSON response written into a buffer of `capacity` bytes (a good
/// guess saves the regrowing copies of a 2,560-score answer).
pub(crate) fn json_response_sized<T: Serialize>(value: &T, capacity: usize) -> Result<Response, ApiError> {
    let mut bytes = Vec::with_capacity(capacity);
    serde_json::to_writer(&mut bytes, value).map_err(|e| {
        ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, ErrorCode::Internal, format!("could not encode the answer: {e}"))
    })?;
    let mut response = (StatusCode::OK, bytes).into_response();
    response.headers_mut().insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    Ok(response)
}
