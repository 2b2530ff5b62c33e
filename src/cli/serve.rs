//! `pigeon serve`: run the reward service until SIGTERM/SIGINT.

use std::net::SocketAddr;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::server::{self, ServerConfig};

/// Serve rewards over HTTP for GRPO trainers (EasyR1, verl, OpenRLHF, TRL).
///
/// Settings come from built-in defaults, then the `--config` TOML file
/// (tables [server], [reward], [openrlhf]; see docs/examples/serve.toml), then
/// the flags below. The deadlines (header, body, idle) and the connection
/// caps are keys of [server]. SIGTERM or Ctrl-C stops accepting connections
/// and waits for the requests in flight (up to `shutdown_grace_secs`).
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Listen address, HOST:PORT [default: 127.0.0.1:8000, or [server] addr in --config].
    #[arg(long, env = "PIGEON_ADDR")]
    pub addr: Option<SocketAddr>,

    /// TOML configuration file.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,

    /// Largest request body in bytes; larger ones get 413 [default: 67108864 = 64 MiB].
    #[arg(long)]
    pub max_body_bytes: Option<usize>,

    /// Scoring requests processed at once [default: 64].
    #[arg(long)]
    pub max_in_flight: Option<usize>,

    /// Scoring requests allowed to wait for a slot; beyond that, 503 + Retry-After [default: 4096].
    #[arg(long)]
    pub max_queued: Option<usize>,

    /// Seconds in-flight requests may take to finish after SIGTERM [default: 30].
    #[arg(long)]
    pub shutdown_grace_secs: Option<u64>,

    /// Require `Authorization: Bearer <token>` on every route but /healthz,
    /// the token read from this environment variable (e.g.
    /// PIGEON_REWARD_TOKEN, which the trainer adapters send) [default: no
    /// token, or [server] token_env in --config].
    #[arg(long, value_name = "VAR")]
    pub token_env: Option<String>,

    /// Async worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
}

impl ServeArgs {
    /// The configuration after applying the file and the flags.
    pub fn resolve(&self) -> anyhow::Result<ServerConfig> {
        let mut config = match &self.config {
            Some(path) => ServerConfig::load(path)?,
            None => ServerConfig::default(),
        };
        let limits = &mut config.server;
        if let Some(addr) = self.addr {
            limits.addr = addr;
        }
        if let Some(v) = self.max_body_bytes {
            limits.max_body_bytes = v;
        }
        if let Some(v) = self.max_in_flight {
            limits.max_in_flight = v.max(1);
        }
        if let Some(v) = self.max_queued {
            limits.max_queued = v;
        }
        if let Some(v) = self.shutdown_grace_secs {
            limits.shutdown_grace_secs = v;
        }
        if let Some(var) = &self.token_env {
            anyhow::ensure!(!var.is_empty(), "--token-env needs the name of an environment variable");
            limits.token_env = Some(var.clone());
        }
        Ok(config)
    }
}

/// Run the server in the foreground.
pub fn run(args: ServeArgs) -> anyhow::Result<()> {
    let config = args.resolve()?;
    // A missing token variable stops here, before anything listens.
    config.server.token()?;
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.enable_all();
    if let Some(n) = args.threads {
        builder.worker_threads(n.max(1));
    }
    let runtime = builder.build().context("starting the async runtime")?;
    runtime.block_on(async {
        let addr = config.server.addr;
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("binding {addr}"))?;
        let bound = listener.local_addr().unwrap_or(addr);
        let limits = &config.server;
        tracing::info!(
            "pigeon reward server listening on http://{bound} (max body {} bytes, {} in flight, {} queued, {} connections, {} per client; timeouts: headers {} s, idle {} s, body {} s + 1 s per {} bytes; {})",
            limits.max_body_bytes,
            limits.max_in_flight,
            limits.max_queued,
            limits.max_connections,
            limits.max_connections_per_client,
            limits.header_timeout_secs,
            limits.idle_timeout_secs,
            limits.body_timeout_secs,
            limits.min_upload_bytes_per_sec,
            match &limits.token_env {
                Some(var) => format!("bearer token from ${var}"),
                None => "no token".to_string(),
            }
        );
        server::serve(listener, &config, server::shutdown_signal()).await
    })
}
