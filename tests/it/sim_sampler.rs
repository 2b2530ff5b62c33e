//! The episode sampler on a hand-built world: an open 8 x 6 m room with goal
//! objects, distances = Euclidean distance to the 1 m goal region.

use std::collections::HashMap;

use pigeon::scene::{Category, Floor, Object, Room, RoomType, Scene, SceneSource};
use pigeon::sim::episode::{Episode, read_episodes, write_episodes};
use pigeon::sim::motion::{MotionConfig, MotionModel};
use pigeon::sim::sampler::{CategoryBalance, SamplerConfig, SceneSampler};
use pigeon::sim::world::{GoalDistance, NavigableMap};

fn object(id: &str, category: Category, x: f32, y: f32) -> Object {
    Object {
        id: id.into(),
        category,
        center: [x, y, 0.4],
        size: [0.6, 0.6, 0.8],
        yaw: 0.0,
        shape: None,
        source_type: None,
    }
}

fn room_scene(id: &str) -> Scene {
    Scene {
        format_version: 1,
        id: id.into(),
        source: SceneSource::Native,
        floors: vec![Floor {
            elevation: 0.0,
            ceiling_height: 2.5,
            rooms: vec![Room {
                id: "r0".into(),
                room_type: RoomType::LivingRoom,
                polygon: vec![[0.0, 0.0], [8.0, 0.0], [8.0, 6.0], [0.0, 6.0]],
            }],
            walls: vec![],
            objects: vec![
                object("chair_1", Category::Chair, 1.0, 1.0),
                object("sofa_1", Category::Sofa, 7.0, 5.0),
                object("bed_1", Category::Bed, 7.0, 1.0),
                object("plant_1", Category::Plant, 1.0, 5.0),
            ],
        }],
        stairs: vec![],
    }
}

/// Navigable: inside the room by 0.18 m and outside every object box grown by
/// 0.18 m. Distance: to the nearest object box minus 1 m (the goal region);
/// beds are unreachable (as if walled in).
struct RoomWorld {
    scene: Scene,
}

impl NavigableMap for RoomWorld {
    fn is_navigable(&self, floor: usize, p: [f32; 2]) -> bool {
        let r = 0.18;
        floor == 0
            && (r..=8.0 - r).contains(&p[0])
            && (r..=6.0 - r).contains(&p[1])
            && self.scene.floors[0].objects.iter().all(|o| box_distance(o, p) > r)
    }
}

impl GoalDistance for RoomWorld {
    fn distance_to(&self, category: Category, floor: usize, p: [f32; 2]) -> Option<f32> {
        if floor != 0 || category == Category::Bed || !self.is_navigable(floor, p) {
            return None;
        }
        self.scene.floors[0]
            .objects
            .iter()
            .filter(|o| o.category == category)
            .map(|o| (box_distance(o, p) - 1.0).max(0.0))
            .reduce(f32::min)
    }
}

fn box_distance(o: &Object, p: [f32; 2]) -> f32 {
    let ex = ((p[0] - o.center[0]).abs() - o.size[0] / 2.0).max(0.0);
    let ey = ((p[1] - o.center[1]).abs() - o.size[1] / 2.0).max(0.0);
    (ex * ex + ey * ey).sqrt()
}

fn sample(scene_ids: &[&str], count_each: usize, seed: u64, config: &SamplerConfig) -> Vec<Episode> {
    let mut balance = CategoryBalance::new(&config.categories, seed);
    let mut out = Vec::new();
    for id in scene_ids {
        let world = RoomWorld { scene: room_scene(id) };
        let motion = MotionModel::new(&world.scene, MotionConfig::default()).unwrap();
        let sampler = SceneSampler {
            scene: &world.scene,
            scene_path: Some(format!("{id}.json")),
            world: &world,
            motion: &motion,
        };
        let got = sampler.sample(count_each, config, seed, &mut balance, || {});
        assert_eq!(got.dropped, vec![Category::Bed], "the walled-in bed is dropped");
        out.extend(got.episodes);
    }
    out
}

#[test]
fn starts_are_navigable_and_far_enough() {
    let config = SamplerConfig {
        min_distance: 2.0,
        max_distance: Some(5.0),
        ..SamplerConfig::default()
    };
    let episodes = sample(&["a"], 40, 7, &config);
    assert_eq!(episodes.len(), 40);
    let world = RoomWorld { scene: room_scene("a") };
    for e in &episodes {
        assert!(world.is_navigable(e.start.floor, [e.start.x, e.start.y]));
        let d = world.distance_to(e.goal_category, 0, [e.start.x, e.start.y]).unwrap();
        assert!((d - e.info.geodesic_distance).abs() < 1e-6);
        assert!((2.0..=5.0).contains(&d), "{d}");
        // The straight line to the nearest goal box, measured here from
        // the scene (not from the fixture's distance, which is derived
        // from the same boxes and would agree with a wrong box or object).
        let nearest_box = world.scene.floors[0]
            .objects
            .iter()
            .filter(|o| o.category == e.goal_category)
            .map(|o| box_distance(o, [e.start.x, e.start.y]))
            .fold(f32::INFINITY, f32::min);
        assert!(
            (e.info.object_euclidean_distance - nearest_box).abs() < 1e-4,
            "object_euclidean_distance {} vs the nearest {:?} box at {nearest_box}",
            e.info.object_euclidean_distance,
            e.goal_category
        );
        assert_eq!(e.info.start_room_type, Some(RoomType::LivingRoom));
        assert!(e.seed < (1u64 << 53));
        assert!(e.validate().is_ok());
    }
}

#[test]
fn only_present_reachable_categories_and_balanced() {
    let episodes = sample(&["a", "b", "c"], 10, 1, &SamplerConfig::default());
    assert_eq!(episodes.len(), 30);
    let mut counts: HashMap<Category, usize> = HashMap::new();
    for e in &episodes {
        *counts.entry(e.goal_category).or_default() += 1;
    }
    // chair, sofa, plant present and reachable; bed unreachable; toilet, tv absent.
    let mut keys: Vec<_> = counts.keys().copied().collect();
    keys.sort();
    assert_eq!(keys, vec![Category::Chair, Category::Plant, Category::Sofa]);
    assert!(counts.values().all(|&n| n == 10), "{counts:?}");
    let ids: std::collections::HashSet<_> = episodes.iter().map(|e| e.episode_id.clone()).collect();
    assert_eq!(ids.len(), 30, "episode ids are unique");
}

#[test]
fn deterministic_for_a_seed() {
    let config = SamplerConfig::default();
    let a = sample(&["a", "b"], 12, 42, &config);
    let b = sample(&["a", "b"], 12, 42, &config);
    assert_eq!(a, b);
    let c = sample(&["a", "b"], 12, 43, &config);
    assert_ne!(a, c);
}

#[test]
fn jsonl_round_trip_and_errors_name_the_line() {
    let episodes = sample(&["a"], 5, 3, &SamplerConfig::default());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("episodes.jsonl");
    write_episodes(&path, &episodes).unwrap();
    assert_eq!(read_episodes(&path).unwrap(), episodes);
    assert!(!dir.path().join("episodes.jsonl.tmp").exists());

    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("{\"episode_id\": \"x\"}\n");
    std::fs::write(&path, text).unwrap();
    let err = format!("{:#}", read_episodes(&path).unwrap_err());
    assert!(err.contains("line 6") && err.contains("missing field"), "{err}");

    let mut bad = episodes[0].clone();
    bad.format_version = 99;
    write_episodes(&path, &[bad]).unwrap();
    let err = format!("{:#}", read_episodes(&path).unwrap_err());
    assert!(err.contains("line 1") && err.contains("format_version 99"), "{err}");
}

/// `floors = cross` draws only starts on a floor without the goal
/// category, `same` only starts on a floor with it (two- and three-floor
/// procedural houses).
#[test]
fn floor_kind_keeps_the_goal_off_or_on_the_start_floor() {
    use pigeon::scene::procedural::{ProceduralConfig, generate};
    use pigeon::sim::sampler::FloorKind;
    use pigeon::truth::{GroundTruth, TruthConfig};
    let mut cross = 0;
    for seed in [1u64, 16, 21] {
        let scene = generate(seed, &ProceduralConfig::default());
        assert!(scene.floors.len() >= 2, "procedural:{seed} has one floor");
        let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        let motion = MotionModel::new(&scene, MotionConfig::default()).unwrap();
        let sampler = SceneSampler {
            scene: &scene,
            scene_path: None,
            world: &truth,
            motion: &motion,
        };
        for (kind, goal_here) in [(FloorKind::Cross, false), (FloorKind::Same, true)] {
            let config = SamplerConfig {
                floors: kind,
                ..SamplerConfig::default()
            };
            let mut balance = CategoryBalance::new(&config.categories, 1);
            let got = sampler.sample(6, &config, 1, &mut balance, || {});
            for e in &got.episodes {
                let on_start = scene.floors[e.start.floor]
                    .objects
                    .iter()
                    .any(|o| o.category == e.goal_category);
                assert_eq!(on_start, goal_here, "{kind:?}: {}", e.episode_id);
            }
            if kind == FloorKind::Cross {
                cross += got.episodes.len();
            }
        }
    }
    assert!(cross > 0, "no cross-floor episode was drawn");
}

#[test]
fn config_validation() {
    assert!(
        SamplerConfig {
            min_distance: -1.0,
            ..SamplerConfig::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        SamplerConfig {
            max_distance: Some(0.5),
            ..SamplerConfig::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        SamplerConfig {
            categories: vec![],
            ..SamplerConfig::default()
        }
        .validate()
        .is_err()
    );
    let c: SamplerConfig = toml::from_str("min_distance = 3.0\ncategories = [\"chair\", \"sofa\"]").unwrap();
    assert_eq!(c.categories, vec![Category::Chair, Category::Sofa]);
}
