//! One parsed ProcTHOR house to our [`Scene`].
//!
//! Frame: ProcTHOR (Unity) is x right, y up, z forward, left-handed. Our frame
//! is `(X, Y, Z) = (x, z, y)`: swapping two axes of a left-handed frame makes
//! it right-handed, so the top view is not mirrored (a ProcTHOR floor point
//! `(x, z)` is our plan point `(X, Y)`).
//!
//! Yaw: Unity's `rotation.y = θ` turns an asset's local +x to `(cos θ, −sin θ)`
//! in `(x, z)`, i.e. clockwise seen from above. In our plan that is
//! `(cos θ, −sin θ)` too, which is a counter-clockwise yaw of `−θ`. The
//! asset's local x extent stays our local x, its local z extent (depth) is our
//! local y, its y extent our height.

use std::collections::HashMap;
use std::f64::consts::{PI, TAU};

use super::assets::AssetDb;
use super::error::FieldError;
use super::polygon::plan_polygon;
use super::schema::{House, HouseObject, Vec3};
use super::walls::WallSet;
use crate::scene::category::{Category, RoomType};
use crate::scene::model::{Floor, Object, OpeningKind, Room, SCENE_FORMAT_VERSION, Scene, SceneSource};

/// Convert `house` to a one-floor scene named `id`.
pub fn convert_house(house: &House, assets: &AssetDb, id: String, source: SceneSource) -> Result<Scene, FieldError> {
    if house.rooms.is_empty() {
        return Err(FieldError::new("rooms", "is empty; a house needs at least one room"));
    }
    if house.walls.is_empty() {
        return Err(FieldError::new("walls", "is empty; a house needs walls"));
    }
    let rooms = house
        .rooms
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let field = format!("rooms[{i}].floorPolygon");
            Ok(Room {
                id: r.id.clone(),
                room_type: RoomType::from_procthor(&r.room_type),
                polygon: plan_polygon(&r.floor_polygon, &field)?,
            })
        })
        .collect::<Result<Vec<_>, FieldError>>()?;

    let mut walls = WallSet::build(&house.walls)?;
    for (list, kind, openings) in [
        ("doors", OpeningKind::Door, &house.doors),
        ("windows", OpeningKind::Window, &house.windows),
    ] {
        for (i, opening) in openings.iter().enumerate() {
            if let Some(asset_id) = &opening.asset_id
                && assets.get(asset_id).is_none()
            {
                return Err(unknown_asset(format!("{list}[{i}].assetId"), asset_id, assets));
            }
            walls.add_opening(opening, kind, list, i)?;
        }
    }
    let walls = walls.walls;
    let ceiling_height = walls.iter().map(|w| w.height).fold(0.0f32, f32::max);

    let mut objects = Vec::new();
    let mut seen = HashMap::new();
    for (i, object) in house.objects.iter().enumerate() {
        convert_object(object, format!("objects[{i}]"), assets, &mut objects, &mut seen)?;
    }

    Ok(Scene {
        format_version: SCENE_FORMAT_VERSION,
        id,
        source,
        floors: vec![Floor {
            elevation: 0.0,
            ceiling_height,
            rooms,
            walls,
            objects,
        }],
        stairs: Vec::new(),
    })
}

fn unknown_asset(field: String, asset_id: &str, assets: &AssetDb) -> FieldError {
    FieldError::new(
        field,
        format!(
            "unknown assetId '{asset_id}' (not in the asset database {})",
            assets.path().display()
        ),
    )
}

/// Append `object` and, after it, its children (depth first), to `out`.
fn convert_object(
    object: &HouseObject,
    field: String,
    assets: &AssetDb,
    out: &mut Vec<Object>,
    seen: &mut HashMap<String, String>,
) -> Result<(), FieldError> {
    if let Some(first) = seen.get(&object.id) {
        return Err(FieldError::new(
            format!("{field}.id"),
            format!("duplicate object id '{}' (first at {first})", object.id),
        ));
    }
    seen.insert(object.id.clone(), field.clone());
    let asset = assets
        .get(&object.asset_id)
        .ok_or_else(|| unknown_asset(format!("{field}.assetId"), &object.asset_id, assets))?;
    finite(&object.position, &format!("{field}.position"))?;
    finite(&object.rotation, &format!("{field}.rotation"))?;
    let object_type = object_type_of(object, &asset.object_type, assets);
    let (size, yaw) = plan_box(asset.extents, &object.rotation);
    let p = object.position;
    out.push(Object {
        id: object.id.clone(),
        category: Category::from_procthor(object_type),
        center: [p.x as f32, p.z as f32, p.y as f32],
        size,
        yaw,
        shape: None,
        source_type: (!object_type.is_empty()).then(|| object_type.to_string()),
    });
    for (j, child) in object.children.iter().enumerate() {
        convert_object(child, format!("{field}.children[{j}]"), assets, out, seen)?;
    }
    Ok(())
}

fn finite(v: &Vec3, field: &str) -> Result<(), FieldError> {
    if v.x.is_finite() && v.y.is_finite() && v.z.is_finite() {
        Ok(())
    } else {
        Err(FieldError::new(field, "is not a finite vector"))
    }
}

/// The object's type: its own `objectType`, else its asset's, else the type
/// its id starts with when that is a type the asset database knows. Ids are
/// not a reliable source: ProcTHOR names small objects `small|4|5`, whose
/// prefix is no type at all (a houseplant, a vase or a laptop), so a prefix
/// never overrides what the house or the asset says.
fn object_type_of<'a>(object: &'a HouseObject, asset_type: &'a str, assets: &AssetDb) -> &'a str {
    let named = |t: &&str| !t.trim().is_empty();
    object
        .object_type
        .as_deref()
        .filter(named)
        .or_else(|| Some(asset_type).filter(named))
        .or_else(|| typed_id_prefix(&object.id).filter(|t| assets.knows_type(t)))
        .unwrap_or("")
}

/// The type-like head of an id (`"Fridge|2|1"`, `"Book|surface|2|0"`,
/// `"small|4|5"`); `None` for the older numeric ids (`"2|0|0"`). Whether it
/// is a type is for the asset database to say.
pub fn typed_id_prefix(id: &str) -> Option<&str> {
    let head = id.split('|').next()?.trim();
    head.chars().next().filter(char::is_ascii_alphabetic).map(|_| head)
}

/// Our full size `[local x, local y, height]` and CCW yaw for an asset with
/// Unity `extents` (x, y, z) under Unity Euler angles `rotation` (degrees,
/// applied z, then x, then y). A tilt about x or z (a bat lying on the floor)
/// is folded into the box: the size is the extent of the tilted asset before
/// the yaw turns it, which is exact for the 90° tilts ProcTHOR uses.
pub fn plan_box(extents: [f64; 3], rotation: &Vec3) -> ([f32; 3], f32) {
    let half = extents.map(|e| e * 0.5);
    let (sx, cx) = rotation.x.to_radians().sin_cos();
    let (sz, cz) = rotation.z.to_radians().sin_cos();
    // tilt = Rx · Rz; the sign convention of either does not change |tilt|
    let tilt = [[cz, -sz, 0.0], [cx * sz, cx * cz, -sx], [sx * sz, sx * cz, cx]];
    let h: [f64; 3] = std::array::from_fn(|i| (0..3).map(|j| tilt[i][j].abs() * half[j]).sum());
    let size = [2.0 * h[0], 2.0 * h[2], 2.0 * h[1]].map(|v| v as f32);
    (size, wrap_angle(-rotation.y.to_radians()) as f32)
}

/// The same angle in (-π, π].
fn wrap_angle(a: f64) -> f64 {
    let a = a % TAU;
    if a <= -PI {
        a + TAU
    } else if a > PI {
        a - TAU
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rot(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3 { x, y, z }
    }

    #[test]
    fn unity_yaw_becomes_ccw_yaw_with_the_long_side_on_the_right_axis() {
        // 2 m wide (Unity x), 0.5 m deep (Unity z). Unity yaw 90° turns local +x
        // to world −z, i.e. our −Y: the long side runs along Y.
        let (size, yaw) = plan_box([2.0, 1.0, 0.5], &rot(0.0, 90.0, 0.0));
        assert_eq!(size, [2.0, 0.5, 1.0]);
        let (s, c) = yaw.sin_cos();
        assert!((c - 0.0).abs() < 1e-6 && (s + 1.0).abs() < 1e-6, "yaw {yaw}");
        let (_, yaw) = plan_box([2.0, 1.0, 0.5], &rot(0.0, 270.0001, 0.0));
        assert!((yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-4, "yaw {yaw}");
    }

    #[test]
    fn a_bat_lying_on_its_side_is_long_in_plan() {
        // a bat is tall in its own frame (Unity y); tilted 90° about z it lies along x
        let (size, _) = plan_box([0.08, 0.96, 0.09], &rot(0.0, 0.0, 90.0));
        assert!(
            (size[0] - 0.96).abs() < 1e-5 && (size[2] - 0.08).abs() < 1e-5,
            "{size:?}"
        );
        let (size, _) = plan_box([0.08, 0.96, 0.09], &rot(90.0, 0.0, 0.0));
        assert!(
            (size[1] - 0.96).abs() < 1e-5 && (size[2] - 0.09).abs() < 1e-5,
            "{size:?}"
        );
    }

    #[test]
    fn typed_ids_give_their_type() {
        assert_eq!(typed_id_prefix("Fridge|2|1"), Some("Fridge"));
        assert_eq!(typed_id_prefix("Book|surface|2|0"), Some("Book"));
        assert_eq!(typed_id_prefix("2|0|0"), None);
    }
}
