//! `vlm`: a served vision-language model answers the agent's decisions
//! through an OpenAI-compatible chat-completions endpoint (vLLM, SGLang),
//! for checkpoint validation (docs/eval.md). The agent and its prompts are the
//! ones that made the training data; only who answers changes. The answer
//! is read by the reward engine's own reader ([`crate::reward::read_answer`]),
//! so a response counts here exactly as it scored in training.
//!
//! A reply that cannot be read, or a request that failed after its retries,
//! is counted and answered as docs/eval.md says: marker 0 for selections,
//! Unconfirmed for confirmations, no for the yes/no decisions; a stair's type
//! gets marker 0 ("unsure"), and the agent keeps its own guess of the way
//! (docs/rewards.md, `stair_type`).

mod client;
mod config;
mod entropy;
mod request;

use std::sync::Arc;

pub use client::{Completion, VlmClient, VlmError, VlmStats, error_chain, parse_completion};
pub use config::VlmConfig;
pub use entropy::ResponseEntropy;
pub use request::{chat_body, chat_body_encoded};

use crate::agent::{Choice, Confirm, Decision, Policy, Reply, Task};
use crate::reward::{ReadAnswer, RewardConfig, read_answer};

/// The policy of one episode; all episodes share one [`VlmClient`].
pub struct VlmPolicy {
    client: Arc<VlmClient>,
    reading: RewardConfig,
}

impl VlmPolicy {
    pub fn new(client: Arc<VlmClient>) -> VlmPolicy {
        VlmPolicy {
            client,
            reading: RewardConfig::default(),
        }
    }
}

/// What one decision's request cost and what came back: for reports that
/// count per episode and recordings that show each decision.
#[derive(Debug, Clone, PartialEq)]
pub struct CallOutcome {
    /// Attempts made (retries are `attempts - 1`).
    pub attempts: u32,
    /// Time of the answered attempt; `None` without an answer.
    pub latency: Option<std::time::Duration>,
    /// `usage.completion_tokens` of the answer, when the server sent it.
    pub completion_tokens: Option<u64>,
    /// The answer's token entropy, when the server sent logprobs.
    pub entropy: Option<ResponseEntropy>,
    /// The answer as the reward engine's reader read it (`None`: unreadable
    /// or no answer).
    pub read: Option<ReadAnswer>,
    /// Why there was no answer, when there was none.
    pub error: Option<String>,
    /// No answer because the server could not be reached at all.
    pub unreachable: bool,
}

impl VlmPolicy {
    /// Answer `decision` and say how the request went.
    pub fn decide_traced(&mut self, decision: &Decision) -> (Reply, CallOutcome) {
        let body = match chat_body(self.client.config(), decision) {
            Ok(body) => body,
            Err(e) => return self.no_answer(decision, e.to_string(), 0, false),
        };
        match self.client.complete(&body) {
            Ok(completion) => {
                let read = read_answer(&completion.text, &self.reading);
                let choice = choice_of(decision, read);
                if choice.is_none() {
                    self.client.count_unreadable();
                }
                let outcome = CallOutcome {
                    attempts: completion.attempts,
                    latency: Some(completion.latency),
                    completion_tokens: completion.completion_tokens,
                    entropy: completion.entropy,
                    read,
                    error: None,
                    unreachable: false,
                };
                let reply = Reply {
                    unreadable: choice.is_none(),
                    text: Some(completion.text),
                    ..Reply::of(choice.unwrap_or_else(|| fallback(decision.task)))
                };
                (reply, outcome)
            }
            Err(e) => {
                let (attempts, unreachable) = (e.attempts(), e.unreachable());
                self.no_answer(decision, e.to_string(), attempts, unreachable)
            }
        }
    }

    fn no_answer(&self, decision: &Decision, error: String, attempts: u32, unreachable: bool) -> (Reply, CallOutcome) {
        tracing::warn!(
            step = decision.step,
            task = decision.task.as_str(),
            "no answer from the VLM: {error}"
        );
        self.client.count_unreadable();
        let reply = Reply {
            unreadable: true,
            ..Reply::of(fallback(decision.task))
        };
        let outcome = CallOutcome {
            attempts,
            latency: None,
            completion_tokens: None,
            entropy: None,
            read: None,
            error: Some(error),
            unreachable,
        };
        (reply, outcome)
    }
}

impl Policy for VlmPolicy {
    fn decide(&mut self, decision: &Decision) -> Reply {
        self.decide_traced(decision).0
    }
}

/// The choice `read` makes for `decision`, or `None` when it is no answer to
/// that question: a marker that was not offered, a word for a selection, a
/// number for a confirmation.
pub fn choice_of(decision: &Decision, read: Option<ReadAnswer>) -> Option<Choice> {
    let read = read?;
    match decision.task {
        Task::FrontierSelect | Task::StairSelect => match read {
            ReadAnswer::Number(0) => Some(Choice::Select(0)),
            ReadAnswer::Number(n) => decision
                .candidates
                .iter()
                .find(|c| u64::from(c.marker) == n)
                .map(|c| Choice::Select(c.marker)),
            _ => None,
        },
        Task::ObjectConfirm => match read {
            ReadAnswer::Yes => Some(Choice::Confirm(Confirm::True)),
            ReadAnswer::No => Some(Choice::Confirm(Confirm::False)),
            ReadAnswer::Unconfirmed => Some(Choice::Confirm(Confirm::Unconfirmed)),
            ReadAnswer::Outdoor => Some(Choice::Confirm(Confirm::Outdoor)),
            ReadAnswer::Number(_) | ReadAnswer::Stair(_) => None,
        },
        Task::FloorSwitch | Task::StagnationBan => match read {
            ReadAnswer::Yes | ReadAnswer::Number(1) => Some(Choice::YesNo(true)),
            ReadAnswer::No | ReadAnswer::Number(0) => Some(Choice::YesNo(false)),
            _ => None,
        },
        Task::StairType => match read {
            ReadAnswer::Stair(way) => Some(Choice::Stair(way)),
            _ => None,
        },
    }
}

/// docs/eval.md's answer for a decision that got no readable reply; for a
/// stair's type, marker 0 ("unsure"): no way is claimed, and the agent
/// falls back on its own guess.
pub fn fallback(task: Task) -> Choice {
    match task {
        Task::FrontierSelect | Task::StairSelect | Task::StairType => Choice::Select(0),
        Task::ObjectConfirm => Choice::Confirm(Confirm::Unconfirmed),
        Task::FloorSwitch | Task::StagnationBan => Choice::YesNo(false),
    }
}

#[cfg(test)]
mod tests;
