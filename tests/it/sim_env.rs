//! The environment end to end on procedural houses: observations have the
//! camera's sizes, depth is the sensor's (raw depth where in range, 0
//! elsewhere), the pose is the camera's optical centre, the counters and
//! metrics equal a hand walk with the motion model, episodes replay
//! exactly, and the judge agrees with ground truth.

use std::sync::Arc;

use pigeon::agent::{Colour, Command, Label};
use pigeon::scene::Scene;
use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::sim::episode::Episode;
use pigeon::sim::metrics::{EpisodeMetrics, MetricsConfig};
use pigeon::sim::motion::{Action, EndReason, MotionConfig, MotionModel, Walker};
use pigeon::sim::render::{Camera, Layers, Renderer, SceneMesh};
use pigeon::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use pigeon::sim::{Env, EnvConfig, EnvError, Pose};
use pigeon::truth::{GroundTruth, TruthConfig};

struct House {
    scene: Arc<Scene>,
    truth: Arc<GroundTruth>,
    mesh: Arc<SceneMesh>,
    episodes: Vec<Episode>,
}

fn house(seed: u64) -> House {
    let scene = generate(
        seed,
        &ProceduralConfig {
            floors: Some(2),
            ..ProceduralConfig::default()
        },
    );
    let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
    let model = MotionModel::new(&scene, MotionConfig::default()).unwrap();
    let config = SamplerConfig::default();
    let mut balance = CategoryBalance::new(&config.categories, seed);
    let episodes = SceneSampler {
        scene: &scene,
        scene_path: None,
        world: &truth,
        motion: &model,
    }
    .sample(6, &config, seed, &mut balance, || {})
    .episodes;
    assert!(!episodes.is_empty());
    House {
        mesh: Arc::new(SceneMesh::build(&scene)),
        scene: Arc::new(scene),
        truth: Arc::new(truth),
        episodes,
    }
}

/// What a detection says, for comparing runs.
type Seen = (Label, f32, u32);

fn env(h: &House) -> Env {
    Env::new(h.scene.clone(), h.truth.clone(), h.mesh.clone(), &EnvConfig::default()).unwrap()
}

/// A walk that turns, looks, moves into walls and along rooms.
fn commands() -> Vec<Command> {
    use Command::*;
    let mut c = Vec::new();
    for k in 0..60 {
        c.push(match k % 7 {
            0..=2 => MoveForward,
            3 => TurnLeft,
            4 => MoveForward,
            5 if k % 2 == 0 => LookDown,
            5 => LookUp,
            _ => TurnRight,
        });
    }
    c
}

#[test]
fn sim_env_observations_are_the_sensor_view_of_the_pose() {
    let h = house(2);
    let mut env = env(&h);
    let camera = Camera::default();
    let sensor = camera.sensor();
    assert_eq!((sensor.width, sensor.height), (320, 240));
    let mut raw = Renderer::new(&sensor);
    let mut full = Renderer::new(&camera);
    let ep = &h.episodes[0];
    let n = (sensor.width * sensor.height) as usize;
    let mut zeros = 0usize;
    let mut readings = 0usize;
    let mut asked = Vec::new();
    let obs = env.reset(ep).unwrap();
    assert_eq!(obs.depth.len(), n);
    let k = obs.intrinsics;
    assert_eq!((k.width, k.height, k.depth_min, k.depth_max), (320, 240, 0.5, 5.0));
    assert!((k.fx - sensor.focal_px()).abs() < 1e-3 && k.fx == k.fy);
    // the colour image is full size, drawn on request, same field of view
    let kc = obs.rgb.intrinsics();
    assert!(matches!(obs.rgb, Colour::OnRequest(_)));
    assert_eq!((kc.width, kc.height), (640, 480));
    assert_eq!((kc.fx, kc.cx, kc.cy), (2.0 * k.fx, 2.0 * k.cx, 2.0 * k.cy));
    for (step, cmd) in std::iter::once(None)
        .chain(commands().into_iter().map(Some))
        .enumerate()
    {
        if let Some(cmd) = cmd {
            env.step(cmd).unwrap();
        }
        let obs = env.observation();
        let pose = env.pose();
        // the camera pose is the optical centre on top of the feet
        assert_eq!(obs.pose.position, [pose.x, pose.y, pose.z + camera.height_m]);
        assert_eq!((obs.pose.yaw, obs.pose.pitch), (pose.yaw, pose.pitch));
        assert_eq!(env.trajectory().len(), step + 1);
        assert_eq!(*env.trajectory().last().unwrap(), pose);
        // depth: the raw render at the sensor size where in range, 0 elsewhere
        let frame = raw.render(&h.mesh, &pose, Layers::SENSORS);
        for (i, (&d, &r)) in obs.depth.iter().zip(frame.depth).enumerate() {
            if (0.5..=5.0).contains(&r) {
                assert_eq!(d, r, "step {step} pixel {i}");
                readings += 1;
            } else {
                assert_eq!(d, 0.0, "step {step} pixel {i}: raw {r}");
                zeros += 1;
            }
        }
        // detections are of objects in view (or stairs), masks inside the sensor image
        for det in obs.detections {
            assert!((0.0..=1.0).contains(&det.confidence));
            assert!(det.mask.x0 + det.mask.width <= 320 && det.mask.y0 + det.mask.height <= 240);
            if let Label::Object(_) = det.label
                && det.confidence > 0.5
            {
                let on_objects = det
                    .mask
                    .pixels()
                    .filter(|&(x, y)| frame.instance[(y * 320 + x) as usize] != 0)
                    .count();
                assert_eq!(on_objects as u32, det.mask.area());
            }
        }
        // the colour view drawn on request is the full-size render of the
        // pose, to the byte (every few steps: it is the slow part)
        if step % 5 == 0 {
            let colour = full.render(&h.mesh, &pose, Layers::ALL);
            assert_eq!(obs.rgb.pixels(&obs.pose), colour.rgb, "step {step}");
            asked.push((obs.pose, pose));
        }
    }
    assert!(zeros > 0 && readings > 0, "{zeros} zeros, {readings} readings");
    // asked again, newest first: the source's recent images, then older
    // ones it has let go of, are still the renders of their poses
    assert!(asked.len() > 10, "{} views asked", asked.len());
    let obs = env.observation();
    for (k, (camera_pose, pose)) in asked.iter().rev().enumerate() {
        let colour = full.render(&h.mesh, pose, Layers::ALL);
        assert_eq!(obs.rgb.pixels(camera_pose), colour.rgb, "view {k} from the newest");
    }
}

#[test]
fn sim_env_full_size_sensors_when_not_downscaled() {
    let h = house(2);
    let config = EnvConfig {
        camera: Camera {
            sensor_downscale: 1,
            ..Camera::default()
        },
        ..EnvConfig::default()
    };
    let mut env = Env::new(h.scene.clone(), h.truth.clone(), h.mesh.clone(), &config).unwrap();
    let obs = env.reset(&h.episodes[0]).unwrap();
    assert_eq!((obs.intrinsics.width, obs.intrinsics.height), (640, 480));
    assert_eq!(obs.depth.len(), 640 * 480);
    assert_eq!(obs.rgb.intrinsics(), obs.intrinsics);
    let bad = EnvConfig {
        camera: Camera {
            sensor_downscale: 3,
            ..Camera::default()
        },
        ..EnvConfig::default()
    };
    let err = Env::new(h.scene.clone(), h.truth.clone(), h.mesh.clone(), &bad).unwrap_err();
    assert!(err.to_string().contains("sensor_downscale"), "{err}");
}

#[test]
fn sim_env_counters_and_metrics_equal_a_hand_walk() {
    let h = house(3);
    let mut env = env(&h);
    let model = MotionModel::new(&h.scene, MotionConfig::default()).unwrap();
    for ep in &h.episodes {
        env.reset(ep).unwrap();
        let start = model
            .start(&*h.truth, ep.start.floor, ep.start.x, ep.start.y, ep.start.yaw)
            .unwrap();
        assert_eq!(env.pose(), start);
        let mut walker = Walker::new(&model, &*h.truth, start);
        let mut cmds = commands();
        cmds.push(Command::Stop);
        for cmd in cmds {
            let rec = walker.act(Action::from(cmd)).unwrap();
            env.step(cmd).unwrap();
            assert_eq!(env.pose(), rec.state);
            assert_eq!(env.collided(), rec.collided);
        }
        assert_eq!(env.steps(), walker.steps());
        assert_eq!(env.collisions(), walker.collisions());
        assert_eq!(env.path_length(), walker.path_length());
        assert_eq!(env.ended(), Some(EndReason::Stopped));
        let end = *walker.state();
        let dt = h.truth.distance_to(ep.goal_category, end.floor, [end.x, end.y]);
        assert_eq!(env.distance_to_goal(), dt);
        let want = EpisodeMetrics::compute(
            &walker.summary(Some(ep.info.geodesic_distance), dt),
            &MetricsConfig::default(),
        );
        assert_eq!(env.metrics(), want);
        // after STOP every command is refused
        assert!(matches!(
            env.step(Command::MoveForward),
            Err(EnvError::EpisodeOver { index, .. }) if index == walker.steps() + 1
        ));
    }
}

#[test]
fn sim_env_replays_an_episode_exactly_and_refuses_bad_ones() {
    let h = house(2);
    let mut env = env(&h);
    assert!(matches!(env.step(Command::TurnLeft), Err(EnvError::NotStarted)));
    let ep = &h.episodes[1];
    let mut run = || {
        let mut log: Vec<(Pose, Vec<Seen>)> = Vec::new();
        let mut record = |env: &Env| {
            let obs = env.observation();
            let dets = obs
                .detections
                .iter()
                .map(|d| (d.label, d.confidence, d.mask.area()))
                .collect();
            log.push((env.pose(), dets));
        };
        env.reset(ep).unwrap();
        record(&env);
        for cmd in commands() {
            env.step(cmd).unwrap();
            record(&env);
        }
        log
    };
    let a = run();
    let b = run();
    assert_eq!(a, b);
    assert!(a.iter().any(|(_, d)| !d.is_empty()), "nothing was ever detected");

    let mut bad = ep.clone();
    bad.start.x = -100.0;
    let err = env.reset(&bad).unwrap_err();
    assert!(err.to_string().contains(&ep.episode_id), "{err}");
    let mut other = ep.clone();
    other.scene_id = "another".into();
    assert!(matches!(env.reset(&other), Err(EnvError::Episode { .. })));
    let mut absent = ep.clone();
    absent.goal_category = pigeon::scene::Category::BaseballBat;
    if !h.scene.objects().any(|(_, o)| o.category == absent.goal_category) {
        let err = env.reset(&absent).unwrap_err();
        assert!(err.to_string().contains("baseball_bat"), "{err}");
    }
}

#[test]
fn sim_env_step_limit_ends_the_episode() {
    let h = house(2);
    let config = EnvConfig {
        motion: MotionConfig {
            max_steps: 5,
            ..MotionConfig::default()
        },
        ..EnvConfig::default()
    };
    let mut env = Env::new(h.scene.clone(), h.truth.clone(), h.mesh.clone(), &config).unwrap();
    env.reset(&h.episodes[0]).unwrap();
    for _ in 0..5 {
        assert_eq!(env.ended(), None);
        env.step(Command::TurnLeft).unwrap();
    }
    assert_eq!(env.ended(), Some(EndReason::StepLimit));
    assert!(!env.metrics().success && !env.metrics().stopped);
    assert!(env.step(Command::Stop).is_err());
    let bad = EnvConfig {
        success_distance: -1.0,
        ..EnvConfig::default()
    };
    let err = Env::new(h.scene.clone(), h.truth.clone(), h.mesh.clone(), &bad).unwrap_err();
    assert!(matches!(err, EnvError::Config { ref field, .. } if field == "success_distance"));
}

#[test]
fn sim_judge_agrees_with_ground_truth() {
    let h = house(3);
    let mut env = env(&h);
    let judge = env.judge();
    assert_eq!(judge.goal(), None);
    assert_eq!(judge.distance([0.0, 0.0], 0.0), None);
    let camera = Camera::default();
    let mut raw = Renderer::new(&camera);
    let categories: Vec<_> = h.scene.objects().map(|(_, o)| o.category).collect();
    for ep in h.episodes.iter().take(3) {
        env.reset(ep).unwrap();
        let goal = ep.goal_category;
        assert_eq!(judge.goal(), Some(goal));
        let g = *h.truth.geometry();
        let mut checked = 0;
        for floor in 0..h.truth.floor_count() {
            let z = h.scene.floors[floor].elevation;
            assert_eq!(judge.floor_of(z + 0.3), Some(floor));
            let nav = h.truth.floor(floor).navigable();
            for i in (0..g.len()).filter(|&i| nav[i]).step_by(211) {
                let p = g.center_of_index(i);
                assert_eq!(
                    judge.distance(p, z),
                    h.truth.distance_to(goal, floor, p),
                    "floor {floor} cell {i}"
                );
                let on_floor = h.truth.floor_field(goal, floor).unwrap().cell(i).is_some();
                assert_eq!(judge.goal_reachable_on_floor(p, z), on_floor);
                if on_floor {
                    assert!(judge.distance(p, z).is_some());
                }
                checked += 1;
            }
        }
        assert!(checked > 50, "{checked}");
        // a point just off the navigable area snaps within half a metre
        let start = [ep.start.x, ep.start.y];
        let z0 = h.scene.floors[ep.start.floor].elevation;
        let d0 = judge.distance(start, z0).unwrap();
        assert!(
            (d0 - ep.info.geodesic_distance).abs() < 0.01,
            "{d0} vs {}",
            ep.info.geodesic_distance
        );
        assert_eq!(judge.floor_of(z0 + 1.2), None);
        // goal pixels: the instance layer rendered at the camera pose
        for cmd in [
            Command::TurnLeft,
            Command::TurnLeft,
            Command::LookDown,
            Command::TurnLeft,
        ] {
            env.step(cmd).unwrap();
            let pose = env.pose();
            let frame = raw.render(&h.mesh, &pose, Layers::ALL);
            let want = frame
                .instance
                .iter()
                .filter(|&&id| id != 0 && categories[id as usize - 1] == goal)
                .count() as u32;
            assert_eq!(judge.goal_pixels(&env.observation().pose), want);
        }
        assert_eq!(judge.image_pixels(), 640 * 480);
    }
    // a judge follows its env, and clones share it
    let other = judge.clone();
    assert_eq!(other.goal(), judge.goal());
}

/// CPU time of this thread, from the scheduler (the machine is shared,
/// so wall time says little).
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// The target: a whole step (motion, RGB + depth + ids at 640 x 480, sensor
/// depth, detector) at 150 steps/s or more on one core. Run with
/// `cargo test --release --test it sim_env -- --ignored --nocapture`.
#[test]
#[ignore = "timing; run on purpose in release"]
fn sim_env_speed_is_at_least_150_steps_per_second() {
    let h = house(1);
    let mut env = env(&h);
    let cmds = commands();
    let (mut steps, t0, w0) = (0usize, thread_cpu_seconds(), std::time::Instant::now());
    for round in 0..20 {
        env.reset(&h.episodes[round % h.episodes.len()]).unwrap();
        for &cmd in &cmds {
            env.step(cmd).unwrap();
            steps += 1;
        }
    }
    let wall = w0.elapsed().as_secs_f64();
    let cpu = t0.zip(thread_cpu_seconds()).map(|(a, b)| b - a).unwrap_or(wall);
    eprintln!(
        "{steps} steps: {:.0} steps/s on one core ({:.2} ms/step CPU), {:.0} steps/s wall clock",
        steps as f64 / cpu,
        cpu * 1e3 / steps as f64,
        steps as f64 / wall
    );
    assert!(steps as f64 / cpu >= 150.0);
}
