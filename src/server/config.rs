//! The server's configuration file (`pigeon serve --config FILE.toml`).
//!
//! Three tables: `[server]` (address and limits), `[reward]` (the reward
//! engine's table, passed through as it is) and `[openrlhf]` (how to cut a
//! response out of an OpenRLHF query). Every key is optional; command-line
//! flags override the file.

use std::net::SocketAddr;
use std::path::Path;

use anyhow::Context;
use serde::Deserialize;

use super::chat_template::ChatTemplate;
use crate::reward::RewardConfig;

/// The whole configuration file. Tables other than these three belong to
/// other pigeon commands sharing the file; they are left alone (with a log line).
#[derive(Debug, Clone, Deserialize)]
#[serde(default)]
pub struct ServerConfig {
    pub server: Limits,
    /// The `[reward]` table as written; kept raw so that a request's `config`
    /// can override single keys of it.
    pub reward: serde_json::Value,
    pub openrlhf: ChatTemplate,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            server: Limits::default(),
            reward: serde_json::Value::Object(Default::default()),
            openrlhf: ChatTemplate::default(),
        }
    }
}

/// `[server]`: where to listen and how much to accept.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Listen address.
    pub addr: SocketAddr,
    /// Largest request body, in bytes (413 above). The default holds an
    /// EasyR1 batch of 2,560 items of ~2 KB each many times over.
    pub max_body_bytes: usize,
    /// Scoring requests processed at once.
    pub max_in_flight: usize,
    /// Scoring requests that may wait for a slot; beyond this, 503.
    pub max_queued: usize,
    /// `Retry-After` seconds sent with a 503.
    pub retry_after_secs: u64,
    /// After SIGTERM/SIGINT, how long in-flight requests may take to finish.
    pub shutdown_grace_secs: u64,
    /// Request bodies at least this large are parsed and scored off the
    /// async workers, with the items spread over all cores (rayon); smaller
    /// ones are scored inline, which is faster for them.
    pub parallel_min_bytes: usize,
    /// Seconds a client may take to send a request's line and headers: from
    /// accepting the connection (its first request) or from the request's
    /// first byte (later ones). Past it the connection is closed.
    pub header_timeout_secs: f64,
    /// Seconds a keep-alive connection may sit between requests, and a
    /// client may take to read an answer. Longer than the 15 s after which
    /// aiohttp drops its own idle connections, so the server does not close
    /// one just as the client reuses it.
    pub idle_timeout_secs: f64,
    /// Every request body gets this many seconds on top of its length over
    /// `min_upload_bytes_per_sec`, and no gap between two of its pieces may
    /// be longer; past either, 408 and the connection is closed.
    pub body_timeout_secs: f64,
    /// The slowest upload the body deadline allows for (bytes per second):
    /// a body of N bytes may take `body_timeout_secs + N / min_upload_bytes_per_sec`.
    pub min_upload_bytes_per_sec: u64,
    /// Connections open at once; beyond it a new connection is answered 503
    /// and closed.
    pub max_connections: usize,
    /// Connections open at once from one client address (a trainer's node).
    pub max_connections_per_client: usize,
    /// Name of an environment variable holding a bearer token: when set,
    /// every route but `/healthz` needs `Authorization: Bearer <token>`.
    pub token_env: Option<String>,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8000)),
            max_body_bytes: 64 * 1024 * 1024,
            max_in_flight: 64,
            max_queued: 4096,
            retry_after_secs: 1,
            shutdown_grace_secs: 30,
            parallel_min_bytes: 64 * 1024,
            header_timeout_secs: 10.0,
            idle_timeout_secs: 60.0,
            body_timeout_secs: 10.0,
            min_upload_bytes_per_sec: 64 * 1024,
            max_connections: 4096,
            max_connections_per_client: 2048,
            token_env: None,
        }
    }
}

/// The longest timeout accepted (a day): beyond it a typo is likelier than intent.
const MAX_TIMEOUT_SECS: f64 = 86_400.0;

impl Limits {
    /// The bearer token every route but `/healthz` requires: the value of
    /// the environment variable `token_env` names, or none without one.
    /// An unset or empty variable is an error naming it, never "no token".
    pub fn token(&self) -> anyhow::Result<Option<super::auth::Token>> {
        let Some(var) = &self.token_env else {
            return Ok(None);
        };
        match std::env::var(var) {
            Ok(value) if !value.trim().is_empty() => Ok(Some(super::auth::Token::new(value.trim()))),
            Ok(_) => anyhow::bail!("the token variable {var} (token_env / --token-env) is empty"),
            Err(_) => anyhow::bail!("the token variable {var} (token_env / --token-env) is not set"),
        }
    }

    /// The per-connection deadlines of these limits.
    pub fn deadlines(&self) -> super::deadlines::Deadlines {
        super::deadlines::Deadlines {
            header: std::time::Duration::from_secs_f64(self.header_timeout_secs),
            idle: std::time::Duration::from_secs_f64(self.idle_timeout_secs),
            body: std::time::Duration::from_secs_f64(self.body_timeout_secs),
            min_upload_bytes_per_sec: self.min_upload_bytes_per_sec,
        }
    }
}

impl ServerConfig {
    /// Read and check a TOML configuration file; errors name the file and key.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        Self::from_toml(&text).with_context(|| format!("in config file {}", path.display()))
    }

    /// Parse and check a configuration from TOML text.
    pub fn from_toml(text: &str) -> anyhow::Result<Self> {
        let table: toml::Table = toml::from_str(text)?;
        for key in table
            .keys()
            .filter(|k| !matches!(k.as_str(), "server" | "reward" | "openrlhf"))
        {
            tracing::info!("config: ignoring [{key}] (not a table of pigeon serve)");
        }
        let config: Self = table.try_into()?;
        config.validate()?;
        Ok(config)
    }

    /// The parsed `[reward]` table.
    pub fn reward_config(&self) -> anyhow::Result<RewardConfig> {
        let config = serde_path_to_error::deserialize::<_, RewardConfig>(self.reward.clone())
            .map_err(|e| anyhow::anyhow!("[reward] {}: {}", e.path(), e.inner()))?;
        config.validate().map_err(|e| anyhow::anyhow!("[reward] {e}"))?;
        Ok(config)
    }

    fn validate(&self) -> anyhow::Result<()> {
        if !self.reward.is_object() {
            anyhow::bail!("[reward] must be a table");
        }
        self.reward_config()?;
        let limits = &self.server;
        if limits.max_body_bytes == 0 {
            anyhow::bail!("[server] max_body_bytes must be positive");
        }
        if limits.max_in_flight == 0 {
            anyhow::bail!("[server] max_in_flight must be positive");
        }
        for (key, secs) in [
            ("header_timeout_secs", limits.header_timeout_secs),
            ("idle_timeout_secs", limits.idle_timeout_secs),
            ("body_timeout_secs", limits.body_timeout_secs),
        ] {
            if !(secs.is_finite() && secs > 0.0 && secs <= MAX_TIMEOUT_SECS) {
                anyhow::bail!("[server] {key} must be a number of seconds in (0, {MAX_TIMEOUT_SECS}], not {secs}");
            }
        }
        if limits.min_upload_bytes_per_sec == 0 {
            anyhow::bail!("[server] min_upload_bytes_per_sec must be positive");
        }
        if limits.max_connections == 0 || limits.max_connections_per_client == 0 {
            anyhow::bail!("[server] max_connections and max_connections_per_client must be positive");
        }
        if limits.token_env.as_deref().is_some_and(str::is_empty) {
            anyhow::bail!("[server] token_env must name an environment variable");
        }
        if self.openrlhf.assistant_headers.iter().all(|h| h.is_empty()) {
            anyhow::bail!("[openrlhf] assistant_headers needs at least one non-empty header");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_defaults() {
        let c = ServerConfig::from_toml("").unwrap();
        assert_eq!(c.server, Limits::default());
        assert_eq!(c.openrlhf, ChatTemplate::default());
    }

    #[test]
    fn unknown_key_is_an_error_naming_it() {
        let err = ServerConfig::from_toml("[server]\nmax_body = 3\n").unwrap_err();
        assert!(format!("{err:#}").contains("max_body"), "{err:#}");
    }

    #[test]
    fn the_documented_example_loads_with_its_stated_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/examples/serve.toml");
        let c = ServerConfig::load(&path).unwrap();
        assert_eq!(c.server, Limits::default());
        assert_eq!(c.openrlhf, ChatTemplate::default());
        assert_eq!(c.reward_config().unwrap(), RewardConfig::default());
    }

    #[test]
    fn bad_reward_value_names_the_key() {
        let err = ServerConfig::from_toml("[reward]\nformat_weight = 2.0\n").unwrap_err();
        assert!(format!("{err:#}").contains("format_weight"), "{err:#}");
    }

    #[test]
    fn bad_timeouts_and_limits_name_the_key() {
        for (text, key) in [
            ("[server]\nheader_timeout_secs = 0\n", "header_timeout_secs"),
            ("[server]\nidle_timeout_secs = -1.0\n", "idle_timeout_secs"),
            ("[server]\nbody_timeout_secs = 1e9\n", "body_timeout_secs"),
            ("[server]\nmin_upload_bytes_per_sec = 0\n", "min_upload_bytes_per_sec"),
            ("[server]\nmax_connections = 0\n", "max_connections"),
            ("[server]\ntoken_env = \"\"\n", "token_env"),
        ] {
            let err = ServerConfig::from_toml(text).unwrap_err();
            assert!(format!("{err:#}").contains(key), "{text}: {err:#}");
        }
        let c = ServerConfig::from_toml("[server]\nheader_timeout_secs = 0.5\nidle_timeout_secs = 2\n").unwrap();
        assert_eq!(c.server.deadlines().header, std::time::Duration::from_millis(500));
        assert_eq!(c.server.deadlines().idle, std::time::Duration::from_secs(2));
    }

    #[test]
    fn a_token_variable_that_is_not_set_is_an_error_naming_it() {
        let limits = Limits {
            token_env: Some("PIGEON_TEST_TOKEN_THAT_IS_NEVER_SET".into()),
            ..Limits::default()
        };
        let err = limits.token().unwrap_err();
        assert!(err.to_string().contains("PIGEON_TEST_TOKEN_THAT_IS_NEVER_SET"), "{err}");
        assert!(Limits::default().token().unwrap().is_none());
    }

    #[test]
    fn bad_address_is_an_error() {
        assert!(ServerConfig::from_toml("[server]\naddr = \"nowhere\"\n").is_err());
    }
}
