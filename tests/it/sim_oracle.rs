//! Motion and ground truth agree: a greedy walker that follows the goal
//! category's distance field with the six discrete actions reaches the goal
//! (and so succeeds by the metrics) from sampled starts of procedural houses,
//! across floors through stairs. A disagreement (a stair motion cannot climb,
//! a door it cannot pass) shows up as a stuck walker. The walker itself is
//! myopic (12 headings, one step of look-ahead) and gets caught in a few
//! corners where the descent runs along a wall between two headings, so the
//! bar is 90 % rather than all.

use pigeon::scene::procedural::{ProceduralConfig, try_generate};
use pigeon::sim::Pose;
use pigeon::sim::episode::Episode;
use pigeon::sim::metrics::{EpisodeMetrics, MetricsConfig};
use pigeon::sim::motion::{Action, MotionConfig, MotionModel, Walker};
use pigeon::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use pigeon::truth::{GroundTruth, TruthConfig};

/// Turn towards the heading (of the 12 reachable ones) whose forward step
/// lowers the distance most, then step; STOP once inside success distance.
fn greedy_walk(model: &MotionModel, truth: &GroundTruth, ep: &Episode) -> (EpisodeMetrics, bool) {
    let cat = ep.goal_category;
    let dist = |s: &Pose| truth.distance_to(cat, s.floor, [s.x, s.y]);
    let start = model
        .start(truth, ep.start.floor, ep.start.x, ep.start.y, ep.start.yaw)
        .unwrap();
    let mut w = Walker::new(model, truth, start);
    let turn = model.config().turn_angle_deg.to_radians();
    let mut crossed_floors = false;
    while w.end().is_none() {
        let s = *w.state();
        let here = dist(&s).unwrap_or(f32::INFINITY);
        if here <= 0.05 {
            w.act(Action::Stop).unwrap();
            break;
        }
        let mut best: Option<(i32, f32)> = None;
        for k in -5..=6 {
            let probe = Pose {
                yaw: s.yaw + k as f32 * turn,
                ..s
            };
            let (next, hit) = model.apply(truth, &probe, Action::MoveForward);
            if hit {
                continue;
            }
            let d = dist(&next).unwrap_or(f32::INFINITY);
            if d < best.map_or(here - 1e-4, |b| b.1) {
                best = Some((k, d));
            }
        }
        let Some((k, _)) = best else {
            w.act(Action::Stop).unwrap();
            break;
        };
        let action = if k > 0 { Action::TurnLeft } else { Action::TurnRight };
        for _ in 0..k.abs() {
            if w.end().is_none() {
                w.act(action).unwrap();
            }
        }
        if w.end().is_none() {
            w.act(Action::MoveForward).unwrap();
            crossed_floors |= w.state().floor != start.floor;
        }
    }
    let end = *w.state();
    let m = EpisodeMetrics::compute(
        &w.summary(Some(ep.info.geodesic_distance), dist(&end)),
        &MetricsConfig::default(),
    );
    (m, crossed_floors)
}

#[test]
fn a_greedy_walker_reaches_sampled_goals() {
    let mut total = 0;
    let mut successes = 0;
    let mut spl = 0.0;
    let mut crossings = 0;
    for seed in [1u64, 2, 3, 11] {
        let scene = try_generate(
            seed,
            &ProceduralConfig {
                floors: Some(2),
                ..ProceduralConfig::default()
            },
        )
        .unwrap();
        let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        let model = MotionModel::new(&scene, MotionConfig::default()).unwrap();
        let config = SamplerConfig::default();
        let mut balance = CategoryBalance::new(&config.categories, seed);
        let sampler = SceneSampler {
            scene: &scene,
            scene_path: None,
            world: &truth,
            motion: &model,
        };
        let episodes = sampler.sample(15, &config, seed, &mut balance, || {}).episodes;
        for ep in &episodes {
            let (m, crossed) = greedy_walk(&model, &truth, ep);
            total += 1;
            successes += usize::from(m.success);
            spl += m.spl;
            crossings += usize::from(crossed && m.success);
            if !m.success {
                eprintln!("{}: {} failed: {m:?}", ep.episode_id, ep.goal_category);
            }
        }
    }
    let rate = successes as f32 / total as f32;
    eprintln!(
        "greedy walker: {successes}/{total} successes, mean SPL {:.3}, {crossings} across floors",
        spl / total as f32
    );
    assert!(rate >= 0.9, "success rate {rate}");
    assert!(crossings >= 1, "no successful episode climbed or descended a stair");
}
