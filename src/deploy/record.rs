//! Every session recorded as MCAP, with the channels of `pigeon eval
//! --record` (camera frames, each step's command and lossless observation,
//! decisions with their images, the agent's map, poses, PoIs), so a run on
//! a robot can be replayed with `pigeon replay` and looked at in Foxglove.
//! Log times are the time since the session opened.

use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use super::wire::OpenSession;
use crate::agent::{Agent, Body, Command, Decision, Observation, Reply};
use crate::eval::RecordSettings;
use crate::eval::recording::Recorder;
use crate::policy::vlm::CallOutcome;

/// One session's recording as it is written.
pub struct SessionRecorder {
    inner: Recorder,
    opened: Instant,
}

impl SessionRecorder {
    /// Start `DIR/SESSION.mcap`; the session's opening is its first message.
    pub fn create(
        dir: &Path,
        session: &str,
        policy: &str,
        open: &OpenSession,
        body: Body,
        settings: &RecordSettings,
        decision_images: crate::codec::ImageOptions,
    ) -> Result<SessionRecorder> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let header = json!({
            "session": session,
            "goal": open.goal,
            "policy": policy,
            "label": open.label,
            "request": open,
        });
        let name = crate::eval::recording::file_name(session);
        let mut inner = Recorder::create_named(dir, &name, "/pigeon/session", &header, settings, decision_images)?;
        inner.set_body(body);
        Ok(SessionRecorder {
            inner,
            opened: Instant::now(),
        })
    }

    pub fn path(&self) -> &Path {
        self.inner.path()
    }

    fn now(&mut self) {
        let ns = u64::try_from(self.opened.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.inner.at_time(ns);
    }

    pub fn observation(&mut self, step: u32, obs: &Observation) {
        self.now();
        self.inner.observation(step, obs);
    }

    pub fn after_step(&mut self, agent: &Agent, step: u32, command: Command, decided: bool) {
        self.now();
        self.inner.after_step(agent, step, command, decided);
    }

    /// A decision and its reply (`outcome`: how the VLM call went, none for
    /// the `random` policy).
    pub fn decision(&mut self, decision: &Decision, reply: &Reply, outcome: Option<&CallOutcome>) {
        self.now();
        let none = CallOutcome {
            attempts: 0,
            latency: None,
            completion_tokens: None,
            entropy: None,
            read: None,
            error: None,
            unreachable: false,
        };
        self.inner.decision(decision, reply, outcome.unwrap_or(&none));
    }

    /// The trajectory and the file's index; the file takes its name.
    pub fn finish(mut self) -> Result<()> {
        self.now();
        self.inner.finish_with(None)
    }
}
