//! `POST /get_reward`: OpenRLHF's remote reward protocol
//! (`--reward.remote_url http://host:port/get_reward`).
//!
//! OpenRLHF >= 0.9.1 sends one sample per request (lists of length 1);
//! 0.9.1 to 0.10.x send empty lists to every URL but the first when several
//! are given (0.11 no longer does); those answer 200 with empty lists.

use std::borrow::Cow;
use std::sync::Arc;

use axum::extract::State;
use axum::response::Response;
use serde::{Deserialize, Serialize};

use super::{json_response, run_sized};
use crate::server::body::{JsonBytes, parse};
use crate::server::error::{ApiError, ErrorCode};
use crate::server::json_string::{JsonStr, ModelText, string_of_raw};
use crate::server::raw_answer::RawAnswer;
use crate::server::scoring::{Origin, Pair, score_pairs};
use crate::server::state::AppState;

/// The body OpenRLHF posts.
#[derive(Debug, Deserialize)]
pub struct GetRewardRequest<'a> {
    /// Full decoded sequences (prompt + response, special tokens kept):
    /// model text, so a lone surrogate escape reads as U+FFFD.
    #[serde(borrow)]
    pub query: Vec<ModelText<'a>>,
    /// The templated prompts; used only when no assistant header is found.
    #[serde(default, borrow)]
    pub prompts: Vec<Prompt<'a>>,
    /// `data[label_key]`: the answer JSON, as a string or an object.
    #[serde(default, borrow)]
    pub labels: Vec<RawAnswer<'a>>,
}

/// One of `prompts`: its text when it is a string (read like `query`); any
/// other JSON value is accepted and unused.
#[derive(Debug)]
pub struct Prompt<'a>(Option<JsonStr<'a>>);

impl<'de: 'a, 'a> Deserialize<'de> for Prompt<'a> {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let raw = <&'de serde_json::value::RawValue>::deserialize(d)?;
        Ok(Prompt(string_of_raw(raw.get())))
    }
}

/// What OpenRLHF reads back.
#[derive(Debug, Serialize)]
pub struct GetRewardResponse {
    /// `overall` per query: the advantage signal.
    pub rewards: Vec<f64>,
    /// The 0..1 signal for dynamic filtering; the same `overall`.
    pub scores: Vec<f64>,
    /// Logged to wandb by OpenRLHF.
    pub extra_logs: ExtraLogs,
}

/// Per-query components, logged by OpenRLHF.
#[derive(Debug, Serialize)]
pub struct ExtraLogs {
    pub accuracy: Vec<f64>,
    pub format: Vec<f64>,
}

/// Score OpenRLHF queries.
pub async fn get_reward(
    State(app): State<Arc<AppState>>,
    JsonBytes(body, _slot): JsonBytes,
) -> Result<Response, ApiError> {
    run_sized(app, body, |app, bytes, mut turn| {
        let request: GetRewardRequest = parse(bytes, &["query", "prompts", "labels"])?;
        let n = request.query.len();
        if request.labels.len() != n {
            return Err(ApiError::bad_request(
                ErrorCode::LengthMismatch,
                format!(
                    "{n} queries but {} labels; set --data.label_key to the pigeon answer column",
                    request.labels.len()
                ),
            )
            .at_field("labels"));
        }
        if !request.prompts.is_empty() && request.prompts.len() != n {
            return Err(ApiError::bad_request(
                ErrorCode::LengthMismatch,
                format!("{n} queries but {} prompts", request.prompts.len()),
            )
            .at_field("prompts"));
        }
        let queries: Vec<Cow<str>> = request.query.iter().map(|q| q.0.decoded()).collect();
        let prompts: Vec<Option<Cow<str>>> = request.prompts.iter().map(|p| p.0.map(|p| p.decoded())).collect();
        let responses: Vec<&str> = queries
            .iter()
            .enumerate()
            .map(|(i, q)| {
                app.template
                    .extract_response(q, prompts.get(i).and_then(|p| p.as_deref()))
            })
            .collect();
        let pairs: Vec<Pair> = responses
            .iter()
            .zip(&request.labels)
            .map(|(response, label)| Pair {
                response: JsonStr::Plain(response),
                ground_truth: label,
            })
            .collect();
        let origin = Origin {
            field: "labels",
            indexed: true,
        };
        let scores = score_pairs(&pairs, &app.reward, origin, turn.parallel(), &app.totals);
        turn.end();
        let scores = scores?;
        let rewards: Vec<f64> = scores.iter().map(|s| s.overall).collect();
        json_response(&GetRewardResponse {
            scores: rewards.clone(),
            rewards,
            extra_logs: ExtraLogs {
                accuracy: scores.iter().map(|s| s.accuracy).collect(),
                format: scores.iter().map(|s| s.format).collect(),
            },
        })
    })
    .await
}
