//! `pigeon deploy`: serve the agent to robots through the step API
//! (docs/deploy.md).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::deploy::{DeployConfig, DeployState};

/// Serve the PIGEON agent to robots: one agent session per robot, one
/// observation posted per step, the next command answered (docs/deploy.md).
///
/// Settings come from `--config deploy.toml` (tables [server], [deploy],
/// [vlm], [agent], [detector]), then the flags. SIGTERM or Ctrl-C closes
/// every session (their recordings too) and stops.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DeployArgs {
    #[command(subcommand)]
    pub command: Option<DeployCommand>,

    /// TOML configuration file.
    #[arg(long, value_name = "deploy.toml")]
    pub config: Option<PathBuf>,

    /// Listen address, HOST:PORT [default: 127.0.0.1:8100, or [server] addr].
    #[arg(long)]
    pub addr: Option<SocketAddr>,

    /// Require `Authorization: Bearer <token>` on every route but /healthz,
    /// the token read from this environment variable [default: [server]
    /// token_env, or no token].
    #[arg(long, value_name = "VAR")]
    pub token_env: Option<String>,

    /// Async worker threads [default: one per core].
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Debug, Subcommand)]
pub enum DeployCommand {
    /// Post episodes recorded by `pigeon eval --record` to a running deploy
    /// server as if a robot sent them; exit 1 unless every command and
    /// decision matches the recording.
    Check(super::deploy_check::CheckArgs),
}

impl DeployArgs {
    /// The configuration after the file and the flags.
    pub fn resolve(&self) -> anyhow::Result<DeployConfig> {
        let Some(path) = &self.config else {
            anyhow::bail!("pigeon deploy needs --config deploy.toml (see docs/deploy.md)");
        };
        let mut config = DeployConfig::load(path)?;
        if let Some(addr) = self.addr {
            config.server.addr = addr;
        }
        if let Some(var) = &self.token_env {
            anyhow::ensure!(!var.is_empty(), "--token-env needs the name of an environment variable");
            config.server.token_env = Some(var.clone());
        }
        Ok(config)
    }
}

pub fn run(args: DeployArgs) -> anyhow::Result<()> {
    if let Some(DeployCommand::Check(check)) = &args.command {
        return super::deploy_check::run(check);
    }
    let config = args.resolve()?;
    config.server.token()?;
    // the clients own runtimes of their own: made and dropped out here
    let state = Arc::new(DeployState::new(config)?);
    if let Some(client) = &state.vlm {
        // a model that is not served costs a clear error before any robot connects
        crate::eval::check_endpoint(client).context("[vlm]")?;
    }
    let mut builder = tokio::runtime::Builder::new_multi_thread();
    builder.enable_all();
    if let Some(n) = args.threads {
        builder.worker_threads(n.max(1));
    }
    let runtime = builder.build().context("starting the async runtime")?;
    let served = runtime.block_on(async {
        let addr = state.config.server.addr;
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .with_context(|| format!("binding {addr}"))?;
        let bound = listener.local_addr().unwrap_or(addr);
        let c = &state.config;
        tracing::info!(
            "pigeon deploy listening on http://{bound} (policy {}, at most {} sessions, {}{}{})",
            match c.deploy.policy {
                crate::deploy::DeployPolicy::Vlm => format!("vlm at {}", c.vlm.as_ref().map_or("", |v| &v.endpoint)),
                crate::deploy::DeployPolicy::Random => "random".to_string(),
            },
            c.deploy.max_sessions,
            match &c.server.token_env {
                Some(var) => format!("bearer token from ${var}"),
                None => "no token".to_string(),
            },
            match &c.detector {
                Some(d) => format!(", detector at {}", d.endpoint),
                None => String::new(),
            },
            match &c.deploy.record_dir {
                Some(d) => format!(", recording into {}", d.display()),
                None => String::new(),
            },
        );
        crate::deploy::serve(listener, state.clone(), crate::server::shutdown_signal()).await
    });
    drop(runtime);
    state.close_all();
    served
}
