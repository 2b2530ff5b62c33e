//! ProcTHOR import errors on variants of a good fixture house, each broken in
//! one field: the message names the file, the house and the field.

use std::path::Path;

use pigeon::scene::procthor::{self, AssetDb, HouseText, ImportError};
use serde_json::{Value, json};

fn fixtures() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/datasets/procthor-fixtures"))
}

fn house() -> Value {
    serde_json::from_str(&std::fs::read_to_string(fixtures().join("four_rooms.json")).unwrap()).unwrap()
}

/// Import `h` as line 7 of `variants.jsonl.gz`; the error's field and message.
fn error_of(h: &Value) -> (String, String) {
    let db = AssetDb::load(&fixtures().join("test-asset-database.json")).unwrap();
    let text = HouseText {
        index: 7,
        text: h.to_string(),
    };
    match procthor::import_house_text("variants.jsonl.gz", false, &text, &db) {
        Ok(_) => panic!("imported"),
        Err(e @ ImportError::House { .. }) => {
            let msg = e.to_string();
            assert!(msg.starts_with("variants.jsonl.gz: house #7 ('variants-7'): "), "{msg}");
            let ImportError::House { field, .. } = e else {
                unreachable!()
            };
            (field, msg)
        }
        Err(e) => panic!("not a house error: {e}"),
    }
}

#[test]
fn procthor_error_a_crossing_floor_polygon() {
    let mut h = house();
    h["rooms"][1]["floorPolygon"] = json!([
        {"x": 4, "y": 0, "z": 0}, {"x": 9, "y": 0, "z": 4}, {"x": 9, "y": 0, "z": 0}, {"x": 4, "y": 0, "z": 3}
    ]);
    let (field, msg) = error_of(&h);
    assert_eq!(field, "rooms[1].floorPolygon");
    assert!(msg.contains("does not close into one region"), "{msg}");
}

#[test]
fn procthor_error_a_hole_past_the_end_of_its_wall() {
    let mut h = house();
    h["doors"][2]["holePolygon"][1]["x"] = json!(3.5);
    let (field, msg) = error_of(&h);
    assert_eq!(field, "doors[2].holePolygon");
    assert!(msg.contains("3 m long") || msg.contains("3.000 m long"), "{msg}");
}

#[test]
fn procthor_error_an_unknown_wall1_that_is_not_exterior() {
    let mut h = house();
    h["windows"][0]["wall1"] = json!("wall|9|0.00|0.00|0.00|4.00");
    let (field, msg) = error_of(&h);
    assert_eq!(field, "windows[0].wall1");
    assert!(msg.contains("unknown wall 'wall|9|0.00|0.00|0.00|4.00'"), "{msg}");
}

#[test]
fn procthor_error_an_unknown_door_asset() {
    let mut h = house();
    h["doors"][0]["assetId"] = json!("Doorway_999");
    let (field, _) = error_of(&h);
    assert_eq!(field, "doors[0].assetId");
}

#[test]
fn procthor_error_a_duplicate_object_id_in_the_children() {
    let mut h = house();
    h["objects"][1]["children"][0]["id"] = json!("CounterTop|2|0");
    let (field, msg) = error_of(&h);
    assert_eq!(field, "objects[1].children[0].id");
    assert!(msg.contains("first at objects[0]"), "{msg}");
}

#[test]
fn procthor_error_a_wrong_type_names_its_path() {
    let mut h = house();
    h["objects"][3]["children"][0]["position"]["x"] = json!("left");
    let (field, msg) = error_of(&h);
    assert_eq!(field, "objects[3].children[0].position.x");
    assert!(msg.contains("expected f64"), "{msg}");
}

#[test]
fn procthor_error_an_old_schema_says_how_to_upgrade() {
    let mut h = house();
    h["metadata"]["schema"] = json!("0.0.1");
    // schema 0.0.1 doors carry boundingBox instead of holePolygon
    h["doors"][0].as_object_mut().unwrap().remove("holePolygon");
    let (field, msg) = error_of(&h);
    assert_eq!(field, "metadata.schema");
    assert!(msg.contains("upgrade_house_version"), "{msg}");
}

#[test]
fn procthor_error_a_house_without_rooms() {
    let mut h = house();
    h["rooms"] = json!([]);
    let (field, _) = error_of(&h);
    assert_eq!(field, "rooms");
}

#[test]
fn procthor_error_not_json_at_all() {
    let db = AssetDb::load(&fixtures().join("test-asset-database.json")).unwrap();
    let text = HouseText {
        index: 2,
        text: "{\"rooms\": [".into(),
    };
    let err = procthor::import_house_text("x.jsonl.gz", false, &text, &db)
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("x.jsonl.gz: house #2 ('x-2'): "), "{err}");
}

#[test]
fn procthor_error_a_missing_file_names_it() {
    let db = AssetDb::load(&fixtures().join("test-asset-database.json")).unwrap();
    let err = procthor::import_file(&fixtures().join("no-such-houses.jsonl.gz"), &db).unwrap_err();
    assert!(!err.is_house_error());
    assert!(
        err.to_string().contains("no-such-houses.jsonl.gz: cannot open"),
        "{err}"
    );
}

#[test]
fn procthor_error_a_truncated_gzip_is_a_file_error_after_the_whole_houses() {
    let db = AssetDb::load(&fixtures().join("test-asset-database.json")).unwrap();
    let bytes = std::fs::read(fixtures().join("houses.jsonl.gz")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.jsonl.gz");
    std::fs::write(&cut, &bytes[..bytes.len() - 40]).unwrap();
    let reader = procthor::HouseReader::open(&cut).unwrap();
    let items: Vec<_> = reader.collect();
    // the first houses decompress whole; then the stream ends early
    assert!(
        items.iter().take(2).all(|r| r.is_ok()),
        "{:?}",
        items.iter().map(|r| r.is_ok()).collect::<Vec<_>>()
    );
    let err = items.last().unwrap().as_ref().unwrap_err();
    assert!(!err.is_house_error(), "{err}");
    assert!(err.to_string().contains("cut.jsonl.gz: read failed"), "{err}");
    assert!(procthor::import_file(&cut, &db).is_err());
}

/// One pretty-printed house in a file named for lines: the first line is `{`,
/// and the error says that each line must hold one house.
#[test]
fn procthor_error_a_pretty_printed_house_named_jsonl_gz_says_one_house_a_line() {
    use std::io::Write;
    let db = AssetDb::load(&fixtures().join("test-asset-database.json")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pretty.jsonl.gz");
    let mut gz = flate2::write::GzEncoder::new(std::fs::File::create(&path).unwrap(), flate2::Compression::fast());
    gz.write_all(serde_json::to_string_pretty(&house()).unwrap().as_bytes())
        .unwrap();
    gz.finish().unwrap();
    let err = procthor::import_file(&path, &db).unwrap_err();
    let msg = err.to_string();
    assert!(err.is_house_error(), "{msg}");
    assert!(
        msg.contains("pretty.jsonl.gz: house #0 ('pretty-0'): (line): EOF while parsing"),
        "{msg}"
    );
    assert!(
        msg.contains("each line of a .jsonl or .jsonl.gz file must hold one whole house"),
        "{msg}"
    );
    // The same house as a single .json imports, and its errors get no such hint.
    let single = dir.path().join("pretty.json");
    std::fs::write(&single, serde_json::to_string_pretty(&house()).unwrap()).unwrap();
    assert!(procthor::import_file(&single, &db).is_ok());
    let cut = HouseText {
        index: 0,
        text: "{\"rooms\": [".into(),
    };
    let err = procthor::import_house_text("cut.json", true, &cut, &db)
        .unwrap_err()
        .to_string();
    assert!(err.contains("EOF while parsing") && !err.contains("each line"), "{err}");
}
