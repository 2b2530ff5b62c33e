//! What every handler shares: the reward config, the chat template, the
//! per-task totals, the metrics handle, the admission slots and the body deadline.

use std::borrow::Cow;

use std::sync::Arc;

use metrics_exporter_prometheus::PrometheusHandle;
use tokio::sync::Semaphore;

use super::admission::Admission;
use super::body::parse_value;
use super::chat_template::ChatTemplate;
use super::config::ServerConfig;
use super::deadlines::Deadlines;
use super::error::{ApiError, ErrorCode};
use super::telemetry::TaskTotals;
use crate::reward::RewardConfig;

/// Large bodies (at least `parallel_min_bytes`) parsed and scored at once.
///
/// One: with several 2,560-item batches in flight on a few cores, letting
/// them all share the cores makes every one of them finish late together
/// (processor sharing), while taking them in arrival order, each with all
/// cores, finishes the first after one service time, the second after two,
/// and so on. Mean latency is the same in a closed loop, but the tail is
/// much shorter (measured in docs/benchmarks.md#reward). Bodies are still
/// received concurrently; only their parse and score waits.
pub const LARGE_BODIES_AT_ONCE: usize = 1;

/// Shared, read-only (apart from the metrics totals) handler state.
#[derive(Debug)]
pub struct AppState {
    /// The server's `[reward]` table, parsed.
    pub reward: RewardConfig,
    /// The same table as written, for per-request overrides.
    pub reward_raw: serde_json::Value,
    /// How to cut OpenRLHF queries.
    pub template: ChatTemplate,
    /// Bodies at least this large are parsed and scored off the async workers, on all cores.
    pub parallel_min_bytes: usize,
    /// Admits large bodies to parsing and scoring one at a time, first come
    /// first served (tokio's semaphore is fair), each using all cores; see
    /// `LARGE_BODIES_AT_ONCE`.
    pub large_body_gate: Arc<Semaphore>,
    pub totals: TaskTotals,
    pub prometheus: PrometheusHandle,
    /// Slots of the scoring routes, taken once a body is in.
    pub admission: Admission,
    /// The body deadline (and the connection deadlines, kept elsewhere).
    pub deadlines: Deadlines,
}

impl AppState {
    /// Build the state from a checked configuration.
    pub fn new(config: &ServerConfig, prometheus: PrometheusHandle) -> anyhow::Result<Self> {
        Ok(Self {
            reward: config.reward_config()?,
            reward_raw: config.reward.clone(),
            template: config.openrlhf.clone(),
            parallel_min_bytes: config.server.parallel_min_bytes,
            large_body_gate: Arc::new(Semaphore::new(LARGE_BODIES_AT_ONCE)),
            totals: TaskTotals::default(),
            prometheus,
            admission: Admission::new(
                config.server.max_in_flight,
                config.server.max_queued,
                config.server.retry_after_secs,
            ),
            deadlines: config.server.deadlines(),
        })
    }

    /// The reward config of one request: the server's, with the keys of the
    /// request's `config` object (if any) replacing the server's.
    pub fn request_config(&self, overrides: Option<&serde_json::Value>) -> Result<Cow<'_, RewardConfig>, ApiError> {
        let Some(overrides) = overrides else {
            return Ok(Cow::Borrowed(&self.reward));
        };
        if overrides.is_null() {
            return Ok(Cow::Borrowed(&self.reward));
        }
        if !overrides.is_object() {
            return Err(
                ApiError::bad_request(ErrorCode::InvalidConfig, "config must be an object of [reward] keys")
                    .at_field("config"),
            );
        }
        let mut merged = self.reward_raw.clone();
        merge(&mut merged, overrides);
        let config = parse_value::<RewardConfig>(merged, "config")?;
        config.validate().map_err(|e| {
            ApiError::bad_request(ErrorCode::InvalidConfig, e.to_string()).at_field(format!("config.{}", e.key))
        })?;
        Ok(Cow::Owned(config))
    }
}

/// Deep-merge `over` into `base`: objects merge key by key, anything else replaces.
fn merge(base: &mut serde_json::Value, over: &serde_json::Value) {
    match (base, over) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (key, value) in o {
                match b.get_mut(key) {
                    Some(slot) => merge(slot, value),
                    None => {
                        b.insert(key.clone(), value.clone());
                    }
                }
            }
        }
        (slot, value) => *slot = value.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::merge;
    use serde_json::json;

    #[test]
    fn merge_replaces_leaves_and_keeps_the_rest() {
        let mut base = json!({"a": 1, "t": {"x": 1, "y": 2}});
        merge(&mut base, &json!({"a": 2, "t": {"y": 3}, "n": true}));
        assert_eq!(base, json!({"a": 2, "t": {"x": 1, "y": 3}, "n": true}));
    }
}
