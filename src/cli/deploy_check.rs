//! `pigeon deploy check`: the proof that the code on the robot is the code
//! that was evaluated. Each episode recorded by `pigeon eval --record` is
//! posted, observation by observation, to a running deploy server as if a
//! robot sent it; every command and every decision the server answers must
//! be the recorded one. A "wait" (a decision pending) is answered by
//! posting the same observation again, as a robot standing still would.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;
use serde_json::{Value, json};

/// Check recordings against a running `pigeon deploy` server.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Recordings of `pigeon eval --record` (`.mcap` files, or folders of them).
    #[arg(required = true, value_name = "RECORDING.mcap")]
    pub recordings: Vec<PathBuf>,

    /// The deploy server, HOST:PORT or a URL.
    #[arg(long, default_value = "127.0.0.1:8100")]
    pub addr: String,

    /// Send `Authorization: Bearer` with the token in this environment variable.
    #[arg(long, value_name = "VAR")]
    pub token_env: Option<String>,

    /// Give up on one observation's command after this many seconds of "wait".
    #[arg(long, default_value_t = 600.0)]
    pub wait_timeout_s: f64,

    /// Also write the report as JSON here.
    #[arg(long, value_name = "FILE.json")]
    pub json: Option<PathBuf>,
}

/// One recording's verdict.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub recording: String,
    pub steps: usize,
    pub steps_matched: usize,
    pub decisions: usize,
    pub decisions_matched: usize,
    /// Steps answered "wait" (posted again).
    pub waits: u64,
    /// Mean round trip of a step whose command came at once, milliseconds.
    pub mean_step_ms: f64,
    pub first_mismatch: Option<String>,
    pub ok: bool,
}

/// What a recording holds for the check.
struct Recorded {
    goal: String,
    observations: Vec<Value>,
    commands: Vec<String>,
    /// Each decision's (step, task, candidates, choice).
    decisions: Vec<Value>,
}

fn read(path: &Path) -> Result<Recorded> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let what = || format!("{}: not a readable MCAP file", path.display());
    let mut goal = None;
    let mut observations = Vec::new();
    let mut commands = Vec::new();
    let mut decisions = Vec::new();
    for message in mcap::MessageStream::new(&bytes).with_context(what)? {
        let message = message.with_context(what)?;
        let topic = message.channel.topic.as_str();
        if !matches!(
            topic,
            "/pigeon/episode" | "/pigeon/observation" | "/pigeon/step" | "/pigeon/decision"
        ) {
            continue;
        }
        let v: Value = serde_json::from_slice(&message.data)
            .with_context(|| format!("{}: a message on {topic} is not JSON", path.display()))?;
        let step = v.get("step").and_then(Value::as_u64).map(|s| s as usize);
        match topic {
            "/pigeon/episode" => goal = v.get("goal_category").and_then(Value::as_str).map(str::to_string),
            "/pigeon/observation" => {
                if step != Some(observations.len()) {
                    bail!("{}: observation {:?} out of order", path.display(), step);
                }
                observations.push(v);
            }
            "/pigeon/step" => {
                if step != Some(commands.len()) {
                    bail!("{}: step {:?} out of order", path.display(), step);
                }
                let c = v.get("command").and_then(Value::as_str).unwrap_or_default();
                commands.push(c.to_string());
            }
            _ => decisions.push(decision_key(&v)),
        }
    }
    let goal = goal.with_context(|| format!("{}: no /pigeon/episode: not an eval recording", path.display()))?;
    if observations.is_empty() {
        bail!(
            "{}: no /pigeon/observation messages; record with `[record] observations = true` (the default) to check a deploy server",
            path.display()
        );
    }
    if observations.len() != commands.len() {
        bail!(
            "{}: {} observations but {} steps",
            path.display(),
            observations.len(),
            commands.len()
        );
    }
    Ok(Recorded {
        goal,
        observations,
        commands,
        decisions,
    })
}

/// What must match of a decision, its numbers as the `f32`s they are (the
/// recording writes them widened to `f64`, the server at `f32` precision).
fn decision_key(d: &Value) -> Value {
    single(&json!({"step": d["step"], "task": d["task"], "candidates": d["candidates"], "choice": d["choice"]}))
}

fn single(v: &Value) -> Value {
    match v {
        Value::Number(n) if !(n.is_u64() || n.is_i64()) => {
            json!(f64::from(n.as_f64().unwrap_or(f64::NAN) as f32))
        }
        Value::Array(a) => Value::Array(a.iter().map(single).collect()),
        Value::Object(o) => Value::Object(o.iter().map(|(k, v)| (k.clone(), single(v))).collect()),
        other => other.clone(),
    }
}

fn open_body(r: &Recorded) -> Result<Value> {
    let first = &r.observations[0];
    let body = first.get("body").filter(|b| !b.is_null()).context(
        "the first observation has no `body` (the robot's camera height and step sizes); record with a newer pigeon",
    )?;
    Ok(json!({
        "goal": r.goal,
        "depth_camera": first["depth_camera"],
        "rgb_camera": first["rgb_camera"],
        "depth_range": first["depth_range"],
        "mount": {"height_m": body["camera_height"]},
        "steps": {"forward_m": body["forward_step"], "turn_deg": body["turn_angle_deg"], "tilt_deg": body["tilt_angle_deg"]},
        "label": "pigeon deploy check",
    }))
}

struct Client {
    http: reqwest::Client,
    base: String,
    token: Option<String>,
}

impl Client {
    async fn call(&self, method: reqwest::Method, path: &str, body: Option<&Value>) -> Result<Value> {
        let mut request = self.http.request(method.clone(), format!("{}{path}", self.base));
        if let Some(t) = &self.token {
            request = request.bearer_auth(t);
        }
        if let Some(b) = body {
            request = request.json(b);
        }
        let response = request
            .send()
            .await
            .with_context(|| format!("{method} {}{path}", self.base))?;
        let status = response.status();
        let text = response.text().await?;
        if !status.is_success() {
            bail!("{method} {path}: HTTP {status}: {text}");
        }
        serde_json::from_str(&text).with_context(|| format!("{method} {path}: the answer is not JSON"))
    }
}

async fn check_one(client: &Client, path: &Path, wait_timeout: Duration) -> Result<CheckReport> {
    let r = read(path)?;
    let opened = client
        .call(reqwest::Method::POST, "/v1/sessions", Some(&open_body(&r)?))
        .await?;
    let id = opened["session"].as_str().context("no session id")?.to_string();
    let step_path = format!("/v1/sessions/{id}/step");
    let mut report = CheckReport {
        recording: path.display().to_string(),
        steps: r.commands.len(),
        steps_matched: 0,
        decisions: r.decisions.len(),
        decisions_matched: 0,
        waits: 0,
        mean_step_ms: 0.0,
        first_mismatch: None,
        ok: false,
    };
    let (mut quick, mut quick_ms) = (0u32, 0.0);
    'steps: for (k, obs) in r.observations.iter().enumerate() {
        let body = json!({
            "timestamp": k as f64 * 0.1,
            "rgb": obs["rgb"],
            "depth": obs["depth"],
            "pose": obs["pose"],
            "detections": obs["detections"],
        });
        let started = Instant::now();
        let mut waited = false;
        let answer = loop {
            let sent = Instant::now();
            let answer = client.call(reqwest::Method::POST, &step_path, Some(&body)).await?;
            if answer["command"]["kind"] != "wait" {
                if !waited {
                    quick += 1;
                    quick_ms += sent.elapsed().as_secs_f64() * 1e3;
                }
                break answer;
            }
            waited = true;
            report.waits += 1;
            if started.elapsed() > wait_timeout {
                bail!("{}: step {k}: still waiting after {wait_timeout:?}", path.display());
            }
            tokio::time::sleep(Duration::from_millis(2)).await;
        };
        let command = &answer["command"];
        let got = match command["kind"].as_str() {
            Some("stop") => "STOP".to_string(),
            _ => command["action"].as_str().unwrap_or_default().to_string(),
        };
        let recorded: Vec<&Value> = r
            .decisions
            .iter()
            .filter(|d| d["step"].as_u64() == Some(k as u64))
            .collect();
        let made: Vec<Value> = answer["decisions"]
            .as_array()
            .map(|ds| ds.iter().map(decision_key).collect())
            .unwrap_or_default();
        for (i, want) in recorded.iter().enumerate() {
            match made.get(i) {
                Some(d) if d == *want => report.decisions_matched += 1,
                other => {
                    report.first_mismatch = Some(format!(
                        "step {k}: decision {i} was {want}, the server's {}",
                        other.map_or("none".to_string(), Value::to_string)
                    ));
                    break 'steps;
                }
            }
        }
        if made.len() > recorded.len() {
            report.first_mismatch = Some(format!(
                "step {k}: the server made {} decisions, the recording {}",
                made.len(),
                recorded.len()
            ));
            break;
        }
        if command["observation"].as_u64() != Some(k as u64) {
            report.first_mismatch = Some(format!(
                "step {k}: the server's command answers observation {}",
                command["observation"]
            ));
            break;
        }
        if got != r.commands[k] {
            report.first_mismatch = Some(format!(
                "step {k}: the recording says {}, the server {got}",
                r.commands[k]
            ));
            break;
        }
        report.steps_matched += 1;
    }
    client
        .call(reqwest::Method::DELETE, &format!("/v1/sessions/{id}"), None)
        .await?;
    report.mean_step_ms = if quick > 0 { quick_ms / f64::from(quick) } else { 0.0 };
    report.ok = report.first_mismatch.is_none()
        && report.steps_matched == report.steps
        && report.decisions_matched == report.decisions;
    Ok(report)
}

/// The `.mcap` files `paths` name (folders searched one level deep).
fn recordings(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "mcap"))
                .collect();
            if found.is_empty() {
                bail!("{}: holds no .mcap recording", p.display());
            }
            found.sort();
            out.extend(found);
        } else {
            out.push(p.clone());
        }
    }
    Ok(out)
}

pub fn run(args: &CheckArgs) -> Result<()> {
    let files = recordings(&args.recordings)?;
    let base = if args.addr.starts_with("http://") {
        args.addr.trim_end_matches('/').to_string()
    } else {
        format!("http://{}", args.addr)
    };
    let token = match &args.token_env {
        Some(var) => Some(std::env::var(var).with_context(|| format!("the token variable {var} is not set"))?),
        None => None,
    };
    let client = Client {
        http: reqwest::Client::builder().timeout(Duration::from_secs(120)).build()?,
        base,
        token,
    };
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let wait = Duration::from_secs_f64(args.wait_timeout_s.max(0.001));
    let mut reports = Vec::new();
    for f in &files {
        let report = runtime.block_on(check_one(&client, f, wait))?;
        println!(
            "{} {}: {}/{} commands, {}/{} decisions match ({} waits, {:.2} ms a step){}",
            if report.ok { "ok  " } else { "FAIL" },
            report.recording,
            report.steps_matched,
            report.steps,
            report.decisions_matched,
            report.decisions,
            report.waits,
            report.mean_step_ms,
            report
                .first_mismatch
                .as_ref()
                .map_or(String::new(), |m| format!(": first mismatch at {m}"))
        );
        reports.push(report);
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&json!({ "recordings": reports }))? + "\n";
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
    }
    let failed = reports.iter().filter(|r| !r.ok).count();
    if failed > 0 {
        bail!(
            "{failed} of {} recordings do not match the deploy server",
            reports.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decisions_match_whether_their_numbers_were_widened_or_not() {
        let x: f32 = 3.925_001_1;
        let recorded = json!({"step": 3, "task": "frontier_select", "choice": {"select": 1},
            "candidates": [{"point": [f64::from(x), 6.625], "marker": 1}]});
        let served: Value = serde_json::from_str(&format!(
            r#"{{"step": 3, "task": "frontier_select", "choice": {{"select": 1}}, "candidates": [{{"point": [{x}, 6.625], "marker": 1}}]}}"#
        ))
        .unwrap();
        assert_ne!(recorded, served);
        assert_eq!(decision_key(&recorded), decision_key(&served));
        let other = json!({"step": 3, "task": "frontier_select", "choice": {"select": 2},
            "candidates": [{"point": [f64::from(x), 6.625], "marker": 1}]});
        assert_ne!(decision_key(&recorded), decision_key(&other));
    }
}
