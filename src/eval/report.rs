//! `DIR/report.json` (`schemas/eval-report.schema.json`): SR, SPL, SoftSPL
//! and distance to goal with 95 % intervals, overall, per goal category and
//! by floor kind; calls per episode by task; the VLM's figures (#Out=0,
//! #Unconf., unreadable replies, response length, token entropy, latency);
//! timing. Built from episode records alone, so `pigeon eval compare`
//! builds the same report for a `pigeon agent run` directory.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::calls::EpisodeCalls;
use super::record::EvalEpisode;
use super::stats::{Interval, bootstrap_mean, wilson};

/// Version written in every report; readers refuse newer. 2 added the
/// token entropy (`calls.mean_token_entropy` and its companions,
/// `top_logprobs`); version 1 reports still read, without them.
pub const REPORT_FORMAT_VERSION: u32 = 2;

/// How the intervals were drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntervalMethod {
    pub confidence: f64,
    /// `wilson`: Wilson's score interval.
    pub success_rate: String,
    /// `percentile_bootstrap`: of the mean, for SPL, SoftSPL and DTG.
    pub means: String,
    pub bootstrap_resamples: u32,
    pub bootstrap_seed: u64,
}

/// The figures of a group of episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Group {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: Interval,
    pub spl: Interval,
    pub soft_spl: Interval,
    /// Mean final geodesic distance to the goal region, metres, over the
    /// episodes whose final position can still reach it; `null` if none can.
    pub distance_to_goal: Option<Interval>,
    /// Episodes whose final position cannot reach the goal (left out of DTG).
    pub unreachable_final: usize,
    /// Policy calls per episode, in all and by task.
    pub calls_per_episode: f64,
    pub calls_per_episode_by_task: BTreeMap<String, f64>,
}

/// The VLM's figures over all episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CallFigures {
    pub calls: u64,
    pub answered: u64,
    /// Calls without an answer after every retry.
    pub failed: u64,
    pub retries: u64,
    /// Replies that could not be read (failed calls included); each got the
    /// fallback answer (0, Unconfirmed, no).
    pub unreadable: u64,
    pub unreadable_by_task: BTreeMap<String, u64>,
    /// Selections, and those answered 0 (#Out=0; readable answers only).
    pub selections: u64,
    pub answered_zero: u64,
    /// Confirmations, and those answered Unconfirmed (#Unconf.; readable answers only).
    pub confirmations: u64,
    pub answered_unconfirmed: u64,
    /// Mean `usage.completion_tokens` over the answers that had it.
    pub mean_completion_tokens: Option<f64>,
    pub answers_with_usage: u64,
    /// Mean answer length, characters, over answered calls.
    pub mean_answer_chars: Option<f64>,
    /// Mean time of an answered attempt, milliseconds.
    pub mean_latency_ms: Option<f64>,
    /// Mean token entropy, nats, over the answers that came with logprobs:
    /// each answer's mean over its tokens, then the mean over answers. Each
    /// token's entropy is over its top `top_logprobs` alternatives and the
    /// probability they leave over as one more outcome: a lower bound of the
    /// full-vocabulary entropy (`crate::policy::vlm` entropy module).
    #[serde(default)]
    pub mean_token_entropy: Option<f64>,
    /// The same over all those answers' tokens pooled (long answers weigh more).
    #[serde(default)]
    pub pooled_token_entropy: Option<f64>,
    #[serde(default)]
    pub answers_with_logprobs: u64,
}

/// Wall-clock figures (the part of a report that differs between two runs
/// of the same episodes).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// The invocation that finished the run, seconds (a resumed run's
    /// earlier invocations are not in it).
    pub wall_seconds: f64,
    /// Time inside episodes, summed over all episodes of every invocation.
    pub episode_seconds: f64,
    /// Episodes finished by earlier invocations (`--resume`).
    pub resumed_episodes: usize,
    /// `vlm.max_in_flight` and the episodes played at once.
    pub max_in_flight: usize,
    pub episodes_in_flight: usize,
    /// Requests in flight, sampled every 50 ms while episodes ran: the mean
    /// and the most seen.
    pub mean_calls_in_flight: f64,
    pub peak_calls_in_flight: usize,
}

/// What was evaluated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    /// `vlm` for `pigeon eval`; the policy of a `pigeon agent run`.
    pub policy: String,
    pub model: Option<String>,
    pub endpoint: Option<String>,
    pub episodes_file: Option<String>,
    pub seed: u64,
    /// Alternatives per token the requests asked for (`[vlm] top_logprobs`),
    /// which bounds the entropy (at most ln(k + 1) a token); `null` when no
    /// logprobs were asked for or no model was served.
    #[serde(default)]
    pub top_logprobs: Option<u32>,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Report {
    pub format_version: u32,
    #[serde(flatten)]
    pub run: RunInfo,
    /// First 16 hex digits of SHA-256 over the sorted episode ids: two
    /// reports with the same value were run on the same episodes.
    pub episode_set: String,
    pub intervals: IntervalMethod,
    pub overall: Group,
    pub per_category: BTreeMap<String, Group>,
    /// `same_floor` (a goal on the start floor) and `cross_floor`.
    pub per_floor_kind: BTreeMap<String, Group>,
    /// `null` for policies without a served model.
    pub calls: Option<CallFigures>,
    /// `null` when the report is rebuilt from another command's records.
    pub timing: Option<Timing>,
}

impl Report {
    /// The report of `records` (in any order; groups are keyed, so the
    /// result does not depend on it).
    pub fn build(run: RunInfo, records: &[EvalEpisode], resamples: u32, seed: u64, timing: Option<Timing>) -> Report {
        let all: Vec<&EvalEpisode> = records.iter().collect();
        let mut per_category: BTreeMap<String, Vec<&EvalEpisode>> = BTreeMap::new();
        let mut per_floor_kind: BTreeMap<String, Vec<&EvalEpisode>> = BTreeMap::new();
        for r in records {
            per_category.entry(r.record.goal_category.clone()).or_default().push(r);
            let kind = if r.record.cross_floor {
                "cross_floor"
            } else {
                "same_floor"
            };
            per_floor_kind.entry(kind.to_string()).or_default().push(r);
        }
        let group = |v: &[&EvalEpisode]| group_of(v, resamples, seed);
        let calls = records.iter().any(|r| r.vlm.is_some()).then(|| {
            let mut sum = EpisodeCalls::default();
            for c in records.iter().filter_map(|r| r.vlm.as_ref()) {
                sum.add(c);
            }
            figures(&sum)
        });
        Report {
            format_version: REPORT_FORMAT_VERSION,
            run,
            episode_set: episode_set(records.iter().map(|r| r.record.episode_id.as_str())),
            intervals: IntervalMethod {
                confidence: 0.95,
                success_rate: "wilson".into(),
                means: "percentile_bootstrap".into(),
                bootstrap_resamples: resamples,
                bootstrap_seed: seed,
            },
            overall: group(&all),
            per_category: per_category.iter().map(|(k, v)| (k.clone(), group(v))).collect(),
            per_floor_kind: per_floor_kind.iter().map(|(k, v)| (k.clone(), group(v))).collect(),
            calls,
            timing,
        }
    }
}

fn group_of(records: &[&EvalEpisode], resamples: u32, seed: u64) -> Group {
    let n = records.len();
    let metric = |f: &dyn Fn(&EvalEpisode) -> f64| records.iter().map(|r| f(r)).collect::<Vec<f64>>();
    let mean_of = |values: Vec<f64>| {
        bootstrap_mean(&values, resamples, seed).unwrap_or(Interval {
            value: 0.0,
            low: 0.0,
            high: 0.0,
        })
    };
    let successes = records.iter().filter(|r| r.record.metrics.success).count();
    let distances: Vec<f64> = records
        .iter()
        .filter_map(|r| r.record.metrics.distance_to_goal.map(f64::from))
        .collect();
    let per = n.max(1) as f64;
    let mut by_task: BTreeMap<String, f64> = BTreeMap::new();
    for r in records {
        for (task, count) in &r.record.decisions {
            *by_task.entry(task.clone()).or_insert(0.0) += f64::from(*count) / per;
        }
    }
    Group {
        episodes: n,
        successes,
        success_rate: wilson(successes, n),
        spl: mean_of(metric(&|r| f64::from(r.record.metrics.spl))),
        soft_spl: mean_of(metric(&|r| f64::from(r.record.metrics.soft_spl))),
        distance_to_goal: bootstrap_mean(&distances, resamples, seed),
        unreachable_final: n - distances.len(),
        calls_per_episode: records.iter().map(|r| f64::from(r.record.policy_calls)).sum::<f64>() / per,
        calls_per_episode_by_task: by_task,
    }
}

fn figures(c: &EpisodeCalls) -> CallFigures {
    let mean = |sum: f64, n: u32| (n > 0).then(|| sum / f64::from(n));
    CallFigures {
        calls: c.calls.into(),
        answered: c.answered.into(),
        failed: c.failed.into(),
        retries: c.retries.into(),
        unreadable: c.unreadable.into(),
        unreadable_by_task: c
            .unreadable_by_task
            .iter()
            .map(|(k, v)| (k.clone(), u64::from(*v)))
            .collect(),
        selections: c.selections.into(),
        answered_zero: c.answered_zero.into(),
        confirmations: c.confirmations.into(),
        answered_unconfirmed: c.answered_unconfirmed.into(),
        mean_completion_tokens: mean(c.completion_tokens as f64, c.answers_with_usage),
        answers_with_usage: c.answers_with_usage.into(),
        mean_answer_chars: mean(c.answer_chars as f64, c.answered),
        mean_latency_ms: mean(c.latency_ms, c.answered),
        mean_token_entropy: mean(c.entropy_sum, c.answers_with_logprobs),
        pooled_token_entropy: (c.entropy_tokens > 0).then(|| c.token_entropy_sum / c.entropy_tokens as f64),
        answers_with_logprobs: c.answers_with_logprobs.into(),
    }
}

/// 16 hex digits of SHA-256 over the sorted ids, one a line.
pub fn episode_set<'a>(ids: impl Iterator<Item = &'a str>) -> String {
    use sha2::{Digest, Sha256};
    let mut ids: Vec<&str> = ids.collect();
    ids.sort_unstable();
    let mut h = Sha256::new();
    for id in ids {
        h.update(id.as_bytes());
        h.update(b"\n");
    }
    h.finalize().iter().take(8).map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entropy_is_averaged_per_answer_and_pooled_over_tokens() {
        // two answers: 2 tokens of mean 0.5 nats, 6 tokens of mean 1.5 nats
        let a = EpisodeCalls {
            calls: 1,
            answered: 1,
            answers_with_logprobs: 1,
            entropy_sum: 0.5,
            entropy_tokens: 2,
            token_entropy_sum: 1.0,
            ..EpisodeCalls::default()
        };
        let b = EpisodeCalls {
            answers_with_logprobs: 1,
            entropy_sum: 1.5,
            entropy_tokens: 6,
            token_entropy_sum: 9.0,
            ..a.clone()
        };
        let mut sum = EpisodeCalls::default();
        sum.add(&a);
        sum.add(&b);
        let f = figures(&sum);
        assert_eq!(f.answers_with_logprobs, 2);
        assert!((f.mean_token_entropy.unwrap() - 1.0).abs() < 1e-12);
        assert!((f.pooled_token_entropy.unwrap() - 10.0 / 8.0).abs() < 1e-12);
        // no logprobs at all: absent, not 0
        let none = figures(&EpisodeCalls {
            calls: 3,
            answered: 3,
            ..EpisodeCalls::default()
        });
        assert_eq!((none.mean_token_entropy, none.pooled_token_entropy), (None, None));
    }

    #[test]
    fn records_and_reports_from_before_the_entropy_still_read() {
        // an episode's `vlm` figures as a resumed run's earlier invocation wrote them
        let old = r#"{"calls": 2, "answered": 2, "failed": 0, "retries": 0, "unreadable": 0,
            "unreadable_by_task": {}, "selections": 2, "answered_zero": 0, "confirmations": 0,
            "answered_unconfirmed": 0, "completion_tokens": 10, "answers_with_usage": 2,
            "answer_chars": 40, "latency_ms": 3.0}"#;
        let calls: EpisodeCalls = serde_json::from_str(old).unwrap();
        assert_eq!((calls.answers_with_logprobs, calls.entropy_tokens), (0, 0));
        let figures = figures(&calls);
        assert_eq!(figures.mean_token_entropy, None);
        let mut v = serde_json::to_value(&figures).unwrap();
        for key in ["mean_token_entropy", "pooled_token_entropy", "answers_with_logprobs"] {
            v.as_object_mut().unwrap().remove(key);
        }
        let back: CallFigures = serde_json::from_value(v).unwrap();
        assert_eq!(back, figures);
    }
}
