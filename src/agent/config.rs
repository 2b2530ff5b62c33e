//! Every parameter of the agent in one place (docs/agent.md), loadable from TOML.
//!
//! Defaults are the paper's navigation hyper-parameters and VLFM's mapping
//! settings (docs/agent.md); the other values are ours and each
//! says why it is what it is.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// The agent's parameters. Unknown keys in a TOML file are an error, so a
/// typo never silently falls back to a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentConfig {
    // ---- paper, table of navigation hyper-parameters ----
    /// tau_stair: detector confidence above which stairs count as seen.
    pub tau_stair: f32,
    /// tau_sus: fused confidence above which an object gets a Suspect Object PoI.
    pub tau_sus: f32,
    /// tau_target: fused confidence above which an object is the target.
    pub tau_target: f32,
    /// t_con: object confirmations per episode, at most.
    pub t_con: u32,
    /// t_acon: active confirmations (after walking to a suspect's viewpoint), at most.
    pub t_acon: u32,
    /// h_floor: cells this far below the agent's floor (metres, negative) are a sinking region.
    pub h_floor: f32,
    /// alpha_exp: floor switching is considered when explored cells / frontier cells exceed it.
    pub alpha_exp: f32,
    /// alpha_stuck: ... or when steps on this floor / explored cells exceed it.
    pub alpha_stuck: f32,
    /// n_floor: summary views shown in a floor-switch decision.
    pub n_floor: usize,
    /// t_stuck: steps toward one PoI before a stagnation review.
    pub t_stuck: u32,
    /// n_stair: stair boundaries offered as Stair PoIs, at most.
    pub n_stair: usize,
    /// n_prox: candidates offered in one selection, at most (the nearest ones).
    pub n_prox: usize,
    /// r_ban: radius made impassable around a banned PoI, metres.
    pub r_ban: f32,

    // ---- online maps (VLFM's settings) ----
    /// Map cell edge, metres (VLFM: 20 cells per metre).
    pub cell: f32,
    /// Side of the square map of one floor, metres, centred on where the agent
    /// first stands on that floor (VLFM: 50 m).
    pub map_size: f32,
    /// Robot radius for the inflated obstacle map, metres.
    pub agent_radius: f32,
    /// Points between these heights above the floor are obstacles, metres.
    /// VLFM uses 0.61 (it has no furniture lower than that to fear); our
    /// houses have low tables and beds, so lower.
    pub min_obstacle_height: f32,
    pub max_obstacle_height: f32,
    /// Depth pixels used per map update: every `depth_stride`-th column and
    /// row. The default, 3, takes 106 x 80 samples from the simulator's
    /// 320 x 240 depth image (a column every 0.75 degrees, 4 cm apart at
    /// 3 m, under a map cell); a robot with 640 x 480 depth would use 6 for
    /// the same density. Measured against 2 on 180 oracle episodes, success
    /// is the same (0.750 against 0.739) and a step is 1.19x cheaper.
    pub depth_stride: u32,
    /// Frontier clusters smaller than this many cells are ignored (noise).
    pub min_frontier_cells: usize,
    /// A connected region of sinking cells (lower than the floor by more
    /// than `h_floor`) of at least this many cells, whose edge meets
    /// explored navigable floor and that no detected stair covers, gets a
    /// Stair PoI going down at that edge (docs/agent.md); the Stair PoIs of a
    /// floor, of both kinds, stay within `n_stair`. 4 cells is 0.01 m2 at
    /// 5 cm cells: a stairwell seen over its rim covers hundreds, so this
    /// only keeps specks out.
    pub min_sinking_cells: usize,

    // ---- decisions and motion ----
    /// Views shown in a selection or confirmation, at most.
    pub max_views: usize,
    /// Markers closer than this to the image edge (pixels) are dropped.
    pub marker_edge_margin: f32,
    /// A PoI counts as reached within this distance, metres.
    pub reach_radius: f32,
    /// The agent stops when this close to a confirmed target's goal point, metres.
    pub stop_radius: f32,
    /// The coefficient an object's goal confidence is multiplied by, per
    /// confirmation answer. `True` (`confirm_gain`) also raises it at least
    /// to tau_target and confirms the object; `False` (`reject_factor`) and
    /// `Outdoor` (`outdoor_factor`) reject it; `Unconfirmed`
    /// (`unsure_factor`) leaves it a candidate. The paper multiplies by a
    /// coefficient per answer without giving values; these are ours.
    pub confirm_gain: f32,
    pub reject_factor: f32,
    pub unsure_factor: f32,
    pub outdoor_factor: f32,
    /// Passive confirmation: when objects seen in the current view have a
    /// goal confidence in [tau_sus, tau_target), ask about that view once,
    /// for all of them together (at most once per object, within t_con).
    pub passive_confirmation: bool,
    /// A passive question is asked only about objects covering at least
    /// this share of the current view: a smaller blob cannot be judged from
    /// the view (and the pixel-count rule's "present" threshold is 1 % of
    /// the image, so it would be labelled absent though it is there); such
    /// an object is confirmed actively, from near, instead.
    pub passive_min_share: f32,
    /// The look-alike table the confirmation prompt names look-alikes from
    /// (schemas/lookalikes.schema.json); unset: the built-in one.
    pub lookalikes_file: Option<PathBuf>,
    /// Directory with prompt template files overriding the built-in ones
    /// (`frontier_select.txt`, ...); unset: the built-in templates.
    pub prompts_dir: Option<PathBuf>,
}

impl Default for AgentConfig {
    fn default() -> Self {
        AgentConfig {
            tau_stair: 0.15,
            tau_sus: 0.25,
            tau_target: 0.70,
            t_con: 5,
            t_acon: 3,
            h_floor: -0.4,
            alpha_exp: 100.0,
            alpha_stuck: 0.01,
            n_floor: 6,
            t_stuck: 40,
            n_stair: 4,
            n_prox: 4,
            r_ban: 3.0,
            cell: 0.05,
            map_size: 50.0,
            agent_radius: 0.18,
            min_obstacle_height: 0.15,
            max_obstacle_height: 0.88,
            depth_stride: 3,
            min_frontier_cells: 8,
            min_sinking_cells: 4,
            max_views: 4,
            marker_edge_margin: 24.0,
            reach_radius: 0.35,
            stop_radius: 0.45,
            confirm_gain: 2.0,
            reject_factor: 0.2,
            unsure_factor: 1.0,
            outdoor_factor: 0.2,
            passive_confirmation: true,
            passive_min_share: 0.01,
            lookalikes_file: None,
            prompts_dir: None,
        }
    }
}

/// A config value out of range, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("agent config field `{field}`: {reason}")]
pub struct ConfigError {
    pub field: &'static str,
    pub reason: String,
}

impl AgentConfig {
    /// Read and validate a TOML file; the error names the file and the field.
    pub fn from_toml_file(path: &std::path::Path) -> anyhow::Result<AgentConfig> {
        use anyhow::Context;
        let text = std::fs::read_to_string(path).with_context(|| format!("reading agent config {}", path.display()))?;
        let config: AgentConfig =
            toml::from_str(&text).with_context(|| format!("parsing agent config {}", path.display()))?;
        config
            .validate()
            .with_context(|| format!("agent config {}", path.display()))?;
        Ok(config)
    }

    /// Check every value, naming the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field: &'static str, reason: &str| {
            Err(ConfigError {
                field,
                reason: reason.to_string(),
            })
        };
        let unit = [
            ("tau_stair", self.tau_stair),
            ("tau_sus", self.tau_sus),
            ("tau_target", self.tau_target),
        ];
        for (field, v) in unit {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(field, "must be in 0..=1");
            }
        }
        if self.tau_sus > self.tau_target {
            return bad("tau_sus", "must not exceed tau_target");
        }
        if self.t_acon > self.t_con {
            return bad("t_acon", "must not exceed t_con");
        }
        if !(self.h_floor.is_finite() && self.h_floor < 0.0) {
            return bad("h_floor", "must be a negative number of metres");
        }
        let positive = [
            ("alpha_exp", self.alpha_exp),
            ("alpha_stuck", self.alpha_stuck),
            ("r_ban", self.r_ban),
            ("cell", self.cell),
            ("map_size", self.map_size),
            ("agent_radius", self.agent_radius),
            ("max_obstacle_height", self.max_obstacle_height),
            ("reach_radius", self.reach_radius),
            ("stop_radius", self.stop_radius),
            ("confirm_gain", self.confirm_gain),
            ("reject_factor", self.reject_factor),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "must be a positive number");
            }
        }
        if !(0.01..=0.5).contains(&self.cell) {
            return bad("cell", "must be in 0.01..=0.5 metres");
        }
        if self.map_size / self.cell > 4096.0 {
            return bad("map_size", "gives more than 4096 cells a side; lower it or raise cell");
        }
        if !(self.min_obstacle_height.is_finite()
            && self.min_obstacle_height >= 0.0
            && self.min_obstacle_height < self.max_obstacle_height)
        {
            return bad("min_obstacle_height", "must be in 0..max_obstacle_height");
        }
        if self.reject_factor >= 1.0 {
            return bad(
                "reject_factor",
                "must be below 1 (it lowers a rejected object's confidence)",
            );
        }
        if self.confirm_gain < 1.0 {
            return bad("confirm_gain", "must be at least 1");
        }
        if !(self.unsure_factor.is_finite() && (0.0..=1.0).contains(&self.unsure_factor)) {
            return bad(
                "unsure_factor",
                "must be in 0..=1 (an unsure answer never raises confidence)",
            );
        }
        if !(self.passive_min_share.is_finite() && (0.0..=1.0).contains(&self.passive_min_share)) {
            return bad("passive_min_share", "must be in 0..=1 (a share of the image)");
        }
        if !(self.outdoor_factor.is_finite() && (0.0..1.0).contains(&self.outdoor_factor)) {
            return bad("outdoor_factor", "must be in 0..1 (it lowers an object seen outdoors)");
        }
        let counts = [
            ("n_floor", self.n_floor),
            ("n_stair", self.n_stair),
            ("n_prox", self.n_prox),
            ("max_views", self.max_views),
        ];
        for (field, v) in counts {
            if v == 0 || v > 16 {
                return bad(field, "must be in 1..=16");
            }
        }
        if self.t_stuck == 0 {
            return bad("t_stuck", "must be at least 1");
        }
        if self.min_sinking_cells == 0 {
            return bad("min_sinking_cells", "must be at least 1 cell");
        }
        if self.depth_stride == 0 || self.depth_stride > 16 {
            return bad("depth_stride", "must be in 1..=16");
        }
        if !(self.marker_edge_margin.is_finite() && self.marker_edge_margin >= 0.0) {
            return bad("marker_edge_margin", "must be a non-negative number of pixels");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_default_config_is_valid_and_has_the_papers_values() {
        let c = AgentConfig::default();
        c.validate().unwrap();
        assert_eq!(
            (c.t_con, c.t_acon, c.t_stuck, c.n_floor, c.n_stair, c.n_prox),
            (5, 3, 40, 6, 4, 4)
        );
        assert_eq!((c.tau_stair, c.tau_sus, c.tau_target, c.r_ban), (0.15, 0.25, 0.70, 3.0));
    }

    #[test]
    fn agent_config_errors_name_the_field() {
        let e = AgentConfig {
            tau_sus: 0.9,
            ..AgentConfig::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "tau_sus");
        let e = toml::from_str::<AgentConfig>("tau_suss = 0.3").unwrap_err();
        assert!(e.to_string().contains("tau_suss"), "{e}");
    }
}
