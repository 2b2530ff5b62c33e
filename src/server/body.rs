//! Reading a JSON request body into typed errors.
//!
//! axum's own `Json` extractor answers with plain-text rejections; trainers
//! need the `{code, message, item, field}` shape, so bodies are taken as bytes
//! (the body limit still applies) and parsed here. The fast path is a plain
//! `serde_json` parse; only a failing body is parsed a second time with
//! `serde_path_to_error` to find the item index and field of the error.

use axum::body::Bytes;
use axum::extract::{FromRequest, Request};
use axum::http::{StatusCode, header};
use serde::de::DeserializeOwned;
use serde::Deserialize;

use super::error::{ApiError, ErrorCode};

/// The raw bytes of a request whose Content-Type is JSON, within the body limit.
#[derive(Debug)]
pub struct JsonBytes(pub Bytes);

impl<S: Send + Sync> FromRequest<S> for JsonBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, ApiError> {
        if !is_json_content_type(req.headers().get(header::CONTENT_TYPE)) {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                ErrorCode::UnsupportedMediaType,
                "expected Content-Type: application/json",
            ));
        }
        Bytes::from_request(req, state).await.map(JsonBytes).map_err(|rejection| {
            if rejection.status() == StatusCode::PAYLOAD_TOO_LARGE {
                ApiError::new(
                    StatusCode::PAYLOAD_TOO_LARGE,
                    ErrorCode::PayloadTooLarge,
                    "request body exceeds the server's max_body_bytes; split the batch or raise the limit",
                )
            } else {
                ApiError::bad_request(ErrorCode::InvalidJson, format!("could not read the request body: {rejection}"))
            }
        })
    }
}

fn is_json_content_type(value: Option<&axum::http::HeaderValue>) -> bool {
    let Some(Ok(value)) = value.map(|v| v.to_str()) else {
        return false;
    };
    let mime = value.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    mime == "application/json" || (mime.starts_with("application/") && mime.ends_with("+json"))
}

/// Parse `bytes` as `T`; on failure, an error naming the item and the field.
///
/// `list_fields` are the top-level arrays whose index is an "item" (e.g.
/// `items`, `query`, `labels`): an error inside `items[3].response` reports
/// item 3, field `response`; an error in `labels[2]` reports item 2, field `labels`.
pub fn parse<'a, T: Deserialize<'a>>(bytes: &'a [u8], list_fields: &[&str]) -> Result<T, ApiError> {
    match serde_json::from_slice::<T>(bytes) {
        Ok(value) => Ok(value),
        Err(_) => Err(locate_error::<T>(bytes, list_fields)),
    }
}

/// Parse an already-decoded JSON value (e.g. a per-request config) as `T`,
/// reporting the failing field under `prefix`.
pub fn parse_value<T: DeserializeOwned>(value: serde_json::Value, prefix: &str) -> Result<T, ApiError> {
    serde_path_to_error::deserialize::<_, T>(value).map_err(|err| {
        let path = path_string(err.path());
        let inner = err.into_inner();
        let field = match (path.is_empty(), missing_field_name(&inner.to_string())) {
            (_, Some(missing)) if path.is_empty() => format!("{prefix}.{missing}"),
            (_, Some(missing)) => format!("{prefix}.{path}.{missing}"),
            (true, None) => prefix.to_string(),
            (false, None) => format!("{prefix}.{path}"),
        };
        ApiError::bad_request(ErrorCode::InvalidConfig, format!("invalid {prefix}: {inner}")).at_field(field)
    })
}

fn locate_error<'a, T: Deserialize<'a>>(bytes: &'a [u8], list_fields: &[&str]) -> ApiError {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let err = match serde_path_to_error::deserialize::<_, T>(&mut de) {
        Ok(_) => {
            // The fast path failed but the tracked parse passed: only possible
            // for trailing characters, which `from_slice` rejects after the value.
            return match de.end() {
                Err(e) => ApiError::bad_request(ErrorCode::InvalidJson, format!("invalid JSON: {e}")),
                Ok(()) => ApiError::bad_request(ErrorCode::InvalidJson, "invalid JSON"),
            };
        }
        Err(err) => err,
    };
    let segments: Vec<String> = err
        .path()
        .iter()
        .map(|s| match s {
            serde_path_to_error::Segment::Seq { index } => format!("[{index}]"),
            serde_path_to_error::Segment::Map { key } => key.clone(),
            serde_path_to_error::Segment::Enum { variant } => variant.clone(),
            serde_path_to_error::Segment::Unknown => "?".to_string(),
        })
        .collect();
    let inner = err.into_inner();
    let message = inner.to_string();
    let code = match inner.classify() {
        serde_json::error::Category::Data if missing_field_name(&message).is_some() => ErrorCode::MissingField,
        serde_json::error::Category::Data => ErrorCode::InvalidField,
        _ => ErrorCode::InvalidJson,
    };
    let mut api = ApiError::bad_request(code, message.clone());
    if code == ErrorCode::InvalidJson {
        return api;
    }
    // Split the path into (item index, field inside the item).
    let mut rest: &[String] = &segments;
    if let [list, index, tail @ ..] = rest
        && list_fields.contains(&list.as_str())
        && let Some(i) = index.strip_prefix('[').and_then(|s| s.strip_suffix(']')).and_then(|s| s.parse().ok())
    {
        api = api.at_item(i);
        rest = if tail.is_empty() && list != "items" { std::slice::from_ref(list) } else { tail };
    }
    let mut field = join_path(rest);
    if let Some(missing) = missing_field_name(&message) {
        field = if field.is_empty() { missing.to_string() } else { format!("{field}.{missing}") };
    }
    if !field.is_empty() {
        api = api.at_field(field);
    }
    api
}

fn join_path(segments: &[String]) -> String {
    let mut out = String::new();
    for s in segments {
        if !out.is_empty() && !s.starts_with('[') {
            out.push('.');
        }
        out.push_str(s);
    }
    out
}

fn path_string(path: &serde_path_to_error::Path) -> String {
    let s = path.to_string();
    if s == "." { String::new() } else { s }
}

/// serde's "missing field `x`" message carries the field name; the path of
/// such an error points at the struct that lacks it.
fn missing_field_name(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("missing field `")?;
    rest.split('`').next()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Batch {
        items: Vec<Item>,
    }
    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Item {
        response: String,
        ground_truth: serde_json::Value,
    }

    #[test]
    fn missing_field_names_item_and_field() {
        let e = parse::<Batch>(br#"{"items":[{"response":"a","ground_truth":1},{"ground_truth":1}]}"#, &["items"]).unwrap_err();
        assert_eq!(e.code, ErrorCode::MissingField);
        assert_eq!(e.item, Some(1));
        assert_eq!(e.field.as_deref(), Some("response"));
    }

    #[test]
    fn wrong_type_names_item_and_field() {
        let e = parse::<Batch>(br#"{"items":[{"response":5,"ground_truth":1}]}"#, &["items"]).unwrap_err();
        assert_eq!(e.code, ErrorCode::InvalidField);
        assert_eq!((e.item, e.field.as_deref()), (Some(0), Some("response")));
    }

    #[test]
    fn top_level_missing_list() {
        let e = parse::<Batch>(br#"{}"#, &["items"]).unwrap_err();
        assert_eq!((e.code, e.item, e.field.as_deref()), (ErrorCode::MissingField, None, Some("items")));
    }

    #[test]
    fn syntax_errors_are_invalid_json() {
        for body in [&b"{"[..], b"", b"nul", b"{\"items\":[]} x", b"\xff\xfe"] {
            let e = parse::<Batch>(body, &["items"]).unwrap_err();
            assert_eq!(e.code, ErrorCode::InvalidJson, "{body:?}");
        }
    }

    #[test]
    fn content_type_check() {
        use axum::http::HeaderValue;
        assert!(is_json_content_type(Some(&HeaderValue::from_static("application/json; charset=utf-8"))));
        assert!(is_json_content_type(Some(&HeaderValue::from_static("application/problem+json"))));
        assert!(!is_json_content_type(Some(&HeaderValue::from_static("text/plain"))));
        assert!(!is_json_content_type(None));
    }
}
