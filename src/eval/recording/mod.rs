//! `--record`: one MCAP file per episode (`DIR/recordings/EPISODE.mcap`),
//! readable in Foxglove and by any MCAP reader. Foxglove's well-known types
//! for what its panels draw (camera frames, the images each decision showed
//! with their markers, the agent's map, the pose, PoIs and the trajectory),
//! our own JSON channels for the episode, each step and each decision.
//! Every schema is a JSON Schema in `schemas/mcap/`, embedded in the file.
//! Log times are simulation times: step `k` at `k * step_ms`.
//!
//! Channels (docs/eval.md describes each):
//! - `/pigeon/episode` (`pigeon.Episode`): the episode, at time 0;
//! - `/pigeon/session` (`pigeon.Session`): a deploy session's opening, at time 0, in place of the episode;
//! - `/pigeon/step` (`pigeon.Step`): each step's pose and command;
//! - `/pigeon/observation` (`pigeon.Observation`): each step's observation,
//!   lossless (with `[record] observations`), for `pigeon deploy check`;
//! - `/pigeon/decision` (`pigeon.Decision`): each decision's prompt, reply,
//!   parsed answer, choice, latency;
//! - `/pigeon/result` (`pigeon.EpisodeResult`): the record and VLM figures, at the end;
//! - `/camera/rgb`, `/camera/depth` (`foxglove.CompressedImage`);
//! - `/decision/image_K` (`foxglove.CompressedImage`): the K-th image of each decision, markers drawn;
//! - `/agent/map` (`foxglove.CompressedImage`): the agent's map at each decision and at the end;
//! - `/tf` (`foxglove.FrameTransform`): `world` to `camera`;
//! - `/scene` (`foxglove.SceneUpdate`): the trajectory and the current decision's candidates.

pub mod foxglove;
mod observation;
mod replay;
mod schemas;
mod writer;

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use image::RgbImage;
use serde_json::{Value, json};

use crate::agent::{Agent, Body, Command, Decision, Observation, PoiKind, Reply};
use crate::codec::ImageOptions;
use crate::policy::vlm::CallOutcome;
use crate::reward::ReadAnswer;
use crate::rollout::Observer;
use crate::sim::episode::Episode;

use super::config::RecordSettings;
use super::record::EvalEpisode;
use writer::McapFile;

pub use replay::{Replay, ReplayDecision, read_replay};
pub use schemas::{CHANNELS, ChannelSpec};

/// The trajectory is re-sent every this many steps (and at decisions and the end).
const TRAJECTORY_EVERY: u32 = 5;

/// Writes one episode's recording as it plays.
pub struct Recorder {
    file: Option<McapFile>,
    tmp: PathBuf,
    path: PathBuf,
    settings: RecordSettings,
    decision_images: ImageOptions,
    /// The camera positions so far (the trajectory).
    trail: Vec<[f64; 3]>,
    step: u32,
    /// The robot as the agent knows it, written with each observation.
    body: Option<Body>,
    /// Log time of step `k` is `start_ns + k * step_ms` (a deploy session
    /// logs wall-clock times instead, see [`Recorder::at_time`]).
    time_ns: Option<u64>,
    error: Option<anyhow::Error>,
}

impl Recorder {
    /// Start `DIR/EPISODE.mcap` (written as a hidden temporary file until
    /// [`Recorder::finish`]); the episode is its first message.
    /// `decision_images` is how the model's images were sent (they are
    /// recorded the same way).
    pub fn create(
        dir: &Path,
        episode: &Episode,
        settings: &RecordSettings,
        decision_images: ImageOptions,
    ) -> Result<Recorder> {
        let name = file_name(&episode.episode_id);
        Recorder::create_named(
            dir,
            &name,
            "/pigeon/episode",
            &serde_json::to_value(episode)?,
            settings,
            decision_images,
        )
    }

    /// Start `DIR/NAME.mcap` with `header` on `topic` as its first message
    /// (a deploy session's recording opens with `/pigeon/session`).
    pub fn create_named(
        dir: &Path,
        name: &str,
        topic: &str,
        header: &Value,
        settings: &RecordSettings,
        decision_images: ImageOptions,
    ) -> Result<Recorder> {
        let path = dir.join(format!("{name}.mcap"));
        let tmp = dir.join(format!(".{name}.mcap.tmp"));
        let mut file = McapFile::create(&tmp)?;
        file.write(topic, 0, header)?;
        Ok(Recorder {
            file: Some(file),
            tmp,
            path,
            settings: settings.clone(),
            decision_images,
            trail: Vec::new(),
            step: 0,
            body: None,
            time_ns: None,
            error: None,
        })
    }

    /// Write `body` with every observation.
    pub fn set_body(&mut self, body: Body) {
        self.body = Some(body);
    }

    /// Log what follows at `ns` rather than at its step's simulated time.
    pub fn at_time(&mut self, ns: u64) {
        self.time_ns = Some(ns);
    }

    /// Where the finished recording will be.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn ns(&self, step: u32) -> u64 {
        self.time_ns
            .unwrap_or(u64::from(step) * self.settings.step_ms * 1_000_000)
    }

    /// Run `f` on the file unless an earlier write failed (the first error
    /// is kept for `finish`).
    fn with_file(&mut self, f: impl FnOnce(&mut McapFile, &Recorder) -> Result<()>) {
        if self.error.is_some() {
            return;
        }
        let Some(mut file) = self.file.take() else { return };
        if let Err(e) = f(&mut file, self) {
            self.error = Some(e);
        }
        self.file = Some(file);
    }

    /// A decision, its reply and how the call went.
    pub fn decision(&mut self, decision: &Decision, reply: &Reply, outcome: &CallOutcome) {
        let ns = self.ns(decision.step);
        let options = self.decision_images;
        self.with_file(|file, _| {
            let mut topics = Vec::new();
            for (k, img) in decision.images.iter().enumerate() {
                let topic = format!("/decision/image_{}", k + 1);
                let bytes = crate::codec::encode(img, &options)?;
                file.write(
                    &topic,
                    ns,
                    &foxglove::compressed_image(
                        ns,
                        &format!("decision_image_{}", k + 1),
                        options.encoding.foxglove_format(),
                        &bytes,
                    ),
                )?;
                topics.push(topic);
            }
            file.write(
                "/pigeon/decision",
                ns,
                &decision_message(ns, decision, reply, outcome, &topics),
            )?;
            file.write("/scene", ns, &candidates_update(ns, decision))
        });
    }

    /// What the agent is about to act on at `step`.
    pub fn observation(&mut self, step: u32, obs: &Observation) {
        self.step = step;
        let ns = self.ns(step);
        let p = obs.pose.position;
        self.trail.push([f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]);
        self.with_file(|file, me| {
            let q = foxglove::yaw_pitch_quaternion(f64::from(obs.pose.yaw), f64::from(obs.pose.pitch));
            let at = me.trail[me.trail.len() - 1];
            file.write("/tf", ns, &foxglove::frame_transform(ns, "world", "camera", at, q))?;
            let camera = step.is_multiple_of(me.settings.camera_every);
            // the colour image at its own resolution (drawn now, once, if the
            // simulator only promised it), depth at the depth sensor's
            let colour = obs.rgb.intrinsics();
            let pixels = match camera || me.settings.observations {
                true => obs.rgb.pixels(&obs.pose),
                false => Vec::new(),
            };
            if me.settings.observations {
                file.write(
                    "/pigeon/observation",
                    ns,
                    &observation::message(ns, step, obs, &pixels, me.body)?,
                )?;
            }
            if camera {
                let rgb = jpeg(&pixels, colour.width, colour.height, me.settings.jpeg_quality)?;
                file.write(
                    "/camera/rgb",
                    ns,
                    &foxglove::compressed_image(ns, "camera", "jpeg", &rgb),
                )?;
                if me.settings.depth {
                    let k = obs.intrinsics;
                    let colours = depth_colours(obs.depth, k.depth_min, k.depth_max);
                    let depth = jpeg(&colours, k.width, k.height, me.settings.jpeg_quality)?;
                    file.write(
                        "/camera/depth",
                        ns,
                        &foxglove::compressed_image(ns, "camera", "jpeg", &depth),
                    )?;
                }
            }
            Ok(())
        });
    }

    /// The agent after `step`, which produced `command`.
    pub fn after_step(&mut self, agent: &Agent, step: u32, command: Command, decided: bool) {
        let ns = self.ns(step);
        let last = command == Command::Stop;
        self.with_file(|file, me| {
            let pose = me.trail.last().copied().unwrap_or([0.0; 3]);
            file.write(
                "/pigeon/step",
                ns,
                &json!({
                    "timestamp": foxglove::time(ns),
                    "step": step,
                    "command": command,
                    "decided": decided,
                    "position": pose,
                }),
            )?;
            if decided || last {
                let map = agent.map_picture(me.settings.map_size);
                file.write(
                    "/agent/map",
                    ns,
                    &foxglove::compressed_image(ns, "map", "png", &png(&map)?),
                )?;
            }
            if decided || last || step.is_multiple_of(TRAJECTORY_EVERY) {
                file.write("/scene", ns, &trajectory_update(ns, &me.trail))?;
            }
            Ok(())
        });
    }

    /// The result message, then the file's index; the file takes its name.
    pub fn finish(self, result: &EvalEpisode) -> Result<()> {
        let value = serde_json::to_value(result)?;
        self.finish_with(Some(("/pigeon/result", value)))
    }

    /// The trajectory, `last` (a topic and its message) if any, then the
    /// file's index; the file takes its name.
    pub fn finish_with(mut self, last: Option<(&str, Value)>) -> Result<()> {
        let ns = self.ns(self.step);
        let trail_update = trajectory_update(ns, &self.trail);
        self.with_file(|file, _| {
            file.write("/scene", ns, &trail_update)?;
            match last {
                Some((topic, value)) => file.write(topic, ns, &value),
                None => Ok(()),
            }
        });
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if let Some(file) = self.file.take() {
            file.finish()?;
        }
        std::fs::rename(&self.tmp, &self.path)
            .map_err(|e| anyhow::anyhow!("renaming {} to {}: {e}", self.tmp.display(), self.path.display()))
    }
}

impl Drop for Recorder {
    /// An episode that did not finish leaves no recording.
    fn drop(&mut self) {
        if self.file.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The observer half of a recording: frames, poses, steps and maps.
pub struct RecordingObserver<'a> {
    recorder: &'a RefCell<Recorder>,
}

impl<'a> RecordingObserver<'a> {
    pub fn new(recorder: &'a RefCell<Recorder>) -> Self {
        RecordingObserver { recorder }
    }
}

impl Observer for RecordingObserver<'_> {
    fn observation(&mut self, step: u32, observation: &Observation) {
        self.recorder.borrow_mut().observation(step, observation);
    }
    fn after_step(&mut self, agent: &Agent, step: u32, command: Command, decided: bool) {
        self.recorder.borrow_mut().after_step(agent, step, command, decided);
    }
}

/// An episode id as a file name: anything but letters, digits, `-`, `_`
/// and `.` becomes `_`.
pub fn file_name(episode_id: &str) -> String {
    episode_id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The reward engine's reading of a reply, as a word: the number, or
/// `yes`, `no`, `unconfirmed`, `outdoor`, or a stair's way (`up`, `down`,
/// `none`).
pub fn answer_word(read: Option<ReadAnswer>) -> Option<String> {
    read.map(|a| match a {
        ReadAnswer::Number(n) => n.to_string(),
        ReadAnswer::Yes => "yes".into(),
        ReadAnswer::No => "no".into(),
        ReadAnswer::Unconfirmed => "unconfirmed".into(),
        ReadAnswer::Outdoor => "outdoor".into(),
        ReadAnswer::Stair(way) => way.as_str().into(),
    })
}

fn decision_message(ns: u64, d: &Decision, reply: &Reply, outcome: &CallOutcome, topics: &[String]) -> Value {
    json!({
        "timestamp": foxglove::time(ns),
        "step": d.step,
        "task": d.task.as_str(),
        "goal": d.goal.name(),
        "prompt": d.prompt,
        "image_topics": topics,
        "candidates": d.candidates,
        "reply": reply.text,
        "answer": answer_word(outcome.read),
        "choice": reply.choice,
        "unreadable": reply.unreadable,
        "latency_ms": outcome.latency.map(|l| l.as_secs_f64() * 1e3),
        "attempts": outcome.attempts,
        "completion_tokens": outcome.completion_tokens,
        "error": outcome.error,
    })
}

fn kind_colour(kind: PoiKind) -> Value {
    match kind {
        PoiKind::Frontier => foxglove::color(0.95, 0.8, 0.1, 0.9),
        PoiKind::SuspectObject => foxglove::color(1.0, 0.5, 0.1, 0.9),
        PoiKind::Stair => foxglove::color(0.63, 0.35, 0.82, 0.9),
        PoiKind::FloorSummary => foxglove::color(0.2, 0.8, 0.9, 0.9),
    }
}

/// The decision's candidates as spheres with their marker numbers.
fn candidates_update(ns: u64, d: &Decision) -> Value {
    let white = || foxglove::color(1.0, 1.0, 1.0, 1.0);
    let mut spheres = Vec::new();
    let mut texts = Vec::new();
    for c in &d.candidates {
        let at = [f64::from(c.point[0]), f64::from(c.point[1]), f64::from(c.floor_z) + 0.1];
        spheres.push(foxglove::sphere(at, 0.3, kind_colour(c.kind)));
        let label = [at[0], at[1], at[2] + 0.4];
        texts.push(foxglove::text(label, &c.marker.to_string(), 24.0, white()));
    }
    let title = [
        f64::from(d.agent_point[0]),
        f64::from(d.agent_point[1]),
        f64::from(d.floor_z) + 2.0,
    ];
    texts.push(foxglove::text(
        title,
        &format!("step {}: {}", d.step, d.task.as_str()),
        16.0,
        white(),
    ));
    foxglove::scene_update(vec![foxglove::entity(
        ns,
        "world",
        "candidates",
        spheres,
        vec![],
        texts,
    )])
}

fn trajectory_update(ns: u64, trail: &[[f64; 3]]) -> Value {
    let line = foxglove::line_strip(trail, 0.05, foxglove::color(0.12, 0.35, 0.95, 1.0));
    foxglove::scene_update(vec![foxglove::entity(
        ns,
        "world",
        "trajectory",
        vec![],
        vec![line],
        vec![],
    )])
}

fn jpeg(rgb: &[u8], w: u32, h: u32, quality: u8) -> Result<Vec<u8>> {
    let img = RgbImage::from_raw(w, h, rgb.to_vec()).context("an image of the wrong size")?;
    Ok(crate::codec::jpeg(&img, quality)?)
}

fn png(img: &RgbImage) -> Result<Vec<u8>> {
    Ok(crate::codec::png(img)?)
}

/// Depth as colours: near dark blue through cyan and yellow to far red;
/// no reading black.
fn depth_colours(depth: &[f32], min: f32, max: f32) -> Vec<u8> {
    const STOPS: [[f32; 3]; 5] = [
        [20.0, 20.0, 120.0],
        [30.0, 110.0, 230.0],
        [40.0, 210.0, 210.0],
        [240.0, 220.0, 40.0],
        [220.0, 40.0, 30.0],
    ];
    let mut out = Vec::with_capacity(depth.len() * 3);
    let span = (max - min).max(1e-3);
    for &d in depth {
        if !(d.is_finite() && d >= min && d <= max) {
            out.extend_from_slice(&[0, 0, 0]);
            continue;
        }
        let t = ((d - min) / span).clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
        let k = (t as usize).min(STOPS.len() - 2);
        let f = t - k as f32;
        for (a, b) in STOPS[k].iter().zip(&STOPS[k + 1]) {
            out.push((a + (b - a) * f) as u8);
        }
    }
    out
}
