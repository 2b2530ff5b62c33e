//! One episode, start to end: the simulator's [`Env`] gives observations,
//! the [`Agent`] turns them into commands, asking a [`Policy`] at each
//! decision. `pigeon agent run`, the collector and checkpoint validation all
//! drive episodes through [`run_episode`], so the agent they measure is one
//! and the same.
//!
//! This module stands between the agent and the world: it may hold ground
//! truth (through the `Env`), the agent it drives may not.

mod failure;
mod record;
mod scenes;

use anyhow::{Context, Result};

use crate::agent::{Agent, AgentConfig, Command, Decision, Observation, Policy, Reply, prompts::Prompts};
use crate::sim::Env;
use crate::sim::episode::Episode;

pub use failure::{EpisodeTrace, FailureCause, FailureFacts, failure_table};
pub use record::{EpisodeRecord, EpisodeSummary, GroupSummary, RunTiming, SummaryFile};
pub use scenes::{LoadedScene, episode_scene, load_scenes, seeded};

/// What a run may watch as it happens: every decision with its reply, and
/// the agent after each step (for pictures).
pub trait Observer {
    /// A decision the policy just answered.
    fn decision(&mut self, _decision: &Decision, _reply: &Reply) {}
    /// What the agent is about to act on at step `step` (0-based): called
    /// before each `Agent::act`, so a recording sees every frame.
    fn observation(&mut self, _step: u32, _observation: &Observation) {}
    /// The agent after the step `step` (0-based) that produced `command`.
    fn after_step(&mut self, _agent: &Agent, _step: u32, _command: Command, _decided: bool) {}
    /// Has the observer all it wants from this episode? [`run_for_decisions`]
    /// stops there; [`run_episode`] always runs to the end.
    fn finished(&self) -> bool {
        false
    }
}

/// Watches nothing.
pub struct NoObserver;
impl Observer for NoObserver {}

/// Passes each decision to the real policy and tells the observer.
struct Watched<'a> {
    policy: &'a mut dyn Policy,
    observer: &'a mut dyn Observer,
    decided: bool,
}

impl Policy for Watched<'_> {
    fn decide(&mut self, decision: &Decision) -> Reply {
        let reply = self.policy.decide(decision);
        self.observer.decision(decision, &reply);
        self.decided = true;
        reply
    }
}

/// How long to run an episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Until {
    /// STOP or the step limit: what success and SPL are measured on.
    End,
    /// Until the agent has settled on its target or the observer has what
    /// it wants (or the episode ended first). Once settled, the agent only
    /// walks to the object and stops: no decision comes unless the approach
    /// fails, which is rare (1 decision of 702 in 215 collection episodes).
    /// For the collector, which keeps only the decisions, those steps were
    /// a tenth of the work for nothing.
    Committed,
}

/// Run one episode to its end (STOP or the step limit).
pub fn run_episode(
    env: &mut Env,
    episode: &Episode,
    config: &AgentConfig,
    prompts: &Prompts,
    policy: &mut dyn Policy,
    observer: &mut dyn Observer,
) -> Result<EpisodeRecord> {
    let (agent, trace) = drive(env, episode, config, prompts, policy, observer, Until::End)?;
    Ok(EpisodeRecord::new(episode, env, &agent, trace))
}

/// Run one episode for its decisions: like [`run_episode`], but it stops as
/// soon as the agent has settled on its target or the observer is
/// [`Observer::finished`], so it gives no outcome to measure. The
/// collector's way of running episodes.
pub fn run_for_decisions(
    env: &mut Env,
    episode: &Episode,
    config: &AgentConfig,
    prompts: &Prompts,
    policy: &mut dyn Policy,
    observer: &mut dyn Observer,
) -> Result<()> {
    drive(env, episode, config, prompts, policy, observer, Until::Committed).map(|_| ())
}

fn drive(
    env: &mut Env,
    episode: &Episode,
    config: &AgentConfig,
    prompts: &Prompts,
    policy: &mut dyn Policy,
    observer: &mut dyn Observer,
    until: Until,
) -> Result<(Agent, EpisodeTrace)> {
    let mut agent = Agent::new(config.clone(), env.body(), episode.goal_category, prompts.clone());
    let mut watched = Watched {
        policy,
        observer,
        decided: false,
    };
    let mut command = {
        let obs = env
            .reset(episode)
            .with_context(|| format!("episode {}", episode.episode_id))?;
        watched.observer.observation(0, &obs);
        agent.act(&obs, &mut watched)
    };
    let mut step = 0u32;
    let mut trace = EpisodeTrace::default();
    loop {
        trace.after_step(env, &agent);
        let decided = std::mem::take(&mut watched.decided);
        watched.observer.after_step(&agent, step, command, decided);
        if until == Until::Committed && (agent.has_target() || watched.observer.finished()) {
            break;
        }
        step += 1;
        env.step(command)
            .with_context(|| format!("episode {} step {step}", episode.episode_id))?;
        let p = env.pose();
        tracing::debug!(
            step,
            ?command,
            x = p.x,
            y = p.y,
            z = p.z,
            floor = p.floor,
            collided = env.collided(),
            "env step"
        );
        if env.ended().is_some() {
            break;
        }
        let obs = env.observation();
        watched.observer.observation(step, &obs);
        command = agent.act(&obs, &mut watched);
    }
    trace.after_step(env, &agent);
    Ok((agent, trace))
}
