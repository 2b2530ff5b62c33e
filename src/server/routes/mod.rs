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

/// Run a parse-and-score closure: inline for small bodies, on rayon's pool
/// (with the closure told to use all cores) for large ones, so that a
/// 2,560-item batch never stalls the async workers. Large bodies are taken
/// in arrival order through `AppState::large_body_gate`.
///
/// The closure runs on a rayon worker itself rather than on tokio's blocking
/// pool: its parallel parts then start on the pool it is already on, one
/// thread handoff and one sleeping thread fewer per batch.
pub(crate) async fn run_sized<F>(app: Arc<AppState>, body: PooledBody, work: F) -> Result<Response, ApiError>
where
    F: FnOnce(&AppState, &[u8], Turn) -> Result<Response, ApiError> + Send + 'static,
{
    if body.len() >= app.parallel_min_bytes {
        // FIFO admission: one large body at a time, with all cores (see LARGE_BODIES_AT_ONCE).
        let permit = app.large_body_gate.clone().acquire_owned().await.map_err(|e| {
            ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                ErrorCode::Internal,
                format!("scoring gate closed: {e}"),
            )
        })?;
        let (done, answer) = tokio::sync::oneshot::channel();
        rayon::spawn(move || {
            // A panic must become a 500, not abort the pool.
            let turn = Turn { permit: Some(permit) };
            let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| work(&app, &body, turn)));
            let _ = done.send(answer);
        });
        match answer.await {
            Ok(Ok(answer)) => answer,
            Ok(Err(_)) => Err(ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                ErrorCode::Internal,
                "scoring task panicked",
            )),
            Err(e) => Err(ApiError::new(
                StatusCode::INTERNAL_SERVER_ERROR,
                ErrorCode::Internal,
                format!("scoring task failed: {e}"),
            )),
        }
    } else {
        work(&app, &body, Turn { permit: None })
    }
}

/// A large body's turn at the cores, which the handler ends as soon as its
/// scores are known: the next body is parsed while this one's answer is
/// written. Small bodies have no turn and run inline.
pub(crate) struct Turn {
    permit: Option<tokio::sync::OwnedSemaphorePermit>,
}

impl Turn {
    /// Whether the work may spread over all cores (a large body).
    pub fn parallel(&self) -> bool {
        self.permit.is_some()
    }

    /// Let the next large body in.
    pub fn end(&mut self) {
        self.permit = None;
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
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::Internal,
            format!("could not encode the answer: {e}"),
        )
    })?;
    let mut response = (StatusCode::OK, bytes).into_response();
    response
        .headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    Ok(response)
}
