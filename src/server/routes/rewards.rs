//! `POST /v1/rewards` (a batch, EasyR1/TRL) and `POST /v1/reward` (one item,
//! verl), both read by `batch_parse`: one grammar for an item, objects only.

use std::sync::Arc;

use axum::extract::State;
use axum::response::Response;
use serde::Serialize;

use super::{json_response, json_response_sized, run_sized};
use crate::reward::Score;
use crate::server::batch_parse::{parse_batch, parse_single};
use crate::server::body::JsonBytes;
use crate::server::error::{ApiError, ErrorCode};
use crate::server::scoring::{Origin, Pair, score_pairs};
use crate::server::state::AppState;

/// `POST /v1/rewards` answer: one score per item, in input order.
#[derive(Debug, Serialize)]
pub struct BatchResponse {
    pub results: Vec<Score>,
}

/// Score a batch.
pub async fn rewards(
    State(app): State<Arc<AppState>>,
    JsonBytes(body, _slot): JsonBytes,
) -> Result<Response, ApiError> {
    run_sized(app, body, |app, bytes, mut turn| {
        let batch = parse_batch(bytes)?;
        let config = app.request_config(batch.config.as_ref())?;
        let pairs: Vec<Pair> = batch
            .items
            .iter()
            .map(|item| Pair {
                response: item.response,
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
pub async fn reward(State(app): State<Arc<AppState>>, JsonBytes(body, _slot): JsonBytes) -> Result<Response, ApiError> {
    run_sized(app, body, |app, bytes, _turn| {
        let request = parse_single(bytes)?;
        let config = app.request_config(request.config.as_ref())?;
        let pair: Vec<Pair> = request
            .items
            .iter()
            .map(|item| Pair {
                response: item.response,
                ground_truth: &item.ground_truth,
            })
            .collect();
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
