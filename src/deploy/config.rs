//! `deploy.toml`: where the deploy server listens (`[server]`, the reward
//! server's table, so the same deadlines, caps and token apply), how many
//! robots it serves and who answers the agent's decisions (`[deploy]`),
//! the served model (`[vlm]`), the agent (`[agent]`, the table
//! `schemas/agent-config.schema.json` describes), an optional detector
//! service (`[detector]`) and what a session's recording holds (`[record]`,
//! as `pigeon eval`'s). Every key is optional but `[vlm]` with the `vlm`
//! policy.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::detector::DetectorConfig;
use crate::agent::AgentConfig;
use crate::eval::RecordSettings;
use crate::policy::vlm::VlmConfig;
use crate::server::Limits;

/// The port the deploy server listens on unless told otherwise (the reward
/// server has 8000).
pub const DEFAULT_PORT: u16 = 8100;

/// Who answers the agent's decisions on a robot: never an oracle, which
/// needs the ground truth a home does not have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeployPolicy {
    /// The served VLM of `[vlm]`.
    Vlm,
    /// Uniform picks seeded per session: for trying a robot's wiring
    /// without a model.
    Random,
}

/// `[deploy]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeploySettings {
    pub policy: DeployPolicy,
    /// Sessions open at once; one more is refused (503).
    pub max_sessions: usize,
    /// A session without a step for this long is closed (seconds).
    pub session_idle_secs: f64,
    /// Write one MCAP recording per session into this directory (relative
    /// to the config file); none when absent.
    pub record_dir: Option<PathBuf>,
    /// Seed of the `random` policy (mixed with the session's number).
    pub seed: u64,
}

impl Default for DeploySettings {
    fn default() -> Self {
        DeploySettings {
            policy: DeployPolicy::Vlm,
            max_sessions: 16,
            session_idle_secs: 600.0,
            record_dir: None,
            seed: 0,
        }
    }
}

/// The whole file.
#[derive(Debug, Clone)]
pub struct DeployConfig {
    pub server: Limits,
    pub deploy: DeploySettings,
    pub vlm: Option<VlmConfig>,
    pub agent: AgentConfig,
    pub detector: Option<DetectorConfig>,
    /// What a session's recording holds (`[record]`, as `pigeon eval`'s).
    pub record: RecordSettings,
}

impl Default for DeployConfig {
    fn default() -> Self {
        DeployConfig {
            server: Limits {
                addr: SocketAddr::from(([127, 0, 0, 1], DEFAULT_PORT)),
                ..Limits::default()
            },
            deploy: DeploySettings::default(),
            vlm: None,
            agent: AgentConfig::default(),
            detector: None,
            record: RecordSettings::default(),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    server: Option<toml::Table>,
    #[serde(default)]
    deploy: DeploySettings,
    vlm: Option<VlmConfig>,
    agent: Option<AgentConfig>,
    detector: Option<DetectorConfig>,
    #[serde(default)]
    record: RecordSettings,
}

impl DeployConfig {
    /// Read `path`; a relative `record_dir` or `[vlm] ca_file` is taken from
    /// the file's folder.
    pub fn load(path: &Path) -> Result<DeployConfig> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut config =
            DeployConfig::from_toml(&text).with_context(|| format!("{}: not a deploy config", path.display()))?;
        if let Some(dir) = &config.deploy.record_dir
            && dir.is_relative()
        {
            let base = path.parent().unwrap_or(Path::new("."));
            config.deploy.record_dir = Some(base.join(dir));
        }
        if let Some(vlm) = &mut config.vlm {
            vlm.paths_relative_to(path);
        }
        Ok(config)
    }

    /// Parse and check a config's text.
    pub fn from_toml(text: &str) -> Result<DeployConfig> {
        let file: File = toml::from_str(text)?;
        let mut server = DeployConfig::default().server;
        if let Some(table) = file.server {
            let addr_given = table.contains_key("addr");
            server = Limits::deserialize(toml::Value::Table(table)).context("[server]")?;
            if !addr_given {
                server.addr.set_port(DEFAULT_PORT);
            }
        }
        let config = DeployConfig {
            server,
            deploy: file.deploy,
            vlm: file.vlm,
            agent: file.agent.unwrap_or_default(),
            detector: file.detector,
            record: file.record,
        };
        config.check()?;
        Ok(config)
    }

    /// Refuse what cannot work, naming the key.
    pub fn check(&self) -> Result<()> {
        self.agent.validate().context("[agent]")?;
        if self.deploy.max_sessions == 0 {
            bail!("[deploy] max_sessions: must be at least 1");
        }
        if !(self.deploy.session_idle_secs.is_finite() && self.deploy.session_idle_secs > 0.0) {
            bail!(
                "[deploy] session_idle_secs: {} is not a positive number of seconds",
                self.deploy.session_idle_secs
            );
        }
        match (&self.vlm, self.deploy.policy) {
            (Some(vlm), _) => vlm.validate().context("[vlm]")?,
            (None, DeployPolicy::Vlm) => {
                bail!(
                    "[vlm]: missing; the vlm policy needs `endpoint` and `model` (or set [deploy] policy = \"random\")"
                )
            }
            (None, DeployPolicy::Random) => {}
        }
        if let Some(d) = &self.detector {
            d.validate().context("[detector]")?;
        }
        self.record.check().context("[record]")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_needs_a_vlm_and_a_random_one_does_not() {
        let e = DeployConfig::from_toml("").unwrap_err();
        assert!(format!("{e:#}").contains("[vlm]"), "{e:#}");
        let c = DeployConfig::from_toml("[deploy]\npolicy = \"random\"\n").unwrap();
        assert_eq!(c.server.addr.port(), DEFAULT_PORT);
    }

    #[test]
    fn server_keys_are_the_reward_servers_and_typos_are_errors() {
        let c = DeployConfig::from_toml("[deploy]\npolicy = \"random\"\n[server]\nmax_body_bytes = 1000\n").unwrap();
        assert_eq!((c.server.max_body_bytes, c.server.addr.port()), (1000, DEFAULT_PORT));
        let c = DeployConfig::from_toml("[deploy]\npolicy = \"random\"\n[server]\naddr = \"127.0.0.1:9\"\n").unwrap();
        assert_eq!(c.server.addr.port(), 9);
        for bad in [
            "[deploy]\npolicy = \"random\"\nmax_sesions = 3\n",
            "[deploy]\npolicy = \"oracle\"\n",
            "[deploy]\npolicy = \"random\"\n[server]\nmax_body = 3\n",
            "[deploy]\npolicy = \"random\"\nmax_sessions = 0\n",
            "[vlm]\nendpoint = \"ftp://x\"\nmodel = \"m\"\n",
            "[deploy]\npolicy = \"random\"\n[record]\ncamera_every = 0\n",
        ] {
            assert!(DeployConfig::from_toml(bad).is_err(), "{bad}");
        }
    }
}
