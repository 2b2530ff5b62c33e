//! The one error shape every endpoint answers with: `{code, message, item, field}`.
//!
//! A trainer that gets a 4xx must be able to find the offending sample without
//! reading server logs, so every error names the item index (or null when the
//! error is about the whole request) and the field (a dotted path, or null).

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// Machine-readable error kinds; `code` in the JSON body.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// The body is not valid JSON.
    InvalidJson,
    /// A required field is absent.
    MissingField,
    /// A field has the wrong JSON type or an unknown name.
    InvalidField,
    /// A ground-truth answer document is malformed.
    InvalidGroundTruth,
    /// The per-request reward config does not parse.
    InvalidConfig,
    /// List fields that must be parallel have different lengths.
    LengthMismatch,
    /// Content-Type is not `application/json`.
    UnsupportedMediaType,
    /// The body exceeds the configured limit.
    PayloadTooLarge,
    /// The body did not arrive within its deadline (408; the connection is closed).
    RequestTimeout,
    /// A token is configured and the request has not got it (401).
    Unauthorized,
    /// The server's queue is full; retry after the `Retry-After` seconds.
    Overloaded,
    /// No such route.
    NotFound,
    /// The route exists but not for this HTTP method.
    MethodNotAllowed,
    /// A server bug (never expected; tests assert it never happens).
    Internal,
    /// Deploy: the session has stopped and takes no more steps (409).
    SessionEnded,
    /// Deploy: every session slot is taken (503).
    TooManySessions,
    /// Deploy: the detector service failed (502); the session lives on.
    DetectorFailed,
}

/// An error response: status plus the JSON body.
#[derive(Debug, Clone, Serialize)]
pub struct ApiError {
    #[serde(skip)]
    pub status: StatusCode,
    #[serde(skip)]
    pub retry_after_secs: Option<u64>,
    /// Close the connection after this answer (`Connection: close`).
    #[serde(skip)]
    pub close: bool,
    pub code: ErrorCode,
    pub message: String,
    /// Index of the offending item in the request's list, if any.
    pub item: Option<usize>,
    /// Path of the offending field inside the item (or the request), if any.
    pub field: Option<String>,
}

impl ApiError {
    /// A 4xx/5xx error about the request as a whole.
    pub fn new(status: StatusCode, code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            status,
            retry_after_secs: None,
            close: false,
            code,
            message: message.into(),
            item: None,
            field: None,
        }
    }

    /// A 400 error.
    pub fn bad_request(code: ErrorCode, message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, code, message)
    }

    /// Name the item index this error is about.
    pub fn at_item(mut self, item: usize) -> Self {
        self.item = Some(item);
        self
    }

    /// Name the field this error is about.
    pub fn at_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }

    /// A 503 telling the client when to come back.
    pub fn overloaded(retry_after_secs: u64) -> Self {
        let mut e = Self::new(
            StatusCode::SERVICE_UNAVAILABLE,
            ErrorCode::Overloaded,
            "the server's request queue is full; retry after the Retry-After delay",
        );
        e.retry_after_secs = Some(retry_after_secs);
        e
    }
}

impl std::fmt::Display for ApiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.message)?;
        if let Some(i) = self.item {
            write!(f, " (item {i})")?;
        }
        if let Some(field) = &self.field {
            write!(f, " (field {field})")?;
        }
        Ok(())
    }
}

impl std::error::Error for ApiError {}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self).unwrap_or_else(|_| b"{\"code\":\"internal\"}".to_vec());
        let mut resp = (self.status, body).into_response();
        let headers = resp.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
        if let Some(secs) = self.retry_after_secs {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(secs));
        }
        if self.close {
            headers.insert(header::CONNECTION, HeaderValue::from_static("close"));
        }
        resp
    }
}
