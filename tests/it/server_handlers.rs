//! The reward server's handlers in-process (tower `oneshot`): the golden
//! vectors through every endpoint, the error shape of each kind of bad
//! request, the admission queue, and a robustness run of 100,000+ generated
//! responses and 20,000+ malformed bodies that must never produce a 5xx.

use std::time::Duration;

use axum::Router;
use axum::body::{Body, to_bytes};
use axum::http::{Request, StatusCode, header};
use pigeon::server::{self, ServerConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use tower::ServiceExt;

fn app() -> Router {
    server::router(&ServerConfig::default()).expect("default config builds")
}

async fn call(app: &Router, path: &str, content_type: Option<&str>, body: impl Into<Body>) -> (StatusCode, Value) {
    let mut req = Request::builder().method("POST").uri(path);
    if let Some(ct) = content_type {
        req = req.header(header::CONTENT_TYPE, ct);
    }
    let resp = app.clone().oneshot(req.body(body.into()).unwrap()).await.unwrap();
    let status = resp.status();
    let bytes = to_bytes(resp.into_body(), usize::MAX).await.unwrap();
    let value = serde_json::from_slice(&bytes).unwrap_or_else(|_| json!({"raw": String::from_utf8_lossy(&bytes)}));
    (status, value)
}

async fn post(app: &Router, path: &str, body: &Value) -> (StatusCode, Value) {
    call(app, path, Some("application/json"), body.to_string()).await
}

fn golden() -> Vec<Value> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reward-tests/golden.jsonl")).unwrap();
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn assert_close(got: &Value, want: &Value, what: &str) {
    for key in ["overall", "accuracy", "format"] {
        let (g, w) = (got[key].as_f64().unwrap(), want[key].as_f64().unwrap());
        assert!((g - w).abs() < 1e-9, "{what}: {key} = {g}, expected {w}");
    }
    assert_eq!(
        got.as_object().unwrap().len(),
        3,
        "{what}: exactly three keys, got {got}"
    );
}

#[tokio::test]
async fn server_golden_vectors_through_the_single_endpoint() {
    let app = app();
    for case in golden() {
        let name = case["name"].as_str().unwrap();
        let mut body = json!({"response": case["response"], "ground_truth": case["ground_truth"]});
        if let Some(config) = case.get("config") {
            body["config"] = config.clone();
        }
        let (status, got) = post(&app, "/v1/reward", &body).await;
        if let Some(err) = case.get("expected_error") {
            assert_eq!(status, StatusCode::BAD_REQUEST, "{name}: {got}");
            assert_eq!(got["code"], "invalid_ground_truth", "{name}");
            let field = err["field"].as_str().unwrap();
            let want = if field == "$" {
                "ground_truth".to_string()
            } else {
                format!("ground_truth.{field}")
            };
            assert_eq!(got["field"], want.as_str(), "{name}: {got}");
            assert_eq!(got["item"], Value::Null, "{name}");
        } else {
            assert_eq!(status, StatusCode::OK, "{name}: {got}");
            assert_close(&got, &case["expected"], name);
        }
    }
}

#[tokio::test]
async fn server_golden_batch_keeps_input_order_and_accepts_object_ground_truths() {
    let app = app();
    let cases: Vec<Value> = golden()
        .into_iter()
        .filter(|c| c.get("expected").is_some() && c.get("config").is_none())
        .collect();
    assert!(cases.len() >= 40);
    // Reversed, with every other ground truth sent as a decoded object.
    let items: Vec<Value> = cases
        .iter()
        .rev()
        .enumerate()
        .map(|(i, c)| {
            let gt = c["ground_truth"].as_str().unwrap();
            let gt = if i % 2 == 0 {
                serde_json::from_str::<Value>(gt).unwrap()
            } else {
                json!(gt)
            };
            json!({"response": c["response"], "ground_truth": gt, "response_length": 12})
        })
        .collect();
    // Large enough to take the parallel path too.
    let mut repeated = Vec::new();
    for _ in 0..40 {
        repeated.extend(items.iter().cloned());
    }
    for (items, label) in [(items.clone(), "inline"), (repeated, "parallel")] {
        let n = items.len();
        let (status, got) = post(&app, "/v1/rewards", &json!({ "items": items })).await;
        assert_eq!(status, StatusCode::OK, "{label}: {got}");
        let results = got["results"].as_array().unwrap();
        assert_eq!(results.len(), n);
        for (i, r) in results.iter().enumerate() {
            let case = &cases[cases.len() - 1 - (i % cases.len())];
            assert_close(r, &case["expected"], &format!("{label} item {i} ({})", case["name"]));
        }
    }
}

#[tokio::test]
async fn server_batch_config_overrides_the_format_weight() {
    let app = app();
    let gt = r#"{"v":1,"task":"floor_switch","should_switch":true}"#;
    let body = json!({"items": [{"response": "<think>x</think><answer>0</answer>", "ground_truth": gt}], "config": {"format_weight": 0.5}});
    let (status, got) = post(&app, "/v1/rewards", &body).await;
    assert_eq!(status, StatusCode::OK, "{got}");
    assert_eq!(
        got["results"][0],
        json!({"overall": 0.5, "accuracy": 0.0, "format": 1.0})
    );
}

/// (code, item, field) of an error body.
type ErrorParts<'a> = (&'a str, Option<u64>, Option<&'a str>);

fn error_of(got: &Value) -> ErrorParts<'_> {
    (
        got["code"].as_str().unwrap(),
        got["item"].as_u64(),
        got["field"].as_str(),
    )
}

#[tokio::test]
async fn server_bad_requests_are_4xx_naming_item_and_field() {
    let app = app();
    let gt = r#"{"v":1,"task":"floor_switch","should_switch":true}"#;
    let ok = json!({"response": "r", "ground_truth": gt});
    let cases: Vec<(&str, Value, StatusCode, ErrorParts)> = vec![
        (
            "/v1/rewards",
            json!({"items": [ok, {"ground_truth": gt}]}),
            StatusCode::BAD_REQUEST,
            ("missing_field", Some(1), Some("response")),
        ),
        (
            "/v1/rewards",
            json!({"items": [ok, ok, {"response": 3, "ground_truth": gt}]}),
            StatusCode::BAD_REQUEST,
            ("invalid_field", Some(2), Some("response")),
        ),
        (
            "/v1/rewards",
            json!({"items": [ok, {"response": "r", "ground_truth": "{\"v\":1,\"task\":\"fly\"}"}]}),
            StatusCode::BAD_REQUEST,
            ("invalid_ground_truth", Some(1), Some("ground_truth.task")),
        ),
        (
            "/v1/rewards",
            json!({"items": [{"response": "r", "ground_truth": 5}]}),
            StatusCode::BAD_REQUEST,
            ("invalid_ground_truth", Some(0), Some("ground_truth")),
        ),
        (
            "/v1/rewards",
            json!({"items": [ok], "config": {"format_weight": 2}}),
            StatusCode::BAD_REQUEST,
            ("invalid_config", None, Some("config.format_weight")),
        ),
        (
            "/v1/rewards",
            json!({"items": [ok], "config": {"format_wieght": 0.2}}),
            StatusCode::BAD_REQUEST,
            ("invalid_config", None, Some("config.format_wieght")),
        ),
        (
            "/v1/rewards",
            json!({"item": []}),
            StatusCode::BAD_REQUEST,
            ("missing_field", None, Some("items")),
        ),
        (
            "/v1/reward",
            json!({"response": "r"}),
            StatusCode::BAD_REQUEST,
            ("missing_field", None, Some("ground_truth")),
        ),
        (
            "/v1/reward",
            json!({"response": "r", "ground_truth": "{\"v\":9,\"task\":\"floor_switch\"}"}),
            StatusCode::BAD_REQUEST,
            ("invalid_ground_truth", None, Some("ground_truth.v")),
        ),
        (
            "/get_reward",
            json!({"query": ["a", "b"], "labels": [gt]}),
            StatusCode::BAD_REQUEST,
            ("length_mismatch", None, Some("labels")),
        ),
        (
            "/get_reward",
            json!({"query": ["a"], "labels": [""]}),
            StatusCode::BAD_REQUEST,
            ("invalid_ground_truth", Some(0), Some("labels")),
        ),
        (
            "/get_reward",
            json!({"query": ["a", 7], "labels": [gt, gt]}),
            StatusCode::BAD_REQUEST,
            ("invalid_field", Some(1), Some("query")),
        ),
        // serde's struct-as-array form is not a request: objects only, on every route.
        (
            "/v1/reward",
            json!(["<answer>1</answer>", gt]),
            StatusCode::BAD_REQUEST,
            ("invalid_field", None, None),
        ),
        (
            "/v1/rewards",
            json!({"items": [ok, ["r", gt]]}),
            StatusCode::BAD_REQUEST,
            ("invalid_field", Some(1), Some("items")),
        ),
        (
            "/v1/rewards",
            json!([[["r", gt]], null]),
            StatusCode::BAD_REQUEST,
            ("invalid_field", None, None),
        ),
        (
            "/get_reward",
            json!([["a"], [], [gt]]),
            StatusCode::BAD_REQUEST,
            ("invalid_field", None, None),
        ),
    ];
    for (path, body, status, want) in cases {
        let (got_status, got) = post(&app, path, &body).await;
        assert_eq!(got_status, status, "{path} {body}: {got}");
        assert_eq!(error_of(&got), want, "{path} {body}: {got}");
        assert!(!got["message"].as_str().unwrap().is_empty());
    }
    // The item that is not an object is named, and the message says what is expected.
    let (_, got) = post(&app, "/v1/rewards", &json!({"items": [["r", "gt"]]})).await;
    assert_eq!(error_of(&got), ("invalid_field", Some(0), Some("items")), "{got}");
    assert!(got["message"].as_str().unwrap().contains("object"), "{got}");
    let (status, got) = call(&app, "/v1/rewards", Some("application/json"), "{\"items\": [").await;
    assert_eq!(
        (status, error_of(&got)),
        (StatusCode::BAD_REQUEST, ("invalid_json", None, None))
    );
    let (status, got) = call(&app, "/v1/rewards", Some("text/plain"), "{}").await;
    assert_eq!(
        (status, error_of(&got).0),
        (StatusCode::UNSUPPORTED_MEDIA_TYPE, "unsupported_media_type")
    );
    let (status, got) = call(&app, "/v1/rewards", None, "{}").await;
    assert_eq!(
        (status, error_of(&got).0),
        (StatusCode::UNSUPPORTED_MEDIA_TYPE, "unsupported_media_type")
    );
    let (status, got) = post(&app, "/nowhere", &json!({})).await;
    assert_eq!((status, error_of(&got).0), (StatusCode::NOT_FOUND, "not_found"));
    let resp = app
        .clone()
        .oneshot(Request::get("/v1/rewards").body(Body::empty()).unwrap())
        .await
        .unwrap();
    assert_eq!(resp.status(), StatusCode::METHOD_NOT_ALLOWED);
}

#[tokio::test]
async fn server_unreadable_responses_score_zero_not_error() {
    let app = app();
    let gt = r#"{"v":1,"task":"frontier_select","candidates":[1,2],"distances":[1.0,2.0]}"#;
    for response in [
        "",
        "\u{0}\u{fffd}\u{1b}[31m",
        "<answer>",
        "</think></think><answer><answer>",
        &"x".repeat(1 << 20),
    ] {
        let (status, got) = post(&app, "/v1/reward", &json!({"response": response, "ground_truth": gt})).await;
        assert_eq!(status, StatusCode::OK, "{got}");
        assert_eq!(got["format"], 0.0);
    }
}

#[tokio::test]
async fn server_scores_stair_type_the_right_word_1_and_anything_else_0() {
    let app = app();
    let down = r#"{"v":1,"task":"stair_type","stair":"down"}"#;
    let cases = [
        (
            "<think>treads fall away</think><answer>down</answer>",
            json!(down),
            1.0,
            1.0,
        ),
        ("<think>a</think><answer>Stair: Down.</answer>", json!(down), 1.0, 1.0),
        ("<think>a</think><answer>up</answer>", json!(down), 0.0, 1.0),
        (
            "<think>a</think><answer>none</answer>",
            json!({"v":1,"task":"stair_type","stair":"none"}),
            1.0,
            1.0,
        ),
        ("<think>a</think><answer>1</answer>", json!(down), 0.0, 1.0),
        ("\u{0}<answer>down up", json!(down), 0.0, 0.0),
        ("down", json!(down), 1.0, 0.0),
    ];
    for (response, gt, accuracy, format) in &cases {
        let (status, got) = post(&app, "/v1/reward", &json!({"response": response, "ground_truth": gt})).await;
        assert_eq!(status, StatusCode::OK, "{got}");
        assert_eq!(
            (got["accuracy"].as_f64(), got["format"].as_f64()),
            (Some(*accuracy), Some(*format)),
            "{response:?}"
        );
    }
    // the batch route too, in order
    let items: Vec<Value> = cases
        .iter()
        .map(|(r, gt, _, _)| json!({"response": r, "ground_truth": gt}))
        .collect();
    let (status, got) = post(&app, "/v1/rewards", &json!({ "items": items })).await;
    assert_eq!(status, StatusCode::OK, "{got}");
    let results = got["results"].as_array().unwrap();
    let accuracies: Vec<f64> = results.iter().map(|r| r["accuracy"].as_f64().unwrap()).collect();
    assert_eq!(accuracies, cases.iter().map(|c| c.2).collect::<Vec<_>>());
    // a malformed stair_type target is a 4xx naming the field
    let bad = json!({"response": "down", "ground_truth": r#"{"v":1,"task":"stair_type","stair":"sideways"}"#});
    let (status, got) = post(&app, "/v1/reward", &bad).await;
    assert!(status.is_client_error(), "{status} {got}");
    assert!(got.to_string().contains("stair"), "{got}");
}

#[tokio::test]
async fn server_empty_lists_answer_200_with_empty_lists() {
    let app = app();
    let (status, got) = post(&app, "/get_reward", &json!({"query": [], "prompts": [], "labels": []})).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(
        got,
        json!({"rewards": [], "scores": [], "extra_logs": {"accuracy": [], "format": []}})
    );
    let (status, got) = post(&app, "/v1/rewards", &json!({"items": []})).await;
    assert_eq!((status, got), (StatusCode::OK, json!({"results": []})));
}

#[tokio::test]
async fn server_body_over_the_limit_is_413_in_the_error_shape() {
    let mut config = ServerConfig::default();
    config.server.max_body_bytes = 1024;
    let app = server::router(&config).unwrap();
    let body = json!({"items": [{"response": "x".repeat(4096), "ground_truth": "{}"}]});
    let (status, got) = post(&app, "/v1/rewards", &body).await;
    assert_eq!(status, StatusCode::PAYLOAD_TOO_LARGE);
    assert_eq!(error_of(&got), ("payload_too_large", None, None));
}

#[tokio::test]
async fn server_admission_queues_then_refuses_with_retry_after() {
    let admission = server::Admission::new(1, 1, 7);
    let first = admission.enter().await.unwrap();
    let queued = tokio::spawn({
        let admission = admission.clone();
        async move { admission.enter().await.map(|_slot| ()) }
    });
    tokio::time::sleep(Duration::from_millis(50)).await;
    assert_eq!(admission.queued(), 1);
    assert!(admission.is_full());
    let refused = admission.enter().await.unwrap_err();
    let refused = axum::response::IntoResponse::into_response(refused);
    assert_eq!(refused.status(), StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(refused.headers()[header::RETRY_AFTER], "7");
    let body: Value = serde_json::from_slice(&to_bytes(refused.into_body(), 4096).await.unwrap()).unwrap();
    assert_eq!(body["code"], "overloaded");
    drop(first);
    queued.await.unwrap().unwrap();
    assert_eq!(admission.queued(), 0);
    assert!(!admission.is_full());
}

async fn scrape(app: &Router) -> String {
    let resp = app
        .clone()
        .oneshot(Request::get("/metrics").body(Body::empty()).unwrap())
        .await
        .unwrap();
    String::from_utf8(to_bytes(resp.into_body(), usize::MAX).await.unwrap().to_vec()).unwrap()
}

/// The value of the metric line that starts with `series` (0 when absent).
fn metric(text: &str, series: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(series).and_then(|v| v.trim().parse().ok()))
        .unwrap_or(0.0)
}

#[tokio::test]
async fn server_metrics_count_requests_items_and_mean_reward_per_task() {
    // The recorder is process-wide and other tests score stagnation_ban
    // items at the same time, so the figures are checked as increments.
    let app = app();
    let (count, sum, mean) = (
        "pigeon_items_scored_total{task=\"stagnation_ban\"}",
        "pigeon_reward_overall_sum{task=\"stagnation_ban\"}",
        "pigeon_reward_overall_mean{task=\"stagnation_ban\"}",
    );
    let before = scrape(&app).await;
    let gt = r#"{"v":1,"task":"stagnation_ban","should_ban":true}"#;
    let body = json!({"items": [{"response": "<think>a</think><answer>1</answer>", "ground_truth": gt}]});
    assert_eq!(post(&app, "/v1/rewards", &body).await.0, StatusCode::OK);
    let text = scrape(&app).await;
    assert!(
        text.contains("pigeon_http_requests_total{route=\"/v1/rewards\",status=\"200\"}"),
        "{text}"
    );
    assert!(
        text.contains("pigeon_http_request_duration_seconds_bucket{route=\"/v1/rewards\""),
        "{text}"
    );
    assert!(metric(&text, count) >= metric(&before, count) + 1.0, "{text}");
    assert!(
        metric(&text, sum) >= metric(&before, sum) + 1.0,
        "the item scored 1: {text}"
    );
    assert!(text.contains(mean), "{text}");
    assert!((0.0..=1.0).contains(&metric(&text, mean)), "{text}");
}

// ---------------------------------------------------------------------------
// Robustness: generated responses and malformed bodies.

const FRAGMENTS: &[&str] = &[
    "<think>",
    "</think>",
    "<answer>",
    "</answer>",
    "<ANSWER>",
    "< answer >",
    "Marker 3.",
    "marker",
    "0",
    "1",
    "2",
    "-1",
    "99999999999999999999",
    "3.5",
    "True",
    "false",
    "Unconfirmed",
    "Outdoor",
    "yes",
    "no",
    "up",
    "down",
    "none",
    "\n",
    " ",
    "\t",
    "\u{0}",
    "\u{feff}",
    "\u{202e}",
    "é",
    "中文",
    "🙂",
    "\\",
    "\"",
    "<|im_end|>",
    "<|im_start|>assistant\n",
    "<",
    ">",
    "</",
    "<answer>2</answer>",
    "<think></think>",
    "NaN",
    "inf",
    "1e308",
    "０",
    "٣",
];

fn random_response(rng: &mut ChaCha8Rng) -> String {
    let mut s = String::new();
    match rng.random_range(0..20u32) {
        0 => s.push_str(&"<think>".repeat(rng.random_range(1..2000))),
        1 => s.extend(
            (0..rng.random_range(0..5000)).map(|_| char::from_u32(rng.random_range(0..0x11000)).unwrap_or('?')),
        ),
        2 => s.push_str(&"a".repeat(rng.random_range(0..200_000))),
        _ => {
            for _ in 0..rng.random_range(0..40) {
                s.push_str(FRAGMENTS[rng.random_range(0..FRAGMENTS.len())]);
            }
        }
    }
    s
}

fn random_ground_truth(rng: &mut ChaCha8Rng) -> Value {
    let gts = [
        json!(r#"{"v":1,"task":"frontier_select","candidates":[1,2,3],"distances":[1.5,null,4.0]}"#),
        json!(r#"{"v":1,"task":"stair_select","candidates":[1],"distances":[null]}"#),
        json!({"v":1,"task":"object_confirm","pixel_count":5000,"image_pixels":100000}),
        json!(r#"{"v":1,"task":"floor_switch","should_switch":false}"#),
        json!({"v":1,"task":"stagnation_ban","should_ban":true,"goal":"bed"}),
        json!(r#"{"v":1,"task":"stair_type","stair":"up"}"#),
    ];
    gts[rng.random_range(0..gts.len())].clone()
}

/// A body that may be anything: valid, truncated, corrupted, mistyped, nested.
fn malformed_body(rng: &mut ChaCha8Rng, valid: &[u8]) -> Vec<u8> {
    let mut b = valid.to_vec();
    match rng.random_range(0..10u32) {
        0 => b.truncate(rng.random_range(0..=b.len())),
        1 => {
            for _ in 0..rng.random_range(1..8) {
                let i = rng.random_range(0..b.len());
                b[i] = rng.random();
            }
        }
        2 => b = (0..rng.random_range(0..512)).map(|_| rng.random()).collect(),
        3 => b = format!("{}{}", "[".repeat(rng.random_range(1..5000)), "]".repeat(rng.random_range(0..10))).into_bytes(),
        4 => {
            let bad = [json!(null), json!(3), json!("s"), json!([]), json!([1]), json!({}), json!([{"response": null}])];
            b = json!({"items": bad[rng.random_range(0..bad.len())], "query": bad[rng.random_range(0..bad.len())],
                       "labels": bad[rng.random_range(0..bad.len())], "response": bad[rng.random_range(0..bad.len())],
                       "ground_truth": bad[rng.random_range(0..bad.len())], "config": bad[rng.random_range(0..bad.len())]})
            .to_string()
            .into_bytes();
        }
        5 => b = json!({"items": [{"response": "r", "ground_truth": format!("{{\"v\":1,\"task\":\"frontier_select\",\"candidates\":[{}],\"distances\":[1e400]}}", rng.random::<i64>())}]}).to_string().into_bytes(),
        6 => b.extend_from_slice(b" trailing"),
        7 => b = json!({"items": [{"response": "r", "ground_truth": random_ground_truth(rng)}], "config": {"selection_mode": "weird", "think_tag": "<bad>"}}).to_string().into_bytes(),
        _ => {
            let i = rng.random_range(0..b.len());
            b.insert(i, [b'"', b'{', b'}', b',', b':', b'\\'][rng.random_range(0..6)]);
        }
    }
    b
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn server_generated_responses_and_malformed_bodies_never_5xx() {
    let app = app();
    let mut rng = ChaCha8Rng::seed_from_u64(20261212);
    let paths = ["/v1/rewards", "/v1/reward", "/get_reward"];
    let mut responses = 0usize;
    // 1) 100,000+ generated responses through all three endpoints.
    while responses < 100_000 {
        let n = rng.random_range(1..400);
        let items: Vec<(String, Value)> = (0..n)
            .map(|_| (random_response(&mut rng), random_ground_truth(&mut rng)))
            .collect();
        responses += n;
        let (status, got) = match rng.random_range(0..3u32) {
            0 => {
                let body = json!({"items": items.iter().map(|(r, g)| json!({"response": r, "ground_truth": g})).collect::<Vec<_>>()});
                post(&app, "/v1/rewards", &body).await
            }
            1 => {
                let queries: Vec<String> = items
                    .iter()
                    .map(|(r, _)| format!("<|im_start|>user\nq<|im_end|>\n<|im_start|>assistant\n{r}<|im_end|>"))
                    .collect();
                let labels: Vec<&Value> = items.iter().map(|(_, g)| g).collect();
                post(
                    &app,
                    "/get_reward",
                    &json!({"query": queries, "prompts": vec!["q"; n], "labels": labels}),
                )
                .await
            }
            _ => {
                let (r, g) = &items[0];
                responses -= n - 1;
                post(&app, "/v1/reward", &json!({"response": r, "ground_truth": g})).await
            }
        };
        assert_eq!(status, StatusCode::OK, "{got}");
        let numbers: Vec<f64> = match (got.get("results"), got.get("rewards")) {
            (Some(results), _) => {
                assert_eq!(results.as_array().unwrap().len(), n);
                results
                    .as_array()
                    .unwrap()
                    .iter()
                    .flat_map(|r| ["overall", "accuracy", "format"].map(|k| r[k].as_f64().unwrap()))
                    .collect()
            }
            (None, Some(rewards)) => {
                assert_eq!(rewards.as_array().unwrap().len(), n);
                rewards
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|r| r.as_f64().unwrap())
                    .collect()
            }
            _ => ["overall", "accuracy", "format"]
                .map(|k| got[k].as_f64().unwrap())
                .to_vec(),
        };
        assert!(numbers.iter().all(|x| (0.0..=1.0).contains(x)), "{got}");
    }
    // 2) 20,000 malformed bodies, with random paths and content types.
    let valid = json!({"items": [{"response": "<think>a</think><answer>1</answer>", "ground_truth": random_ground_truth(&mut rng)}], "query": ["q"], "labels": ["{}"]}).to_string().into_bytes();
    let mut statuses = std::collections::BTreeMap::new();
    for _ in 0..20_000 {
        let body = malformed_body(&mut rng, &valid);
        let path = paths[rng.random_range(0..paths.len())];
        let ct = [
            "application/json",
            "application/json; charset=utf-8",
            "text/plain",
            "application/x-www-form-urlencoded",
        ][rng.random_range(0..4)];
        let ct = if rng.random_range(0..10u32) == 0 {
            None
        } else {
            Some(ct)
        };
        let (status, got) = call(&app, path, ct, body).await;
        assert!(status.as_u16() < 500, "{path}: {status} {got}");
        if !status.is_success() {
            assert!(
                got["code"].is_string() && got["message"].is_string(),
                "{path}: {status} {got}"
            );
            assert!(got.get("item").is_some() && got.get("field").is_some(), "{got}");
        }
        *statuses.entry(status.as_u16()).or_insert(0) += 1;
    }
    assert!(statuses.get(&400).copied().unwrap_or(0) > 1000, "{statuses:?}");
    assert!(statuses.get(&415).copied().unwrap_or(0) > 1000, "{statuses:?}");
}
