//! Summary figures of a scene, printed by `pigeon scene stats` (schema:
//! `schemas/scene-stats.schema.json`).

use std::collections::BTreeMap;

use serde::Serialize;

use super::geometry::signed_area;
use super::model::Scene;

/// What a scene holds, by floor, room type and object category.
#[derive(Debug, Clone, Serialize)]
pub struct SceneStats {
    pub scene_id: String,
    pub floors: usize,
    pub rooms: usize,
    pub objects: usize,
    pub stairs: usize,
    /// Room type name -> number of rooms of that type (all floors).
    pub rooms_by_type: BTreeMap<String, usize>,
    /// Category name -> number of instances (all floors).
    pub objects_by_category: BTreeMap<String, usize>,
    pub per_floor: Vec<FloorStats>,
}

/// One floor's figures.
#[derive(Debug, Clone, Serialize)]
pub struct FloorStats {
    pub floor: usize,
    pub elevation: f32,
    pub rooms: usize,
    pub objects: usize,
    /// Area of the room polygons (wall centre lines), m^2.
    pub floor_area_m2: f64,
    /// Navigable area from the ground-truth BEV layer (eroded by the agent
    /// radius), m^2; filled in by whoever has ground truth.
    pub navigable_area_m2: Option<f64>,
}

/// Count a scene's floors, rooms and objects; `navigable_area_m2` is left
/// `None` because it needs ground truth.
pub fn stats(scene: &Scene) -> SceneStats {
    let mut rooms_by_type = BTreeMap::new();
    let mut objects_by_category = BTreeMap::new();
    let mut per_floor = Vec::new();
    for (fi, floor) in scene.floors.iter().enumerate() {
        for room in &floor.rooms {
            *rooms_by_type.entry(room.room_type.name().to_string()).or_insert(0) += 1;
        }
        for object in &floor.objects {
            *objects_by_category
                .entry(object.category.name().to_string())
                .or_insert(0) += 1;
        }
        let area: f64 = floor
            .rooms
            .iter()
            .map(|r| f64::from(signed_area(&r.polygon).abs()))
            .sum();
        per_floor.push(FloorStats {
            floor: fi,
            elevation: floor.elevation,
            rooms: floor.rooms.len(),
            objects: floor.objects.len(),
            floor_area_m2: (area * 100.0).round() / 100.0,
            navigable_area_m2: None,
        });
    }
    SceneStats {
        scene_id: scene.id.clone(),
        floors: scene.floors.len(),
        rooms: scene.floors.iter().map(|f| f.rooms.len()).sum(),
        objects: scene.floors.iter().map(|f| f.objects.len()).sum(),
        stairs: scene.stairs.len(),
        rooms_by_type,
        objects_by_category,
        per_floor,
    }
}
