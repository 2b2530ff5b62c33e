//! `pigeon deploy`: the agent that made the training data drives a real
//! robot, with the trained VLM as its policy, through a step API.
//!
//! A robot opens a session (goal, cameras, mount, step sizes), posts one
//! observation per step and gets the next command back: a discrete action
//! (with the waypoint it serves, for robots with their own local planner),
//! "wait" while a decision is pending, or stop. Each session runs the
//! unchanged [`crate::agent::Agent`] on its own thread (`session.rs`).
//! Detections come with the observation or from a detector service
//! (`detector.rs`). The HTTP side is the reward server's: its accept loop
//! and deadlines, its bearer token and its error shape.
//!
//! Routes: `POST /v1/sessions`, `GET /v1/sessions`,
//! `GET|DELETE /v1/sessions/{id}`, `POST /v1/sessions/{id}/step`,
//! `GET /healthz`, `GET /openapi.json`. docs/deploy.md tells a robot
//! integrator how to use them.
//!
//! Nothing here may reach ground truth or the simulator: a home has none.

pub mod config;
pub mod decode;
pub mod detector;
mod record;
mod routes;
pub mod session;
pub mod wire;

use std::collections::HashMap;
use std::future::Future;
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::middleware;
use axum::routing::{get, post};
use tokio::net::TcpListener;

pub use config::{DeployConfig, DeployPolicy};
pub use routes::OPENAPI_JSON;

use crate::agent::prompts::Prompts;
use crate::policy::vlm::VlmClient;
use detector::DetectorClient;
use session::Session;

/// What every handler shares.
pub struct DeployState {
    pub config: DeployConfig,
    /// The served model's client (`vlm` policy), shared by every session.
    pub vlm: Option<Arc<VlmClient>>,
    pub detector: Option<Arc<DetectorClient>>,
    pub prompts: Prompts,
    sessions: Mutex<HashMap<String, Arc<Session>>>,
    next_session: AtomicU64,
}

impl DeployState {
    /// The state for `config`: the VLM and detector clients made (their own
    /// runtimes, so build this outside any async context, and drop it there).
    pub fn new(config: DeployConfig) -> anyhow::Result<DeployState> {
        let prompts = Prompts::for_config(&config.agent)?;
        let vlm = match (config.deploy.policy, &config.vlm) {
            (DeployPolicy::Vlm, Some(v)) => Some(Arc::new(VlmClient::new(v.clone())?)),
            _ => None,
        };
        let detector = match &config.detector {
            Some(d) => Some(Arc::new(DetectorClient::new(d.clone())?)),
            None => None,
        };
        Ok(DeployState {
            config,
            vlm,
            detector,
            prompts,
            sessions: Mutex::new(HashMap::new()),
            next_session: AtomicU64::new(1),
        })
    }

    /// Close every session (blocking: their threads finish what they hold).
    pub fn close_all(&self) {
        let sessions: Vec<Arc<Session>> = self
            .sessions
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .drain()
            .map(|(_, s)| s)
            .collect();
        for s in sessions {
            s.close();
        }
    }

    /// Close sessions idle longer than `[deploy] session_idle_secs`.
    fn close_idle(&self) {
        let limit = self.config.deploy.session_idle_secs;
        let idle: Vec<Arc<Session>> = {
            let mut map = self.sessions.lock().unwrap_or_else(|p| p.into_inner());
            let ids: Vec<String> = map
                .iter()
                .filter(|(_, s)| s.idle_secs() > limit)
                .map(|(id, _)| id.clone())
                .collect();
            ids.iter().filter_map(|id| map.remove(id)).collect()
        };
        for s in idle {
            tracing::warn!(session = %s.id, "closing a session idle for more than {limit} s");
            s.close();
        }
    }
}

/// The router over `state`, with `token` required on every route but
/// `/healthz` when given.
pub fn router(state: Arc<DeployState>, token: Option<crate::server::Token>) -> Router {
    let mut app = Router::new()
        .route("/v1/sessions", post(routes::open).get(routes::list))
        .route("/v1/sessions/{id}", get(routes::get).delete(routes::delete))
        .route("/v1/sessions/{id}/step", post(routes::step))
        .route("/healthz", get(crate::server::routes::meta::healthz))
        .route("/openapi.json", get(routes::openapi))
        .fallback(crate::server::routes::meta::not_found)
        .method_not_allowed_fallback(crate::server::routes::meta::method_not_allowed)
        .layer(DefaultBodyLimit::max(state.config.server.max_body_bytes))
        .with_state(state);
    if let Some(token) = token {
        app = app.layer(middleware::from_fn_with_state(
            Arc::new(token),
            crate::server::auth::require_token,
        ));
    }
    app
}

/// Serve `state` on `listener` until `shutdown` resolves, through the
/// reward server's accept loop (its connection caps and deadlines).
pub async fn serve(
    listener: TcpListener,
    state: Arc<DeployState>,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let limits = state.config.server.clone();
    let token = limits.token()?;
    if let Ok(addr) = listener.local_addr()
        && !addr.ip().is_loopback()
        && token.is_none()
    {
        tracing::warn!(
            "listening on {addr}, beyond loopback, without a token: anyone who can reach the port can drive the robot; start with --token-env VAR"
        );
    }
    crate::server::deadlines::register_metrics();
    let app = router(state.clone(), token);
    crate::server::accept::ensure_fd_limit(limits.max_connections);
    let reaper_state = state.clone();
    let reaper = tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs(5));
        loop {
            tick.tick().await;
            let s = reaper_state.clone();
            let _ = tokio::task::spawn_blocking(move || s.close_idle()).await;
        }
    });
    crate::server::accept::run(listener, app, &limits, shutdown).await;
    reaper.abort();
    Ok(())
}
