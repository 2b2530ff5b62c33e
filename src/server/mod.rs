//! The reward service (docs/server.md): the trainer posts sampled responses with
//! their ground truths and gets `{overall, accuracy, format}` back.
//!
//! Routes: `POST /v1/rewards` (batch), `POST /v1/reward` (one item),
//! `POST /get_reward` (OpenRLHF), `GET /healthz`, `GET /metrics`,
//! `GET /openapi.json`. Decisions are in docs/server.md.

pub mod accept;
pub mod admission;
pub mod auth;
pub mod batch_parse;
mod batch_scan;
pub mod bench;
pub mod body;
pub mod chat_template;
pub mod config;
pub mod connection;
pub mod deadlines;
pub mod error;
pub mod json_string;
pub mod load;
pub mod raw_answer;
pub mod routes;
pub mod scoring;
pub mod soak;
pub mod state;
pub mod telemetry;
pub mod workload;

use std::future::Future;
use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::middleware;
use axum::routing::{get, post};
use tokio::net::TcpListener;

pub use admission::Admission;
pub use auth::Token;
pub use chat_template::ChatTemplate;
pub use config::{Limits, ServerConfig};
pub use error::{ApiError, ErrorCode};
pub use state::AppState;

/// The full router for `config`, ready for [`serve`] or `tower::ServiceExt::oneshot`;
/// the token, if `[server] token_env` names one, is read from the environment.
pub fn router(config: &ServerConfig) -> anyhow::Result<Router> {
    router_with_token(config, config.server.token()?)
}

/// The full router for `config` with `token` required (or none).
pub fn router_with_token(config: &ServerConfig, token: Option<auth::Token>) -> anyhow::Result<Router> {
    let prometheus = telemetry::prometheus().map_err(anyhow::Error::msg)?;
    deadlines::register_metrics();
    let state = Arc::new(AppState::new(config, prometheus)?);
    let limits = &config.server;
    let scoring = Router::new()
        .route("/v1/rewards", post(routes::rewards::rewards))
        .route("/v1/reward", post(routes::rewards::reward))
        .route("/get_reward", post(routes::openrlhf::get_reward));
    let meta = Router::new()
        .route("/healthz", get(routes::meta::healthz))
        .route("/metrics", get(routes::meta::metrics))
        .route("/openapi.json", get(routes::meta::openapi));
    let mut app = scoring
        .merge(meta)
        .fallback(routes::meta::not_found)
        .method_not_allowed_fallback(routes::meta::method_not_allowed)
        .layer(DefaultBodyLimit::max(limits.max_body_bytes))
        .with_state(state);
    if let Some(token) = token {
        app = app.layer(middleware::from_fn_with_state(Arc::new(token), auth::require_token));
    }
    Ok(app.layer(middleware::from_fn(telemetry::track)))
}

/// Serve `config` on `listener` until `shutdown` resolves, then stop
/// accepting, let in-flight requests finish (at most `shutdown_grace_secs`)
/// and return.
pub async fn serve(
    listener: TcpListener,
    config: &ServerConfig,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let token = config.server.token()?;
    if let Ok(addr) = listener.local_addr()
        && !addr.ip().is_loopback()
        && token.is_none()
    {
        tracing::warn!(
            "listening on {addr}, beyond loopback, without a token: anyone who can reach the port can score and read /metrics; start with --token-env VAR (see docs/server.md)"
        );
    }
    let app = router_with_token(config, token)?;
    accept::ensure_fd_limit(config.server.max_connections);
    let grace = Duration::from_secs(config.server.shutdown_grace_secs);
    let stopping = Arc::new(tokio::sync::Notify::new());
    let notify = stopping.clone();
    let server = accept::run(listener, app, &config.server, async move {
        shutdown.await;
        tracing::info!("shutdown requested: finishing requests in flight");
        notify.notify_one();
    });
    tokio::select! {
        () = server => {},
        () = async { stopping.notified().await; tokio::time::sleep(grace).await } => {
            tracing::warn!("requests still in flight after the {}s grace period; exiting", grace.as_secs());
        }
    }
    tracing::info!("server stopped");
    Ok(())
}

/// Resolves on SIGINT (Ctrl-C) or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut sig) => {
                sig.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
}
