//! Scoring a list of (response, ground truth) pairs with the reward engine:
//! ground truths parsed strictly (the first bad one is the error), responses
//! scored leniently, input order kept, large lists spread over all cores.

use std::collections::HashMap;

use rayon::prelude::*;

use super::error::{ApiError, ErrorCode};
use super::telemetry::TaskTotals;
use crate::reward::{Answer, AnswerError, RewardConfig, Score, parse_answer, score};

/// One pair to score; both borrowed from the request body.
#[derive(Debug, Clone, Copy)]
pub struct Pair<'a> {
    pub response: &'a str,
    pub ground_truth: &'a serde_json::Value,
}

/// Where a list of pairs came from, so that errors name the right field.
#[derive(Debug, Clone, Copy)]
pub struct Origin {
    /// Field that holds the ground truth, e.g. `ground_truth` or `labels`.
    pub field: &'static str,
    /// Whether items are indexed (a batch) or the request is a single item.
    pub indexed: bool,
}

/// Parse one ground truth: the answer JSON as a string, or as a JSON object.
pub fn parse_ground_truth(value: &serde_json::Value) -> Result<Answer, GroundTruthError> {
    match value {
        serde_json::Value::String(text) => parse_answer(text).map_err(GroundTruthError::Answer),
        serde_json::Value::Object(_) => parse_answer(&value.to_string()).map_err(GroundTruthError::Answer),
        other => Err(GroundTruthError::NotJson(json_type(other))),
    }
}

/// Why a ground truth was refused.
#[derive(Debug)]
pub enum GroundTruthError {
    /// The engine refused the answer document.
    Answer(AnswerError),
    /// Neither a string nor an object (the JSON type found).
    NotJson(&'static str),
}

impl GroundTruthError {
    fn into_api(self, origin: Origin, index: usize) -> ApiError {
        let (message, inner_field) = match self {
            GroundTruthError::Answer(err) => (format!("malformed ground truth: {err}"), err.field().to_string()),
            GroundTruthError::NotJson(found) => (
                format!("ground truth must be the answer JSON as a string or an object, found {found}"),
                String::new(),
            ),
        };
        let field = if inner_field.is_empty() || inner_field == "$" { origin.field.to_string() } else { format!("{}.{inner_field}", origin.field) };
        let err = ApiError::bad_request(ErrorCode::InvalidGroundTruth, message).at_field(field);
        if origin.indexed { err.at_item(index) } else { err }
    }
}

fn json_type(value: &serde_json::Value) -> &'static str {
    match value {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "a boolean",
        serde_json::Value::Number(_) => "a number",
        serde_json::Value::String(_) => "a string",
        serde_json::Value::Array(_) => "an array",
        serde_json::Value::Object(_) => "an object",
    }
}

/// Score `pairs` in order. With `parallel`, ground truths and responses are
/// processed on rayon's pool (call it off the async workers).
pub fn score_pairs(
    pairs: &[Pair<'_>],
    config: &RewardConfig,
    origin: Origin,
    parallel: bool,
    totals: &TaskTotals,
) -> Result<Vec<Score>, ApiError> {
    let answers = parse_all(pairs, parallel).map_err(|(i, e)| e.into_api(origin, i))?;
    let scores: Vec<Score> = if parallel {
        pairs.par_iter().zip(answers.par_iter()).map(|(p, a)| score(p.response, a, config)).collect()
    } else {
        pairs.iter().zip(answers.iter()).map(|(p, a)| score(p.response, a, config)).collect()
    };
    record(&answers, &scores, totals);
    Ok(scores)
}

/// Parse every ground truth; the error of the lowest index wins, so that the
/// answer does not depend on thread timing.
fn parse_all(pairs: &[Pair<'_>], parallel: bool) -> Result<Vec<Answer>, (usize, GroundTruthError)> {
    let parsed: Vec<Result<Answer, GroundTruthError>> = if parallel {
        pairs.par_iter().map(|p| parse_ground_truth(p.ground_truth)).collect()
    } else {
        pairs.iter().map(|p| parse_ground_truth(p.ground_truth)).collect()
    };
    let mut answers = Vec::with_capacity(parsed.len());
    for (i, result) in parsed.into_iter().enumerate() {
        answers.push(result.map_err(|e| (i, e))?);
    }
    Ok(answers)
}

fn record(answers: &[Answer], scores: &[Score], totals: &TaskTotals) {
    let mut batch: HashMap<&str, (u64, f64)> = HashMap::new();
    for (answer, s) in answers.iter().zip(scores) {
        let entry = batch.entry(answer.task().as_str()).or_insert((0, 0.0));
        entry.0 += 1;
        entry.1 += s.overall;
    }
    if !batch.is_empty() {
        totals.record(&batch);
    }
}
