//! ProcTHOR house JSON (schema "1.0.0") as serde structs.
//!
//! Only the fields the importer reads are declared; everything else in a house
//! (materials, lights, agent poses, ...) is skipped by serde. Fields that every
//! schema-1.0.0 house has are required, so a missing one is reported by
//! `serde_path_to_error` with its path (e.g. `objects[3].children[0]`).

use serde::Deserialize;

/// A point in ProcTHOR's Unity frame: x right, y up, z forward (left-handed).
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct Vec3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// One ProcTHOR house.
#[derive(Debug, Deserialize)]
pub struct House {
    /// Not part of ProcTHOR-10K houses; some tools add one and we keep it.
    #[serde(default)]
    pub id: Option<String>,
    pub rooms: Vec<HouseRoom>,
    pub walls: Vec<HouseWall>,
    #[serde(default)]
    pub doors: Vec<HouseOpening>,
    #[serde(default)]
    pub windows: Vec<HouseOpening>,
    #[serde(default)]
    pub objects: Vec<HouseObject>,
    #[serde(default)]
    pub metadata: Option<HouseMetadata>,
}

/// The parts of `metadata` we check.
#[derive(Debug, Deserialize)]
pub struct HouseMetadata {
    #[serde(default)]
    pub schema: Option<String>,
}

#[derive(Debug, Deserialize)]
pub struct HouseRoom {
    pub id: String,
    #[serde(rename = "roomType")]
    pub room_type: String,
    #[serde(rename = "floorPolygon")]
    pub floor_polygon: Vec<Vec3>,
}

/// A wall face: `polygon` is `[p0 bottom, p1 bottom, p0 top, p1 top]`.
#[derive(Debug, Deserialize)]
pub struct HouseWall {
    pub id: String,
    pub polygon: Vec<Vec3>,
}

/// A door or a window. `holePolygon` is `[min corner, max corner]` in wall0's
/// local frame: x along wall0 from `polygon[0]`, y up from the floor.
#[derive(Debug, Deserialize)]
pub struct HouseOpening {
    pub id: String,
    #[serde(rename = "assetId", default)]
    pub asset_id: Option<String>,
    pub wall0: String,
    #[serde(default)]
    pub wall1: Option<String>,
    #[serde(rename = "holePolygon")]
    pub hole_polygon: Vec<Vec3>,
}

/// An object; `children` (objects standing on or in it) use world coordinates too.
#[derive(Debug, Deserialize)]
pub struct HouseObject {
    pub id: String,
    #[serde(rename = "assetId")]
    pub asset_id: String,
    /// Only the Objaverse-era houses carry an explicit type.
    #[serde(rename = "objectType", default)]
    pub object_type: Option<String>,
    /// World position of the bounding-box centre.
    pub position: Vec3,
    /// Euler angles in degrees (Unity order: z, then x, then y).
    pub rotation: Vec3,
    #[serde(default)]
    pub children: Vec<HouseObject>,
}
