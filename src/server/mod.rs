//! The reward service (SPEC §10): the trainer posts sampled responses with
//! their ground truths and gets `{overall, accuracy, format}` back.
//!
//! Routes: `POST /v1/rewards` (batch), `POST /v1/reward` (one item),
//! `POST /get_reward` (OpenRLHF), `GET /healthz`, `GET /metrics`,
//! `GET /openapi.json`. Decisions are in docs/server.md.

pub mod admission;
pub mod batch_parse;
mod batch_scan;
pub mod bench;
pub mod body;
pub mod chat_template;
pub mod config;
pub mod error;
pub mod json_string;
pub mod load;
pub mod raw_answer;
pub mod routes;
pub mod scoring;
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
pub use chat_template::ChatTemplate;
pub use config::{Limits, ServerConfig};
pub use error::{ApiError, ErrorCode};
pub use state::AppState;

/// The full router for `config`, ready for `axum::serve` or `tower::ServiceExt::oneshot`.
pub fn router(config: &ServerConfig) -> anyhow::Result<Router> {
    let prometheus = telemetry::prometheus().map_err(anyhow::Error::msg)?;
    let state = Arc::new(AppState::new(config, prometheus)?);
    let limits = &config.server;
    let admission = Admission::new(limits.max_in_flight, limits.max_queued, limits.retry_after_secs);
    let scoring = Router::new()
        .route("/v1/rewards", post(routes::rewards::rewards))
        .route("/v1/reward", post(routes::rewards::reward))
        .route("/get_reward", post(routes::openrlhf::get_reward))
        .route_layer(middleware::from_fn_with_state(admission, admission::admit));
    let meta = Router::new()
        .route("/healthz", get(routes::meta::healthz))
        .route("/metrics", get(routes::meta::metrics))
        .route("/openapi.json", get(routes::meta::openapi));
    Ok(scoring
        .merge(meta)
        .fallback(routes::meta::not_found)
        .method_not_allowed_fallback(routes::meta::method_not_allowed)
        .layer(DefaultBodyLimit::max(limits.max_body_bytes))
        .layer(middleware::from_fn(telemetry::track))
        .with_state(state))
}

/// Serve `config` on `listener` until `shutdown` resolves, then stop
/// accepting, let in-flight requests finish (at most `shutdown_grace_secs`)
/// and return.
pub async fn serve(
    listener: TcpListener,
    config: &ServerConfig,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> anyhow::Result<()> {
    let app = router(config)?;
    let grace = Duration::from_secs(config.server.shutdown_grace_secs);
    let stopping = Arc::new(tokio::sync::Notify::new());
    let notify = stopping.clone();
    let server = axum::serve(listener, app).with_graceful_shutdown(async move {
        shutdown.await;
        tracing::info!("shutdown requested: finishing requests in flight");
        notify.notify_one();
    });
    tokio::select! {
        result = server => result?,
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
