//! One scene job's work: load the scene with its ground truth, sample its
//! episodes, and run each episode with the collection policy, turning every
//! decision into an encoded sample (or the reason it is left out).
//!
//! Everything here is pure in the job and the recipe, so jobs and episodes
//! can run on any thread in any order; the driver puts their outcomes back
//! in order.

use std::collections::HashMap;
use std::sync::Arc;

use anyhow::{Context, Result};

use super::job::Keeper;
use super::label::{DropReason, LabelRules, label};
use super::plan::SceneJob;
use crate::agent::prompts::Prompts;
use crate::agent::{AgentConfig, Decision, Reply, Task};
use crate::dataset::{EncodedSample, ImageOptions, RecentImages, Recipe, Sample, Split, sample_id};
use crate::policy::{PolicyKind, Verifier};
use crate::rollout::{Observer, run_for_decisions};
use crate::scene::Scene;
use crate::sim::episode::Episode;
use crate::sim::motion::MotionModel;
use crate::sim::render::SceneMesh;
use crate::sim::sampler::{CategoryBalance, SceneSampler};
use crate::sim::{Env, EnvConfig, Judge};
use crate::truth::{GroundTruth, TruthConfig};

/// What every episode of a run shares.
pub struct RunSettings {
    pub agent: AgentConfig,
    pub prompts: Prompts,
    pub env: EnvConfig,
    pub images: ImageOptions,
    pub rules: LabelRules,
    /// Tasks the recipe keeps (others are not even encoded).
    pub keep: Vec<Task>,
    pub policy: PolicyKind,
    pub seed: u64,
}

impl RunSettings {
    /// The settings a recipe asks for: its image size on the default
    /// camera, the default agent and the built-in prompts, the epsilon policy.
    pub fn from_recipe(recipe: &Recipe) -> RunSettings {
        let mut env = EnvConfig::default();
        env.camera.width = recipe.images.width;
        env.camera.height = recipe.images.height;
        RunSettings {
            agent: AgentConfig::default(),
            prompts: Prompts::builtin(),
            env,
            images: recipe.image_options(),
            rules: LabelRules {
                drop_ambiguous_confirmations: recipe.drop_ambiguous_confirmations,
                drop_uniform_selections: recipe.drop_uniform_selections,
            },
            keep: Task::ALL.into_iter().filter(|&t| recipe.keeps(t)).collect(),
            policy: PolicyKind::Epsilon,
            seed: recipe.seed,
        }
    }
}

/// A loaded scene job: the scene, what every episode in it shares, and its episodes.
pub struct LoadedJob {
    pub job: SceneJob,
    scene: Arc<Scene>,
    truth: Arc<GroundTruth>,
    mesh: Arc<SceneMesh>,
    pub episodes: Vec<Episode>,
}

impl LoadedJob {
    /// Load the job's scene and sample its episodes (seeded by the run seed
    /// and the scene, so a scene gets the same episodes in every piece).
    pub fn load(job: &SceneJob, recipe: &Recipe, settings: &RunSettings) -> Result<LoadedJob> {
        let scene = job.scene.load()?;
        let truth = GroundTruth::build(&scene, &TruthConfig::default())
            .with_context(|| format!("ground truth of {}", job.scene.key))?;
        let motion =
            MotionModel::new(&scene, settings.env.motion).with_context(|| format!("scene {}", job.scene.key))?;
        let sampler_config = &recipe.episodes.sampler;
        let mut balance = CategoryBalance::new(&sampler_config.categories, recipe.seed ^ job.index as u64);
        let sampler = SceneSampler {
            scene: &scene,
            scene_path: Some(job.scene.key.clone()),
            world: &truth,
            motion: &motion,
        };
        let episodes = sampler
            .sample(job.episodes as usize, sampler_config, recipe.seed, &mut balance, || {})
            .episodes;
        let mesh = SceneMesh::build(&scene);
        Ok(LoadedJob {
            job: job.clone(),
            scene: Arc::new(scene),
            truth: Arc::new(truth),
            mesh: Arc::new(mesh),
            episodes,
        })
    }

    /// Run episode `k` of the job; one outcome per decision, in the order
    /// asked. The episode stops once the agent has settled on its target
    /// (no decision comes after that) or once `keeper`, the job's keeper so
    /// far, would be full with its rows.
    pub fn run(&self, k: usize, settings: &RunSettings, keeper: &Keeper) -> Result<Vec<Outcome>> {
        let episode = &self.episodes[k];
        let mut env = Env::new(self.scene.clone(), self.truth.clone(), self.mesh.clone(), &settings.env)
            .with_context(|| format!("episode {}", episode.episode_id))?;
        let judge = env.judge();
        let mut policy = settings.policy.build(Box::new(judge.clone()), episode.seed, None)?;
        let mut labeller = Labeller {
            judge,
            settings,
            episode,
            split: self.job.split,
            scene_key: &self.job.scene.key,
            asked: HashMap::new(),
            outcomes: Vec::new(),
            keeper: keeper.clone(),
            recent: RecentImages::new(),
        };
        run_for_decisions(
            &mut env,
            episode,
            &settings.agent,
            &settings.prompts,
            policy.as_mut(),
            &mut labeller,
        )?;
        labeller.outcomes.into_iter().collect()
    }
}

/// What became of one decision.
#[derive(Debug)]
pub struct Outcome {
    pub task: Task,
    pub sample: Result<EncodedSample, DropReason>,
}

/// Labels and encodes each decision as the policy answers it.
struct Labeller<'a> {
    judge: Judge,
    settings: &'a RunSettings,
    episode: &'a Episode,
    split: Split,
    /// The recipe's name for the scene (`procedural:7`, a file), so a
    /// checker can load it again; stored in `meta.scene`.
    scene_key: &'a str,
    /// Decisions asked so far per (step, task), for unique sample ids.
    asked: HashMap<(u32, Task), u32>,
    outcomes: Vec<Result<Outcome>>,
    /// The job's keeper as it will be after this episode's rows so far.
    keeper: Keeper,
    /// The episode's last encoded images, for decisions showing them again.
    recent: RecentImages,
}

impl Observer for Labeller<'_> {
    fn decision(&mut self, decision: &Decision, reply: &Reply) {
        let seen = self.asked.entry((decision.step, decision.task)).or_insert(0);
        let repeat = *seen;
        *seen += 1;
        let outcome = self.outcome(decision, reply, repeat);
        if let Ok(Outcome { task, sample: Ok(_) }) = &outcome {
            // a capped task's row is left out and does not count
            let _ = self.keeper.take(*task);
        }
        self.outcomes.push(outcome);
    }

    fn finished(&self) -> bool {
        self.keeper.full()
    }
}

impl Labeller<'_> {
    fn outcome(&mut self, decision: &Decision, reply: &Reply, repeat: u32) -> Result<Outcome> {
        let task = decision.task;
        if !self.settings.keep.contains(&task) {
            return Ok(Outcome {
                task,
                sample: Err(DropReason::TaskNotKept),
            });
        }
        let mut labelled = match label(decision, reply, &self.judge as &dyn Verifier, self.settings.rules) {
            Ok(l) => l,
            Err(reason) => {
                return Ok(Outcome {
                    task,
                    sample: Err(reason),
                });
            }
        };
        if let serde_json::Value::Object(meta) = &mut labelled.meta {
            meta.insert("scene".into(), self.scene_key.into());
        }
        let episode_id = &self.episode.episode_id;
        let sample = Sample {
            sample_id: sample_id(episode_id, decision.step, task, repeat),
            task,
            scene_id: self.episode.scene_id.clone(),
            episode_id: episode_id.clone(),
            step: decision.step,
            goal: decision.goal.name().to_string(),
            prompt: decision.prompt.clone(),
            answer: labelled.answer.to_json(),
            images: decision.images.clone(),
            meta: labelled.meta,
            split: self.split,
        };
        let encoded = sample
            .encode_with(&self.settings.images, &mut self.recent)
            .with_context(|| format!("episode {episode_id} step {}", decision.step))?;
        Ok(Outcome {
            task,
            sample: Ok(encoded),
        })
    }
}
