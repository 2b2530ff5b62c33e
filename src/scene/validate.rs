//! Structural checks every scene must pass, whatever its source.
//!
//! These are the checks that need no ground truth: unique ids, sound
//! polygons, openings inside their walls, stairs joining adjacent floors,
//! objects standing inside a room of their floor. Reachability (can one walk
//! to every room and object) needs BEV layers and lives in `truth`.

use std::collections::HashSet;

use super::error::{Issue, ValidationError};
use super::geometry::{convex_overlap, point_in_polygon_tol, self_intersection, signed_area};
use super::model::{Floor, Object, OpeningKind, SCENE_FORMAT_VERSION, Scene, Stair, Wall};

/// How far (metres) a point may lie outside the rooms and still count as in.
const INSIDE_TOL: f32 = 0.02;
/// How far an object's footprint corner may stick out of the rooms (sources
/// such as ProcTHOR place furniture flush with the wall centre line).
const FOOTPRINT_TOL: f32 = 0.08;
/// Smallest room area (m^2) that is not degenerate.
const MIN_ROOM_AREA: f32 = 0.05;

/// Check a scene's structure; `Err` lists every problem found, each naming
/// the item and the field.
pub fn validate(scene: &Scene) -> Result<(), ValidationError> {
    let mut v = Checker { issues: Vec::new() };
    v.scene(scene);
    if v.issues.is_empty() {
        Ok(())
    } else {
        Err(ValidationError { issues: v.issues })
    }
}

struct Checker {
    issues: Vec<Issue>,
}

impl Checker {
    fn push(&mut self, item: &str, field: &str, message: impl Into<String>) {
        self.issues.push(Issue {
            item: item.to_string(),
            field: field.to_string(),
            message: message.into(),
        });
    }

    fn scene(&mut self, scene: &Scene) {
        if scene.format_version == 0 || scene.format_version > SCENE_FORMAT_VERSION {
            self.push(
                "scene",
                "format_version",
                format!(
                    "{} is not a known version (1..={SCENE_FORMAT_VERSION})",
                    scene.format_version
                ),
            );
        }
        if scene.id.trim().is_empty() {
            self.push("scene", "id", "is empty");
        }
        if scene.floors.is_empty() {
            self.push("scene", "floors", "a scene needs at least one floor");
        }
        let mut room_ids = HashSet::new();
        let mut wall_ids = HashSet::new();
        let mut object_ids = HashSet::new();
        for (fi, floor) in scene.floors.iter().enumerate() {
            let item = format!("floors[{fi}]");
            if !floor.elevation.is_finite() {
                self.push(&item, "elevation", "is not a finite number");
            }
            if !(floor.ceiling_height > 0.0 && floor.ceiling_height.is_finite()) {
                self.push(
                    &item,
                    "ceiling_height",
                    format!("{} is not a positive height", floor.ceiling_height),
                );
            }
            let below = fi.checked_sub(1).map(|b| scene.floors[b].elevation);
            if let Some(below) = below
                && floor.elevation.partial_cmp(&below) != Some(std::cmp::Ordering::Greater)
            {
                self.push(
                    &item,
                    "elevation",
                    format!("{} is not above the floor below ({below})", floor.elevation),
                );
            }
            if floor.rooms.is_empty() {
                self.push(&item, "rooms", "a floor needs at least one room");
            }
            self.rooms(fi, floor, &mut room_ids);
            for (wi, wall) in floor.walls.iter().enumerate() {
                self.wall(&format!("floors[{fi}].walls[{wi}] ({})", wall.id), wall, &mut wall_ids);
            }
            for (oi, object) in floor.objects.iter().enumerate() {
                let item = format!("floors[{fi}].objects[{oi}] ({})", object.id);
                self.object(&item, fi, object, scene, &mut object_ids);
            }
        }
        let mut stair_ids = HashSet::new();
        for (si, stair) in scene.stairs.iter().enumerate() {
            self.stair(&format!("stairs[{si}] ({})", stair.id), stair, scene, &mut stair_ids);
        }
    }

    fn unique(&mut self, item: &str, id: &str, seen: &mut HashSet<String>, kind: &str) {
        if id.trim().is_empty() {
            self.push(item, "id", "is empty");
        } else if !seen.insert(id.to_string()) {
            self.push(item, "id", format!("'{id}' is used by another {kind} of this scene"));
        }
    }

    fn rooms(&mut self, fi: usize, floor: &Floor, ids: &mut HashSet<String>) {
        for (ri, room) in floor.rooms.iter().enumerate() {
            let item = format!("floors[{fi}].rooms[{ri}] ({})", room.id);
            self.unique(&item, &room.id, ids, "room");
            let poly = &room.polygon;
            if poly.len() < 3 {
                self.push(
                    &item,
                    "polygon",
                    format!("has {} vertices, a room needs at least 3", poly.len()),
                );
                continue;
            }
            if let Some(vi) = poly.iter().position(|v| !(v[0].is_finite() && v[1].is_finite())) {
                self.push(&item, &format!("polygon[{vi}]"), "is not a finite point");
                continue;
            }
            let n = poly.len();
            if let Some(vi) = (0..n).find(|&i| {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                (a[0] - b[0]).abs() < 1e-4 && (a[1] - b[1]).abs() < 1e-4
            }) {
                self.push(
                    &item,
                    &format!("polygon[{vi}]"),
                    "repeats the next vertex (do not close the polygon)",
                );
                continue;
            }
            let area = signed_area(poly);
            if area.abs() < MIN_ROOM_AREA {
                self.push(&item, "polygon", format!("is degenerate (area {area:.4} m^2)"));
                continue;
            }
            if let Some((i, j)) = self_intersection(poly) {
                self.push(&item, "polygon", format!("edges {i} and {j} cross (self-intersecting)"));
                continue;
            }
            if area < 0.0 {
                self.push(&item, "polygon", "runs clockwise; rooms must be counter-clockwise");
            }
        }
    }

    fn wall(&mut self, item: &str, wall: &Wall, ids: &mut HashSet<String>) {
        self.unique(item, &wall.id, ids, "wall");
        let nums = [wall.a[0], wall.a[1], wall.b[0], wall.b[1]];
        if nums.iter().any(|v| !v.is_finite()) {
            self.push(item, "a/b", "is not a finite point");
            return;
        }
        let length = wall.length();
        if length < 1e-3 {
            self.push(item, "b", "equals `a`: the wall has no length");
        }
        if !(wall.thickness > 0.0 && wall.thickness.is_finite()) {
            self.push(
                item,
                "thickness",
                format!("{} is not a positive thickness", wall.thickness),
            );
        }
        if !(wall.height > 0.0 && wall.height.is_finite()) {
            self.push(item, "height", format!("{} is not a positive height", wall.height));
        }
        let mut spans: Vec<(f32, f32, usize)> = Vec::new();
        for (oi, o) in wall.openings.iter().enumerate() {
            let field = format!("openings[{oi}]");
            if ![o.start, o.end, o.bottom, o.top].iter().all(|v| v.is_finite()) {
                self.push(item, &field, "holds a number that is not finite");
                continue;
            }
            if !(o.start >= -1e-3 && o.start < o.end && o.end <= length + 1e-3) {
                self.push(
                    item,
                    &format!("{field}.start/end"),
                    format!(
                        "[{}, {}] is not a span inside the wall (length {length:.3})",
                        o.start, o.end
                    ),
                );
            }
            if !(o.bottom >= -1e-3 && o.bottom < o.top && o.top <= wall.height + 1e-3) {
                self.push(
                    item,
                    &format!("{field}.bottom/top"),
                    format!(
                        "[{}, {}] is not inside the wall's height {}",
                        o.bottom, o.top, wall.height
                    ),
                );
            }
            if o.kind == OpeningKind::Door && o.bottom.abs() > 0.01 {
                self.push(
                    item,
                    &format!("{field}.bottom"),
                    format!("a door starts at the floor, not at {}", o.bottom),
                );
            }
            spans.push((o.start, o.end, oi));
        }
        spans.sort_by(|a, b| a.0.total_cmp(&b.0));
        for pair in spans.windows(2) {
            if pair[1].0 < pair[0].1 - 1e-3 {
                self.push(
                    item,
                    &format!("openings[{}]", pair[1].2),
                    format!("overlaps openings[{}]", pair[0].2),
                );
            }
        }
    }

    fn object(&mut self, item: &str, fi: usize, o: &Object, scene: &Scene, ids: &mut HashSet<String>) {
        self.unique(item, &o.id, ids, "object");
        if o.numbers().iter().any(|v| !v.is_finite()) {
            self.push(item, "center/size/yaw", "holds a number that is not finite");
            return;
        }
        if let Some(axis) = o.size.iter().position(|&s| s <= 0.0) {
            self.push(
                item,
                &format!("size[{axis}]"),
                format!("{} is not a positive extent", o.size[axis]),
            );
            return;
        }
        let floor = &scene.floors[fi];
        let polys: Vec<&[[f32; 2]]> = floor
            .rooms
            .iter()
            .filter(|r| r.polygon.len() >= 3)
            .map(|r| r.polygon.as_slice())
            .collect();
        let c = [o.center[0], o.center[1]];
        if !polys.iter().any(|p| point_in_polygon_tol(c, p, INSIDE_TOL)) {
            self.push(
                item,
                "center",
                format!("({:.3}, {:.3}) is not inside any room of floor {fi}", c[0], c[1]),
            );
            return;
        }
        for (k, corner) in o.footprint().iter().enumerate() {
            if !polys.iter().any(|p| point_in_polygon_tol(*corner, p, FOOTPRINT_TOL)) {
                self.push(
                    item,
                    "size/yaw",
                    format!(
                        "footprint corner {k} ({:.3}, {:.3}) lies outside the rooms of floor {fi}",
                        corner[0], corner[1]
                    ),
                );
                break;
            }
        }
        let bottom = o.center[2] - o.size[2] * 0.5;
        if bottom < floor.elevation - 0.05 || bottom > floor.elevation + floor.ceiling_height {
            self.push(
                item,
                "center[2]",
                format!(
                    "the box bottom z = {bottom:.3} is not between floor {fi}'s floor ({}) and ceiling",
                    floor.elevation
                ),
            );
        }
        for stair in &scene.stairs {
            if (stair.lower_floor == fi || stair.upper_floor == fi)
                && convex_overlap(&o.footprint(), &stair.footprint(), INSIDE_TOL)
            {
                let what = if stair.lower_floor == fi {
                    "stair"
                } else {
                    "stairwell of stair"
                };
                self.push(item, "center/size", format!("overlaps the {what} '{}'", stair.id));
            }
        }
    }

    fn stair(&mut self, item: &str, s: &Stair, scene: &Scene, ids: &mut HashSet<String>) {
        self.unique(item, &s.id, ids, "stair");
        let n = scene.floors.len();
        if s.lower_floor >= n {
            self.push(
                item,
                "lower_floor",
                format!("floor {} does not exist ({n} floors)", s.lower_floor),
            );
            return;
        }
        if s.upper_floor != s.lower_floor + 1 || s.upper_floor >= n {
            self.push(
                item,
                "upper_floor",
                format!(
                    "{} is not the floor right above lower_floor {} ({n} floors)",
                    s.upper_floor, s.lower_floor
                ),
            );
            return;
        }
        let nums = [s.bottom[0], s.bottom[1], s.yaw, s.width, s.run, s.rise];
        if nums.iter().any(|v| !v.is_finite()) {
            self.push(item, "bottom/yaw/width/run/rise", "holds a number that is not finite");
            return;
        }
        for (field, value) in [("width", s.width), ("run", s.run), ("rise", s.rise)] {
            if value <= 0.0 {
                self.push(item, field, format!("{value} is not a positive length"));
                return;
            }
        }
        if s.steps == 0 {
            self.push(item, "steps", "a stair needs at least one step");
        }
        let gap = scene.floors[s.upper_floor].elevation - scene.floors[s.lower_floor].elevation;
        if (gap - s.rise).abs() > 0.02 {
            self.push(
                item,
                "rise",
                format!("{} differs from the floor-to-floor height {gap:.3}", s.rise),
            );
        }
        let lower = &scene.floors[s.lower_floor];
        let upper = &scene.floors[s.upper_floor];
        let in_rooms = |floor: &Floor, p: [f32; 2]| {
            floor
                .rooms
                .iter()
                .filter(|r| r.polygon.len() >= 3)
                .any(|r| point_in_polygon_tol(p, &r.polygon, INSIDE_TOL))
        };
        for (k, corner) in s.footprint().iter().enumerate() {
            if !in_rooms(lower, *corner) {
                self.push(
                    item,
                    "bottom/yaw/width/run",
                    format!(
                        "footprint corner {k} ({:.3}, {:.3}) is outside the rooms of floor {}",
                        corner[0], corner[1], s.lower_floor
                    ),
                );
                return;
            }
        }
        let d = s.direction();
        let (b, t) = (s.bottom, s.top());
        let before = [b[0] - d[0] * 0.1, b[1] - d[1] * 0.1];
        if !in_rooms(lower, before) {
            self.push(
                item,
                "bottom",
                format!("no floor of floor {} in front of the first step", s.lower_floor),
            );
        }
        let beyond = [t[0] + d[0] * 0.1, t[1] + d[1] * 0.1];
        if !in_rooms(upper, beyond) {
            self.push(
                item,
                "run",
                format!("the top edge does not meet a room of floor {}", s.upper_floor),
            );
        }
    }
}
