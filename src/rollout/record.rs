//! What a run writes: one record per episode (`episodes.jsonl`,
//! `schemas/agent-episode.schema.json`) and the summary over them
//! (`summary.json`, `schemas/agent-summary.schema.json`).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::failure::{EpisodeTrace, FailureCause, FailureFacts};
use crate::agent::{Agent, AgentEnd};
use crate::sim::Env;
use crate::sim::episode::Episode;
use crate::sim::metrics::{EpisodeMetrics, MetricsSummary};
use crate::sim::motion::EndReason;

/// One episode's outcome. Everything in it follows from the episode, the
/// seed and the configs, so a run's `episodes.jsonl` is byte-identical for a
/// seed whatever the thread count; timing lives in [`RunTiming`].
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub episode_id: String,
    pub scene_id: String,
    pub goal_category: String,
    pub seed: u64,
    /// Floor the episode starts on, and whether a goal is on another floor
    /// than the start (every goal instance elsewhere).
    pub start_floor: usize,
    pub cross_floor: bool,
    /// Habitat's metrics, as `sim walk` writes them.
    pub metrics: EpisodeMetrics,
    /// Why the simulator ended the episode.
    pub end_reason: EndReason,
    /// Why the agent stopped, when it did: `reached_target` or `nothing_left`.
    pub agent_end: Option<AgentEnd>,
    /// Decisions asked, by task.
    pub decisions: BTreeMap<String, u32>,
    /// Policy calls in all.
    pub policy_calls: u32,
    pub unsure_selections: u32,
    pub unreadable_replies: u32,
    pub blocked_moves: u32,
    pub floors_visited: u32,
    /// PoIs banned by stagnation reviews, and of them those banned without
    /// asking (too few views of the PoI: stuck).
    pub bans: u32,
    #[serde(default)]
    pub auto_bans: u32,
    /// Confirmations asked about the current view, and after walking up to
    /// an object.
    #[serde(default)]
    pub passive_confirmations: u32,
    #[serde(default)]
    pub active_confirmations: u32,
    /// Climbs started, and of them those given up.
    #[serde(default)]
    pub climbs: u32,
    #[serde(default)]
    pub climbs_failed: u32,
    /// Largest share of a frame the goal covered (ground truth).
    #[serde(default)]
    pub goal_view_share: f32,
    /// Why the episode failed (docs/agent.md, "Why episodes fail"); null
    /// for a success.
    #[serde(default)]
    pub failure: Option<FailureCause>,
}

impl EpisodeRecord {
    pub fn new(episode: &Episode, env: &Env, agent: &Agent, trace: EpisodeTrace) -> EpisodeRecord {
        let stats = agent.stats();
        let facts = FailureFacts::of(env, agent, trace);
        EpisodeRecord {
            episode_id: episode.episode_id.clone(),
            scene_id: episode.scene_id.clone(),
            goal_category: episode.goal_category.name().to_string(),
            seed: episode.seed,
            start_floor: episode.start.floor,
            cross_floor: !env.goal_on_floor(episode.start.floor),
            metrics: env.metrics(),
            end_reason: env.ended().unwrap_or(EndReason::StepLimit),
            agent_end: agent.end(),
            decisions: stats.decisions.clone(),
            policy_calls: stats.decisions.values().sum(),
            unsure_selections: stats.unsure_selections,
            unreadable_replies: stats.unreadable,
            blocked_moves: stats.blocked_moves,
            floors_visited: stats.floors_visited,
            bans: stats.bans,
            auto_bans: stats.auto_bans,
            passive_confirmations: stats.passive_confirmations,
            active_confirmations: stats.active_confirmations,
            climbs: stats.climbs,
            climbs_failed: stats.climbs_failed,
            goal_view_share: facts.sightings.max_share,
            failure: facts.cause(),
        }
    }
}

/// Averages over a group of episodes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GroupSummary {
    pub episodes: usize,
    pub success_rate: f32,
    pub spl: f32,
    pub soft_spl: f32,
    /// Mean final distance to goal over episodes that could still reach it.
    pub mean_distance_to_goal: Option<f32>,
    /// Mean decisions per episode, by task.
    pub decisions_per_episode: BTreeMap<String, f32>,
    pub policy_calls_per_episode: f32,
    /// Failed episodes by cause (docs/agent.md, "Why episodes fail").
    #[serde(default)]
    pub failures: BTreeMap<String, u32>,
}

impl GroupSummary {
    pub fn of(records: &[&EpisodeRecord]) -> GroupSummary {
        let metrics: Vec<EpisodeMetrics> = records.iter().map(|r| r.metrics).collect();
        let m = MetricsSummary::of(&metrics);
        let n = records.len().max(1) as f32;
        let mut decisions: BTreeMap<String, f32> = BTreeMap::new();
        for r in records {
            for (task, count) in &r.decisions {
                *decisions.entry(task.clone()).or_insert(0.0) += *count as f32 / n;
            }
        }
        GroupSummary {
            episodes: records.len(),
            success_rate: m.success_rate,
            spl: m.spl,
            soft_spl: m.soft_spl,
            mean_distance_to_goal: m.distance_to_goal,
            decisions_per_episode: decisions,
            policy_calls_per_episode: records.iter().map(|r| r.policy_calls as f32).sum::<f32>() / n,
            failures: records
                .iter()
                .filter_map(|r| r.failure)
                .fold(BTreeMap::new(), |mut m, c| {
                    *m.entry(c.as_str().to_string()).or_insert(0) += 1;
                    m
                }),
        }
    }
}

/// The whole run's summary: overall, per goal category, and split by
/// whether the goal is on the start floor.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SummaryFile {
    pub policy: String,
    pub seed: u64,
    #[serde(flatten)]
    pub overall: GroupSummary,
    pub per_category: BTreeMap<String, GroupSummary>,
    /// Episodes whose goal is on the start floor (`same_floor`) or only on
    /// another floor (`cross_floor`).
    pub per_floor_kind: BTreeMap<String, GroupSummary>,
    /// How long the run took: the one part of a run's output that differs
    /// between two runs with the same seed.
    pub timing: RunTiming,
}

/// Wall-clock figures of a run, kept out of the per-episode records so those
/// stay deterministic.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunTiming {
    /// Worker threads the episodes ran on.
    pub threads: usize,
    /// The whole run, scene loading included, seconds.
    pub wall_seconds: f64,
    /// Time spent inside episodes, summed over episodes (so over threads), seconds.
    pub episode_seconds: f64,
    /// Simulator steps per second of episode time: one thread's speed.
    pub steps_per_second: f64,
}

/// Builds a [`SummaryFile`].
pub struct EpisodeSummary;

impl EpisodeSummary {
    pub fn of(policy: &str, seed: u64, records: &[EpisodeRecord], timing: RunTiming) -> SummaryFile {
        let all: Vec<&EpisodeRecord> = records.iter().collect();
        let mut per_category: BTreeMap<String, Vec<&EpisodeRecord>> = BTreeMap::new();
        let mut per_floor_kind: BTreeMap<String, Vec<&EpisodeRecord>> = BTreeMap::new();
        for r in records {
            per_category.entry(r.goal_category.clone()).or_default().push(r);
            let kind = if r.cross_floor { "cross_floor" } else { "same_floor" };
            per_floor_kind.entry(kind.to_string()).or_default().push(r);
        }
        SummaryFile {
            policy: policy.to_string(),
            seed,
            overall: GroupSummary::of(&all),
            per_category: per_category
                .into_iter()
                .map(|(k, v)| (k, GroupSummary::of(&v)))
                .collect(),
            per_floor_kind: per_floor_kind
                .into_iter()
                .map(|(k, v)| (k, GroupSummary::of(&v)))
                .collect(),
            timing,
        }
    }
}
