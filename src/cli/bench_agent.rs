//! `pigeon bench agent`: how fast the agent's own maps and planner are, on
//! one thread, on analytic depth images of box rooms (no simulator).
//!
//! Figures (milliseconds; per-step median, p90 and max over a trajectory):
//! - `map_update_160x120` / `map_update_640x480`: one `FloorMap::integrate`
//!   (obstacles, explored space, heights, frontiers) along a tour of the
//!   two-room synthetic house, from a fresh map; targets 1 ms and 2 ms. The
//!   detail gives the frontier share and the update time on a second tour of
//!   the same, now warm, map, with how many bytes its buffers grew by (0: no
//!   allocation in a warm update; `tests/it/agent_maps_alloc.rs` counts
//!   allocations directly).
//! - `plan_20m*_grid_astar` / `plan_20m*_pathfinding_astar`: one shortest
//!   path of about 20 m through the doors of a 5 x 5-room house mapped on the
//!   1000 x 1000 grid, with the hand-written search the planner uses and
//!   with the `pathfinding` crate's `astar` (same moves, same costs);
//!   `plan_20m*_planner_next`: a whole `Planner::next` that has to plan.
//! - `agent_step_640x480*` (agent step with rendering): the real simulator
//!   (`sim::Env`, procedural house seed 3) and the whole agent driven by the
//!   oracle policy over several episodes, one thread. `_whole` is one step
//!   (env + agent, target 6.67 ms = 150 steps/s); `_env` the render, sensor
//!   depth and detector; `_agent` the agent's `act` with the policy's time
//!   taken out (the detail gives the policy's share and steps/s of each part).
//!
//! Each section is a function adding [`Figure`]s, so more can be added
//! beside them.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use serde::Serialize;

use super::bench_timing::time_sorted_ms;

use crate::agent::map::synthetic::{BoxWorld, TWO_ROOMS_TOUR, tour};
use crate::agent::planner::{Planner, grid_astar, pathfinding_astar};
use crate::agent::prompts::Prompts;
use crate::agent::{Agent, AgentConfig, Body, CameraPose, Decision, FloorMap, Intrinsics, Policy, Reply};
use crate::policy::OraclePolicy;

/// Arguments of `pigeon bench agent`.
#[derive(Debug, Args)]
pub struct AgentBenchArgs {
    /// Steps of the map-update trajectory (each timed once per resolution).
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u64).range(2..))]
    pub steps: u64,
    /// Timed repetitions of each planner query (after one warm-up).
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    pub plans: u64,
    /// Simulator steps of the agent-step benchmark, over as many episodes as it takes.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(10..))]
    pub agent_steps: u64,
    /// Run only the figures whose name contains this text (e.g. `plan`).
    #[arg(long)]
    pub only: Option<String>,
    /// Write a picture of each benchmark's final map (one pixel per cell)
    /// into this directory, as `<figure>.png`.
    #[arg(long)]
    pub map_png: Option<PathBuf>,
}

/// One measured figure.
#[derive(Debug, Serialize)]
pub struct Figure {
    pub name: String,
    pub median_ms: f64,
    pub p90_ms: f64,
    pub max_ms: f64,
    /// The target for the median, when there is one.
    pub target_ms: Option<f64>,
    pub samples: usize,
    pub detail: String,
}

impl Figure {
    /// A figure from unsorted per-run milliseconds.
    pub fn from_ms(name: String, mut ms: Vec<f64>, target_ms: Option<f64>, detail: String) -> Figure {
        ms.sort_by(f64::total_cmp);
        let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
        Figure {
            name,
            median_ms: at(0.5),
            p90_ms: at(0.9),
            max_ms: ms[ms.len() - 1],
            target_ms,
            samples: ms.len(),
            detail,
        }
    }
}

pub fn run(args: &AgentBenchArgs) -> anyhow::Result<()> {
    let wanted = |name: &str| args.only.as_deref().is_none_or(|o| name.contains(o));
    let mut figures = Vec::new();
    for (w, h) in [(160, 120), (640, 480)] {
        let name = format!("map_update_{w}x{h}");
        if wanted(&name) {
            let target = if w <= 160 { 1.0 } else { 2.0 };
            figures.push(map_update(
                name,
                w,
                h,
                args.steps as usize,
                target,
                args.map_png.as_deref(),
            )?);
        }
    }
    if wanted("plan_20m") {
        figures.extend(plan_20m(args.plans as usize, args.map_png.as_deref())?);
    }
    if wanted("agent_step_640x480") {
        figures.extend(agent_step(args.agent_steps as usize)?);
    }
    for f in &figures {
        let verdict = match f.target_ms {
            Some(t) if f.median_ms <= t => format!("target {t} ms ok"),
            Some(t) => format!("target {t} ms OVER TARGET"),
            None => String::new(),
        };
        eprintln!(
            "{:<36} median {:>7.3} ms  p90 {:>7.3}  max {:>7.3}  ({} runs)  {verdict}  [{}]",
            f.name, f.median_ms, f.p90_ms, f.max_ms, f.samples, f.detail
        );
    }
    println!("{}", serde_json::to_string_pretty(&figures)?);
    Ok(())
}

/// Time `FloorMap::integrate` along the two-room tour at `w x h` pixels:
/// one tour on a fresh map (the figure), then the same tour again on the
/// warm map (its time and buffer growth go in the detail).
fn map_update(name: String, w: u32, h: u32, steps: usize, target: f64, png: Option<&Path>) -> anyhow::Result<Figure> {
    let world = BoxWorld::two_rooms();
    // the stride these figures were always measured at (the default is for
    // the simulator's half-size depth image)
    let config = AgentConfig {
        depth_stride: 4,
        ..AgentConfig::default()
    };
    let body = Body::default();
    let k = Intrinsics::from_hfov(w, h, 79.0, 0.5, 5.0);
    let poses = tour(&TWO_ROOMS_TOUR, steps, &body);
    let start = TWO_ROOMS_TOUR[0];
    let mut map = FloorMap::new(0.0, start, &config);
    let mut depth = Vec::new();
    let mut run = |map: &mut FloorMap, poses: &[CameraPose]| {
        let mut ms = Vec::with_capacity(poses.len());
        let mut frontier_ms = 0.0;
        for pose in poses {
            world.render_depth(&k, pose, &mut depth);
            let t = Instant::now();
            let update = map.integrate(&depth, &k, pose, &body, &config);
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            frontier_ms += map.last_frontier_time().as_secs_f64() * 1e3;
            std::hint::black_box(update);
        }
        (ms, frontier_ms)
    };
    let (ms, frontier_ms) = run(&mut map, &poses);
    let total: f64 = ms.iter().sum();
    let bytes = map.reserved_bytes();
    // The warm check repeats the start of the tour (a full turn and a walk
    // into the second room), which is enough to show no buffer grows.
    let (mut warm, _) = run(&mut map, &poses[..poses.len().min(120)]);
    let grown = map.reserved_bytes() - bytes;
    warm.sort_by(f64::total_cmp);
    let detail = format!(
        "stride {}, frontiers {:.0}% of the time; {} cells explored, {} frontier cells in {} clusters; \
         warm second tour median {:.3} ms, buffers grew {grown} bytes",
        config.depth_stride,
        100.0 * frontier_ms / total.max(1e-9),
        map.explored_cells(),
        map.frontier_cells(),
        map.frontiers().len(),
        warm[warm.len() / 2],
    );
    save_picture(png, &name, &map, &[])?;
    Ok(Figure::from_ms(name, ms, Some(target), detail))
}

/// Write the map's explored part (with a margin) as `<dir>/<name>.png`.
fn save_picture(dir: Option<&Path>, name: &str, map: &FloorMap, path: &[[f32; 2]]) -> anyhow::Result<()> {
    use anyhow::Context;
    let Some(dir) = dir else {
        return Ok(());
    };
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let region = map.explored_box().map(|b| b.expanded(20, map.geometry()));
    let file = dir.join(format!("{name}.png"));
    map.picture(region, path)
        .save(&file)
        .with_context(|| format!("writing {}", file.display()))?;
    eprintln!("wrote {}", file.display());
    Ok(())
}

/// A 5 x 5-room house (5 m rooms) mapped by a full turn in every room and
/// every door, then paths of about 20 m from a corner room.
fn plan_20m(reps: usize, png: Option<&Path>) -> anyhow::Result<Vec<Figure>> {
    let world = BoxWorld::room_grid(5, 5, 5.0);
    let config = AgentConfig::default();
    let body = Body::default();
    let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
    let mut map = FloorMap::new(0.0, [12.5, 12.5], &config);
    let mut depth = Vec::new();
    let mut spots = Vec::new();
    for i in 0..5 {
        for j in 0..5 {
            let c = [2.5 + 5.0 * i as f32, 2.5 + 5.0 * j as f32];
            spots.push(c);
            if i < 4 {
                spots.push([c[0] + 2.5, c[1]]);
            }
            if j < 4 {
                spots.push([c[0], c[1] + 2.5]);
            }
        }
    }
    for s in &spots {
        for step in 0..12 {
            let pose = CameraPose {
                position: [s[0], s[1], body.camera_height],
                yaw: step as f32 * std::f32::consts::PI / 6.0,
                pitch: 0.0,
            };
            world.render_depth(&k, &pose, &mut depth);
            map.integrate(&depth, &k, &pose, &body, &config);
        }
    }
    let g = map.geometry();
    let grid = format!("{} x {} cells, {} explored", g.width, g.height, map.explored_cells());
    // From a corner room's centre, through the mid-wall doors: to a room
    // 19 m away along a staircase of doors, and to one 23 m away where many
    // paths tie (more nodes to expand).
    let queries = [("plan_20m", [12.5, 17.5]), ("plan_20m_diagonal", [17.5, 17.5])];
    let from = [2.5, 2.5];
    let mut figures = Vec::new();
    let mut planner = Planner::new();
    for (name, goal) in queries {
        let mut ours = None;
        let ms = time_sorted_ms(reps, || ours = grid_astar(&mut planner, &map, from, goal));
        let expanded = planner.last_expanded();
        let length = planner.path_length_to(&map, from, goal);
        let mut theirs = None;
        let ms_pf = time_sorted_ms(reps, || theirs = pathfinding_astar(&map, from, goal));
        let same = ours.map(|o| o.0) == theirs.map(|t| t.0);
        let describe =
            |r: Option<(u32, usize)>| r.map_or("no path".to_string(), |(c, n)| format!("cost {c}, {n} cells"));
        let mut replan = Vec::with_capacity(reps);
        for _ in 0..reps {
            planner.reset();
            let t = Instant::now();
            std::hint::black_box(planner.next(&map, from, 0.0, goal, 0.35));
            replan.push(t.elapsed().as_secs_f64() * 1e3);
        }
        save_picture(png, name, &map, planner.path())?;
        figures.push(Figure::from_ms(
            format!("{name}_grid_astar"),
            ms,
            None,
            format!(
                "{grid}; {}, {expanded} nodes expanded, path {:.2} m",
                describe(ours),
                length.unwrap_or(f32::NAN)
            ),
        ));
        figures.push(Figure::from_ms(
            format!("{name}_pathfinding_astar"),
            ms_pf,
            None,
            format!("{}; same cost as grid_astar: {same}", describe(theirs)),
        ));
        figures.push(Figure::from_ms(
            format!("{name}_planner_next"),
            replan,
            None,
            "Planner::next with no cached path: goal check, search, path, command".into(),
        ));
    }
    Ok(figures)
}

/// Procedural house of the agent-step benchmark (two floors, stairs).
const AGENT_STEP_SCENE_SEED: u64 = 3;

/// Episodes sampled for the agent-step benchmark; it cycles through them
/// until it has taken enough steps.
const AGENT_STEP_EPISODES: usize = 8;

/// A policy that keeps count of the time spent answering.
struct TimedPolicy<P> {
    inner: P,
    spent: Duration,
    calls: u32,
}

impl<P: Policy> Policy for TimedPolicy<P> {
    fn decide(&mut self, decision: &Decision) -> Reply {
        let t = Instant::now();
        let reply = self.inner.decide(decision);
        self.spent += t.elapsed();
        self.calls += 1;
        reply
    }
}

/// Agent step with rendering: the simulator renders, makes sensor depth and
/// detects; the agent perceives and acts, the oracle answering its
/// decisions. Each part timed per step, one thread, 640 x 480.
fn agent_step(steps: usize) -> anyhow::Result<Vec<Figure>> {
    use anyhow::Context;

    use crate::scene::procedural::{ProceduralConfig, try_generate};
    use crate::sim::motion::{MotionConfig, MotionModel};
    use crate::sim::render::SceneMesh;
    use crate::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
    use crate::sim::{Env, EnvConfig};
    use crate::truth::{GroundTruth, TruthConfig};

    let seed = AGENT_STEP_SCENE_SEED;
    let scene = try_generate(seed, &ProceduralConfig::default())?;
    let truth = GroundTruth::build(&scene, &TruthConfig::default())?;
    let motion = MotionModel::new(&scene, MotionConfig::default())?;
    let sampler_config = SamplerConfig::default();
    let mut balance = CategoryBalance::new(&sampler_config.categories, seed);
    let episodes = SceneSampler {
        scene: &scene,
        scene_path: None,
        world: &truth,
        motion: &motion,
    }
    .sample(AGENT_STEP_EPISODES, &sampler_config, seed, &mut balance, || {})
    .episodes;
    anyhow::ensure!(!episodes.is_empty(), "procedural:{seed} gave no episodes");
    let floors = scene.floors.len();
    let mesh = Arc::new(SceneMesh::build(&scene));
    let (scene, truth) = (Arc::new(scene), Arc::new(truth));
    let env_config = EnvConfig::default();
    let (w, h) = (env_config.camera.width, env_config.camera.height);
    let mut env = Env::new(scene, truth, mesh, &env_config)?;
    let prompts = Prompts::builtin();

    let (mut env_ms, mut agent_ms, mut whole_ms) = (Vec::new(), Vec::new(), Vec::new());
    let (mut policy_time, mut calls, mut runs, mut successes) = (Duration::ZERO, 0u32, 0usize, 0usize);
    while whole_ms.len() < steps {
        let episode = &episodes[runs % episodes.len()];
        runs += 1;
        let mut agent = Agent::new(
            AgentConfig::default(),
            env.body(),
            episode.goal_category,
            prompts.clone(),
        );
        let mut policy = TimedPolicy {
            inner: OraclePolicy::new(env.judge(), episode.seed),
            spent: Duration::ZERO,
            calls: 0,
        };
        let t = Instant::now();
        env.reset(episode)
            .with_context(|| format!("episode {}", episode.episode_id))?;
        let mut sense = t.elapsed();
        loop {
            let before = policy.spent;
            let t = Instant::now();
            let command = agent.act(&env.observation(), &mut policy);
            let acting = t.elapsed().saturating_sub(policy.spent - before);
            env_ms.push(sense.as_secs_f64() * 1e3);
            agent_ms.push(acting.as_secs_f64() * 1e3);
            whole_ms.push((sense + t.elapsed()).as_secs_f64() * 1e3);
            if whole_ms.len() >= steps {
                break;
            }
            let t = Instant::now();
            env.step(command)?;
            sense = t.elapsed();
            if env.ended().is_some() {
                break;
            }
        }
        successes += usize::from(env.metrics().success);
        policy_time += policy.spent;
        calls += policy.calls;
    }
    let total = |ms: &[f64]| ms.iter().sum::<f64>() / 1e3;
    let (env_s, agent_s, whole_s) = (total(&env_ms), total(&agent_ms), total(&whole_ms));
    let rate = |s: f64| whole_ms.len() as f64 / s.max(1e-9);
    let context = format!(
        "procedural:{seed} ({floors} floor(s)), {} steps over {runs} episodes ({successes} successes), one thread",
        whole_ms.len()
    );
    Ok(vec![
        Figure::from_ms(
            format!("agent_step_{w}x{h}_whole"),
            whole_ms.clone(),
            Some(1e3 / 150.0),
            format!(
                "{context}; {:.0} steps/s whole step (target 150); render+detector {:.0}%, agent {:.0}%, policy {:.1}%",
                rate(whole_s),
                100.0 * env_s / whole_s.max(1e-9),
                100.0 * agent_s / whole_s.max(1e-9),
                100.0 * policy_time.as_secs_f64() / whole_s.max(1e-9),
            ),
        ),
        Figure::from_ms(
            format!("agent_step_{w}x{h}_env"),
            env_ms,
            None,
            format!(
                "Env::reset/step: motion, render (RGB, depth, ids), sensor depth, detector; {:.0} steps/s alone",
                rate(env_s)
            ),
        ),
        Figure::from_ms(
            format!("agent_step_{w}x{h}_agent"),
            agent_ms,
            None,
            format!(
                "Agent::act without the policy: maps, objects, memory, PoIs, decisions, planner; {:.0} steps/s alone; \
                 the oracle answered {calls} decisions in {:.1} ms in all",
                rate(agent_s),
                policy_time.as_secs_f64() * 1e3
            ),
        ),
    ])
}
