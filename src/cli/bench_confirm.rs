//! `pigeon bench confirm`: what the confirmation loop does with the
//! simulated detector's distortions, over oracle-driven episodes in
//! procedural houses.
//!
//! Each episode runs the whole agent with the oracle policy (the collector's
//! labels: the pixel-count rule on the views shown). Every `object_confirm`
//! question is labelled as a corpus row would be (present, absent or
//! ambiguous). After each step the agent's fused objects are compared with
//! ground truth: a fused object whose plan centre lies in a goal instance's
//! box (grown by [`MATCH_MARGIN`]) is a real goal, any other one holding the
//! goal label a look-alike or a false positive. The figures are the ones
//! docs/detector.md calibrates against: the share of confirmation rows that
//! are present, and, of the episodes in which the agent saw a real goal
//! only below tau_target, those in which it confirmed it before the end.

use std::collections::{BTreeMap, HashSet};
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;

use crate::agent::objects::ObjectState;
use crate::agent::{Agent, AgentConfig, Command, Confirm, Decision, Label, Reply, Task, prompts::Prompts};
use crate::policy::{OraclePolicy, rules};
use crate::rollout::{Observer, run_episode};
use crate::scene::procedural::{ProceduralConfig, try_generate};
use crate::scene::{Category, Scene};
use crate::sim::render::SceneMesh;
use crate::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use crate::sim::{Env, EnvConfig, Judge};
use crate::truth::{GroundTruth, TruthConfig};

/// A fused centre this far (metres, plan) outside a goal instance's box
/// still matches it: fused centres sit on the visible surface.
pub const MATCH_MARGIN: f32 = 0.3;

/// Arguments of `pigeon bench confirm`.
#[derive(Debug, Args)]
pub struct ConfirmBenchArgs {
    /// First procedural house seed.
    #[arg(long, default_value_t = 300)]
    pub house_seed: u64,
    /// Procedural houses to run episodes in.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..))]
    pub houses: u64,
    /// Episodes sampled per house.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Seed of the episode sampler and the oracle.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Env config TOML (its `[detector]` section sets the detector model);
    /// default: the built-in settings.
    #[arg(long)]
    pub env: Option<std::path::PathBuf>,
    /// Agent config TOML (confirmation budgets, coefficients, passive
    /// confirmation on or off); default: the built-in settings.
    #[arg(long)]
    pub agent: Option<std::path::PathBuf>,
}

/// What one episode showed about its real goals and look-alikes.
#[derive(Debug, Default, Clone)]
struct GoalSighting {
    /// Fused objects that are real goals and had, at some step, a goal-label
    /// detector confidence in [tau_sus, tau_target).
    below: HashSet<u32>,
    /// One of them is confirmed by the policy (at the latest step).
    confirmed_below: bool,
    /// A fused object that is not a real goal reached tau_target as the goal.
    lookalike_above: bool,
}

/// Labels confirmation questions and follows the fused objects.
struct Watch<'a> {
    judge: Judge,
    scene: &'a Scene,
    goal: Category,
    config: &'a AgentConfig,
    rows: BTreeMap<&'static str, u64>,
    sighting: GoalSighting,
}

impl Watch<'_> {
    /// Does the plan point lie in (or near) a goal instance's box on a floor
    /// whose height matches?
    fn is_real_goal(&self, center: [f32; 3]) -> bool {
        self.scene.objects().any(|(_, o)| {
            if o.category != self.goal {
                return false;
            }
            let (dx, dy) = (center[0] - o.center[0], center[1] - o.center[1]);
            let (s, c) = (-o.yaw).sin_cos();
            let (lx, ly) = (dx * c - dy * s, dx * s + dy * c);
            let dz = (center[2] - o.center[2]).abs();
            lx.abs() <= o.size[0] / 2.0 + MATCH_MARGIN
                && ly.abs() <= o.size[1] / 2.0 + MATCH_MARGIN
                && dz <= o.size[2] / 2.0 + 1.0
        })
    }
}

impl Observer for Watch<'_> {
    fn decision(&mut self, decision: &Decision, _reply: &Reply) {
        if decision.task != Task::ObjectConfirm {
            return;
        }
        let (count, pixels) = rules::goal_pixel_count(&self.judge, decision);
        let row = match rules::confirmation(count, pixels) {
            Confirm::True => "present",
            Confirm::False => "absent",
            _ => "ambiguous",
        };
        *self.rows.entry(row).or_insert(0) += 1;
    }

    fn after_step(&mut self, agent: &Agent, _step: u32, _command: Command, _decided: bool) {
        let goal = Label::Object(self.goal);
        let (sus, target) = (self.config.tau_sus, self.config.tau_target);
        let mut confirmed = false;
        for o in agent.objects().objects() {
            let Some(score) = o.labels().iter().find(|s| s.label == goal) else {
                continue;
            };
            if self.is_real_goal(o.center()) {
                if score.detector >= sus && score.detector < target {
                    self.sighting.below.insert(o.id());
                }
                confirmed |= self.sighting.below.contains(&o.id()) && o.state() == ObjectState::Confirmed;
            } else if score.detector >= target {
                self.sighting.lookalike_above = true;
            }
        }
        self.sighting.confirmed_below = confirmed;
    }
}

pub fn run(args: &ConfirmBenchArgs) -> Result<()> {
    let agent_config = match &args.agent {
        Some(p) => AgentConfig::from_toml_file(p)?,
        None => AgentConfig::default(),
    };
    let prompts = Prompts::for_config(&agent_config)?;
    let env_config = match &args.env {
        Some(p) => EnvConfig::from_toml_file(p)?,
        None => EnvConfig::default(),
    };
    let sampler_config = SamplerConfig {
        min_distance: 1.5,
        ..SamplerConfig::default()
    };
    let started = Instant::now();
    let mut rows: BTreeMap<&'static str, u64> = BTreeMap::new();
    let (mut episodes, mut successes, mut seen_below, mut confirmed_below, mut lookalike_above) =
        (0u64, 0u64, 0u64, 0u64, 0u64);
    let (mut passive, mut active) = (0u64, 0u64);
    for house in args.house_seed..args.house_seed + args.houses {
        let Ok(scene) = try_generate(house, &ProceduralConfig::default()) else {
            continue;
        };
        let scene = Arc::new(scene);
        let truth = Arc::new(GroundTruth::build(&scene, &TruthConfig::default())?);
        let mesh = Arc::new(SceneMesh::build(&scene));
        let mut env = Env::new(scene.clone(), truth.clone(), mesh, &env_config)?;
        let mut balance = CategoryBalance::new(&sampler_config.categories, args.seed ^ house);
        let sampler = SceneSampler {
            scene: &scene,
            scene_path: None,
            world: &*truth,
            motion: env.motion(),
        };
        let sampled = sampler
            .sample(
                args.episodes as usize,
                &sampler_config,
                args.seed ^ house,
                &mut balance,
                || {},
            )
            .episodes;
        for ep in &sampled {
            let mut policy = OraclePolicy::new(env.judge(), args.seed ^ ep.seed);
            let mut watch = Watch {
                judge: env.judge(),
                scene: &scene,
                goal: ep.goal_category,
                config: &agent_config,
                rows: BTreeMap::new(),
                sighting: GoalSighting::default(),
            };
            let record = run_episode(&mut env, ep, &agent_config, &prompts, &mut policy, &mut watch)?;
            episodes += 1;
            successes += u64::from(record.metrics.success);
            passive += u64::from(record.passive_confirmations);
            active += u64::from(record.active_confirmations);
            for (k, n) in watch.rows {
                *rows.entry(k).or_insert(0) += n;
            }
            let s = watch.sighting;
            seen_below += u64::from(!s.below.is_empty());
            confirmed_below += u64::from(s.confirmed_below);
            lookalike_above += u64::from(s.lookalike_above);
        }
    }
    if episodes == 0 {
        bail!("no episode could be sampled in the {} houses", args.houses);
    }
    let pct = |a: u64, b: u64| 100.0 * a as f64 / b.max(1) as f64;
    println!(
        "{episodes} oracle episodes in {} houses from seed {} ({:.0} s): SR {:.3}",
        args.houses,
        args.house_seed,
        started.elapsed().as_secs_f64(),
        successes as f64 / episodes as f64
    );
    let (present, absent, ambiguous) = (
        rows.get("present").copied().unwrap_or(0),
        rows.get("absent").copied().unwrap_or(0),
        rows.get("ambiguous").copied().unwrap_or(0),
    );
    let labelled = present + absent;
    println!(
        "object_confirm questions: {} ({passive} passive, {active} active); rows present {present} / absent {absent} \
         ({:.1} % present), ambiguous (dropped) {ambiguous}",
        labelled + ambiguous,
        pct(present, labelled)
    );
    println!(
        "episodes with a real goal seen only in [tau_sus, tau_target): {seen_below}; confirmed before the end: \
         {confirmed_below} ({:.1} %)",
        pct(confirmed_below, seen_below)
    );
    println!(
        "episodes in which something not the goal reached tau_target as the goal: {lookalike_above} ({:.1} %)",
        pct(lookalike_above, episodes)
    );
    Ok(())
}
