//! ProcTHOR import on the project's hand-written houses
//! (datasets/procthor-fixtures) with the fixture asset database, whose sizes
//! are ours (round numbers by type), so expected sizes are known exactly.
//! The Python test (tests/python/test_procthor.py) repeats the import with
//! ProcTHOR's real asset database installed from PyPI.

use std::path::{Path, PathBuf};

use pigeon::scene::procthor::{self, AssetDb, ImportError, WALL_THICKNESS};
use pigeon::scene::{Category, Object, OpeningKind, RoomType, Scene};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/procthor-fixtures")
}

fn assets() -> AssetDb {
    AssetDb::load(&fixtures().join("test-asset-database.json")).expect("fixture asset database")
}

fn import_one(name: &str) -> Scene {
    let mut scenes = procthor::import_file(&fixtures().join(name), &assets()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scenes.len(), 1);
    scenes.remove(0)
}

fn object<'a>(scene: &'a Scene, id: &str) -> &'a Object {
    scene.floors[0]
        .objects
        .iter()
        .find(|o| o.id == id)
        .unwrap_or_else(|| panic!("no object {id}"))
}

/// Plan extent (dx, dy) of an object's footprint.
fn plan_extent(o: &Object) -> (f32, f32) {
    let fp = o.footprint();
    let span = |k: usize| {
        let lo = fp.iter().map(|p| p[k]).fold(f32::MAX, f32::min);
        let hi = fp.iter().map(|p| p[k]).fold(f32::MIN, f32::max);
        hi - lo
    };
    (span(0), span(1))
}

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < 1e-4
}

fn centroid(poly: &[[f32; 2]]) -> [f32; 2] {
    let n = poly.len() as f32;
    [
        poly.iter().map(|p| p[0]).sum::<f32>() / n,
        poly.iter().map(|p| p[1]).sum::<f32>() / n,
    ]
}

/// Centre of every opening of `kind`, as a plan point on its wall.
fn opening_centres(scene: &Scene, kind: OpeningKind) -> Vec<[f32; 2]> {
    let mut out = Vec::new();
    for w in &scene.floors[0].walls {
        let len = w.length();
        let d = [(w.b[0] - w.a[0]) / len, (w.b[1] - w.a[1]) / len];
        for o in w.openings.iter().filter(|o| o.kind == kind) {
            let t = (o.start + o.end) * 0.5;
            out.push([w.a[0] + d[0] * t, w.a[1] + d[1] * t]);
        }
    }
    out
}

fn has_point(points: &[[f32; 2]], p: [f32; 2]) -> bool {
    points
        .iter()
        .any(|q| (q[0] - p[0]).abs() < 1e-3 && (q[1] - p[1]).abs() < 1e-3)
}

#[test]
fn procthor_points_land_at_x_z_y_and_the_plan_is_not_mirrored() {
    let s = import_one("four_rooms.json");
    // ProcTHOR position (x, y up, z) = (5.6, 0.45, 3.4) becomes (X, Y, Z) = (5.6, 3.4, 0.45)
    let sofa = object(&s, "Sofa|3|0");
    assert!(
        close(sofa.center[0], 5.6) && close(sofa.center[1], 3.4) && close(sofa.center[2], 0.45),
        "{:?}",
        sofa.center
    );
    let room = |ty: RoomType| {
        let r = s.floors[0].rooms.iter().find(|r| r.room_type == ty).unwrap();
        centroid(&r.polygon)
    };
    // kitchen is left of (smaller x than) the living room in ProcTHOR's top view, and stays left
    assert!(room(RoomType::Kitchen)[0] < room(RoomType::LivingRoom)[0]);
    // the bathroom is north (larger z) of the kitchen and stays north (larger Y)
    assert!(room(RoomType::Bathroom)[1] > room(RoomType::Kitchen)[1]);
    assert!(close(room(RoomType::Bedroom)[0], 6.5) && close(room(RoomType::Bedroom)[1], 5.5));
    // every room polygon is counter-clockwise in our frame
    for r in &s.floors[0].rooms {
        let n = r.polygon.len();
        let area: f32 = (0..n)
            .map(|i| {
                let (a, b) = (r.polygon[i], r.polygon[(i + 1) % n]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f32>()
            * 0.5;
        assert!(area > 0.0, "room {} is clockwise", r.id);
    }
}

#[test]
fn procthor_a_long_object_turned_90_degrees_runs_along_y() {
    let s = import_one("rect_room.json");
    // fixture sofa: 2.0 m wide (Unity x), 0.82 high (y), 0.9 deep (z), rotation.y = 90
    let sofa = object(&s, "1|0|0");
    assert_eq!(sofa.size, [2.0, 0.9, 0.82]);
    let (dx, dy) = plan_extent(sofa);
    assert!(close(dx, 0.9) && close(dy, 2.0), "footprint {dx} x {dy}");
    // Unity yaw 90 (clockwise from above) is our -90 (counter-clockwise positive)
    assert!(close(sofa.yaw, -std::f32::consts::FRAC_PI_2), "{}", sofa.yaw);
    // an unrotated object keeps its long side along x
    let plant = object(&s, "1|2|0");
    assert_eq!(plant.yaw, 0.0);
    // a bed (1.6 wide, 2.1 long along Unity z) at 180 degrees stays long along Y
    let s4 = import_one("four_rooms.json");
    let (dx, dy) = plan_extent(object(&s4, "Bed|5|0"));
    assert!(close(dx, 1.6) && close(dy, 2.1), "bed footprint {dx} x {dy}");
    // arbitrary angles: 37 degrees clockwise is -37 degrees here
    let l = import_one("l_room.json");
    assert!(close(object(&l, "Chair|2|3").yaw, -37f32.to_radians()));
}

#[test]
fn procthor_sizes_types_and_children_come_from_the_asset_database() {
    let s = import_one("four_rooms.json");
    let tv = object(&s, "Television|surface|3|2");
    // fixture DB: Television 1.1 wide, 0.7 high, 0.2 deep -> [1.1, 0.2, 0.7]
    assert_eq!(tv.size, [1.1, 0.2, 0.7]);
    assert_eq!(tv.category, Category::TvMonitor);
    assert_eq!(tv.source_type.as_deref(), Some("Television"));
    // 20 top-level objects and 9 children, one of them two levels deep
    assert_eq!(s.floors[0].objects.len(), 29);
    let nested = object(&s, "Apple|surface|2|8");
    assert_eq!(nested.category, Category::Apple);
    // every ProcTHOR ObjectNav target type is in this house
    for t in pigeon::scene::category::PROCTHOR_TARGETS {
        let c = Category::from_procthor(t);
        assert!(s.floors[0].objects.iter().any(|o| o.category == c), "no {t}");
    }
    // numeric ids ("1|1|1") take the asset's type
    let r = import_one("rect_room.json");
    assert_eq!(object(&r, "1|1|1").category, Category::TvMonitor);
    // an explicit objectType wins over the asset's (Chair_002_2 is a Chair asset)
    let l = import_one("l_room.json");
    assert_eq!(object(&l, "2|8|0").category, Category::Seating);
    assert_eq!(object(&l, "2|8|0").source_type.as_deref(), Some("ArmChair"));
    // a bat lying on its side (rotation.z = 90) is long in plan and 8 cm high
    let bat = object(&l, "BaseballBat|2|4");
    assert!(close(bat.size[0], 0.96) && close(bat.size[2], 0.08), "{:?}", bat.size);
}

#[test]
fn procthor_doors_and_windows_sit_at_the_right_place_on_the_right_wall() {
    let s = import_one("four_rooms.json");
    let doors = opening_centres(&s, OpeningKind::Door);
    let windows = opening_centres(&s, OpeningKind::Window);
    assert_eq!(doors.len(), 4, "{doors:?}");
    assert_eq!(windows.len(), 2, "{windows:?}");
    // kitchen | living room, measured on the kitchen's face from (4, 4) toward (4, 0)
    assert!(has_point(&doors, [4.0, 2.5]), "{doors:?}");
    // living | bedroom, named from the bedroom's face (9,4)->(4,4): reversed onto the merged wall
    assert!(has_point(&doors, [7.5, 4.0]), "{doors:?}");
    // bathroom | bedroom and the exterior door
    assert!(has_point(&doors, [4.0, 5.8]), "{doors:?}");
    assert!(has_point(&doors, [6.5, 0.0]), "{doors:?}");
    assert!(has_point(&windows, [0.0, 1.98]), "{windows:?}");
    assert!(has_point(&windows, [6.765, 7.0]), "{windows:?}");
    for w in &s.floors[0].walls {
        for o in &w.openings {
            assert!(o.start >= 0.0 && o.end <= w.length() + 1e-4 && o.start < o.end);
            if o.kind == OpeningKind::Door {
                assert_eq!(o.bottom, 0.0);
                assert!(close(o.top, 2.07) || close(o.top, 2.13));
            } else {
                assert!(o.bottom > 0.5 && o.top < 2.8);
            }
        }
    }
    // an exterior door whose exterior face walls[] leaves out still lands
    let r = import_one("rect_room.json");
    assert!(has_point(&opening_centres(&r, OpeningKind::Door), [2.5, 0.0]));
    assert!(has_point(&opening_centres(&r, OpeningKind::Window), [2.0, 3.0]));
}

#[test]
fn procthor_both_faces_of_a_wall_become_one_wall() {
    let s = import_one("four_rooms.json");
    let walls = &s.floors[0].walls;
    // 16 room faces + 8 exterior faces: 4 interior and 8 exterior walls
    assert_eq!(walls.len(), 12);
    for (i, a) in walls.iter().enumerate() {
        assert_eq!(a.thickness, WALL_THICKNESS);
        assert!(close(a.height, 2.8));
        for b in &walls[i + 1..] {
            let same = |p: [f32; 2], q: [f32; 2]| close(p[0], q[0]) && close(p[1], q[1]);
            assert!(
                !((same(a.a, b.a) && same(a.b, b.b)) || (same(a.a, b.b) && same(a.b, b.a))),
                "{} and {} coincide",
                a.id,
                b.id
            );
        }
    }
    assert!(close(s.floors[0].ceiling_height, 2.8));
    assert_eq!(s.floors[0].elevation, 0.0);
    assert_eq!(s.floors.len(), 1);
    assert!(s.stairs.is_empty());
    // the L room keeps its six corners
    let l = import_one("l_room.json");
    assert_eq!(l.floors[0].rooms[0].polygon.len(), 6);
    assert_eq!(l.floors[0].rooms[0].room_type, RoomType::Bedroom);
    assert_eq!(l.floors[0].walls.len(), 6);
}

#[test]
fn procthor_a_jsonl_gz_gives_the_same_houses_as_the_json_files() {
    let scenes = procthor::import_file(&fixtures().join("houses.jsonl.gz"), &assets()).unwrap();
    let ids: Vec<_> = scenes.iter().map(|s| s.id.as_str()).collect();
    assert_eq!(ids, ["houses-0", "houses-1", "houses-2"]);
    for (scene, single) in scenes.iter().zip(["rect_room.json", "l_room.json", "four_rooms.json"]) {
        let one = import_one(single);
        assert_eq!(scene.floors, one.floors, "{single}");
        assert_eq!(one.id, single.trim_end_matches(".json"));
    }
    match &scenes[2].source {
        pigeon::scene::SceneSource::Procthor { file, house } => {
            assert_eq!(file, "houses.jsonl.gz");
            assert_eq!(house, "2");
        }
        other => panic!("{other:?}"),
    }
}

fn import_error(name: &str) -> String {
    match procthor::import_file(&fixtures().join(name), &assets()) {
        Ok(_) => panic!("{name} imported"),
        Err(e @ ImportError::House { .. }) => e.to_string(),
        Err(e) => panic!("{name}: not a house error: {e}"),
    }
}

#[test]
fn procthor_a_bad_house_names_the_file_the_house_and_the_field() {
    let cases = [
        (
            "broken/missing_position.json",
            "objects[1].children[0]",
            "missing field `position`",
        ),
        (
            "broken/unknown_asset.json",
            "objects[2].assetId",
            "unknown assetId 'Houseplant_999'",
        ),
        (
            "broken/two_vertex_room.json",
            "rooms[0].floorPolygon",
            "2 distinct vertices",
        ),
        (
            "broken/unknown_wall.json",
            "doors[0].wall0",
            "unknown wall 'wall|1|9.00|9.00|9.00|9.99'",
        ),
    ];
    for (file, field, what) in cases {
        let msg = import_error(file);
        let stem = Path::new(file).file_stem().unwrap().to_str().unwrap();
        assert!(msg.contains(file), "{msg}");
        assert!(msg.contains(&format!("house #0 ('{stem}')")), "{msg}");
        assert!(msg.contains(field), "{msg}");
        assert!(msg.contains(what), "{msg}");
    }
    // in a .jsonl.gz the house is its line
    let msg = import_error("broken/mixed.jsonl.gz");
    assert!(
        msg.contains("house #1 ('mixed-1')") && msg.contains("objects[2].assetId"),
        "{msg}"
    );
}

#[test]
fn procthor_the_good_houses_of_a_mixed_file_still_load_one_by_one() {
    let path = fixtures().join("broken/mixed.jsonl.gz");
    let reader = procthor::HouseReader::open(&path).unwrap();
    let db = assets();
    let mut ok = Vec::new();
    let mut bad = Vec::new();
    let texts: Vec<_> = procthor::HouseReader::open(&path).unwrap().collect();
    for text in texts {
        match procthor::import_house(&reader, &text.unwrap(), &db) {
            Ok(scene) => ok.push(scene.id),
            Err(ImportError::House { house, field, .. }) => bad.push((house.index, field)),
            Err(e) => panic!("{e}"),
        }
    }
    assert_eq!(ok, ["mixed-0", "mixed-2", "mixed-4"]);
    assert_eq!(bad.len(), 3, "{bad:?}");
    assert_eq!(bad[0], (1, "objects[2].assetId".to_string()));
    assert_eq!(bad[1], (3, "doors[0].wall0".to_string()));
    assert_eq!(bad[2].0, 5);
}

#[test]
fn procthor_fixture_houses_are_valid_and_fully_reachable() {
    use pigeon::truth::{GroundTruth, TruthConfig, check_scene};
    for scene in procthor::import_file(&fixtures().join("houses.jsonl.gz"), &assets()).unwrap() {
        pigeon::scene::validate(&scene).unwrap_or_else(|e| panic!("{}: {e}", scene.id));
        let gt = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        let report = check_scene(&scene, &gt);
        assert!(report.is_ok(), "{}: {report}", scene.id);
    }
}

/// `four_rooms.json` with its object ids rewritten by `rename` (old id to new
/// id) and `objectType` set on the objects named in `typed`, imported.
fn import_renamed(rename: &[(&str, &str)], typed: &[(&str, &str)]) -> Scene {
    let text = std::fs::read_to_string(fixtures().join("four_rooms.json")).expect("fixture");
    let mut house: serde_json::Value = serde_json::from_str(&text).expect("fixture JSON");
    fn walk(o: &mut serde_json::Value, rename: &[(&str, &str)], typed: &[(&str, &str)]) {
        let id = o["id"].as_str().unwrap_or_default().to_string();
        if let Some(&(_, t)) = typed.iter().find(|(old, _)| *old == id) {
            o["objectType"] = serde_json::json!(t);
        }
        if let Some(&(_, new)) = rename.iter().find(|(old, _)| *old == id) {
            o["id"] = serde_json::json!(new);
        }
        if let Some(children) = o.get_mut("children").and_then(|c| c.as_array_mut()) {
            for c in children {
                walk(c, rename, typed);
            }
        }
    }
    for o in house["objects"].as_array_mut().expect("objects") {
        walk(o, rename, typed);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("renamed.json");
    std::fs::write(&path, serde_json::to_vec(&house).unwrap()).unwrap();
    let mut scenes = procthor::import_file(&path, &assets()).unwrap_or_else(|e| panic!("{e}"));
    scenes.remove(0)
}

#[test]
fn an_objects_type_comes_from_the_house_or_its_asset_whatever_its_id_says() {
    // ids in every style ProcTHOR writes: typed (`Bowl|surface|2|7`), small
    // objects (`small|4|5`), numeric (`2|0|0`), and a prefix that names
    // another type than the asset's
    let s = import_renamed(
        &[
            ("HousePlant|3|3", "small|3|3"),
            ("Bowl|surface|2|7", "small|2|7"),
            ("Mug|surface|2|1", "small|4|5"),
            ("Television|surface|3|2", "3|2|0"),
            ("Sofa|3|0", "Chair|3|0"),
        ],
        &[("Fridge|2|3", "Fridge")],
    );
    let expect = [
        ("small|3|3", "HousePlant", Category::Plant),
        ("small|2|7", "Bowl", Category::from_procthor("Bowl")),
        ("small|4|5", "Mug", Category::from_procthor("Mug")),
        ("3|2|0", "Television", Category::TvMonitor),
        ("Chair|3|0", "Sofa", Category::Sofa),
        ("Fridge|2|3", "Fridge", Category::from_procthor("Fridge")),
        ("Chair|2|9", "Chair", Category::Chair),
    ];
    for (id, source_type, category) in expect {
        let o = object(&s, id);
        assert_eq!(o.source_type.as_deref(), Some(source_type), "{id}");
        assert_eq!(o.category, category, "{id}");
    }
    assert!(
        s.floors[0]
            .objects
            .iter()
            .all(|o| o.source_type.as_deref() != Some("small")),
        "no object is typed by a `small|` prefix"
    );
}

#[test]
fn an_object_type_in_the_house_wins_over_its_asset() {
    let s = import_renamed(&[], &[("Sofa|3|0", "ArmChair")]);
    assert_eq!(object(&s, "Sofa|3|0").source_type.as_deref(), Some("ArmChair"));
}
