//! `pigeon sim walk`: take a list of actions through a scene's [`Env`],
//! writing what the agent sees after each one, a log of poses and
//! collisions, and the episode's metrics when a goal category is given.
//!
//! Output directory:
//! - `frame_0000.png` (the start) and `frame_NNNN.png` after action N;
//! - `walk.jsonl`: one line per frame (schemas/walk-log.schema.json);
//! - `metrics.json` with `--goal` (schemas/episode-metrics.schema.json).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde::Serialize;

use std::sync::Arc;

use crate::cli::scene_input::{SceneRef, single_scene};
use crate::scene::{Category, Scene};
use crate::sim::episode::{Episode, StartPose, read_episodes, write_jsonl_atomically};
use crate::sim::motion::{Action, EndReason, MotionConfig, MotionModel, parse_actions};
use crate::sim::render::{SceneMesh, picture};
use crate::sim::world::NavigableMap;
use crate::sim::{Env, EnvConfig, EnvError, EpisodeStart, Pose};
use crate::truth::{GroundTruth, TruthConfig};

/// Arguments of `pigeon sim walk`.
#[derive(Debug, Args)]
pub struct WalkArgs {
    /// Scene: a native scene JSON file or `procedural:SEED`. Optional with
    /// --episode, which names its scene.
    #[arg(required_unless_present = "episode")]
    pub scene: Option<String>,
    /// Replay an episode's start and goal: `EPISODES.jsonl#EPISODE_ID` (or
    /// just the file for its first episode). The scene comes from the
    /// episode's `scene_path` unless SCENE is given; `d0` for SPL is the
    /// episode's `info.geodesic_distance`.
    #[arg(long, conflicts_with_all = ["start", "goal"])]
    pub episode: Option<String>,
    /// Actions, comma- or space-separated: F (MOVE_FORWARD), L (TURN_LEFT),
    /// R (TURN_RIGHT), U (LOOK_UP), D (LOOK_DOWN), S (STOP), or the Habitat
    /// names; a count in front repeats (`4F,L,2F,S`).
    #[arg(long, conflicts_with = "actions_file", required_unless_present = "actions_file")]
    pub actions: Option<String>,
    /// File with actions in the same syntax (any mix of commas, spaces and
    /// newlines; `#` starts a comment).
    #[arg(long)]
    pub actions_file: Option<PathBuf>,
    /// Start pose `X,Y,YAW[,FLOOR]`: metres, metres, degrees counter-clockwise
    /// from +x, floor index (default 0). Default: the navigable point nearest
    /// the centre of floor 0's first room, facing +x.
    #[arg(long, allow_hyphen_values = true)]
    pub start: Option<String>,
    /// Goal category: log the geodesic distance to it each step and write
    /// metrics.json (success, SPL, SoftSPL, distance to goal).
    #[arg(long)]
    pub goal: Option<Category>,
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Motion settings as TOML (forward_step, turn_angle_deg, tilt_angle_deg,
    /// min_pitch_deg, max_pitch_deg, max_steps, max_climb, collision_step).
    #[arg(long)]
    pub motion: Option<PathBuf>,
    /// Camera settings as TOML (see `pigeon sim render --help`).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Success distance for the metrics, metres.
    #[arg(long, default_value_t = 0.1)]
    pub success_distance: f32,
    /// Write the log and metrics only, no PNG frames.
    #[arg(long)]
    pub no_frames: bool,
}

/// One line of `walk.jsonl`: the pose after an action (step 0 is the start).
#[derive(Debug, Clone, Serialize)]
pub struct WalkLogRecord {
    pub step: u32,
    /// `null` on the start line.
    pub action: Option<Action>,
    #[serde(flatten)]
    pub state: Pose,
    /// The action was a MOVE_FORWARD that was blocked (the agent stayed put).
    pub collided: bool,
    /// Set on the line of the action that ended the episode.
    pub ended: Option<EndReason>,
    /// Geodesic distance to the goal (`--goal` only; `null` if unreachable).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance_to_goal: Option<Option<f32>>,
    /// The frame's file name in the output directory (absent with --no-frames).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frame: Option<String>,
}

/// Run `pigeon sim walk`: resolve the scene, build the env, start it,
/// take the actions, write what was seen.
pub fn walk(args: &WalkArgs) -> Result<()> {
    let episode = args.episode.as_deref().map(find_episode).transpose()?;
    let (scene_ref, scene) = walk_scene(args, episode.as_ref())?;
    let goal = args.goal.or(episode.as_ref().map(|e| e.goal_category));
    let actions = read_actions(args)?;
    let config = env_config(args)?;
    check_action_count(&actions, &config.motion)?;
    let truth = Arc::new(
        GroundTruth::build(&scene, &TruthConfig::default())
            .with_context(|| format!("ground truth of {}", scene_ref.label()))?,
    );
    let mesh = Arc::new(SceneMesh::build(&scene));
    let scene = Arc::new(scene);
    let mut env = Env::new(scene.clone(), truth.clone(), mesh, &config).context(scene_ref.label())?;
    match &episode {
        Some(e) => {
            env.reset(e)?;
        }
        None => begin_given_start(&mut env, args.start.as_deref(), &scene, &truth, goal)?,
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let log = take_actions(&mut env, &actions, args, goal)?;
    write_jsonl_atomically(&args.out.join("walk.jsonl"), log.iter())?;
    eprintln!("{}", end_summary(&env));
    if let Some(category) = goal {
        write_metrics(&env, &args.out, category)?;
    }
    Ok(())
}

/// The scene to walk: SCENE, else the episode's `scene_path`; an episode
/// must be for the scene it is walked in.
fn walk_scene(args: &WalkArgs, episode: Option<&Episode>) -> Result<(SceneRef, Scene)> {
    let scene_arg = match (&args.scene, episode) {
        (Some(s), _) => s.clone(),
        (None, Some(e)) => e
            .scene_path
            .clone()
            .with_context(|| format!("episode {} has no scene_path; give SCENE", e.episode_id))?,
        (None, None) => bail!("give SCENE or --episode"),
    };
    let scene_ref = single_scene(&scene_arg)?;
    let scene = scene_ref.load()?;
    if let Some(e) = episode
        && e.scene_id != scene.id
    {
        bail!(
            "episode {} is for scene {}, but {} is scene {}",
            e.episode_id,
            e.scene_id,
            scene_arg,
            scene.id
        );
    }
    Ok((scene_ref, scene))
}

/// Camera and motion from their TOML files, the success distance from the
/// command line; checked.
fn env_config(args: &WalkArgs) -> Result<EnvConfig> {
    let config = EnvConfig {
        camera: crate::cli::sim::load_camera(args.camera.as_deref())?,
        motion: load_toml::<MotionConfig>(args.motion.as_deref(), "motion config")?,
        success_distance: args.success_distance,
        ..EnvConfig::default()
    };
    if !(args.success_distance.is_finite() && args.success_distance >= 0.0) {
        bail!("--success-distance must be a non-negative number");
    }
    config.validate()?;
    Ok(config)
}

/// Start a walk without an episode file: at `--start`, else at the default
/// start; `d0` for SPL is the goal's distance from there.
fn begin_given_start(
    env: &mut Env,
    start: Option<&str>,
    scene: &Scene,
    truth: &GroundTruth,
    goal: Option<Category>,
) -> Result<()> {
    let (id, start) = match start {
        Some(text) => {
            let (x, y, yaw_deg, floor) = parse_start(text)?;
            (
                "--start",
                StartPose {
                    x,
                    y,
                    floor,
                    yaw: yaw_deg.to_radians(),
                },
            )
        }
        None => ("default start", default_start(scene, truth, env.motion())?),
    };
    let d0 = goal.and_then(|c| truth.distance_to(c, start.floor, [start.x, start.y]));
    let spec = EpisodeStart {
        id,
        start,
        goal,
        start_goal_distance: d0,
        seed: 0,
    };
    if let Err(err) = env.begin(&spec) {
        // The reason alone: the id is said here, not twice.
        let reason = match err {
            EnvError::Episode { reason, .. } => reason,
            other => other.to_string(),
        };
        bail!("{id}: {reason}");
    }
    Ok(())
}

/// Take the actions, writing a frame after each (unless --no-frames); the
/// log's first line is the start.
fn take_actions(
    env: &mut Env,
    actions: &[Action],
    args: &WalkArgs,
    goal: Option<Category>,
) -> Result<Vec<WalkLogRecord>> {
    let record = |action: Option<Action>, env: &Env| -> Result<WalkLogRecord> {
        Ok(WalkLogRecord {
            step: env.steps(),
            action,
            state: env.pose(),
            collided: env.collided(),
            ended: env.ended(),
            distance_to_goal: goal.map(|_| env.distance_to_goal()),
            frame: if args.no_frames {
                None
            } else {
                Some(save_frame(env, &args.out)?)
            },
        })
    };
    let mut log = vec![record(None, env)?];
    for &action in actions {
        env.act(action)?;
        log.push(record(Some(action), env)?);
    }
    Ok(log)
}

/// Save the current view as `frame_NNNN.png` in `out`; its file name.
fn save_frame(env: &Env, out: &Path) -> Result<String> {
    let name = format!("frame_{:04}.png", env.steps());
    let obs = env.observation();
    let k = obs.rgb.intrinsics();
    let img =
        image::RgbImage::from_raw(k.width, k.height, obs.rgb.pixels(&obs.pose)).context("the view has no RGB image")?;
    picture::save_png(&img, &out.join(&name))?;
    Ok(name)
}

/// One line on where the walk ended.
fn end_summary(env: &Env) -> String {
    let end = env.pose();
    format!(
        "{} actions, {} collisions, {:.2} m walked; end ({:.2}, {:.2}) floor {} yaw {:.0} deg{}",
        env.steps(),
        env.collisions(),
        env.path_length(),
        end.x,
        end.y,
        end.floor,
        end.yaw.to_degrees().round() + 0.0,
        match env.ended() {
            Some(r) => format!(" ({r})"),
            None => String::new(),
        }
    )
}

/// Write `metrics.json` (one JSON line, through a temporary file) and say
/// the figures.
fn write_metrics(env: &Env, out: &Path, category: Category) -> Result<()> {
    let metrics = env.metrics();
    write_jsonl_atomically(&out.join("metrics.json"), std::iter::once(&metrics))?;
    eprintln!(
        "goal {category}: success {}, SPL {:.3}, SoftSPL {:.3}, distance to goal {}",
        metrics.success,
        metrics.spl,
        metrics.soft_spl,
        metrics
            .distance_to_goal
            .map_or("unreachable".into(), |d| format!("{d:.2} m"))
    );
    Ok(())
}

/// `FILE#ID` (or `FILE`, its first episode) from an episodes JSONL file.
fn find_episode(spec: &str) -> Result<Episode> {
    let (file, id) = match spec.rsplit_once('#') {
        Some((f, id)) => (f, Some(id)),
        None => (spec, None),
    };
    let episodes = read_episodes(Path::new(file))?;
    match id {
        Some(id) => episodes
            .into_iter()
            .find(|e| e.episode_id == id)
            .with_context(|| format!("{file}: no episode with episode_id '{id}'")),
        None => episodes
            .into_iter()
            .next()
            .with_context(|| format!("{file}: holds no episodes")),
    }
}

fn read_actions(args: &WalkArgs) -> Result<Vec<Action>> {
    let (text, origin) = match (&args.actions, &args.actions_file) {
        (Some(a), _) => (a.clone(), "--actions".to_string()),
        (None, Some(p)) => (
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            p.display().to_string(),
        ),
        (None, None) => bail!("give --actions or --actions-file"),
    };
    // `parse_actions` says what is wrong as a String: there is no cause to keep.
    parse_actions(&text).map_err(|e| anyhow::anyhow!("{origin}: {e}"))
}

/// Actions after STOP or beyond the step limit are refused up front, so a
/// walk never writes half its frames and then fails.
fn check_action_count(actions: &[Action], config: &MotionConfig) -> Result<()> {
    if let Some(i) = actions.iter().position(|&a| a == Action::Stop)
        && i + 1 < actions.len()
    {
        bail!(
            "action {} ({}) comes after STOP (action {})",
            i + 2,
            actions[i + 1],
            i + 1
        );
    }
    if actions.len() > config.max_steps as usize {
        bail!(
            "{} actions exceed the {}-step limit (max_steps in --motion)",
            actions.len(),
            config.max_steps
        );
    }
    Ok(())
}

fn load_toml<T: serde::de::DeserializeOwned + Default>(path: Option<&Path>, what: &str) -> Result<T> {
    match path {
        None => Ok(T::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {what} {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("parsing {what} {}", p.display()))
        }
    }
}

fn parse_start(text: &str) -> Result<(f32, f32, f32, usize)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if !(3..=4).contains(&parts.len()) {
        bail!("--start wants X,Y,YAW[,FLOOR] (metres, metres, degrees, floor index), got '{text}'");
    }
    let num = |i: usize, what: &str| -> Result<f32> {
        let v: f32 = parts[i]
            .parse()
            .with_context(|| format!("--start {what} '{}' is not a number", parts[i]))?;
        if !v.is_finite() {
            bail!("--start {what} must be finite");
        }
        Ok(v)
    };
    let floor = match parts.get(3) {
        Some(f) => f
            .parse()
            .with_context(|| format!("--start FLOOR '{f}' is not a floor index"))?,
        None => 0,
    };
    Ok((num(0, "X")?, num(1, "Y")?, num(2, "YAW")?, floor))
}

/// The navigable point nearest the centroid of floor 0's first room (off
/// stairs), searched on a 5 cm lattice out to 10 m; facing +x.
fn default_start(scene: &Scene, map: &dyn NavigableMap, model: &MotionModel) -> Result<StartPose> {
    let room = scene
        .floors
        .first()
        .and_then(|f| f.rooms.first())
        .context("the scene has no room on floor 0 to start in; give --start")?;
    let n = room.polygon.len() as f32;
    let c = room
        .polygon
        .iter()
        .fold([0.0f32; 2], |a, v| [a[0] + v[0] / n, a[1] + v[1] / n]);
    let step = 0.05f32;
    for ring in 0..=200i32 {
        let mut best: Option<([f32; 2], f32)> = None;
        for i in -ring..=ring {
            for j in -ring..=ring {
                if i.abs().max(j.abs()) != ring {
                    continue;
                }
                let p = [c[0] + i as f32 * step, c[1] + j as f32 * step];
                let d = (i * i + j * j) as f32;
                if map.is_navigable(0, p) && !model.on_stair(0, p) && best.is_none_or(|(_, bd)| d < bd) {
                    best = Some((p, d));
                }
            }
        }
        if let Some((p, _)) = best {
            return Ok(StartPose {
                x: p[0],
                y: p[1],
                floor: 0,
                yaw: 0.0,
            });
        }
    }
    bail!(
        "no navigable point within 10 m of room {}'s centre on floor 0; give --start",
        room.id
    )
}
