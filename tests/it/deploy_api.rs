//! The deploy server's step API in process: a simulated robot (a procedural
//! house) drives a session and gets exactly the commands the agent gives
//! when it is run directly on the same observations; bad input gets a clear
//! 4xx naming the field and the session lives on.

use std::sync::Arc;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use base64::Engine;
use serde_json::{Value, json};
use tower::ServiceExt;

use pigeon::agent::prompts::Prompts;
use pigeon::agent::{Agent, AgentConfig, Colour, Command, Intrinsics, Observation};
use pigeon::deploy::{DeployConfig, DeployState, router};
use pigeon::policy::RandomPolicy;
use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::sim::motion::{MotionConfig, MotionModel};
use pigeon::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use pigeon::sim::{Env, EnvConfig};
use pigeon::truth::{GroundTruth, TruthConfig};

const B64: base64::engine::GeneralPurpose = base64::engine::general_purpose::STANDARD;

fn app(config: &str, token: Option<&str>) -> axum::Router {
    let config = DeployConfig::from_toml(config).unwrap();
    let state = Arc::new(DeployState::new(config).unwrap());
    router(state, token.map(pigeon::server::Token::new))
}

fn random_app() -> axum::Router {
    app("[deploy]\npolicy = \"random\"\nseed = 0\nmax_sessions = 2\n", None)
}

async fn call(app: &axum::Router, method: &str, uri: &str, body: Option<&Value>) -> (StatusCode, Value) {
    let request = Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(match body {
            Some(v) => Body::from(serde_json::to_vec(v).unwrap()),
            None => Body::empty(),
        })
        .unwrap();
    let response = app.clone().oneshot(request).await.unwrap();
    let status = response.status();
    let bytes = axum::body::to_bytes(response.into_body(), usize::MAX).await.unwrap();
    let value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
    (status, value)
}

fn camera(k: &Intrinsics) -> Value {
    json!({"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy})
}

fn open_body(goal: &str, depth: &Intrinsics, rgb: &Intrinsics) -> Value {
    json!({
        "goal": goal,
        "depth_camera": camera(depth),
        "rgb_camera": camera(rgb),
        "depth_range": {"min_m": depth.depth_min, "max_m": depth.depth_max},
        "mount": {"height_m": 0.88},
        "steps": {"forward_m": 0.25, "turn_deg": 30.0, "tilt_deg": 30.0},
        "label": "test robot",
    })
}

fn png(rgb: &[u8], k: &Intrinsics) -> String {
    let img = image::RgbImage::from_raw(k.width, k.height, rgb.to_vec()).unwrap();
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
        .unwrap();
    B64.encode(out)
}

fn f32_depth(depth: &[f32]) -> String {
    B64.encode(depth.iter().flat_map(|d| d.to_le_bytes()).collect::<Vec<u8>>())
}

fn step_body(t: f64, rgb: &str, depth: &str, obs: &Observation, detections: Value) -> Value {
    let p = obs.pose;
    json!({
        "timestamp": t,
        "rgb": {"format": "png", "data": rgb},
        "depth": {"format": "f32_m", "data": depth},
        "pose": {"x": p.position[0], "y": p.position[1], "z": p.position[2], "yaw": p.yaw, "pitch": p.pitch},
        "detections": detections,
    })
}

fn detections_json(obs: &Observation) -> Value {
    Value::Array(
        obs.detections
            .iter()
            .map(|d| {
                let label = match d.label {
                    pigeon::agent::Label::Stairs => "stairs".to_string(),
                    pigeon::agent::Label::Object(c) => c.name().to_string(),
                };
                json!({
                    "category": label,
                    "confidence": d.confidence,
                    "box": [d.mask.x0, d.mask.y0, d.mask.width, d.mask.height],
                    "rle": pigeon::deploy::decode::bits_rle(&d.mask.bits),
                })
            })
            .collect(),
    )
}

fn house_env(seed: u64) -> (Env, Vec<pigeon::sim::episode::Episode>) {
    let scene = generate(seed, &ProceduralConfig::default());
    let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
    let model = MotionModel::new(&scene, MotionConfig::default()).unwrap();
    let config = SamplerConfig::default();
    let mut balance = CategoryBalance::new(&config.categories, seed);
    let episodes = SceneSampler {
        scene: &scene,
        scene_path: None,
        world: &truth,
        motion: &model,
    }
    .sample(3, &config, seed, &mut balance, || {})
    .episodes;
    let mesh = Arc::new(pigeon::sim::render::SceneMesh::build(&scene));
    let env = Env::new(Arc::new(scene), Arc::new(truth), mesh, &EnvConfig::default()).unwrap();
    (env, episodes)
}

/// Post one observation until its command comes (a decision answers
/// "wait" first); the command and the decisions made for it.
async fn command_for(app: &axum::Router, id: &str, body: &Value) -> (Value, Vec<Value>) {
    for _ in 0..1000 {
        let (status, v) = call(app, "POST", &format!("/v1/sessions/{id}/step"), Some(body)).await;
        assert_eq!(status, StatusCode::OK, "{v}");
        if v["command"]["kind"] != "wait" {
            return (v["command"].clone(), v["decisions"].as_array().unwrap().clone());
        }
        tokio::time::sleep(std::time::Duration::from_millis(1)).await;
    }
    panic!("no command after 1000 waits");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deploy_a_simulated_robot_gets_the_commands_of_the_agent_run_directly() {
    let app = app("[deploy]\npolicy = \"random\"\nseed = 0\nmax_sessions = 8\n", None);
    // houses until a walk has asked decisions (many short ones ask none)
    let (mut decided, mut sessions) = (0, 0);
    for seed in 4..8 {
        let (mut env, episodes) = house_env(seed);
        for episode in &episodes {
            sessions += 1;
            decided += drive_one(&app, &mut env, episode, sessions).await;
        }
        if decided > 0 {
            break;
        }
    }
    assert!(decided > 0, "the walks asked no decision");
}

/// One episode through a session (the `n`-th opened) and directly;
/// the decisions asked.
async fn drive_one(app: &axum::Router, env: &mut Env, episode: &pigeon::sim::episode::Episode, n: u64) -> usize {
    let (dk, ck) = {
        let obs = env.reset(episode).unwrap();
        (obs.intrinsics, obs.rgb.intrinsics())
    };
    let (status, opened) = call(
        app,
        "POST",
        "/v1/sessions",
        Some(&open_body(episode.goal_category.name(), &dk, &ck)),
    )
    .await;
    assert_eq!(status, StatusCode::CREATED, "{opened}");
    let id = opened["session"].as_str().unwrap().to_string();
    assert_eq!(opened["policy"], "random");
    // the same agent, run directly with the session's policy (seed 0 ^ session n)
    let mut agent = Agent::new(
        AgentConfig::default(),
        env.body(),
        episode.goal_category,
        Prompts::builtin(),
    );
    let mut policy = RandomPolicy::new(n);
    let mut decided = 0;
    for step in 0..150u32 {
        let obs = env.observation();
        let rgb = obs.rgb.pixels(&obs.pose);
        let body = step_body(
            f64::from(step) * 0.1,
            &png(&rgb, &ck),
            &f32_depth(obs.depth),
            &obs,
            detections_json(&obs),
        );
        let (command, decisions) = command_for(app, &id, &body).await;
        let direct = Observation {
            rgb: Colour::Pixels {
                rgb: &rgb,
                intrinsics: ck,
            },
            ..obs
        };
        let expected = agent.act(&direct, &mut policy);
        decided += decisions.len();
        assert_eq!(command["observation"], step, "{command}");
        let got: Command = match command["kind"].as_str() {
            Some("stop") => Command::Stop,
            _ => serde_json::from_value(command["action"].clone()).unwrap(),
        };
        assert_eq!(got, expected, "step {step}: {command}");
        if got == Command::Stop {
            break;
        }
        env.step(got).unwrap();
        if env.ended().is_some() {
            break;
        }
    }
    let (status, state) = call(app, "GET", &format!("/v1/sessions/{id}"), None).await;
    assert_eq!(status, StatusCode::OK);
    assert_eq!(state["agent"]["step"], agent.view().step);
    assert_eq!(state["observations_used"], agent.view().step);
    assert_eq!(state["decisions"], decided);
    let (status, closed) = call(app, "DELETE", &format!("/v1/sessions/{id}"), None).await;
    assert_eq!(status, StatusCode::OK, "{closed}");
    let (status, e) = call(app, "GET", &format!("/v1/sessions/{id}"), None).await;
    assert_eq!((status, e["code"].as_str()), (StatusCode::NOT_FOUND, Some("not_found")));
    decided
}

/// A small robot whose depth sees nothing: the agent turns around twice,
/// finds nothing to explore and stops.
fn blind() -> (Intrinsics, Value) {
    let k = Intrinsics::from_hfov(8, 6, 79.0, 0.5, 5.0);
    (k, open_body("bed", &k, &k))
}

fn blind_step(k: &Intrinsics, t: f64, yaw: f32, depth: &[f32]) -> Value {
    let rgb = vec![128u8; (k.width * k.height * 3) as usize];
    json!({
        "timestamp": t,
        "rgb": {"format": "png", "data": png(&rgb, k)},
        "depth": {"format": "f32_m", "data": f32_depth(depth)},
        "pose": {"x": 0.0, "y": 0.0, "z": 0.88, "yaw": yaw},
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deploy_bad_input_gets_a_clear_4xx_and_the_session_lives_on() {
    let app = random_app();
    let (k, open) = blind();
    let (_, opened) = call(&app, "POST", "/v1/sessions", Some(&open)).await;
    let id = opened["session"].as_str().unwrap().to_string();
    let uri = format!("/v1/sessions/{id}/step");
    let n = (k.width * k.height) as usize;
    let good = blind_step(&k, 0.0, 0.0, &vec![0.0; n]);

    let expect = |status: StatusCode, code: &str, field: Option<&str>, (s, v): (StatusCode, Value)| {
        assert_eq!(s, status, "{v}");
        assert_eq!(v["code"], code, "{v}");
        assert_eq!(v["field"].as_str(), field, "{v}");
        assert!(v["message"].as_str().is_some_and(|m| !m.is_empty()));
        assert_eq!(v.as_object().unwrap().len(), 4, "the error shape: {v}");
    };
    // a wrong image size
    let mut wrong = good.clone();
    let big = vec![0u8; 16 * 6 * 3];
    wrong["rgb"]["data"] = json!(png(&big, &Intrinsics { width: 16, ..k }));
    let r = call(&app, "POST", &uri, Some(&wrong)).await;
    expect(StatusCode::BAD_REQUEST, "invalid_field", Some("rgb"), r.clone());
    assert!(r.1["message"].as_str().unwrap().contains("16x6"), "{}", r.1);
    // depth in millimetres sent as float metres
    let mm = blind_step(&k, 0.0, 0.0, &vec![1500.0; n]);
    let r = call(&app, "POST", &uri, Some(&mm)).await;
    assert!(r.1["message"].as_str().unwrap().contains("metres"), "{}", r.1);
    expect(StatusCode::BAD_REQUEST, "invalid_field", Some("depth"), r);
    // not JSON, a missing field, an unknown field, a bad detection
    let r = call(&app, "POST", &uri, None).await;
    expect(StatusCode::BAD_REQUEST, "invalid_json", None, r);
    let mut missing = good.clone();
    missing.as_object_mut().unwrap().remove("pose");
    expect(
        StatusCode::BAD_REQUEST,
        "missing_field",
        Some("pose"),
        call(&app, "POST", &uri, Some(&missing)).await,
    );
    let mut extra = good.clone();
    extra["pose"]["roll"] = json!(0.0);
    expect(
        StatusCode::BAD_REQUEST,
        "invalid_field",
        Some("pose.roll"),
        call(&app, "POST", &uri, Some(&extra)).await,
    );
    let mut det = good.clone();
    det["detections"] = json!([{"category": "bed", "confidence": 0.5, "box": [6, 0, 4, 4]}]);
    expect(
        StatusCode::BAD_REQUEST,
        "invalid_field",
        Some("detections[0].box"),
        call(&app, "POST", &uri, Some(&det)).await,
    );
    // an unknown session
    expect(
        StatusCode::NOT_FOUND,
        "not_found",
        None,
        call(&app, "POST", "/v1/sessions/nope/step", Some(&good)).await,
    );
    // the session took none of that in and goes on: a blind robot turns
    // around once, then stops; a step after stop is a 409
    let mut stopped = false;
    for t in 0..40 {
        let body = blind_step(&k, f64::from(t), t as f32 * 30f32.to_radians(), &vec![0.0; n]);
        let (command, _) = command_for(&app, &id, &body).await;
        if command["kind"] == "stop" {
            assert_eq!(command["end"], "nothing_left", "{command}");
            assert_eq!(command["observation"], 24, "two turns around first: {command}");
            stopped = true;
            break;
        }
        assert_eq!(command["action"], "TURN_LEFT", "{command}");
    }
    assert!(stopped);
    expect(
        StatusCode::CONFLICT,
        "session_ended",
        None,
        call(&app, "POST", &uri, Some(&blind_step(&k, 99.0, 0.0, &vec![0.0; n]))).await,
    );
    // timestamps never go back
    let (_, opened) = call(&app, "POST", "/v1/sessions", Some(&open)).await;
    let uri = format!("/v1/sessions/{}/step", opened["session"].as_str().unwrap());
    let (s, _) = call(&app, "POST", &uri, Some(&blind_step(&k, 5.0, 0.0, &vec![0.0; n]))).await;
    assert_eq!(s, StatusCode::OK);
    expect(
        StatusCode::BAD_REQUEST,
        "invalid_field",
        Some("timestamp"),
        call(&app, "POST", &uri, Some(&blind_step(&k, 4.0, 0.0, &vec![0.0; n]))).await,
    );
    // two sessions are open: a third is refused
    expect(
        StatusCode::SERVICE_UNAVAILABLE,
        "too_many_sessions",
        None,
        call(&app, "POST", "/v1/sessions", Some(&open)).await,
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deploy_opening_checks_every_field_it_names() {
    let app = random_app();
    let (_, open) = blind();
    let cases = [
        ("/goal", json!("unicorn"), "goal"),
        ("/depth_camera/fx", json!(0.0), "depth_camera.fx"),
        ("/depth_camera/cx", json!(100.0), "depth_camera.cx"),
        ("/depth_range/max_m", json!(0.1), "depth_range"),
        ("/mount/height_m", json!(88.0), "mount.height_m"),
        ("/steps/turn_deg", json!(-30.0), "steps.turn_deg"),
    ];
    for (pointer, value, field) in cases {
        let mut body = open.clone();
        *body.pointer_mut(pointer).unwrap() = value;
        let (s, v) = call(&app, "POST", "/v1/sessions", Some(&body)).await;
        assert_eq!((s, v["field"].as_str()), (StatusCode::BAD_REQUEST, Some(field)), "{v}");
    }
    let (s, v) = call(&app, "GET", "/v1/sessions", None).await;
    assert_eq!((s, v["sessions"].as_array().map(Vec::len)), (StatusCode::OK, Some(0)));
    let (s, v) = call(&app, "PUT", "/v1/sessions", None).await;
    assert_eq!(
        (s, v["code"].as_str()),
        (StatusCode::METHOD_NOT_ALLOWED, Some("method_not_allowed"))
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn deploy_the_token_guards_every_route_but_healthz() {
    let app = app("[deploy]\npolicy = \"random\"\n", Some("s3cret"));
    let (s, v) = call(&app, "GET", "/v1/sessions", None).await;
    assert_eq!(
        (s, v["code"].as_str()),
        (StatusCode::UNAUTHORIZED, Some("unauthorized"))
    );
    let (s, _) = call(&app, "GET", "/healthz", None).await;
    assert_eq!(s, StatusCode::OK);
    let request = Request::builder()
        .uri("/v1/sessions")
        .header("authorization", "Bearer s3cret")
        .body(Body::empty())
        .unwrap();
    assert_eq!(app.clone().oneshot(request).await.unwrap().status(), StatusCode::OK);
}

#[tokio::test]
async fn deploy_openapi_components_are_the_schema_files_defs() {
    let (s, doc) = call(&random_app(), "GET", "/openapi.json", None).await;
    assert_eq!(s, StatusCode::OK);
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/schemas/deploy.schema.json");
    let schema = std::fs::read_to_string(path).unwrap();
    let defs: Value = serde_json::from_str(&schema.replace("#/$defs/", "#/components/schemas/")).unwrap();
    assert_eq!(doc["components"]["schemas"], defs["$defs"]);
    for route in [
        "/v1/sessions",
        "/v1/sessions/{id}",
        "/v1/sessions/{id}/step",
        "/healthz",
    ] {
        assert!(doc["paths"][route].is_object(), "{route}");
    }
}
