//! Reading a recording back (`pigeon replay`): its channels, the episode,
//! each decision and the result; optionally every image written out.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use anyhow::{Context, Result, bail};
use base64::Engine;
use serde_json::Value;

/// One decision as recorded.
#[derive(Debug, Clone)]
pub struct ReplayDecision {
    pub step: u64,
    pub task: String,
    pub choice: Value,
    pub answer: Option<String>,
    pub unreadable: bool,
    pub latency_ms: Option<f64>,
    pub reply: Option<String>,
}

/// What a recording holds.
#[derive(Debug, Clone, Default)]
pub struct Replay {
    /// Messages per topic, with the topic's schema name.
    pub channels: BTreeMap<String, (String, u64)>,
    pub episode: Option<Value>,
    /// A deploy session's opening (`/pigeon/session`), in place of the episode.
    pub session: Option<Value>,
    pub result: Option<Value>,
    pub decisions: Vec<ReplayDecision>,
    /// `/pigeon/step` messages.
    pub steps: u64,
    /// Image files written (with `frames`).
    pub frames_written: u64,
}

/// Read `path`; with `frames`, write every image message into
/// `frames/<topic>/step_NNNNN.<jpg|png>`.
pub fn read_replay(path: &Path, frames: Option<&Path>) -> Result<Replay> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let what = || format!("{}: not a readable MCAP file", path.display());
    let mut replay = Replay::default();
    let mut step_at: HashMap<u64, u64> = HashMap::new();
    let mut images: Vec<(String, u64, Value)> = Vec::new();
    for message in mcap::MessageStream::new(&bytes).with_context(what)? {
        let message = message.with_context(what)?;
        let topic = message.channel.topic.clone();
        let schema = message
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        replay.channels.entry(topic.clone()).or_insert((schema.clone(), 0)).1 += 1;
        let value: Value = serde_json::from_slice(&message.data)
            .with_context(|| format!("{}: a message on {topic} is not JSON", path.display()))?;
        match topic.as_str() {
            "/pigeon/episode" => replay.episode = Some(value),
            "/pigeon/session" => replay.session = Some(value),
            "/pigeon/result" => replay.result = Some(value),
            "/pigeon/step" => {
                replay.steps += 1;
                if let Some(step) = value.get("step").and_then(Value::as_u64) {
                    step_at.insert(message.log_time, step);
                }
            }
            "/pigeon/decision" => replay.decisions.push(
                decision_of(&value)
                    .with_context(|| format!("{}: a /pigeon/decision message lacks a field", path.display()))?,
            ),
            _ if schema == "foxglove.CompressedImage" && frames.is_some() => {
                images.push((topic, message.log_time, value));
            }
            _ => {}
        }
    }
    if replay.episode.is_none() && replay.session.is_none() {
        bail!(
            "{}: no /pigeon/episode or /pigeon/session message: not a pigeon recording",
            path.display()
        );
    }
    if let Some(dir) = frames {
        for (topic, ns, value) in images {
            let sub = dir.join(topic.trim_start_matches('/').replace('/', "_"));
            std::fs::create_dir_all(&sub).with_context(|| format!("creating {}", sub.display()))?;
            let ext = match value.get("format").and_then(Value::as_str) {
                Some("png") => "png",
                _ => "jpg",
            };
            let name = match step_at.get(&ns) {
                Some(step) => format!("step_{step:05}.{ext}"),
                None => format!("t_{ns}.{ext}"),
            };
            let data = value
                .get("data")
                .and_then(Value::as_str)
                .with_context(|| format!("{}: an image on {topic} has no data", path.display()))?;
            let raw = base64::engine::general_purpose::STANDARD
                .decode(data)
                .with_context(|| format!("{}: an image on {topic} is not base64", path.display()))?;
            let out = sub.join(name);
            std::fs::write(&out, raw).with_context(|| format!("writing {}", out.display()))?;
            replay.frames_written += 1;
        }
    }
    Ok(replay)
}

fn decision_of(v: &Value) -> Option<ReplayDecision> {
    Some(ReplayDecision {
        step: v.get("step")?.as_u64()?,
        task: v.get("task")?.as_str()?.to_string(),
        choice: v.get("choice")?.clone(),
        answer: v.get("answer")?.as_str().map(str::to_string),
        unreadable: v.get("unreadable")?.as_bool()?,
        latency_ms: v.get("latency_ms")?.as_f64(),
        reply: v.get("reply")?.as_str().map(str::to_string),
    })
}
