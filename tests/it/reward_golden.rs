//! The golden reward vectors (reward-tests/golden.jsonl) through the Rust
//! engine: every case's scores within 1e-9, every malformed target an error
//! naming the expected field. The Python reference scorer and `pigeon score`
//! are held to the same file by tests/python/test_reward_golden.py.

use pigeon::reward::{RewardConfig, Score, score_json};
use serde_json::Value;

fn golden_cases() -> Vec<Value> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/reward-tests/golden.jsonl");
    let text = std::fs::read_to_string(path).expect("reward-tests/golden.jsonl is readable");
    text.lines()
        .enumerate()
        .map(|(i, line)| serde_json::from_str(line).unwrap_or_else(|e| panic!("golden.jsonl line {}: {e}", i + 1)))
        .collect()
}

#[test]
fn reward_golden_vectors() {
    let cases = golden_cases();
    assert!(cases.len() >= 60, "only {} golden cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let name = case["name"].as_str().expect("name");
        let response = case["response"].as_str().expect("response");
        let ground_truth = case["ground_truth"].as_str().expect("ground_truth is a string");
        let cfg: RewardConfig = match case.get("config") {
            Some(c) => serde_json::from_value(c.clone()).expect("config"),
            None => RewardConfig::default(),
        };
        cfg.validate().expect("golden configs are valid");
        let got = score_json(response, ground_truth, &cfg);
        match (case.get("expected"), case.get("expected_error"), got) {
            (Some(expected), None, Ok(score)) => {
                let want = Score {
                    overall: expected["overall"].as_f64().unwrap(),
                    accuracy: expected["accuracy"].as_f64().unwrap(),
                    format: expected["format"].as_f64().unwrap(),
                };
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-9;
                if !(close(score.overall, want.overall)
                    && close(score.accuracy, want.accuracy)
                    && close(score.format, want.format))
                {
                    failures.push(format!("{name}: got {score:?}, want {want:?}"));
                }
            }
            (None, Some(expected), Err(err)) => {
                if err.field() != expected["field"].as_str().unwrap() {
                    failures.push(format!(
                        "{name}: error on `{}` ({err}), want {}",
                        err.field(),
                        expected["field"]
                    ));
                }
            }
            (_, _, got) => failures.push(format!("{name}: unexpected outcome {got:?}")),
        }
    }
    assert!(
        failures.is_empty(),
        "{} golden failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn reward_golden_covers_every_task_and_mode() {
    let cases = golden_cases();
    let tasks: Vec<String> = cases
        .iter()
        .filter_map(|c| serde_json::from_str::<Value>(c["ground_truth"].as_str()?).ok())
        .filter_map(|gt| gt["task"].as_str().map(str::to_string))
        .collect();
    for task in [
        "frontier_select",
        "stair_select",
        "object_confirm",
        "floor_switch",
        "stagnation_ban",
        "stair_type",
    ] {
        assert!(tasks.iter().any(|t| t == task), "no golden case for task {task}");
    }
    for mode in ["binary", "random"] {
        assert!(
            cases.iter().any(|c| c["config"]["selection_mode"] == mode),
            "no golden case for selection_mode {mode}"
        );
    }
    assert!(cases.iter().filter(|c| c.get("expected_error").is_some()).count() >= 20);
}
