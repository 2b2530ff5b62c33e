//! One episode's VLM figures: what its decisions cost and what came back
//! (#Out=0, #Unconf., response length, token entropy). Kept per episode
//! (in `DIR/episodes.jsonl`), so a resumed run's report counts the
//! episodes of every invocation alike.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::agent::{Choice, Confirm, Decision, Reply, Task};
use crate::policy::vlm::CallOutcome;

/// Counters of one episode's requests. "Answered 0" and "answered
/// Unconfirmed" count readable answers only: a reply that could not be
/// read (and so fell back to 0 or Unconfirmed) is counted in `unreadable`
/// and nowhere else.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeCalls {
    /// Decisions sent to the endpoint.
    pub calls: u32,
    /// Calls that got a chat completion.
    pub answered: u32,
    /// Calls without an answer after every retry.
    pub failed: u32,
    /// Attempts beyond the first, over all calls.
    pub retries: u32,
    /// Replies that could not be read as an answer to their question,
    /// failed calls included.
    pub unreadable: u32,
    /// `unreadable` by task.
    pub unreadable_by_task: BTreeMap<String, u32>,
    /// frontier_select and stair_select calls, and how many were answered 0 (#Out=0).
    pub selections: u32,
    pub answered_zero: u32,
    /// object_confirm calls, and how many were answered Unconfirmed (#Unconf.).
    pub confirmations: u32,
    pub answered_unconfirmed: u32,
    /// Sum of `usage.completion_tokens` over the answers that had it, and how many did.
    pub completion_tokens: u64,
    pub answers_with_usage: u32,
    /// Sum of answer lengths, characters (answered calls).
    pub answer_chars: u64,
    /// Sum of the answered attempts' latencies, milliseconds.
    pub latency_ms: f64,
    /// Answers that came with per-token logprobs, and the sum of their mean
    /// token entropies (nats; each answer's mean over its tokens).
    #[serde(default)]
    pub answers_with_logprobs: u32,
    #[serde(default)]
    pub entropy_sum: f64,
    /// Those answers' tokens, and the sum of the tokens' entropies (nats).
    #[serde(default)]
    pub entropy_tokens: u64,
    #[serde(default)]
    pub token_entropy_sum: f64,
}

impl EpisodeCalls {
    /// Count one decision's call.
    pub fn count(&mut self, decision: &Decision, reply: &Reply, outcome: &CallOutcome) {
        self.calls += 1;
        self.retries += outcome.attempts.saturating_sub(1);
        match outcome.latency {
            Some(latency) => {
                self.answered += 1;
                self.latency_ms += latency.as_secs_f64() * 1e3;
                self.answer_chars += reply.text.as_deref().map_or(0, |t| t.chars().count() as u64);
                if let Some(tokens) = outcome.completion_tokens {
                    self.completion_tokens += tokens;
                    self.answers_with_usage += 1;
                }
                if let Some(e) = outcome.entropy {
                    self.answers_with_logprobs += 1;
                    self.entropy_sum += e.mean();
                    self.entropy_tokens += e.tokens;
                    self.token_entropy_sum += e.sum;
                }
            }
            None => self.failed += 1,
        }
        if reply.unreadable {
            self.unreadable += 1;
            *self
                .unreadable_by_task
                .entry(decision.task.as_str().to_string())
                .or_insert(0) += 1;
        }
        match decision.task {
            Task::FrontierSelect | Task::StairSelect => {
                self.selections += 1;
                if !reply.unreadable && reply.choice == Choice::Select(0) {
                    self.answered_zero += 1;
                }
            }
            Task::ObjectConfirm => {
                self.confirmations += 1;
                if !reply.unreadable && reply.choice == Choice::Confirm(Confirm::Unconfirmed) {
                    self.answered_unconfirmed += 1;
                }
            }
            Task::FloorSwitch | Task::StagnationBan => {}
            Task::StairType => {}
        }
    }

    /// Add another episode's counters.
    pub fn add(&mut self, other: &EpisodeCalls) {
        self.calls += other.calls;
        self.answered += other.answered;
        self.failed += other.failed;
        self.retries += other.retries;
        self.unreadable += other.unreadable;
        for (task, n) in &other.unreadable_by_task {
            *self.unreadable_by_task.entry(task.clone()).or_insert(0) += n;
        }
        self.selections += other.selections;
        self.answered_zero += other.answered_zero;
        self.confirmations += other.confirmations;
        self.answered_unconfirmed += other.answered_unconfirmed;
        self.completion_tokens += other.completion_tokens;
        self.answers_with_usage += other.answers_with_usage;
        self.answer_chars += other.answer_chars;
        self.latency_ms += other.latency_ms;
        self.answers_with_logprobs += other.answers_with_logprobs;
        self.entropy_sum += other.entropy_sum;
        self.entropy_tokens += other.entropy_tokens;
        self.token_entropy_sum += other.token_entropy_sum;
    }
}
