//! Scoring a list of (response, ground truth) pairs with the reward engine:
//! ground truths parsed strictly (the first bad one is the error), responses
//! scored leniently, input order kept, large lists spread over all cores.
//!
//! GRPO sends n rollouts of one prompt next to each other (EasyR1: n = 5), so
//! a ground truth equal to the previous one is parsed once.

use std::collections::HashMap;

use rayon::prelude::*;

use super::error::{ApiError, ErrorCode};
use super::json_string::JsonStr;
use super::raw_answer::{RawAnswer, RawAnswerError};
use super::telemetry::TaskTotals;
use crate::reward::{Answer, RewardConfig, Score, score};

/// One pair to score, borrowed from the request.
#[derive(Debug, Clone, Copy)]
pub struct Pair<'r, 'a> {
    /// Decoded by the worker that scores it, when it has escapes.
    pub response: JsonStr<'r>,
    pub ground_truth: &'r RawAnswer<'a>,
}

/// Where a list of pairs came from, so that errors name the right field.
#[derive(Debug, Clone, Copy)]
pub struct Origin {
    /// Field that holds the ground truth, e.g. `ground_truth` or `labels`.
    pub field: &'static str,
    /// Whether items are indexed (a batch) or the request is a single item.
    pub indexed: bool,
}

/// Pairs per parallel work unit.
const CHUNK: usize = 128;

/// Score `pairs` in order. With `parallel`, the work is spread over rayon's
/// pool (call it off the async workers).
pub fn score_pairs(
    pairs: &[Pair<'_, '_>],
    config: &RewardConfig,
    origin: Origin,
    parallel: bool,
    totals: &TaskTotals,
) -> Result<Vec<Score>, ApiError> {
    let chunks: Vec<Result<Scored, (usize, RawAnswerError)>> = if parallel && pairs.len() > CHUNK {
        pairs
            .par_chunks(CHUNK)
            .enumerate()
            .map(|(c, chunk)| score_chunk(chunk, c * CHUNK, config))
            .collect()
    } else {
        vec![score_chunk(pairs, 0, config)]
    };
    let mut scores = Vec::with_capacity(pairs.len());
    let mut by_task: HashMap<&'static str, (u64, f64)> = HashMap::new();
    for chunk in chunks {
        // Chunks are in input order, so the first error met is the lowest index.
        let chunk = chunk.map_err(|(i, e)| to_api(e, origin, i))?;
        for (task, (n, sum)) in chunk.by_task {
            let entry = by_task.entry(task).or_insert((0, 0.0));
            entry.0 += n;
            entry.1 += sum;
        }
        scores.extend(chunk.scores);
    }
    if !by_task.is_empty() {
        totals.record(&by_task);
    }
    Ok(scores)
}

/// One chunk's scores and per-task (count, sum of overall).
struct Scored {
    scores: Vec<Score>,
    by_task: Vec<(&'static str, (u64, f64))>,
}

fn score_chunk(
    pairs: &[Pair<'_, '_>],
    offset: usize,
    config: &RewardConfig,
) -> Result<Scored, (usize, RawAnswerError)> {
    let mut scores = Vec::with_capacity(pairs.len());
    let mut by_task: Vec<(&'static str, (u64, f64))> = Vec::new();
    let mut previous: Option<(&RawAnswer, Answer)> = None;
    let mut decoded = String::new();
    for (i, pair) in pairs.iter().enumerate() {
        let reuse = matches!(&previous, Some((gt, _)) if *gt == pair.ground_truth);
        if !reuse {
            let answer = pair.ground_truth.parse().map_err(|e| (offset + i, e))?;
            previous = Some((pair.ground_truth, answer));
        }
        let Some((_, answer)) = &previous else { continue };
        let response = match pair.response {
            JsonStr::Plain(text) => text,
            JsonStr::Escaped(text) => {
                decoded.clear();
                text.decode_into(&mut decoded);
                &decoded
            }
        };
        let s = score(response, answer, config);
        let task = answer.task().as_str();
        match by_task.iter_mut().find(|(t, _)| *t == task) {
            Some((_, (n, sum))) => {
                *n += 1;
                *sum += s.overall;
            }
            None => by_task.push((task, (1, s.overall))),
        }
        scores.push(s);
    }
    Ok(Scored { scores, by_task })
}

fn to_api(error: RawAnswerError, origin: Origin, index: usize) -> ApiError {
    let (message, inner_field) = match error {
        RawAnswerError::Answer(err) => (format!("malformed ground truth: {err}"), err.field().to_string()),
        RawAnswerError::NotAnswer(found) => (
            format!("ground truth must be the answer JSON as a string or an object, found {found}"),
            String::new(),
        ),
    };
    let field = if inner_field.is_empty() || inner_field == "$" {
        origin.field.to_string()
    } else {
        format!("{}.{inner_field}", origin.field)
    };
    let err = ApiError::bad_request(ErrorCode::InvalidGroundTruth, message).at_field(field);
    if origin.indexed { err.at_item(index) } else { err }
}
