//! Native scene JSON: exact round trips, and errors that name the file and
//! the field.

use std::path::Path;

use pigeon::scene::native::{self, from_str, load, save, to_string};
use pigeon::scene::procedural::{ProceduralConfig, generate};
use pigeon::scene::{Category, Scene, SceneError};
use proptest::prelude::*;

fn fixture(name: &str) -> Scene {
    load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/scenes").join(name)).unwrap()
}

#[test]
fn scene_generated_scenes_round_trip_exactly() {
    let cfg = ProceduralConfig::default();
    for seed in 0..200 {
        let scene = generate(seed, &cfg);
        let text = to_string(&scene).unwrap();
        let back = from_str(&text).unwrap();
        assert_eq!(back, scene, "seed {seed}");
        // bit-exact floats, not just equal ones
        assert_eq!(to_string(&back).unwrap(), text, "seed {seed}");
    }
}

fn arbitrary_floats(values: Vec<f32>) -> Scene {
    // only the serde layer: the values are not a sound scene
    let mut scene = fixture("two-room-house.json");
    let mut it = values.into_iter().cycle();
    for floor in &mut scene.floors {
        for o in &mut floor.objects {
            o.center = [it.next().unwrap(), it.next().unwrap(), it.next().unwrap()];
            o.size = [it.next().unwrap(), it.next().unwrap(), it.next().unwrap()];
            o.yaw = it.next().unwrap();
        }
        for room in &mut floor.rooms {
            for v in &mut room.polygon {
                *v = [it.next().unwrap(), it.next().unwrap()];
            }
        }
    }
    scene
}

proptest! {
    #[test]
    fn scene_any_finite_f32_survives_serde(values in prop::collection::vec(
        any::<f32>().prop_filter("finite", |v| v.is_finite()), 1..64)) {
        let scene = arbitrary_floats(values);
        let text = serde_json::to_string(&scene).unwrap();
        let back: Scene = serde_json::from_str(&text).unwrap();
        prop_assert_eq!(&back, &scene);
        for (a, b) in back.objects().zip(scene.objects()) {
            prop_assert_eq!(a.1.yaw.to_bits(), b.1.yaw.to_bits());
        }
    }
}

#[test]
fn scene_fixtures_load_and_round_trip() {
    for name in ["two-room-house.json", "two-floor-house.json"] {
        let scene = fixture(name);
        assert_eq!(from_str(&to_string(&scene).unwrap()).unwrap(), scene, "{name}");
    }
    let two = fixture("two-floor-house.json");
    assert_eq!(two.floors.len(), 2);
    assert_eq!(two.stairs.len(), 1);
}

#[test]
fn scene_save_writes_atomically_and_loads_back() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("house.json");
    let scene = generate(3, &ProceduralConfig::default());
    save(&scene, &path).unwrap();
    assert_eq!(load(&path).unwrap(), scene);
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporary file is left: {names:?}");

    // an invalid scene is refused and the existing file stays untouched
    let mut bad = scene.clone();
    bad.floors[0].rooms[0].polygon.truncate(2);
    let err = save(&bad, &path).unwrap_err().to_string();
    assert!(err.contains("house.json") && err.contains("polygon"), "{err}");
    assert_eq!(load(&path).unwrap(), scene);
}

fn parse_error(text: &str) -> SceneError {
    native::parse(text, "bad.json").unwrap_err()
}

#[test]
fn scene_errors_name_the_file_and_field() {
    let good = to_string(&fixture("two-room-house.json")).unwrap();

    let missing = good.replacen("\"room_type\": \"bedroom\",", "", 1);
    let err = parse_error(&missing).to_string();
    assert!(
        err.starts_with("bad.json: at `floors[0].rooms[1]`") && err.contains("room_type"),
        "{err}"
    );

    let wrong_type = good.replacen("\"thickness\": 0.12", "\"thickness\": \"thin\"", 1);
    let err = parse_error(&wrong_type).to_string();
    assert!(err.contains("floors[0].walls[0].thickness"), "{err}");

    let unknown_cat = good.replacen("\"category\": \"sofa\"", "\"category\": \"hammock\"", 1);
    let err = parse_error(&unknown_cat).to_string();
    assert!(
        err.contains("floors[0].objects[0].category") && err.contains("hammock"),
        "{err}"
    );

    let unknown_field = good.replacen("\"yaw\":", "\"colour\": 1, \"yaw\":", 1);
    let err = parse_error(&unknown_field).to_string();
    assert!(err.contains("colour"), "{err}");

    let newer = good.replacen("\"format_version\": 1", "\"format_version\": 7", 1);
    let newer = newer.replacen("\"floors\":", "\"future_field\": true, \"floors\":", 1);
    match parse_error(&newer) {
        SceneError::UnsupportedVersion { found: 7, .. } => {}
        other => panic!("{other}"),
    }

    let err = parse_error("{\"format_version\": 1,").to_string();
    assert!(err.starts_with("bad.json:"), "{err}");

    let err = load(Path::new("/nonexistent/house.json")).unwrap_err().to_string();
    assert!(err.contains("/nonexistent/house.json"), "{err}");
}

#[test]
fn scene_validation_names_item_and_field() {
    let base = fixture("two-floor-house.json");
    let problem = |f: &dyn Fn(&mut Scene)| {
        let mut s = base.clone();
        f(&mut s);
        let err = pigeon::scene::validate(&s).unwrap_err();
        err.issues.iter().map(|i| i.to_string()).collect::<Vec<_>>().join("\n")
    };
    let e = problem(&|s| s.floors[0].rooms[1].id = "f0_hall".into());
    assert!(e.contains("floors[0].rooms[1] (f0_hall): field `id`"), "{e}");
    let e = problem(&|s| s.floors[0].rooms[0].polygon.reverse());
    assert!(e.contains("clockwise"), "{e}");
    let e = problem(&|s| s.floors[0].rooms[0].polygon = vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 1.0]]);
    assert!(e.contains("self-intersecting"), "{e}");
    let e = problem(&|s| s.floors[0].rooms[0].polygon = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
    assert!(e.contains("degenerate"), "{e}");
    let e = problem(&|s| s.floors[0].walls[0].openings[0].end = 99.0);
    assert!(
        e.contains("floors[0].walls[0] (f0_south): field `openings[0].start/end`"),
        "{e}"
    );
    let e = problem(&|s| s.floors[0].walls[2].openings[0].bottom = 0.5);
    assert!(e.contains("openings[0].bottom"), "{e}");
    let e = problem(&|s| s.stairs[0].upper_floor = 2);
    assert!(e.contains("stairs[0] (stair): field `upper_floor`"), "{e}");
    let e = problem(&|s| s.stairs[0].rise = 2.0);
    assert!(e.contains("field `rise`"), "{e}");
    let e = problem(&|s| s.floors[0].objects[0].center[0] = 20.0);
    assert!(e.contains("floors[0].objects[0] (f0_tv): field `center`"), "{e}");
    let e = problem(&|s| {
        s.floors[0].objects[0].center[0] = 2.0;
        s.floors[0].objects[0].center[1] = 3.6;
    });
    assert!(e.contains("overlaps the stair"), "{e}");
    let e = problem(&|s| s.floors[1].objects[1].id = "f1_bed".into());
    assert!(e.contains("'f1_bed' is used by another object"), "{e}");
    let e = problem(&|s| s.format_version = 9);
    assert!(e.contains("format_version"), "{e}");
}

#[test]
fn scene_schema_enums_match_the_category_table() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("schemas/scene.schema.json")).unwrap();
    let schema: serde_json::Value = serde_json::from_str(&text).unwrap();
    let names = |def: &str| -> Vec<String> {
        schema["$defs"][def]["enum"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let cats: Vec<String> = Category::ALL.iter().map(|c| c.name().to_string()).collect();
    assert_eq!(
        names("category"),
        cats,
        "schemas/scene.schema.json category enum is out of date"
    );
    let rooms: Vec<String> = pigeon::scene::RoomType::ALL
        .iter()
        .map(|r| r.name().to_string())
        .collect();
    assert_eq!(names("room_type"), rooms);
    let version = &schema["properties"]["format_version"]["maximum"];
    assert_eq!(version.as_u64(), Some(u64::from(pigeon::scene::SCENE_FORMAT_VERSION)));
}
