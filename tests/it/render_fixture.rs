//! The hand-built test house serialises as native JSON and reads back equal;
//! with `PIGEON_WRITE_HAND_HOUSE=path` it is also written out for
//! `pigeon sim render` by hand.

use crate::render_common;

#[test]
fn render_hand_house_round_trips_through_json() {
    let scene = render_common::hand_house();
    let json = serde_json::to_string_pretty(&scene).unwrap();
    let back: pigeon::scene::Scene = serde_json::from_str(&json).unwrap();
    assert_eq!(back, scene);
    if let Ok(path) = std::env::var("PIGEON_WRITE_HAND_HOUSE") {
        std::fs::write(path, json).unwrap();
    }
}
