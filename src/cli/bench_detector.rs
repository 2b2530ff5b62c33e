//! `pigeon bench detector`: what the simulated detector reports about goals
//! over walks through procedural houses, and what it costs per frame.
//!
//! Each sampled episode is walked by a greedy ground-truth walker (a full
//! look-around at the start, then down the goal category's distance field
//! until the goal region), and every view on the way is rendered at the
//! sensor size and run through the detector, seeded with the episode's seed
//! as an env does. A detection labelled with the goal category is sorted by
//! the instance under its mask: a real goal, a look-alike (an instance of
//! another category) or a false positive (structure). The figures are the
//! calibration docs/detector.md records: per episode the highest goal
//! confidence a real goal got, per look-alike instance the highest goal
//! confidence it got, each as a histogram.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;

use crate::agent::Label;
use crate::scene::Category;
use crate::scene::procedural::{ProceduralConfig, try_generate};
use crate::sim::Pose;
use crate::sim::detector::{Detector, DetectorConfig};
use crate::sim::episode::Episode;
use crate::sim::motion::{Action, MotionConfig, MotionModel};
use crate::sim::render::{Camera, Layers, Renderer, SceneMesh};
use crate::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use crate::truth::{GroundTruth, TruthConfig};

/// Arguments of `pigeon bench detector`.
#[derive(Debug, Args)]
pub struct DetectorBenchArgs {
    /// First procedural house seed.
    #[arg(long, default_value_t = 100)]
    pub house_seed: u64,
    /// Procedural houses to walk through.
    #[arg(long, default_value_t = 30, value_parser = clap::value_parser!(u64).range(1..))]
    pub houses: u64,
    /// Episodes sampled per house.
    #[arg(long, default_value_t = 6, value_parser = clap::value_parser!(u64).range(1..))]
    pub episodes: u64,
    /// Seed of the episode sampler.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// Confidence bins of the histograms: the agent's tau_sus (0.25) and
/// tau_target (0.70) are bin edges.
const EDGES: [f32; 6] = [0.0, 0.25, 0.45, 0.70, 0.85, 1.0];

/// Counts of confidences per bin of [`EDGES`].
#[derive(Debug, Default, Clone)]
struct Histogram {
    bins: [u64; EDGES.len() - 1],
}

impl Histogram {
    fn add(&mut self, c: f32) {
        let k = EDGES[1..EDGES.len() - 1].iter().take_while(|&&e| c >= e).count();
        self.bins[k] += 1;
    }

    fn total(&self) -> u64 {
        self.bins.iter().sum()
    }

    /// Share in [0.25, 0.70) and at or above 0.70.
    fn shares(&self) -> (f64, f64) {
        let n = self.total().max(1) as f64;
        (
            (self.bins[1] + self.bins[2]) as f64 / n,
            (self.bins[3] + self.bins[4]) as f64 / n,
        )
    }

    fn print(&self, label: &str) {
        let n = self.total();
        let cells: Vec<String> = self
            .bins
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                format!(
                    "[{:.2},{:.2}{} {:>5.1}%",
                    EDGES[k],
                    EDGES[k + 1],
                    if k + 2 == EDGES.len() { "]" } else { ")" },
                    100.0 * c as f64 / n.max(1) as f64
                )
            })
            .collect();
        let (mid, high) = self.shares();
        println!(
            "{label:<44} n={n:>6}  {}  | in [0.25,0.70): {:.1}%, >= 0.70: {:.1}%",
            cells.join("  "),
            100.0 * mid,
            100.0 * high
        );
    }
}

/// CPU time consumed by the calling thread (Linux `schedstat`), so the
/// figure holds on a busy machine; wall clock where it is not available.
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// The views of one episode: a look-around at the start, then a greedy
/// descent of the goal category's distance field (the heading of the 12
/// whose forward step lowers it most), until the goal region or the step
/// limit.
fn walk(model: &MotionModel, truth: &GroundTruth, ep: &Episode) -> Result<Vec<Pose>> {
    let cat = ep.goal_category;
    let dist = |s: &Pose| truth.distance_to(cat, s.floor, [s.x, s.y]).unwrap_or(f32::INFINITY);
    let mut pose = model.start(truth, ep.start.floor, ep.start.x, ep.start.y, ep.start.yaw)?;
    let turn = model.config().turn_angle_deg.to_radians();
    let turns = (std::f32::consts::TAU / turn).round() as usize;
    let mut views = vec![pose];
    for _ in 0..turns {
        pose = model.apply(truth, &pose, Action::TurnLeft).0;
        views.push(pose);
    }
    for _ in 0..model.config().max_steps {
        let here = dist(&pose);
        if here <= 0.05 {
            break;
        }
        let mut best: Option<(i32, f32)> = None;
        for k in -5..=6 {
            let probe = Pose {
                yaw: pose.yaw + k as f32 * turn,
                ..pose
            };
            let (next, hit) = model.apply(truth, &probe, Action::MoveForward);
            let d = dist(&next);
            if !hit && d < best.map_or(here - 1e-4, |b| b.1) {
                best = Some((k, d));
            }
        }
        let Some((k, _)) = best else { break };
        let action = if k > 0 { Action::TurnLeft } else { Action::TurnRight };
        for _ in 0..k.abs() {
            pose = model.apply(truth, &pose, action).0;
            views.push(pose);
        }
        pose = model.apply(truth, &pose, Action::MoveForward).0;
        views.push(pose);
    }
    Ok(views)
}

/// What the walks showed.
#[derive(Default)]
struct Tally {
    episodes: u64,
    /// Episodes in which some real goal was reported as the goal.
    goal_seen: u64,
    frames: u64,
    detections: u64,
    detect_seconds: f64,
    /// Per episode, the highest goal confidence of a real goal.
    real_max: Histogram,
    /// Per episode and goal category.
    real_max_by_goal: BTreeMap<Category, Histogram>,
    /// Every goal-labelled detection of a real goal.
    real_all: Histogram,
    /// Per look-alike instance and episode, its highest goal confidence.
    lookalike_max: Histogram,
    /// Every goal-labelled detection of a look-alike.
    lookalike_all: Histogram,
    /// Look-alike instances whose highest goal confidence beat their highest
    /// confidence as their own category (so the goal label leads).
    lookalike_leads: u64,
    /// Look-alike instances reported as the goal, by their own category.
    lookalike_by_category: BTreeMap<Category, u64>,
    false_positives: Histogram,
}

pub fn run(args: &DetectorBenchArgs) -> Result<()> {
    let camera = Camera::default();
    let sensor = camera.sensor();
    let config = DetectorConfig::default().at_downscale(camera.sensor_downscale);
    let sampler_config = SamplerConfig {
        min_distance: 1.5,
        ..SamplerConfig::default()
    };
    let mut renderer = Renderer::new(&sensor);
    let mut tally = Tally::default();
    let mut out = Vec::new();
    let started = Instant::now();
    for house in args.house_seed..args.house_seed + args.houses {
        let Ok(scene) = try_generate(house, &ProceduralConfig::default()) else {
            continue;
        };
        let truth = GroundTruth::build(&scene, &TruthConfig::default())?;
        let mesh = SceneMesh::build(&scene);
        let model = MotionModel::new(&scene, MotionConfig::default())?;
        let categories: Vec<Category> = scene.objects().map(|(_, o)| o.category).collect();
        let mut detector = Detector::for_scene(&config, &scene)?;
        let mut balance = CategoryBalance::new(&sampler_config.categories, args.seed ^ house);
        let sampler = SceneSampler {
            scene: &scene,
            scene_path: None,
            world: &truth,
            motion: &model,
        };
        let episodes = sampler
            .sample(
                args.episodes as usize,
                &sampler_config,
                args.seed ^ house,
                &mut balance,
                || {},
            )
            .episodes;
        for ep in &episodes {
            let goal = ep.goal_category;
            detector.reset(ep.seed);
            tally.episodes += 1;
            let mut real_best: Option<f32> = None;
            // per instance: (best as the goal, best as its own category)
            let mut lookalikes: BTreeMap<u32, (f32, f32)> = BTreeMap::new();
            for pose in walk(&model, &truth, ep)? {
                let frame = renderer.render(&mesh, &pose, Layers::PERCEPTION);
                let t0 = thread_cpu_seconds();
                let t = Instant::now();
                detector.detect(&frame, &mut out);
                tally.detect_seconds += match (thread_cpu_seconds(), t0) {
                    (Some(b), Some(a)) => b - a,
                    _ => t.elapsed().as_secs_f64(),
                };
                tally.frames += 1;
                tally.detections += out.len() as u64;
                for det in &out {
                    let Label::Object(label) = det.label else { continue };
                    let Some((x, y)) = det.mask.pixels().next() else {
                        continue;
                    };
                    let id = frame.instance[(y * frame.width + x) as usize];
                    let own = id.checked_sub(1).and_then(|k| categories.get(k as usize)).copied();
                    match own {
                        None if label == goal => tally.false_positives.add(det.confidence),
                        None => {}
                        Some(c) if c == goal && label == goal => {
                            tally.real_all.add(det.confidence);
                            real_best = Some(real_best.map_or(det.confidence, |b: f32| b.max(det.confidence)));
                        }
                        Some(c) if c == goal => {}
                        Some(c) => {
                            let entry = lookalikes.entry(id).or_insert((-1.0, -1.0));
                            if label == goal {
                                tally.lookalike_all.add(det.confidence);
                                entry.0 = entry.0.max(det.confidence);
                            } else if label == c {
                                entry.1 = entry.1.max(det.confidence);
                            }
                        }
                    }
                }
            }
            if let Some(best) = real_best {
                tally.goal_seen += 1;
                tally.real_max.add(best);
                tally.real_max_by_goal.entry(goal).or_default().add(best);
            }
            for (id, (as_goal, as_own)) in lookalikes {
                if as_goal >= 0.0 {
                    tally.lookalike_max.add(as_goal);
                    tally.lookalike_leads += u64::from(as_goal > as_own);
                    *tally
                        .lookalike_by_category
                        .entry(categories[id as usize - 1])
                        .or_default() += 1;
                }
            }
        }
    }
    if tally.frames == 0 {
        bail!("no episode could be sampled in the {} houses", args.houses);
    }
    println!(
        "{} houses from seed {}, {} episodes, {} views at {}x{} ({:.0} s)",
        args.houses,
        args.house_seed,
        tally.episodes,
        tally.frames,
        sensor.width,
        sensor.height,
        started.elapsed().as_secs_f64()
    );
    println!(
        "detector: {:.1} us per view on one core, {:.2} detections per view",
        1e6 * tally.detect_seconds / tally.frames as f64,
        tally.detections as f64 / tally.frames as f64
    );
    println!(
        "episodes whose goal was reported as the goal: {} of {}",
        tally.goal_seen, tally.episodes
    );
    tally.real_max.print("real goal, highest per episode");
    for (goal, h) in &tally.real_max_by_goal {
        h.print(&format!("  goal {}", goal.name()));
    }
    tally.real_all.print("real goal, every detection");
    tally
        .lookalike_max
        .print("look-alike as the goal, highest per instance");
    tally.lookalike_all.print("look-alike as the goal, every detection");
    let n = tally.lookalike_max.total();
    println!(
        "look-alike instances whose goal label beat their own: {} of {} ({:.1}%)",
        tally.lookalike_leads,
        n,
        100.0 * tally.lookalike_leads as f64 / n.max(1) as f64
    );
    let by: Vec<String> = tally
        .lookalike_by_category
        .iter()
        .map(|(c, k)| format!("{} {k}", c.name()))
        .collect();
    println!("look-alike instances by their own category: {}", by.join(", "));
    tally.false_positives.print("false positive labelled as the goal");
    Ok(())
}
