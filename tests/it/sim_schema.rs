//! The episode schema's enums are the category and room tables, so the
//! schema cannot drift from the code.

use pigeon::scene::{Category, RoomType};

fn schema(name: &str) -> serde_json::Value {
    let path = format!("{}/schemas/{name}", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

fn names(v: &serde_json::Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|s| s.as_str().unwrap().to_string())
        .collect()
}

#[test]
fn episode_schema_enums_match_the_tables() {
    let s = schema("episode.schema.json");
    let cats: Vec<String> = Category::ALL.iter().map(|c| c.name().to_string()).collect();
    assert_eq!(names(&s["properties"]["goal_category"]["enum"]), cats);
    let rooms: Vec<String> = RoomType::ALL.iter().map(|r| r.name().to_string()).collect();
    assert_eq!(
        names(&s["properties"]["info"]["properties"]["start_room_type"]["enum"]),
        rooms
    );
}

#[test]
fn walk_log_schema_lists_every_action() {
    let s = schema("walk-log.schema.json");
    let listed = names(&s["properties"]["action"]["oneOf"][0]["enum"]);
    for a in pigeon::sim::motion::Action::ALL {
        assert!(listed.contains(&a.name().to_string()), "{a} missing");
    }
}
