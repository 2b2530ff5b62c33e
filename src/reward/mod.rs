//! The verifiable reward engine (docs/rewards.md): pure functions that score one
//! sampled model response against its ground-truth target.
//!
//! Targets ([`Answer`]) are parsed strictly: a malformed one is an
//! [`AnswerError`] naming the field. Responses are read leniently and never
//! fail: text whose answer cannot be read scores accuracy 0. Every decision
//! on edge cases is written down in `docs/rewards.md`; the golden vectors in
//! `reward-tests/golden.jsonl` pin them, and the pure-Python reference scorer
//! `integrations/reference/pigeon_reference.py` reproduces them.

pub mod answer;
pub mod config;
mod confirm;
mod draw;
mod reading;
mod response;
mod selection;

pub use answer::{
    ANSWER_VERSION, Answer, AnswerError, Confirmation, Selection, StairWay, Target, Task, parse_answer,
    parse_answer_value,
};
pub use config::{ConfigError, RewardConfig, SelectionMode};

use serde::{Deserialize, Serialize};

/// The reward of one response. Every result has exactly these three numeric
/// keys, because EasyR1 averages every key it is given.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// (1 - w) * accuracy + w * format, in [0, 1].
    pub overall: f64,
    /// How right the answer is, in [0, 1].
    pub accuracy: f64,
    /// 1 when the response is exactly one reasoning block then one answer block, else 0.
    pub format: f64,
}

/// Score `response` against `answer`. Never fails: unreadable text scores
/// accuracy 0, and every number is finite and within [0, 1].
pub fn score(response: &str, answer: &Answer, cfg: &RewardConfig) -> Score {
    let structure = response::read_structure(response, &cfg.think_tag, &cfg.answer_tag);
    let value = reading::read_value(structure.answer_text);
    let accuracy = match &answer.target {
        Target::FrontierSelect(s) | Target::StairSelect(s) => {
            selection::selection_accuracy(s, value, cfg.selection_mode, || {
                draw::random_draw(response, answer.task(), s)
            })
        }
        Target::ObjectConfirm(c) => confirm::confirm_accuracy(c, value),
        Target::FloorSwitch { should_switch: truth } | Target::StagnationBan { should_ban: truth } => {
            binary_accuracy(*truth, value)
        }
        Target::StairType { stair } => stair_accuracy(*stair, value),
    };
    let accuracy = clamp_unit(accuracy, 0.0);
    let format = if structure.format_ok { 1.0 } else { 0.0 };
    // A config that skipped validation must still give scores in [0, 1].
    let w = clamp_unit(cfg.format_weight, config::DEFAULT_FORMAT_WEIGHT);
    Score {
        overall: (1.0 - w) * accuracy + w * format,
        accuracy,
        format,
    }
}

/// The one value a response answers, read exactly as scoring reads it, so
/// that checkpoint validation and training agree on what a model said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReadAnswer {
    /// A non-negative integer (a marker number, or 1 / 0 for yes / no).
    Number(u64),
    /// True / yes.
    Yes,
    /// False / no.
    No,
    /// Unconfirmed / unsure.
    Unconfirmed,
    /// Outdoor / outside.
    Outdoor,
    /// Up / down / none (stair_type).
    Stair(StairWay),
}

/// What `response` answers, or `None` when the answer cannot be read (no
/// single value, a negative number, prose). Never fails on any text.
pub fn read_answer(response: &str, cfg: &RewardConfig) -> Option<ReadAnswer> {
    let structure = response::read_structure(response, &cfg.think_tag, &cfg.answer_tag);
    match reading::read_value(structure.answer_text)? {
        reading::Value::Number {
            negative: false,
            magnitude,
        } => Some(ReadAnswer::Number(magnitude)),
        reading::Value::Number { negative: true, .. } => None,
        reading::Value::Yes => Some(ReadAnswer::Yes),
        reading::Value::No => Some(ReadAnswer::No),
        reading::Value::Unconfirmed => Some(ReadAnswer::Unconfirmed),
        reading::Value::Outdoor => Some(ReadAnswer::Outdoor),
        reading::Value::Stair(w) => Some(ReadAnswer::Stair(w)),
    }
}

/// Parse `answer_json` (the dataset's `answer` string) and score `response`
/// against it; the error is about the target, never about the response.
pub fn score_json(response: &str, answer_json: &str, cfg: &RewardConfig) -> Result<Score, AnswerError> {
    let answer = parse_answer(answer_json)?;
    Ok(score(response, &answer, cfg))
}

/// floor_switch / stagnation_ban: 1 when the 1/0 (or yes/no, true/false)
/// answer matches the truth; any other answer 0.
fn binary_accuracy(truth: bool, value: Option<reading::Value>) -> f64 {
    use reading::Value;
    let said = match value {
        Some(
            Value::Number {
                negative: false,
                magnitude: 1,
            }
            | Value::Yes,
        ) => true,
        Some(
            Value::Number {
                negative: false,
                magnitude: 0,
            }
            | Value::No,
        ) => false,
        _ => return 0.0,
    };
    if said == truth { 1.0 } else { 0.0 }
}

/// stair_type: 1 when the word (up, down, none) is the truth; any other
/// answer, a number or yes / no included, 0.
fn stair_accuracy(truth: StairWay, value: Option<reading::Value>) -> f64 {
    match value {
        Some(reading::Value::Stair(said)) if said == truth => 1.0,
        _ => 0.0,
    }
}

fn clamp_unit(x: f64, fallback: f64) -> f64 {
    if x.is_finite() { x.clamp(0.0, 1.0) } else { fallback }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stair(truth: StairWay) -> Answer {
        Answer::new(Target::StairType { stair: truth })
    }

    #[test]
    fn stair_type_scores_the_right_word_1_and_anything_else_0() {
        let cfg = RewardConfig::default();
        let acc = |response: &str, truth: StairWay| score(response, &stair(truth), &cfg).accuracy;
        for truth in StairWay::ALL {
            for said in StairWay::ALL {
                let response = format!("<think>the treads rise away</think><answer>{said}</answer>");
                let s = score(&response, &stair(truth), &cfg);
                let want = if said == truth { 1.0 } else { 0.0 };
                assert_eq!((s.accuracy, s.format), (want, 1.0), "{said} for {truth}");
                assert!((s.overall - (0.9 * want + 0.1)).abs() < 1e-12);
            }
        }
        // lenient reading as for every task; words of other tasks and numbers score 0
        assert_eq!(
            acc("<think>x</think><answer>Stair: Down.</answer>", StairWay::Down),
            1.0
        );
        assert_eq!(acc("down", StairWay::Down), 1.0);
        assert_eq!(score("down", &stair(StairWay::Down), &cfg).format, 0.0);
        for wrong in ["yes", "no", "1", "0", "up down", "upstairs", "none of them", "", "True"] {
            let response = format!("<think>x</think><answer>{wrong}</answer>");
            for truth in StairWay::ALL {
                assert_eq!(acc(&response, truth), 0.0, "{wrong:?}");
            }
        }
    }

    #[test]
    fn stair_type_garbage_never_panics_and_stays_in_range() {
        let cfg = RewardConfig::default();
        let long = "down ".repeat(10_000);
        let texts = [
            "\u{0}\u{fffd}<answer>",
            "<answer>up</answer><answer>none</answer>",
            "< answer >none",
            "-up",
            "\u{3000}none\u{3002}",
            long.as_str(),
            "<think><think></answer></think>",
        ];
        for text in texts {
            for truth in StairWay::ALL {
                let s = score(text, &stair(truth), &cfg);
                for x in [s.overall, s.accuracy, s.format] {
                    assert!((0.0..=1.0).contains(&x), "{text:?}: {s:?}");
                }
            }
        }
        // the last answer block counts: "none"
        assert_eq!(score(texts[1], &stair(StairWay::NotStair), &cfg).accuracy, 1.0);
        assert_eq!(score(texts[4], &stair(StairWay::NotStair), &cfg).accuracy, 1.0);
        // a stair word is no answer to another task
        let switch = Answer::new(Target::FloorSwitch { should_switch: true });
        assert_eq!(
            score("<think>x</think><answer>up</answer>", &switch, &cfg).accuracy,
            0.0
        );
        assert_eq!(
            read_answer("<think>x</think><answer>none</answer>", &cfg),
            Some(ReadAnswer::Stair(StairWay::NotStair))
        );
    }
}
