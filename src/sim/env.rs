//! The environment: one scene's simulator behind the agent boundary.
//!
//! [`Env`] owns what a robot's world is made of (the scene, its ground
//! truth, its mesh, a renderer, the motion model and the simulated
//! detector) and hands the agent only [`Observation`]s: RGB, sensor depth,
//! the camera pose, intrinsics and detections. Ground truth stays private;
//! those allowed to consult it get a [`Judge`] from [`Env::judge`].
//!
//! Building ground truth and the mesh is the caller's job, so one scene's
//! `Arc<GroundTruth>` and `Arc<SceneMesh>` serve every episode (and every
//! thread) of that scene: the truth's distance fields are computed once per
//! category, cached, and thread-safe.
//!
//! Per step the env renders depth, instance ids and stair ids once at the
//! sensor size (`camera.sensor_downscale`, reusing its buffers), turns depth
//! into sensor depth (readings outside `[depth_min, depth_max]` become 0, no
//! reading) and runs the detector. The full-size colour image is handed out
//! as [`Colour::OnRequest`]: drawn from the step's pose when a decision shows
//! that view ([`crate::sim::colour`]).

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;
use serde::{Deserialize, Serialize};

use crate::agent::{Body, CameraPose, Colour, ColourSource, Command, Detection, Intrinsics, Observation};
use crate::scene::{Category, Scene};
use crate::sim::Pose;
use crate::sim::colour::SceneColour;
use crate::sim::detector::{Detector, DetectorConfig};
use crate::sim::episode::{Episode, StartPose};
use crate::sim::judge::Judge;
use crate::sim::metrics::{EpisodeMetrics, MetricsConfig, TrajectorySummary};
use crate::sim::motion::{Action, EndReason, MotionConfig, MotionError, MotionModel};
use crate::sim::render::{Camera, Layers, Renderer, SceneMesh};
use crate::truth::GroundTruth;

/// Everything an env is configured with, loadable from TOML (tables
/// `[camera]`, `[motion]`, `[detector]` and `success_distance`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    /// The agent's camera: resolution, field of view, mount, sensor range.
    pub camera: Camera,
    pub motion: MotionConfig,
    pub detector: DetectorConfig,
    /// STOP within this geodesic distance (metres) of the goal region is a success.
    pub success_distance: f32,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            camera: Camera::default(),
            motion: MotionConfig::default(),
            detector: DetectorConfig::default(),
            success_distance: MetricsConfig::default().success_distance,
        }
    }
}

impl EnvConfig {
    /// Check every part, naming the bad field.
    pub fn validate(&self) -> Result<(), EnvError> {
        self.camera.validate().map_err(|reason| EnvError::Config {
            field: "camera".into(),
            reason,
        })?;
        self.motion.validate().map_err(|e| match e {
            MotionError::Config { field, reason } => EnvError::Config {
                field: format!("motion.{field}"),
                reason,
            },
            other => EnvError::Config {
                field: "motion".into(),
                reason: other.to_string(),
            },
        })?;
        self.detector.validate().map_err(|e| EnvError::Config {
            field: format!("detector.{}", e.field),
            reason: e.reason,
        })?;
        if !(self.success_distance.is_finite() && self.success_distance >= 0.0) {
            return Err(EnvError::Config {
                field: "success_distance".into(),
                reason: "must be a non-negative number".into(),
            });
        }
        Ok(())
    }

    /// Read and check a TOML file (missing fields take their defaults).
    pub fn from_toml_file(path: &Path) -> anyhow::Result<EnvConfig> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading env config {}", path.display()))?;
        let config: EnvConfig =
            toml::from_str(&text).with_context(|| format!("parsing env config {}", path.display()))?;
        config
            .validate()
            .with_context(|| format!("env config {}", path.display()))?;
        Ok(config)
    }
}

/// Why an env could not be built, reset or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EnvError {
    #[error("env config field `{field}`: {reason}")]
    Config { field: String, reason: String },
    #[error("scene '{scene}': {reason}")]
    Scene { scene: String, reason: String },
    #[error("episode {episode}: {reason}")]
    Episode { episode: String, reason: String },
    #[error("episode {episode}: action {index} ({action}) comes after the episode ended ({reason})")]
    EpisodeOver {
        episode: String,
        index: u32,
        action: Action,
        reason: EndReason,
    },
    #[error("no episode is running: call reset first")]
    NotStarted,
}

/// How to start an episode without an episode file (`sim walk` with a
/// hand-given start); [`Env::reset`] builds one from an [`Episode`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeStart<'a> {
    /// Names the episode in errors.
    pub id: &'a str,
    pub start: StartPose,
    /// The category to find; `None` for a walk without one (no distances,
    /// no success).
    pub goal: Option<Category>,
    /// `d0` of SPL, metres; `None` when the goal is unreachable from the start.
    pub start_goal_distance: Option<f32>,
    /// Seeds the detector's random stream.
    pub seed: u64,
}

/// The running episode's state and counters.
#[derive(Debug, Clone)]
struct Run {
    episode_id: String,
    goal: Option<Category>,
    start_goal_distance: Option<f32>,
    pose: Pose,
    steps: u32,
    collisions: u32,
    path_length: f32,
    end: Option<EndReason>,
    /// The last action was a blocked move.
    collided: bool,
    trajectory: Vec<Pose>,
    /// Instance id -> is of the goal category (index 0: no object).
    goal_ids: Vec<bool>,
    sightings: GoalSightings,
}

/// How much of the goal the camera has shown so far: for explaining a
/// failed episode ([`crate::rollout`]), never for the agent.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GoalSightings {
    /// Largest share of a sensor frame covered by goal-category instances.
    pub max_share: f32,
    /// First observation (0: the reset) in which that share reached
    /// [`GoalSightings::SEEN_SHARE`].
    pub first_seen_step: Option<u32>,
}

impl GoalSightings {
    /// A goal covering this share of the frame counts as seen: 0.2 % is a
    /// 0.3 m plant about 4 m away in a 79-degree view, which the detector
    /// can score.
    pub const SEEN_SHARE: f32 = 0.002;

    pub fn seen(&self) -> bool {
        self.first_seen_step.is_some()
    }
}

/// One scene's simulator: reset to an episode, step with commands, read
/// observations and metrics.
pub struct Env {
    scene: Arc<Scene>,
    truth: Arc<GroundTruth>,
    mesh: Arc<SceneMesh>,
    config: EnvConfig,
    motion: MotionModel,
    /// Draws the per-step sensors at the sensor size.
    renderer: Renderer,
    /// Draws full-size colour views on request.
    colour: Arc<dyn ColourSource>,
    detector: Detector,
    judge: Judge,
    /// Of the depth image (the sensor size).
    intrinsics: Intrinsics,
    /// Sensor depth of the current view (out-of-range readings 0).
    depth: Vec<f32>,
    detections: Vec<Detection>,
    run: Option<Run>,
}

impl std::fmt::Debug for Env {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Env")
            .field("scene", &self.scene.id)
            .field("episode", &self.run.as_ref().map(|r| &r.episode_id))
            .field("steps", &self.steps())
            .finish()
    }
}

impl Env {
    /// An env for `scene` with its ground truth and mesh (built by the
    /// caller, shareable across envs); fails on a bad config or when the
    /// truth or mesh belong to another scene.
    pub fn new(
        scene: Arc<Scene>,
        truth: Arc<GroundTruth>,
        mesh: Arc<SceneMesh>,
        config: &EnvConfig,
    ) -> Result<Env, EnvError> {
        config.validate()?;
        let mismatch = |reason: String| EnvError::Scene {
            scene: scene.id.clone(),
            reason,
        };
        if truth.scene_id() != scene.id || truth.floor_count() != scene.floors.len() {
            return Err(mismatch(format!(
                "the ground truth is of scene '{}' ({} floors)",
                truth.scene_id(),
                truth.floor_count()
            )));
        }
        if mesh.stair_count() != scene.stairs.len() {
            return Err(mismatch(format!(
                "the mesh has {} stairs, the scene {}",
                mesh.stair_count(),
                scene.stairs.len()
            )));
        }
        let motion = MotionModel::new(&scene, config.motion).map_err(|e| mismatch(e.to_string()))?;
        let detector_config = config.detector.at_downscale(config.camera.sensor_downscale);
        let detector = Detector::for_scene(&detector_config, &scene).map_err(|e| EnvError::Config {
            field: format!("detector.{}", e.field),
            reason: e.reason,
        })?;
        let c = &config.camera;
        let judge = Judge::new(&scene, truth.clone(), mesh.clone(), c);
        let sensor = c.sensor();
        Ok(Env {
            intrinsics: Intrinsics::from_hfov(sensor.width, sensor.height, c.hfov_deg, c.depth_min, c.depth_max),
            renderer: Renderer::new(&sensor),
            colour: Arc::new(SceneColour::new(mesh.clone(), c)),
            depth: vec![0.0; (sensor.width * sensor.height) as usize],
            detections: Vec::new(),
            scene,
            truth,
            mesh,
            config: config.clone(),
            motion,
            detector,
            judge,
            run: None,
        })
    }

    /// Start `episode`: the agent stands at its start pose, level. Errors
    /// name the episode: another scene's episode, a goal category the scene
    /// lacks, a start off the navigable floor.
    pub fn reset(&mut self, episode: &Episode) -> Result<Observation<'_>, EnvError> {
        let bad = |reason: String| EnvError::Episode {
            episode: episode.episode_id.clone(),
            reason,
        };
        if episode.scene_id != self.scene.id {
            return Err(bad(format!(
                "is for scene '{}', this env runs scene '{}'",
                episode.scene_id, self.scene.id
            )));
        }
        let goal = episode.goal_category;
        if !self.scene.objects().any(|(_, o)| o.category == goal) {
            return Err(bad(format!("goal category {goal} is not in scene '{}'", self.scene.id)));
        }
        self.begin(&EpisodeStart {
            id: &episode.episode_id,
            start: episode.start,
            goal: Some(goal),
            start_goal_distance: Some(episode.info.geodesic_distance),
            seed: episode.seed,
        })
    }

    /// Start an episode from a start pose (see [`EpisodeStart`]).
    pub fn begin(&mut self, spec: &EpisodeStart<'_>) -> Result<Observation<'_>, EnvError> {
        let s = spec.start;
        let pose = self
            .motion
            .start(&*self.truth, s.floor, s.x, s.y, s.yaw)
            .map_err(|e| EnvError::Episode {
                episode: spec.id.to_string(),
                reason: e.to_string(),
            })?;
        self.detector.reset(spec.seed);
        self.judge.set_goal(spec.goal);
        let mut trajectory = Vec::with_capacity(self.config.motion.max_steps as usize + 1);
        trajectory.push(pose);
        self.run = Some(Run {
            episode_id: spec.id.to_string(),
            goal: spec.goal,
            start_goal_distance: spec.start_goal_distance,
            pose,
            steps: 0,
            collisions: 0,
            path_length: 0.0,
            end: None,
            collided: false,
            trajectory,
            goal_ids: std::iter::once(false)
                .chain(self.scene.objects().map(|(_, o)| Some(o.category) == spec.goal))
                .collect(),
            sightings: GoalSightings::default(),
        });
        self.sense(pose);
        Ok(self.observation())
    }

    /// Carry out the agent's command and observe the result. Errors before
    /// the first reset and after the episode ended (STOP or the step limit).
    pub fn step(&mut self, command: Command) -> Result<Observation<'_>, EnvError> {
        self.act(Action::from(command))
    }

    /// [`Env::step`] with a simulator action.
    pub fn act(&mut self, action: Action) -> Result<Observation<'_>, EnvError> {
        let run = self.run.as_mut().ok_or(EnvError::NotStarted)?;
        if let Some(reason) = run.end {
            return Err(EnvError::EpisodeOver {
                episode: run.episode_id.clone(),
                index: run.steps + 1,
                action,
                reason,
            });
        }
        let (next, collided) = self.motion.apply(&*self.truth, &run.pose, action);
        run.path_length += crate::sim::metrics::path_length(&[run.pose.position(), next.position()]);
        run.pose = next;
        run.steps += 1;
        run.collided = collided;
        run.collisions += u32::from(collided);
        if action == Action::Stop {
            run.end = Some(EndReason::Stopped);
        } else if run.steps >= self.config.motion.max_steps {
            run.end = Some(EndReason::StepLimit);
        }
        run.trajectory.push(next);
        self.sense(next);
        Ok(self.observation())
    }

    /// Render the view from `pose`, make sensor depth and detect.
    fn sense(&mut self, pose: Pose) {
        let frame = self.renderer.render(&self.mesh, &pose, Layers::PERCEPTION);
        let (lo, hi) = (self.config.camera.depth_min, self.config.camera.depth_max);
        for (out, &d) in self.depth.iter_mut().zip(frame.depth) {
            *out = if d >= lo && d <= hi { d } else { 0.0 };
        }
        self.detector.detect(&frame, &mut self.detections);
        if let Some(run) = self.run.as_mut()
            && run.goal.is_some()
        {
            let goal = frame
                .instance
                .iter()
                .filter(|&&id| run.goal_ids.get(id as usize).copied().unwrap_or(false))
                .count();
            let share = goal as f32 / frame.instance.len().max(1) as f32;
            let s = &mut run.sightings;
            s.max_share = s.max_share.max(share);
            if share >= GoalSightings::SEEN_SHARE && s.first_seen_step.is_none() {
                s.first_seen_step = Some(run.steps);
            }
        }
    }

    /// The current observation (the last reset's or step's) again. Before
    /// the first reset its depth image is empty.
    pub fn observation(&self) -> Observation<'_> {
        let started = self.run.is_some();
        Observation {
            rgb: Colour::OnRequest(&self.colour),
            depth: if started { &self.depth } else { &[] },
            pose: self.camera_pose(),
            intrinsics: self.intrinsics,
            detections: &self.detections,
        }
    }

    /// The robot as the agent knows it: camera height and step sizes.
    pub fn body(&self) -> Body {
        let m = &self.config.motion;
        Body {
            camera_height: self.config.camera.height_m,
            forward_step: m.forward_step,
            turn_angle_deg: m.turn_angle_deg,
            tilt_angle_deg: m.tilt_angle_deg,
        }
    }

    /// The depth image's intrinsics (the sensor size) and the depth sensor's
    /// range; the colour image's are `observation().rgb.intrinsics()`.
    pub fn intrinsics(&self) -> Intrinsics {
        self.intrinsics
    }

    /// The agent's pose (its feet). Before the first reset, the origin.
    pub fn pose(&self) -> Pose {
        self.run.as_ref().map_or(
            Pose {
                x: 0.0,
                y: 0.0,
                floor: 0,
                z: 0.0,
                yaw: 0.0,
                pitch: 0.0,
            },
            |r| r.pose,
        )
    }

    /// The camera's pose for the current agent pose: the optical centre
    /// `[x, y, z + camera.height_m]`, the heading, and the pose's pitch plus
    /// the camera's mounting pitch.
    pub fn camera_pose(&self) -> CameraPose {
        let p = self.pose();
        CameraPose {
            position: [p.x, p.y, p.z + self.config.camera.height_m],
            yaw: p.yaw,
            pitch: p.pitch + self.config.camera.pitch_deg.to_radians(),
        }
    }

    /// Actions taken this episode, STOP included.
    pub fn steps(&self) -> u32 {
        self.run.as_ref().map_or(0, |r| r.steps)
    }

    /// Why the episode ended; `None` while it runs (or before any).
    pub fn ended(&self) -> Option<EndReason> {
        self.run.as_ref().and_then(|r| r.end)
    }

    /// Blocked moves this episode.
    pub fn collisions(&self) -> u32 {
        self.run.as_ref().map_or(0, |r| r.collisions)
    }

    /// Was the last action a blocked move?
    pub fn collided(&self) -> bool {
        self.run.as_ref().is_some_and(|r| r.collided)
    }

    /// Metres walked this episode (3D: a stair counts its slope).
    pub fn path_length(&self) -> f32 {
        self.run.as_ref().map_or(0.0, |r| r.path_length)
    }

    /// Geodesic metres from the agent to the goal region; `None` when
    /// unreachable or without a goal.
    pub fn distance_to_goal(&self) -> Option<f32> {
        let run = self.run.as_ref()?;
        self.truth.distance_to(run.goal?, run.pose.floor, run.pose.plan())
    }

    /// Does `floor` hold a goal region cell of the episode's goal category?
    pub fn goal_on_floor(&self, floor: usize) -> bool {
        self.run
            .as_ref()
            .and_then(|r| r.goal)
            .is_some_and(|g| self.truth.distance_field(g).goal_on_floor(floor))
    }

    /// The episode's metrics so far (Habitat's definitions, `d0` the
    /// episode's recorded geodesic distance).
    pub fn metrics(&self) -> EpisodeMetrics {
        let summary = TrajectorySummary {
            stopped: self.ended() == Some(EndReason::Stopped),
            path_length: self.path_length(),
            steps: self.steps(),
            collisions: self.collisions(),
            start_goal_distance: self.run.as_ref().and_then(|r| r.start_goal_distance),
            final_distance: self.distance_to_goal(),
        };
        EpisodeMetrics::compute(
            &summary,
            &MetricsConfig {
                success_distance: self.config.success_distance,
            },
        )
    }

    /// How much of the goal the episode's frames have shown (ground truth:
    /// for failure analysis, not for the agent).
    pub fn goal_sightings(&self) -> GoalSightings {
        self.run.as_ref().map_or_else(GoalSightings::default, |r| r.sightings)
    }

    /// Every pose of the episode: the start, then one per action.
    pub fn trajectory(&self) -> &[Pose] {
        self.run.as_ref().map_or(&[], |r| &r.trajectory)
    }

    /// A handle on ground truth for oracle policies, the labeller and
    /// metrics; it follows this env's episodes (see [`Judge`]).
    pub fn judge(&self) -> Judge {
        self.judge.clone()
    }

    /// The configuration the env runs with.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// The motion model (for tools that choose starts, e.g. off stairs).
    pub fn motion(&self) -> &MotionModel {
        &self.motion
    }

    /// Id of the scene.
    pub fn scene_id(&self) -> &str {
        &self.scene.id
    }
}
