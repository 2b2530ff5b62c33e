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
    fn bad_address_is_an_error() {
        assert!(ServerConfig::from_toml("[server]\naddr = \"nowhere\"\n").is_err());
    }
}
