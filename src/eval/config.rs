//! `pigeon eval --config eval.toml`: the `[vlm]` table (the served model,
//! as for `pigeon agent run --vlm-config`), `[eval]` (how episodes run and
//! how intervals are drawn) and `[record]` (what `--record` writes).
//! Command-line flags override the file; unknown keys are an error naming
//! the key.

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use crate::policy::vlm::VlmConfig;

/// Everything `pigeon eval` reads from its config file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    pub vlm: VlmConfig,
    pub eval: EvalSettings,
    pub record: RecordSettings,
}

/// How episodes run and how the report's intervals are drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalSettings {
    /// Episodes played at once; 0 means twice `vlm.max_in_flight` (at
    /// least 2), so that while some episodes render and plan, others have
    /// requests waiting: the endpoint, not the agent, sets the pace.
    pub episodes_in_flight: usize,
    /// Resamples of the percentile bootstrap behind the SPL, SoftSPL and
    /// distance intervals.
    pub bootstrap_resamples: u32,
    /// Seed of the bootstrap's resampling, so a report is the same for the
    /// same episodes.
    pub bootstrap_seed: u64,
}

impl Default for EvalSettings {
    fn default() -> Self {
        EvalSettings {
            episodes_in_flight: 0,
            bootstrap_resamples: 2000,
            bootstrap_seed: 0,
        }
    }
}

/// What `--record` puts in each episode's MCAP file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordSettings {
    /// Write the camera's RGB (and depth) every this many steps; decisions,
    /// poses and the trajectory are written at every step regardless.
    pub camera_every: u32,
    /// Also write the depth image, as a colour map.
    pub depth: bool,
    /// JPEG quality of the camera frames (decision images keep the quality
    /// the model got).
    pub jpeg_quality: u8,
    /// Side of the agent's map pictures, pixels.
    pub map_size: u32,
    /// Also write every step's observation losslessly (`/pigeon/observation`:
    /// PNG colour, float32 depth, pose, detections), so `pigeon deploy
    /// check` can post the episode to a deploy server as a robot would.
    pub observations: bool,
    /// Simulated time of one step, milliseconds: step `k` is logged at
    /// `k * step_ms` (the simulator has no clock; 100 ms plays an episode
    /// of 500 steps in 50 s at 1x).
    pub step_ms: u64,
}

impl Default for RecordSettings {
    fn default() -> Self {
        RecordSettings {
            camera_every: 1,
            depth: true,
            jpeg_quality: 80,
            map_size: 480,
            observations: true,
            step_ms: 100,
        }
    }
}

impl RecordSettings {
    /// Refuse settings that cannot work, naming the key (`pigeon deploy`'s
    /// `[record]` is checked the same way).
    pub fn check(&self) -> Result<()> {
        if self.camera_every == 0 {
            bail!("record `camera_every`: must be at least 1");
        }
        if !(1..=100).contains(&self.jpeg_quality) {
            bail!("record `jpeg_quality`: {} is not in 1..=100", self.jpeg_quality);
        }
        if !(64..=4096).contains(&self.map_size) {
            bail!("record `map_size`: {} is not in 64..=4096", self.map_size);
        }
        if self.step_ms == 0 {
            bail!("record `step_ms`: must be at least 1");
        }
        Ok(())
    }
}

impl EvalConfig {
    /// Read `path` (TOML); a relative `[vlm] ca_file` is taken from its folder.
    pub fn from_toml_file(path: &Path) -> Result<EvalConfig> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut config: EvalConfig =
            toml::from_str(&text).with_context(|| format!("{}: not an eval config", path.display()))?;
        config.vlm.paths_relative_to(path);
        config
            .check()
            .with_context(|| format!("{}: bad eval config", path.display()))?;
        Ok(config)
    }

    /// Refuse settings that cannot work, naming the key (the `[vlm]` table
    /// is checked when its client is made, after the flags are applied).
    pub fn check(&self) -> Result<()> {
        if self.eval.bootstrap_resamples < 100 {
            bail!(
                "eval `bootstrap_resamples`: {} is too few for a 95 % interval (at least 100)",
                self.eval.bootstrap_resamples
            );
        }
        self.record.check()
    }

    /// Episodes at once, `episodes_in_flight` resolved.
    pub fn episodes_in_flight(&self) -> usize {
        match self.eval.episodes_in_flight {
            0 => (2 * self.vlm.max_in_flight).max(2),
            n => n,
        }
    }
}
