//! The handlers: open a session, step it, look at it, close it.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};

use super::DeployState;
use super::decode::Cameras;
use super::session::{Session, SessionPolicy, StepOutcome, Worker};
use super::wire::{CameraSpec, CommandOut, OpenSession, SessionOpened, StepRequest, StepResponse};
use crate::agent::{Agent, Body, Intrinsics};
use crate::policy::RandomPolicy;
use crate::policy::vlm::VlmPolicy;
use crate::scene::Category;
use crate::server::body::parse;
use crate::server::{ApiError, ErrorCode};

/// The OpenAPI 3.1 description of every route.
pub const OPENAPI_JSON: &str = include_str!("openapi.json");

fn bad(field: &str, message: impl Into<String>) -> ApiError {
    ApiError::bad_request(ErrorCode::InvalidField, message).at_field(field)
}

fn unknown_session(id: &str) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        ErrorCode::NotFound,
        format!(
            "no session '{id}' (closed, timed out after being idle, or never opened); open one with POST /v1/sessions"
        ),
    )
}

/// `GET /openapi.json`.
pub async fn openapi() -> Response {
    let mut r = (StatusCode::OK, OPENAPI_JSON).into_response();
    r.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static("application/json"));
    r
}

fn camera(field: &str, c: &CameraSpec, min: f32, max: f32) -> Result<Intrinsics, ApiError> {
    if !(1..=8192).contains(&c.width) || !(1..=8192).contains(&c.height) {
        return Err(bad(
            field,
            format!("{}x{} is not a camera resolution (1..=8192 a side)", c.width, c.height),
        ));
    }
    for (name, v) in [("fx", c.fx), ("fy", c.fy)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(bad(
                &format!("{field}.{name}"),
                format!("{v} is not a positive focal length in pixels"),
            ));
        }
    }
    for (name, v, side) in [("cx", c.cx, c.width), ("cy", c.cy, c.height)] {
        if !(v.is_finite() && v >= 0.0 && v <= side as f32) {
            return Err(bad(
                &format!("{field}.{name}"),
                format!("{v} is not a principal point inside 0..={side} pixels"),
            ));
        }
    }
    Ok(Intrinsics {
        width: c.width,
        height: c.height,
        fx: c.fx,
        fy: c.fy,
        cx: c.cx,
        cy: c.cy,
        depth_min: min,
        depth_max: max,
    })
}

/// The session's cameras and body, checked.
fn robot(open: &OpenSession) -> Result<(Cameras, Body), ApiError> {
    let r = open.depth_range;
    if !(r.min_m.is_finite() && r.max_m.is_finite() && r.min_m >= 0.0 && r.min_m < r.max_m && r.max_m <= 100.0) {
        return Err(bad(
            "depth_range",
            format!(
                "[{}, {}] is not a depth range in metres (0 <= min_m < max_m <= 100)",
                r.min_m, r.max_m
            ),
        ));
    }
    let depth = camera("depth_camera", &open.depth_camera, r.min_m, r.max_m)?;
    let rgb = match &open.rgb_camera {
        Some(c) => camera("rgb_camera", c, r.min_m, r.max_m)?,
        None => depth,
    };
    let m = open.mount;
    if !(m.height_m.is_finite() && m.height_m > 0.05 && m.height_m < 3.0) {
        return Err(bad(
            "mount.height_m",
            format!("{} m is not a camera height above the floor (0.05-3 m)", m.height_m),
        ));
    }
    let s = open.steps;
    if !(s.forward_m.is_finite() && s.forward_m > 0.0 && s.forward_m <= 2.0) {
        return Err(bad(
            "steps.forward_m",
            format!("{} m is not a forward step (0-2 m)", s.forward_m),
        ));
    }
    for (name, v) in [("turn_deg", s.turn_deg), ("tilt_deg", s.tilt_deg)] {
        if !(v.is_finite() && v > 0.0 && v <= 90.0) {
            return Err(bad(
                &format!("steps.{name}"),
                format!("{v} is not an angle in (0, 90] degrees"),
            ));
        }
    }
    Ok((
        Cameras { rgb, depth },
        Body {
            camera_height: m.height_m,
            forward_step: s.forward_m,
            turn_angle_deg: s.turn_deg,
            tilt_angle_deg: s.tilt_deg,
        },
    ))
}

/// `POST /v1/sessions`.
pub async fn open(State(app): State<Arc<DeployState>>, body: Bytes) -> Result<Response, ApiError> {
    let open: OpenSession = parse(&body, &[])?;
    let goal = Category::from_name(&open.goal).ok_or_else(|| {
        bad(
            "goal",
            format!(
                "'{}' is not a category (snake_case names such as bed, tv_monitor)",
                open.goal
            ),
        )
    })?;
    let (cameras, body) = robot(&open)?;
    let n = app.next_session.fetch_add(1, Ordering::Relaxed);
    let id = format!("s{n}-{:08x}", rand::random::<u32>());
    let policy = match &app.vlm {
        Some(client) => SessionPolicy::Vlm(VlmPolicy::new(client.clone())),
        None => SessionPolicy::Random(Box::new(RandomPolicy::new(app.config.deploy.seed ^ n))),
    };
    let recorder = match &app.config.deploy.record_dir {
        Some(dir) => Some(
            super::record::SessionRecorder::create(
                dir,
                &id,
                policy.name(),
                &open,
                body,
                &app.config.record,
                app.config.vlm.clone().unwrap_or_default().image_options(),
            )
            .map_err(|e| internal(format!("starting the session's recording: {e:#}")))?,
        ),
        None => None,
    };
    let recording = recorder.as_ref().map(|r| r.path().display().to_string());
    let worker = Worker {
        agent: Agent::new(app.config.agent.clone(), body, goal, app.prompts.clone()),
        policy,
        cameras,
        detector: app.detector.clone(),
        recorder,
    };
    let session = {
        let mut sessions = app.sessions.lock().unwrap_or_else(|p| p.into_inner());
        if sessions.len() >= app.config.deploy.max_sessions {
            let mut e = ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                ErrorCode::TooManySessions,
                format!(
                    "all {} sessions are in use ([deploy] max_sessions); close one with DELETE /v1/sessions/ID",
                    sessions.len()
                ),
            );
            e.retry_after_secs = Some(5);
            return Err(e);
        }
        let session = Arc::new(
            Session::start(
                id.clone(),
                goal.name().to_string(),
                open.label.clone(),
                recording.clone(),
                worker,
            )
            .map_err(|e| internal(format!("starting the session's thread: {e}")))?,
        );
        sessions.insert(id.clone(), session.clone());
        session
    };
    tracing::info!(session = %id, goal = goal.name(), label = ?open.label, "session opened");
    let answer = SessionOpened {
        session: session.id.clone(),
        goal: session.goal.clone(),
        policy: session.policy,
        recording,
    };
    Ok((StatusCode::CREATED, Json(answer)).into_response())
}

fn internal(message: String) -> ApiError {
    ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, ErrorCode::Internal, message)
}

fn session(app: &DeployState, id: &str) -> Result<Arc<Session>, ApiError> {
    app.sessions
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .get(id)
        .cloned()
        .ok_or_else(|| unknown_session(id))
}

/// `POST /v1/sessions/{id}/step`.
pub async fn step(
    State(app): State<Arc<DeployState>>,
    Path(id): Path<String>,
    body: Bytes,
) -> Result<Json<StepResponse>, ApiError> {
    let session = session(&app, &id)?;
    let request: StepRequest = parse(&body, &["detections"])?;
    let outcome = session.step(request).await?;
    Ok(Json(match outcome {
        StepOutcome::Command { finished, used } => {
            if let CommandOut::Stop { end, .. } = &finished.command {
                tracing::info!(session = %id, ?end, "the agent stopped");
            }
            StepResponse {
                session: id,
                command: finished.command,
                pending: None,
                decisions: finished.decisions,
                agent: finished.view,
                observation_used: used,
                decode_ms: if used { finished.decode_ms } else { 0.0 },
                act_ms: if used { finished.act_ms } else { 0.0 },
            }
        }
        StepOutcome::Wait { pending, view, used } => StepResponse {
            session: id,
            command: CommandOut::Wait {
                reason: "a decision is pending; do not move, keep posting observations",
            },
            pending,
            decisions: Vec::new(),
            agent: view,
            observation_used: used,
            decode_ms: 0.0,
            act_ms: 0.0,
        },
    }))
}

/// `GET /v1/sessions/{id}`.
pub async fn get(State(app): State<Arc<DeployState>>, Path(id): Path<String>) -> Result<Response, ApiError> {
    Ok(Json(session(&app, &id)?.state()).into_response())
}

/// `GET /v1/sessions`: the open sessions' ids.
pub async fn list(State(app): State<Arc<DeployState>>) -> Response {
    let mut ids: Vec<String> = app
        .sessions
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .keys()
        .cloned()
        .collect();
    ids.sort();
    Json(serde_json::json!({ "sessions": ids })).into_response()
}

/// `DELETE /v1/sessions/{id}`: waits for the session's thread to finish
/// what it holds and its recording to close.
pub async fn delete(State(app): State<Arc<DeployState>>, Path(id): Path<String>) -> Result<Response, ApiError> {
    let session = app
        .sessions
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .remove(&id)
        .ok_or_else(|| unknown_session(&id))?;
    let closed = tokio::task::spawn_blocking(move || session.close())
        .await
        .map_err(|e| internal(format!("closing the session: {e}")))?;
    tracing::info!(session = %id, steps = closed.observations_used, "session closed");
    Ok(Json(closed).into_response())
}
