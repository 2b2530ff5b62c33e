//! Realistic request content for the benchmark and the load and robustness
//! tests: ground truths taken from the golden vectors, responses generated
//! (about 300 tokens of reasoning in the think block, then the answer block),
//! deterministic for a seed.

use std::path::Path;

use anyhow::Context;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::raw_answer::RawAnswer;

/// The golden vectors shared by the engine's and the server's tests.
pub const GOLDEN_PATH: &str = "reward-tests/golden.jsonl";

/// A ground truth from the golden vectors with an answer the model may give.
#[derive(Debug, Clone)]
pub struct Target {
    /// The answer JSON exactly as the golden line holds it (string or object).
    pub ground_truth: serde_json::Value,
    /// Text of the last answer block of the golden response ("3", "True", ...),
    /// so that generated responses are sometimes right and sometimes wrong.
    pub answer_text: String,
}

/// Ground truths of `path` that the engine accepts, with their answer texts.
pub fn load_targets(path: &Path) -> anyhow::Result<Vec<Target>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut targets = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let value: serde_json::Value =
            serde_json::from_str(line).with_context(|| format!("{}:{}: not JSON", path.display(), n + 1))?;
        let Some(ground_truth) = value.get("ground_truth") else {
            continue;
        };
        if RawAnswer::from_value(ground_truth).parse().is_err() {
            continue;
        }
        let response = value.get("response").and_then(|r| r.as_str()).unwrap_or("");
        targets.push(Target {
            ground_truth: ground_truth.clone(),
            answer_text: last_answer(response),
        });
    }
    if targets.is_empty() {
        anyhow::bail!("{}: no usable ground truths", path.display());
    }
    Ok(targets)
}

fn last_answer(response: &str) -> String {
    response
        .rsplit_once("<answer>")
        .and_then(|(_, rest)| rest.split_once("</answer>"))
        .map(|(inner, _)| inner.trim().to_string())
        .filter(|s| !s.is_empty() && s.len() < 40)
        .unwrap_or_else(|| "1".to_string())
}

const WORDS: &[&str] = &[
    "the",
    "marker",
    "view",
    "left",
    "right",
    "corridor",
    "door",
    "kitchen",
    "bedroom",
    "sofa",
    "bed",
    "toilet",
    "chair",
    "plant",
    "tv",
    "stairs",
    "floor",
    "unexplored",
    "region",
    "looks",
    "likely",
    "lead",
    "goal",
    "object",
    "so",
    "I",
    "should",
    "choose",
    "because",
    "far",
    "near",
    "open",
    "space",
    "beyond",
    "wall",
    "room",
    "seems",
    "visible",
    "no",
    "sign",
    "of",
    "a",
    "and",
    "to",
    "in",
    "is",
    "with",
    "through",
    "end",
    "hallway",
    "first",
    "second",
    "third",
    "image",
    "shows",
    "bathroom",
    "living",
    "area",
    "table",
    "counter",
    "window",
    "map",
];

const ANSWERS: &[&str] = &["0", "1", "2", "3", "4", "5", "True", "False", "Unconfirmed", "Outdoor"];

/// One response: mostly well-formed, sometimes with the other answer, a
/// missing think block, extra words or no answer at all.
pub fn realistic_response(rng: &mut ChaCha8Rng, target: &Target, reasoning_words: usize) -> String {
    let mut out = String::with_capacity(reasoning_words * 6 + 64);
    let kind = rng.random_range(0..100u32);
    if kind >= 5 {
        out.push_str("<think>");
    }
    for i in 0..reasoning_words {
        if i > 0 {
            out.push(if rng.random_range(0..12u32) == 0 { '\n' } else { ' ' });
        }
        out.push_str(WORDS[rng.random_range(0..WORDS.len())]);
        if rng.random_range(0..15u32) == 0 {
            out.push('.');
        }
    }
    if kind >= 5 {
        out.push_str("</think>");
    }
    if kind < 97 {
        out.push('\n');
        let answer = if rng.random_range(0..3u32) == 0 {
            ANSWERS[rng.random_range(0..ANSWERS.len())]
        } else {
            target.answer_text.as_str()
        };
        out.push_str("<answer>");
        if kind % 10 == 7 {
            out.push_str("Marker ");
        }
        out.push_str(answer);
        out.push_str("</answer>");
    }
    out
}

/// `n` (response, ground truth) items cycling through `targets`, each target
/// used five times in a row like GRPO's n = 5 rollouts per prompt.
pub fn items(targets: &[Target], n: usize, reasoning_words: usize, seed: u64) -> Vec<serde_json::Value> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let target = &targets[(i / 5) % targets.len()];
            serde_json::json!({
                "response": realistic_response(&mut rng, target, reasoning_words),
                "ground_truth": target.ground_truth,
            })
        })
        .collect()
}
