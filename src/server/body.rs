//! Reading a JSON request body into typed errors.
//!
//! axum's own `Json` extractor answers with plain-text rejections; trainers
//! need the `{code, message, item, field}` shape, so bodies are taken as bytes
//! (the body limit still applies) and parsed here. The fast path is a plain
//! `serde_json` parse; only a failing body is parsed a second time with
//! `serde_path_to_error` to find the item index and field of the error.

use std::marker::PhantomData;
use std::sync::Arc;

use axum::RequestExt;
use axum::extract::{FromRequest, Request};
use axum::http::{StatusCode, header};
use http_body_util::BodyExt;

use serde::Deserialize;
use serde::de::{self, DeserializeOwned, DeserializeSeed, Deserializer, MapAccess, Visitor};

use super::admission::Slot;
use super::deadlines::{BODIES_INCOMPLETE, Deadlines, count_timeout};
use super::error::{ApiError, ErrorCode};
use super::state::AppState;

/// The raw bytes of a request whose Content-Type is JSON, within the body
/// limit and the body deadline, and the admission slot the request took
/// once its body was in (hold it until the answer is ready).
#[derive(Debug)]
pub struct JsonBytes(pub PooledBody, pub Slot);

impl FromRequest<Arc<AppState>> for JsonBytes {
    type Rejection = ApiError;

    async fn from_request(req: Request, app: &Arc<AppState>) -> Result<Self, ApiError> {
        if !is_json_content_type(req.headers().get(header::CONTENT_TYPE)) {
            return Err(ApiError::new(
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                ErrorCode::UnsupportedMediaType,
                "expected Content-Type: application/json",
            ));
        }
        // Refused now rather than after the upload, when it would be refused too.
        if app.admission.is_full() {
            return Err(ApiError::overloaded(app.admission.retry_after_secs()));
        }
        let declared = req
            .headers()
            .get(header::CONTENT_LENGTH)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.parse::<usize>().ok());
        // The DefaultBodyLimit layer's limit, enforced by the body itself.
        let body = req.into_limited_body();
        let buffer = read_before_deadline(body, declared, &app.deadlines).await?;
        let slot = app.admission.enter().await?;
        Ok(JsonBytes(buffer, slot))
    }
}

/// Read `body` into a pooled buffer, within its deadline: the whole body
/// within `Deadlines::body_allowance` of its declared length (of what has
/// arrived, without one), and no gap between two pieces longer than the
/// floor. Past either, 408 and the connection is closed.
async fn read_before_deadline(
    mut body: axum::body::Body,
    declared: Option<usize>,
    deadlines: &Deadlines,
) -> Result<PooledBody, ApiError> {
    let started = tokio::time::Instant::now();
    let mut buffer = PooledBody::default();
    let mut deadline = started + deadlines.body_allowance(declared.unwrap_or(0));
    loop {
        let gap = tokio::time::Instant::now() + deadlines.body;
        let next = match tokio::time::timeout_at(deadline.min(gap), body.frame()).await {
            Ok(next) => next,
            Err(_) => {
                count_timeout("body");
                let mut error = ApiError::new(
                    StatusCode::REQUEST_TIMEOUT,
                    ErrorCode::RequestTimeout,
                    format!(
                        "the request body did not arrive in time ({} of {} bytes after {:.1} s; the server allows {:.0} s plus 1 s per {} bytes, and {:.0} s without data)",
                        buffer.bytes.len(),
                        declared.map_or_else(|| "?".to_string(), |n| n.to_string()),
                        started.elapsed().as_secs_f64(),
                        deadlines.body.as_secs_f64(),
                        deadlines.min_upload_bytes_per_sec,
                        deadlines.body.as_secs_f64(),
                    ),
                );
                error.close = true;
                return Err(error);
            }
        };
        let Some(frame) = next else {
            return Ok(buffer);
        };
        let frame = frame.map_err(|e| body_error(&e))?;
        if let Ok(data) = frame.into_data() {
            buffer.extend(&data, declared.unwrap_or(0));
            if declared.is_none() {
                deadline = started + deadlines.body_allowance(buffer.bytes.len());
            }
        }
    }
}

/// A failed body read: 413 when the body limit was hit, else 400 (the
/// client went away mid-body; counted, though nobody reads the answer).
fn body_error(error: &axum::Error) -> ApiError {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(error);
    while let Some(e) = source {
        if e.is::<http_body_util::LengthLimitError>() {
            return ApiError::new(
                StatusCode::PAYLOAD_TOO_LARGE,
                ErrorCode::PayloadTooLarge,
                "request body exceeds the server's max_body_bytes; split the batch or raise the limit",
            );
        }
        source = e.source();
    }
    metrics::counter!(BODIES_INCOMPLETE).increment(1);
    ApiError::bad_request(
        ErrorCode::InvalidJson,
        format!("could not read the request body: {error}"),
    )
}

/// A request body in a buffer that goes back to a process-wide pool when
/// dropped.
///
/// A 2,560-item batch is 3.6 MB: a fresh buffer that size is mapped anew by
/// the allocator for every request and costs a zeroed page fault per 4 KiB
/// on first touch (≈ 4 % of the server's CPU in the 8-client benchmark).
/// Reused buffers are already mapped. Only large bodies use the pool; the
/// pool keeps at most `POOL_BYTES` in all. A body is given its buffer
/// (sized from `Content-Length`) only once `SIZE_AFTER` bytes of it have
/// arrived, so that clients that send headers and then stall do not take
/// the pool's buffers from the trainers.
#[derive(Debug, Default)]
pub struct PooledBody {
    bytes: Vec<u8>,
    /// Whether `bytes` is the buffer sized for the whole body.
    sized: bool,
}

/// Bytes of a body that must arrive before it gets its full-size buffer.
const SIZE_AFTER: usize = 16 << 10;

/// Bodies declared at least this large take their buffer from the pool.
const POOL_MIN_BYTES: usize = 64 << 10;
/// Buffers larger than this are freed rather than kept.
const POOL_MAX_BUFFER: usize = 32 << 20;
/// Total capacity the pool keeps.
const POOL_BYTES: usize = 96 << 20;
/// Preallocation is capped so that a lying Content-Length reserves little
/// (the body limit still stops the read).
const MAX_PREALLOCATION: usize = 64 << 20;

static POOL: std::sync::Mutex<Vec<Vec<u8>>> = std::sync::Mutex::new(Vec::new());

impl PooledBody {
    /// Append `data` to a body declared `declared` bytes long (0: unknown).
    fn extend(&mut self, data: &[u8], declared: usize) {
        if !self.sized && self.bytes.len() + data.len() >= declared.clamp(1, SIZE_AFTER) {
            let mut sized = Self::with_capacity(declared.max(self.bytes.len() + data.len()));
            sized.bytes.extend_from_slice(&self.bytes);
            std::mem::swap(self, &mut sized);
            self.sized = true;
        }
        self.bytes.extend_from_slice(data);
    }

    /// An empty body with room for `declared` bytes.
    fn with_capacity(declared: usize) -> Self {
        let want = declared.min(MAX_PREALLOCATION);
        if want < POOL_MIN_BYTES {
            return Self {
                bytes: Vec::with_capacity(want),
                sized: false,
            };
        }
        let reused = POOL.lock().ok().and_then(|mut pool| {
            // The smallest buffer that fits, else none (growing one would copy).
            let best = (0..pool.len())
                .filter(|&i| pool[i].capacity() >= want)
                .min_by_key(|&i| pool[i].capacity())?;
            Some(pool.swap_remove(best))
        });
        Self {
            bytes: reused.unwrap_or_else(|| Vec::with_capacity(want)),
            sized: false,
        }
    }
}

impl std::ops::Deref for PooledBody {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        &self.bytes
    }
}

impl Drop for PooledBody {
    fn drop(&mut self) {
        let capacity = self.bytes.capacity();
        if !(POOL_MIN_BYTES..=POOL_MAX_BUFFER).contains(&capacity) {
            return;
        }
        if let Ok(mut pool) = POOL.lock() {
            let kept: usize = pool.iter().map(Vec::capacity).sum();
            if kept + capacity <= POOL_BYTES {
                let mut bytes = std::mem::take(&mut self.bytes);
                bytes.clear();
                pool.push(bytes);
            }
        }
    }
}

fn is_json_content_type(value: Option<&axum::http::HeaderValue>) -> bool {
    let Some(Ok(value)) = value.map(|v| v.to_str()) else {
        return false;
    };
    let mime = value.split(';').next().unwrap_or("").trim().to_ascii_lowercase();
    mime == "application/json" || (mime.starts_with("application/") && mime.ends_with("+json"))
}

/// Parse `bytes` as `T`, a JSON object; on failure, an error naming the
/// item and the field.
///
/// `list_fields` are the top-level arrays whose index is an "item" (e.g.
/// `items`, `query`, `labels`): an error inside `items[3].response` reports
/// item 3, field `response`; an error in `labels[2]` reports item 2, field `labels`.
///
/// The body must be an object: serde's derived structs also take the
/// struct-as-array form (`["text", {...}]`), which no client means to send
/// and which the batch scanner does not read, so every route refuses it.
pub fn parse<'a, T: Deserialize<'a>>(bytes: &'a [u8], list_fields: &[&str]) -> Result<T, ApiError> {
    parse_seed(bytes, || ObjectSeed(PhantomData), list_fields)
}

/// Parse `bytes` with the seed `make` gives, checking that nothing but
/// whitespace follows the value; on failure, run a fresh seed again with
/// the path tracked, for the error naming the item and field. The tracked
/// run reads the same grammar with the same serde_json depth budget, so it
/// fails exactly where the first run failed.
pub fn parse_seed<'a, S: DeserializeSeed<'a>>(
    bytes: &'a [u8],
    make: impl Fn() -> S,
    list_fields: &[&str],
) -> Result<S::Value, ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    match make().deserialize(&mut de).and_then(|value| de.end().map(|()| value)) {
        Ok(value) => Ok(value),
        Err(_) => Err(locate_error(bytes, make(), list_fields)),
    }
}

/// Deserializes `T` from a JSON object only (`deserialize_map`), never from
/// serde_json's struct-as-array form.
struct ObjectSeed<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> DeserializeSeed<'de> for ObjectSeed<T> {
    type Value = T;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<T, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de, T: Deserialize<'de>> Visitor<'de> for ObjectSeed<T> {
    type Value = T;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a JSON object")
    }
    fn visit_map<M: MapAccess<'de>>(self, map: M) -> Result<T, M::Error> {
        T::deserialize(de::value::MapAccessDeserializer::new(map))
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

fn locate_error<'a, S: DeserializeSeed<'a>>(bytes: &'a [u8], seed: S, list_fields: &[&str]) -> ApiError {
    match tracked(bytes, seed, list_fields) {
        Err(api) => api,
        // Unreachable: the untracked parse failed on the same bytes.
        Ok(()) => ApiError::bad_request(ErrorCode::InvalidJson, "invalid JSON"),
    }
}

/// Parse `bytes` with `seed` under `serde_path_to_error`: nothing, or the
/// error naming the item and field.
pub(crate) fn tracked<'a, S: DeserializeSeed<'a>>(
    bytes: &'a [u8],
    seed: S,
    list_fields: &[&str],
) -> Result<(), ApiError> {
    let mut de = serde_json::Deserializer::from_slice(bytes);
    let mut track = serde_path_to_error::Track::new();
    let parsed = seed.deserialize(serde_path_to_error::Deserializer::new(&mut de, &mut track));
    let err = match parsed {
        Ok(_) => {
            return de
                .end()
                .map_err(|e| ApiError::bad_request(ErrorCode::InvalidJson, format!("invalid JSON: {e}")));
        }
        Err(err) => serde_path_to_error::Error::new(track.path(), err),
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
        return Err(api);
    }
    // Split the path into (item index, field inside the item).
    let mut rest: &[String] = &segments;
    if let [list, index, tail @ ..] = rest
        && list_fields.contains(&list.as_str())
        && let Some(i) = index
            .strip_prefix('[')
            .and_then(|s| s.strip_suffix(']'))
            .and_then(|s| s.parse().ok())
    {
        api = api.at_item(i);
        rest = tail;
    }
    let mut field = join_path(rest);
    if let Some(missing) = missing_field_name(&message) {
        field = if field.is_empty() {
            missing.to_string()
        } else {
            format!("{field}.{missing}")
        };
    }
    // The item itself is wrong (`labels[2]` a number, `items[0]` an
    // array): the field is the list that holds it.
    if field.is_empty()
        && api.item.is_some()
        && let Some(list) = segments.first()
    {
        field.clone_from(list);
    }
    if !field.is_empty() {
        api = api.at_field(field);
    }
    Err(api)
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
        let e = parse::<Batch>(
            br#"{"items":[{"response":"a","ground_truth":1},{"ground_truth":1}]}"#,
            &["items"],
        )
        .unwrap_err();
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
        assert_eq!(
            (e.code, e.item, e.field.as_deref()),
            (ErrorCode::MissingField, None, Some("items"))
        );
    }

    #[test]
    fn syntax_errors_are_invalid_json() {
        for body in [&b"{"[..], b"", b"nul", b"{\"items\":[]} x", b"\xff\xfe"] {
            let e = parse::<Batch>(body, &["items"]).unwrap_err();
            assert_eq!(e.code, ErrorCode::InvalidJson, "{body:?}");
        }
    }

    #[test]
    fn a_body_gets_its_full_buffer_only_once_it_is_being_sent() {
        // A stalled uploader's byte: a small buffer, not one for 3.6 MB.
        let mut stalled = PooledBody::default();
        stalled.extend(b"{", 3_600_000);
        assert!(!stalled.sized && stalled.bytes.capacity() < SIZE_AFTER);
        // A body that is arriving gets the buffer for all of it, keeping what came.
        let mut body = PooledBody::default();
        body.extend(&[b'a'; 1000], 3_600_000);
        body.extend(&vec![b'b'; SIZE_AFTER], 3_600_000);
        assert!(body.sized && body.bytes.capacity() >= 3_600_000);
        assert_eq!(
            (body.bytes.len(), body.bytes[999], body.bytes[1000]),
            (1000 + SIZE_AFTER, b'a', b'b')
        );
        // Small bodies are sized on their first piece; unknown lengths grow.
        let mut small = PooledBody::default();
        small.extend(b"{}", 2);
        assert!(small.sized && &*small == b"{}");
        let mut chunked = PooledBody::default();
        for _ in 0..100 {
            chunked.extend(&[b'x'; 1000], 0);
        }
        assert_eq!(chunked.len(), 100_000);
    }

    #[test]
    fn content_type_check() {
        use axum::http::HeaderValue;
        assert!(is_json_content_type(Some(&HeaderValue::from_static(
            "application/json; charset=utf-8"
        ))));
        assert!(is_json_content_type(Some(&HeaderValue::from_static(
            "application/problem+json"
        ))));
        assert!(!is_json_content_type(Some(&HeaderValue::from_static("text/plain"))));
        assert!(!is_json_content_type(None));
    }
}
