//! One robot's session: the agent on a thread of its own, so that a decision
//! the VLM takes seconds to answer never holds up the robot's control loop.
//!
//! `Agent::act` is synchronous and calls its policy inside. The session's
//! thread runs it; the step handler hands an observation over and waits for
//! the first thing the thread says: the command (a step without a decision,
//! milliseconds), or that a decision has begun. Then the step answers
//! "wait" (no motion). Observations posted while the decision is pending are
//! dropped (the robot stands still, so they add nothing); the first step
//! after the answer gets the command the agent computed from the observation
//! that raised the decision. With a deterministic policy the commands are
//! thus a function of the observations taken in, whatever the timing:
//! `pigeon deploy check` re-posts an observation until its command comes.

use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use tokio::sync::oneshot;

use super::decode::{Cameras, Frame, decode_step};
use super::detector::DetectorClient;
use super::record::SessionRecorder;
use super::wire::{CommandOut, DecisionOut, PendingOut, StepRequest, Waypoint};
use crate::agent::{Agent, AgentView, Candidate, Colour, Command, Decision, Observation, Policy, Reply};
use crate::policy::RandomPolicy;
use crate::policy::vlm::{CallOutcome, VlmPolicy};
use crate::server::{ApiError, ErrorCode};

/// Who answers this session's decisions.
pub enum SessionPolicy {
    Vlm(VlmPolicy),
    Random(Box<RandomPolicy>),
}

impl SessionPolicy {
    pub fn name(&self) -> &'static str {
        match self {
            SessionPolicy::Vlm(_) => "vlm",
            SessionPolicy::Random(_) => "random",
        }
    }

    fn decide(&mut self, decision: &Decision) -> (Reply, Option<CallOutcome>) {
        match self {
            SessionPolicy::Vlm(p) => {
                let (reply, outcome) = p.decide_traced(decision);
                (reply, Some(outcome))
            }
            SessionPolicy::Random(p) => (p.decide(decision), None),
        }
    }
}

/// A decision the thread is waiting on.
#[derive(Debug, Clone)]
struct Pending {
    task: &'static str,
    step: u32,
    candidates: Vec<Candidate>,
    since: Instant,
}

impl Pending {
    fn out(&self) -> PendingOut {
        PendingOut {
            task: self.task,
            step: self.step,
            candidates: self.candidates.clone(),
            waiting_ms: self.since.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// A command the agent computed, with what came with it.
#[derive(Debug, Clone)]
pub struct Finished {
    pub command: CommandOut,
    pub decisions: Vec<DecisionOut>,
    pub view: AgentView,
    /// Milliseconds: decoding and checking the observation (with the
    /// detector service's call, if any), and the agent's step.
    pub decode_ms: f64,
    pub act_ms: f64,
}

/// What the thread tells the step handler first.
enum Event {
    Done(Result<Finished, ApiError>),
    /// A decision began; the command will be in `Shared::ready`.
    Pending,
}

struct Job {
    step: StepRequest,
    reply: oneshot::Sender<Event>,
}

/// What the handlers and the thread share.
struct Shared {
    /// The thread holds an observation.
    busy: bool,
    pending: Option<Pending>,
    /// A command finished after its step had answered "wait".
    ready: Option<Finished>,
    stopped: bool,
    /// The agent panicked: the session is broken (never expected).
    failed: Option<String>,
    view: AgentView,
    posted: u64,
    used: u64,
    decisions: u32,
    last_command: Option<Command>,
    last_timestamp: Option<f64>,
    last_seen: Instant,
}

/// What a step gets back.
pub enum StepOutcome {
    /// The command, fresh (`used`: from this step's observation) or the one
    /// a finished decision left.
    Command { finished: Finished, used: bool },
    /// `used`: this step's observation raised the decision (it was taken in).
    Wait {
        pending: Option<PendingOut>,
        view: AgentView,
        used: bool,
    },
}

/// A session as the server keeps it.
pub struct Session {
    pub id: String,
    pub goal: String,
    pub label: Option<String>,
    pub policy: &'static str,
    pub recording: Option<String>,
    shared: Arc<Mutex<Shared>>,
    jobs: Mutex<Option<mpsc::Sender<Job>>>,
    thread: Mutex<Option<std::thread::JoinHandle<()>>>,
}

/// What the session's thread owns.
pub struct Worker {
    pub agent: Agent,
    pub policy: SessionPolicy,
    pub cameras: Cameras,
    pub detector: Option<Arc<DetectorClient>>,
    pub recorder: Option<SessionRecorder>,
}

fn state_error(message: impl Into<String>) -> ApiError {
    ApiError::new(
        axum::http::StatusCode::INTERNAL_SERVER_ERROR,
        ErrorCode::Internal,
        message,
    )
}

impl Session {
    /// Start the session's thread.
    pub fn start(
        id: String,
        goal: String,
        label: Option<String>,
        recording: Option<String>,
        worker: Worker,
    ) -> std::io::Result<Session> {
        let policy = worker.policy.name();
        let shared = Arc::new(Mutex::new(Shared {
            busy: false,
            pending: None,
            ready: None,
            stopped: false,
            failed: None,
            view: worker.agent.view(),
            posted: 0,
            used: 0,
            decisions: 0,
            last_command: None,
            last_timestamp: None,
            last_seen: Instant::now(),
        }));
        let (tx, rx) = mpsc::channel();
        let thread_shared = shared.clone();
        let thread = std::thread::Builder::new()
            .name(format!("pigeon-{id}"))
            .spawn(move || run(worker, &thread_shared, &rx))?;
        Ok(Session {
            id,
            goal,
            label,
            policy,
            recording,
            shared,
            jobs: Mutex::new(Some(tx)),
            thread: Mutex::new(Some(thread)),
        })
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Shared> {
        self.shared.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Post one observation; answers as soon as the thread has a command or
    /// has begun a decision.
    pub async fn step(&self, step: StepRequest) -> Result<StepOutcome, ApiError> {
        let rx = {
            let mut s = self.lock();
            s.posted += 1;
            s.last_seen = Instant::now();
            if let Some(why) = &s.failed {
                return Err(state_error(format!("session {} is broken: {why}", self.id)));
            }
            if let Some(last) = s.last_timestamp
                && step.timestamp < last
            {
                return Err(ApiError::bad_request(
                    ErrorCode::InvalidField,
                    format!(
                        "timestamp {} is before the previous step's {last}: timestamps never decrease within a session",
                        step.timestamp
                    ),
                )
                .at_field("timestamp"));
            }
            if s.stopped && s.ready.is_none() {
                return Err(ApiError::new(
                    axum::http::StatusCode::CONFLICT,
                    ErrorCode::SessionEnded,
                    format!(
                        "session {} has stopped (the agent said STOP); open a new session for another episode",
                        self.id
                    ),
                ));
            }
            if step.timestamp.is_finite() {
                s.last_timestamp = Some(step.timestamp);
            }
            if s.busy {
                return Ok(StepOutcome::Wait {
                    pending: s.pending.as_ref().map(Pending::out),
                    view: s.view.clone(),
                    used: false,
                });
            }
            if let Some(finished) = s.ready.take() {
                return Ok(StepOutcome::Command { finished, used: false });
            }
            let (reply, rx) = oneshot::channel();
            let jobs = self.jobs.lock().unwrap_or_else(|p| p.into_inner());
            let Some(jobs) = jobs.as_ref() else {
                return Err(state_error(format!("session {} is closing", self.id)));
            };
            if jobs.send(Job { step, reply }).is_err() {
                return Err(state_error(format!("session {}'s agent thread has ended", self.id)));
            }
            s.busy = true;
            rx
        };
        match rx.await {
            Ok(Event::Done(Ok(finished))) => Ok(StepOutcome::Command { finished, used: true }),
            Ok(Event::Done(Err(e))) => Err(e),
            Ok(Event::Pending) => {
                let s = self.lock();
                Ok(StepOutcome::Wait {
                    pending: s.pending.as_ref().map(Pending::out),
                    view: s.view.clone(),
                    used: true,
                })
            }
            Err(_) => Err(state_error(format!(
                "session {}'s agent thread ended during the step",
                self.id
            ))),
        }
    }

    /// The session's state for `GET`.
    pub fn state(&self) -> super::wire::SessionState {
        let s = self.lock();
        super::wire::SessionState {
            session: self.id.clone(),
            goal: self.goal.clone(),
            label: self.label.clone(),
            policy: self.policy,
            observations_posted: s.posted,
            observations_used: s.used,
            stopped: s.stopped,
            pending: s.pending.as_ref().map(Pending::out),
            last_command: s.last_command,
            decisions: s.decisions,
            agent: s.view.clone(),
            idle_secs: s.last_seen.elapsed().as_secs_f64(),
        }
    }

    /// Seconds since the last step (or the opening).
    pub fn idle_secs(&self) -> f64 {
        self.lock().last_seen.elapsed().as_secs_f64()
    }

    /// End the session: the thread finishes what it holds (a pending
    /// decision included), closes the recording and exits. Blocking: call
    /// off the async workers.
    pub fn close(&self) -> super::wire::SessionClosed {
        self.jobs.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(t) = self.thread.lock().unwrap_or_else(|p| p.into_inner()).take() {
            let _ = t.join();
        }
        let s = self.lock();
        super::wire::SessionClosed {
            session: self.id.clone(),
            observations_used: s.used,
            decisions: s.decisions,
            recording: self.recording.clone(),
        }
    }
}

/// Tells the step handler when a decision begins, and collects the
/// decisions answered for the response (and the recording).
struct Announcing<'a> {
    policy: &'a mut SessionPolicy,
    shared: &'a Mutex<Shared>,
    first: &'a mut Option<oneshot::Sender<Event>>,
    decisions: &'a mut Vec<DecisionOut>,
    recorder: Option<&'a mut SessionRecorder>,
}

impl Policy for Announcing<'_> {
    fn decide(&mut self, decision: &Decision) -> Reply {
        let lock = || self.shared.lock().unwrap_or_else(|p| p.into_inner());
        lock().pending = Some(Pending {
            task: decision.task.as_str(),
            step: decision.step,
            candidates: decision.candidates.clone(),
            since: Instant::now(),
        });
        if let Some(tx) = self.first.take() {
            let _ = tx.send(Event::Pending);
        }
        let (reply, outcome) = self.policy.decide(decision);
        {
            let mut s = self.shared.lock().unwrap_or_else(|p| p.into_inner());
            s.pending = None;
            s.decisions += 1;
        }
        if let Some(r) = self.recorder.as_deref_mut() {
            r.decision(decision, &reply, outcome.as_ref());
        }
        self.decisions.push(DecisionOut {
            task: decision.task.as_str().to_string(),
            step: decision.step,
            candidates: decision.candidates.clone(),
            prompt: decision.prompt.clone(),
            choice: reply.choice,
            reply: reply.text.clone(),
            unreadable: reply.unreadable,
            latency_ms: outcome.as_ref().and_then(|o| o.latency).map(|l| l.as_secs_f64() * 1e3),
            error: outcome.and_then(|o| o.error),
        });
        reply
    }
}

/// The session's thread: one observation at a time until the session closes.
fn run(mut w: Worker, shared: &Mutex<Shared>, jobs: &mpsc::Receiver<Job>) {
    while let Ok(job) = jobs.recv() {
        let started = Instant::now();
        let mut first = Some(job.reply);
        let result = match decode_step(&job.step, &w.cameras) {
            Err(e) => Err(e),
            Ok(frame) => match detections_of(&w, &frame) {
                Err(e) => Err(e),
                Ok(detections) => act(&mut w, shared, &frame, &detections, &mut first, started),
            },
        };
        let mut s = shared.lock().unwrap_or_else(|p| p.into_inner());
        s.busy = false;
        let result = match result {
            Ok(Ok(finished)) => {
                s.view = finished.view.clone();
                s.used += 1;
                if let CommandOut::Stop { .. } = finished.command {
                    s.stopped = true;
                    s.last_command = Some(Command::Stop);
                } else if let CommandOut::Action { action, .. } = finished.command {
                    s.last_command = Some(action);
                }
                Ok(finished)
            }
            Ok(Err(why)) => {
                s.failed = Some(why.clone());
                Err(state_error(format!("the agent failed on this observation: {why}")))
            }
            Err(e) => Err(e),
        };
        match first.take() {
            Some(tx) => {
                let _ = tx.send(Event::Done(result));
            }
            None => s.ready = result.ok(),
        }
    }
    if let Some(r) = w.recorder.take()
        && let Err(e) = r.finish()
    {
        tracing::error!("closing a session's recording: {e:#}");
    }
}

/// The frame's detections: the robot's own, or the detector service's.
fn detections_of(w: &Worker, frame: &Frame) -> Result<Vec<crate::agent::Detection>, ApiError> {
    match (&frame.detections, &w.detector) {
        (Some(d), _) => Ok(d.clone()),
        (None, Some(client)) => client.detect(&frame.rgb, &w.cameras),
        (None, None) => Ok(Vec::new()),
    }
}

/// One `Agent::act`, a panic caught and reported as the session's end.
fn act(
    w: &mut Worker,
    shared: &Mutex<Shared>,
    frame: &Frame,
    detections: &[crate::agent::Detection],
    first: &mut Option<oneshot::Sender<Event>>,
    started: Instant,
) -> Result<Result<Finished, String>, ApiError> {
    let decode_ms = started.elapsed().as_secs_f64() * 1e3;
    let acting = Instant::now();
    let obs = Observation {
        rgb: Colour::Pixels {
            rgb: &frame.rgb,
            intrinsics: w.cameras.rgb,
        },
        depth: &frame.depth,
        pose: frame.pose,
        intrinsics: w.cameras.depth,
        detections,
    };
    let observation = w.agent.view().step;
    if let Some(r) = w.recorder.as_mut() {
        r.observation(observation, &obs);
    }
    let mut decisions = Vec::new();
    let mut announcing = Announcing {
        policy: &mut w.policy,
        shared,
        first,
        decisions: &mut decisions,
        recorder: w.recorder.as_mut(),
    };
    let agent = &mut w.agent;
    let command = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| agent.act(&obs, &mut announcing))) {
        Ok(c) => c,
        Err(panic) => {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            return Ok(Err(why));
        }
    };
    let view = w.agent.view();
    if let Some(r) = w.recorder.as_mut() {
        r.after_step(&w.agent, observation, command, !decisions.is_empty());
    }
    let command = match command {
        Command::Stop => CommandOut::Stop {
            end: view.end,
            observation,
        },
        action => CommandOut::Action {
            action,
            waypoint: view.waypoint.map(|[x, y]| Waypoint {
                x,
                y,
                floor_z: view.feet_z,
            }),
            observation,
        },
    };
    Ok(Ok(Finished {
        command,
        decisions,
        view,
        decode_ms,
        act_ms: acting.elapsed().as_secs_f64() * 1e3,
    }))
}
