//! `POST /v1/rewards` (a batch, EasyR1/TRL) and `POST /v1/reward` (one item, verl).

use std::borrow::Cow;
use std::sync::Arc;

use axum::extract::State;
use axum::response::Response;
use serde::{Deserialize, Serialize};

use super::{json_response, json_response_sized, run_sized};
use crate::reward::Score;
use crate::server::batch_parse::parse_batch;
use crate::server::body::{JsonBytes, parse};
use crate::server::error::{ApiError, ErrorCode};
use crate::server::json_string::JsonStr;
use crate::server::raw_answer::RawAnswer;
use crate::server::scoring::{Origin, Pair, score_pairs};
use crate::server::state::AppState;

/// One (response, ground truth) pair as sent; other keys (e.g. EasyR1's
/// `response_length`) are ignored.
#[derive(Debug, Deserialize)]
pub struct RewardItem<'a> {
    /// The sampled model response; any text, never an error.
    #[serde(borrow)]
    pub response: Cow<'a, str>,
    /// The answer JSON, as a string or an object.
    #[serde(borrow)]
    pub ground_truth: RawAnswer<'a>,
}

/// `POST /v1/rewards` body, as the derived parser reads it (the reference
/// for errors; the fast path is `batch_parse`).
#[derive(Debug, Deserialize)]
pub struct BatchRequest<'a> {
    #[serde(borrow)]
    pub items: Vec<RewardItem<'a>>,
    /// `[reward]` keys overriding the server's for this request.
    #[serde(default)]
    pub config: Option<serde_json::Value>,
}

/// `POST /v1/reward` body: one item plus an optional config.
#[derive(Debug, Deserialize)]
pub struct SingleRequest<'a> {
    #[serde(borrow)]
    pub response: Cow<'a, str>,
    #[serde(borrow)]
    pub ground_truth: RawAnswer<'a>,
    #[serde(default)]
    pub config: Option<serde_json::Value>,
}

/// `POST /v1/rewards` answer: one score per item, in input order.
#[derive(Debug, Serialize)]
pub struct BatchResponse {
    pub results: Vec<Score>,
}

/// Score a batch.
pub async fn rewards(State(app): State<Arc<AppState>>, JsonBytes(body): JsonBytes) -> Result<Response, ApiError> {
    run_sized(app, body, |app, bytes, mut turn| {
        // Fast path; a body it refuses is parsed by the derived BatchRequest for the error.
        let Some(batch) = parse_batch(bytes) else {
            parse::<BatchRequest>(bytes, &["items"])?;
            return Err(ApiError::bad_request(
                ErrorCode::InvalidJson,
                "request body is not a valid batch",
            ));
        };
        let config = app.request_config(batch.config.as_ref())?;
        let pairs: Vec<Pair> = batch
            .items
            .iter()
            .map(|item| Pair {
                response: batch.text(&item.response),
                ground_truth: &item.ground_truth,
            })
            .collect();
        let origin = Origin {
            field: "ground_truth",
            indexed: true,
        };
        let results = score_pairs(&pairs, &config, origin, turn.parallel(), &app.totals);
        turn.end();
        let results = results?;
        // {"overall":0.0,"accuracy":0.0,"format":1.0} is 44 bytes; longer numbers are rarer.
        let capacity = 16 + results.len() * 64;
        json_response_sized(&BatchResponse { results }, capacity)
    })
    .await
}

/// Score one item.
pub async fn reward(State(app): State<Arc<AppState>>, JsonBytes(body): JsonBytes) -> Result<Response, ApiError> {
    run_sized(app, body, |app, bytes, _turn| {
        let request: SingleRequest = parse(bytes, &[])?;
        let config = app.request_config(request.config.as_ref())?;
        let pair = [Pair {
            response: JsonStr::Plain(&request.response),
            ground_truth: &request.ground_truth,
        }];
        let origin = Origin {
            field: "ground_truth",
            indexed: false,
        };
        let mut results = score_pairs(&pair, &config, origin, false, &app.totals)?;
        match results.pop() {
            Some(score) => json_response(&score),
            None => Err(ApiError::new(
                axum::http::StatusCode::INTERNAL_SERVER_ERROR,
                ErrorCode::Internal,
                "no score produced",
            )),
        }
    })
    .await
}
