//! `pigeon replay FILE.mcap`: what an episode recording holds (its
//! channels, the episode, its result) and every decision; with `--frames
//! DIR`, every image of it written out (camera frames, decision images with
//! their markers, the agent's maps), one folder per channel.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::Value;

use crate::eval::recording::read_replay;

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A recording written by `pigeon eval --record` (OUT/recordings/EPISODE.mcap).
    pub file: PathBuf,
    /// Write every image into this directory: <channel>/step_NNNNN.jpg|png.
    #[arg(long)]
    pub frames: Option<PathBuf>,
}

pub fn run(args: &ReplayArgs) -> Result<()> {
    if let Some(dir) = &args.frames {
        std::fs::create_dir_all(dir)?;
    }
    let replay = read_replay(&args.file, args.frames.as_deref())?;
    let s = |v: &Value, k: &str| {
        v.get(k)
            .map_or("?".to_string(), |x| x.as_str().map_or(x.to_string(), str::to_string))
    };
    match (&replay.episode, &replay.session) {
        (Some(ep), _) => println!(
            "episode {} in {}: find a {}, seed {}",
            s(ep, "episode_id"),
            s(ep, "scene_id"),
            s(ep, "goal_category"),
            s(ep, "seed")
        ),
        (None, Some(session)) => println!(
            "deploy session {} ({}): find a {}, policy {}",
            s(session, "session"),
            s(session, "label"),
            s(session, "goal"),
            s(session, "policy")
        ),
        (None, None) => anyhow::bail!("{}: neither an episode nor a session", args.file.display()),
    }
    match &replay.result {
        Some(r) => {
            let m = r.get("metrics").cloned().unwrap_or(Value::Null);
            println!(
                "result: success {}, SPL {}, SoftSPL {}, distance to goal {}, {} steps, {} policy calls, {} unreadable",
                s(&m, "success"),
                s(&m, "spl"),
                s(&m, "soft_spl"),
                s(&m, "distance_to_goal"),
                s(&m, "steps"),
                s(r, "policy_calls"),
                s(r, "unreadable_replies"),
            );
        }
        None => println!("result: none (the recording stops before the episode's end)"),
    }
    println!("channels:");
    for (topic, (schema, count)) in &replay.channels {
        println!("  {topic:<20} {schema:<26} {count} messages");
    }
    println!("decisions ({}):", replay.decisions.len());
    println!("  step  task             answer       choice              latency_ms  reply");
    for d in &replay.decisions {
        let reply: String = d
            .reply
            .as_deref()
            .unwrap_or("(no answer)")
            .chars()
            .filter(|c| !c.is_control())
            .take(60)
            .collect();
        println!(
            "  {:<5} {:<16} {:<12} {:<19} {:<11} {}{}",
            d.step,
            d.task,
            d.answer.as_deref().unwrap_or("unreadable"),
            d.choice.to_string(),
            d.latency_ms.map_or("-".into(), |l| format!("{l:.1}")),
            reply,
            if d.unreadable { "  [unreadable]" } else { "" }
        );
    }
    if let Some(dir) = &args.frames {
        println!("{} images written to {}", replay.frames_written, dir.display());
    }
    Ok(())
}
