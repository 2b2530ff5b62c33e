//! Procedural houses over many seeds: structurally valid, homelike, all HM3D
//! goal categories present, deterministic, and within the limits.

use std::collections::HashSet;

use pigeon::scene::geometry::convex_overlap;
use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::scene::{Category, HM3D_GOALS, RoomType, Scene, validate};
use rayon::prelude::*;

const SEEDS: u64 = 600;

fn check_house(scene: &Scene) -> Result<(), String> {
    validate(scene).map_err(|e| e.to_string())?;
    let rooms: usize = scene.floors.iter().map(|f| f.rooms.len()).sum();
    if !(3..=12).contains(&rooms) {
        return Err(format!("{rooms} rooms"));
    }
    if !(1..=3).contains(&scene.floors.len()) || scene.stairs.len() + 1 != scene.floors.len() {
        return Err(format!("{} floors, {} stairs", scene.floors.len(), scene.stairs.len()));
    }
    for (k, floor) in scene.floors.iter().enumerate() {
        let area: f32 = floor
            .rooms
            .iter()
            .map(|r| pigeon::scene::geometry::signed_area(&r.polygon))
            .sum();
        if !(39.5..=250.5).contains(&area) {
            return Err(format!("floor {k} area {area}"));
        }
        for w in &floor.walls {
            if !(0.0999..=0.1501).contains(&w.thickness) || !(2.5999..=2.8001).contains(&w.height) {
                return Err(format!("wall {} thickness {} height {}", w.id, w.thickness, w.height));
            }
            for o in &w.openings {
                if o.kind == pigeon::scene::OpeningKind::Door {
                    let width = o.end - o.start;
                    if !(0.79..=1.01).contains(&width) || !(1.99..=2.11).contains(&o.top) {
                        return Err(format!("door on {} is {width} x {}", w.id, o.top));
                    }
                }
            }
        }
        for r in &floor.rooms {
            let xs: Vec<f32> = r.polygon.iter().map(|p| p[0]).collect();
            let ys: Vec<f32> = r.polygon.iter().map(|p| p[1]).collect();
            let w = xs.iter().cloned().fold(f32::MIN, f32::max) - xs.iter().cloned().fold(f32::MAX, f32::min);
            let h = ys.iter().cloned().fold(f32::MIN, f32::max) - ys.iter().cloned().fold(f32::MAX, f32::min);
            let min_w = if r.room_type == RoomType::Hallway { 1.65 } else { 2.19 };
            if w.min(h) < min_w {
                return Err(format!("room {} is {w:.2} x {h:.2}", r.id));
            }
        }
        // pieces never overlap one another
        for (i, a) in floor.objects.iter().enumerate() {
            for b in &floor.objects[i + 1..] {
                if convex_overlap(&a.footprint(), &b.footprint(), 1e-3) {
                    return Err(format!("{} overlaps {}", a.id, b.id));
                }
            }
        }
    }
    for s in &scene.stairs {
        let step = s.rise / s.steps as f32;
        let slope = (s.rise / s.run).atan().to_degrees();
        if !(0.15..=0.18).contains(&step) || !(30.0..=37.0).contains(&slope) || !(0.9..=1.1).contains(&s.width) {
            return Err(format!("stair {}: step {step}, slope {slope}, width {}", s.id, s.width));
        }
    }
    Ok(())
}

#[test]
fn scene_generated_houses_are_valid_over_many_seeds() {
    let cfg = ProceduralConfig::default();
    let failures: Vec<String> = (0..SEEDS)
        .into_par_iter()
        .filter_map(|seed| {
            check_house(&generate(seed, &cfg))
                .err()
                .map(|e| format!("seed {seed}: {e}"))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} bad houses:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn scene_hm3d_goals_are_in_every_house_with_four_rooms() {
    let cfg = ProceduralConfig::default();
    let results: Vec<(usize, bool, usize)> = (0..SEEDS)
        .into_par_iter()
        .map(|seed| {
            let s = generate(seed, &cfg);
            let cats: HashSet<Category> = s.objects().map(|(_, o)| o.category).collect();
            let rooms = s.floors.iter().map(|f| f.rooms.len()).sum();
            let chairs = s.objects().filter(|(_, o)| o.category == Category::Chair).count();
            (rooms, HM3D_GOALS.iter().all(|c| cats.contains(c)), chairs)
        })
        .collect();
    for (seed, (rooms, all, chairs)) in results.iter().enumerate() {
        if *rooms >= 4 {
            assert!(all, "seed {seed}: a {rooms}-room house misses an HM3D goal category");
        }
        assert!(*chairs >= 2, "seed {seed}: only {chairs} chairs");
    }
    let share = results.iter().filter(|r| r.1).count() as f64 / results.len() as f64;
    assert!(share >= 0.9, "only {:.1} % of houses hold all six goals", share * 100.0);
}

#[test]
fn scene_generation_is_deterministic_and_varied() {
    let cfg = ProceduralConfig::default();
    for seed in [0u64, 7, 123_456_789] {
        assert_eq!(generate(seed, &cfg), generate(seed, &cfg));
    }
    let floors: HashSet<usize> = (0..60).map(|s| generate(s, &cfg).floors.len()).collect();
    assert_eq!(floors.len(), 3, "floor counts drawn: {floors:?}");
    assert_ne!(generate(1, &cfg), generate(2, &cfg));
}

#[test]
fn scene_floors_option_is_obeyed() {
    for floors in 1..=3u32 {
        let cfg = ProceduralConfig {
            floors: Some(floors),
            ..ProceduralConfig::default()
        };
        for seed in 0..40 {
            let s = generate(seed, &cfg);
            assert_eq!(s.floors.len(), floors as usize, "seed {seed}");
            check_house(&s).unwrap_or_else(|e| panic!("seed {seed} floors {floors}: {e}"));
        }
    }
}

#[test]
fn scene_config_parses_from_toml_and_rejects_bad_values() {
    let cfg = ProceduralConfig::from_toml("floors = 2\nrooms = { min = 6, max = 9 }\nclutter = 0.2\n").unwrap();
    assert_eq!(cfg.floors, Some(2));
    assert_eq!((cfg.rooms.min, cfg.rooms.max), (6, 9));
    for seed in 0..20 {
        let s = generate(seed, &cfg);
        let rooms: usize = s.floors.iter().map(|f| f.rooms.len()).sum();
        assert!((6..=9).contains(&rooms), "seed {seed}: {rooms} rooms");
    }
    let err = ProceduralConfig::from_toml("floors = 4\n").unwrap_err();
    assert_eq!(err.field, "floors");
    let err = ProceduralConfig::from_toml("rooms = { min = 2, max = 5 }\n").unwrap_err();
    assert_eq!(err.field, "rooms");
    let err = ProceduralConfig::from_toml("colour = 3\n").unwrap_err();
    assert!(err.message.contains("colour"), "{}", err.message);
}

/// The property test of the issue: every house over many seeds passes
/// structural validation and ground truth's reachability checks (all rooms
/// reachable on foot, every object's goal region reachable, floors joined).
#[test]
fn scene_generated_houses_pass_ground_truth_checks() {
    use pigeon::truth::{GroundTruth, TruthConfig, check_scene};
    let cfg = ProceduralConfig::default();
    let truth = TruthConfig::default();
    let failures: Vec<String> = (0..SEEDS)
        .into_par_iter()
        .filter_map(|seed| {
            let scene = generate(seed, &cfg);
            if let Err(e) = validate(&scene) {
                return Some(format!("seed {seed}: {e}"));
            }
            let gt = match GroundTruth::build(&scene, &truth) {
                Ok(gt) => gt,
                Err(e) => return Some(format!("seed {seed}: ground truth: {e}")),
            };
            let report = check_scene(&scene, &gt);
            (!report.is_ok()).then(|| format!("seed {seed}: {report}"))
        })
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {SEEDS} houses fail:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
