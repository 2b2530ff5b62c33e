//! ProcTHOR wall faces to our walls, and doors/windows to openings.
//!
//! ProcTHOR stores a wall once per side: an interior wall is two faces (one
//! per room, running in opposite directions) and an exterior wall is the
//! room's face plus, in most houses, a `wall|exterior|...` face. Faces with
//! the same two end points (to the millimetre) become one of our walls, with
//! [`WALL_THICKNESS`] and the taller face's height; the openings of both
//! faces land on it once.

use std::collections::HashMap;

use super::error::FieldError;
use super::schema::{HouseOpening, HouseWall, Vec3};
use crate::scene::model::{Opening, OpeningKind, Wall};

/// Thickness given to every imported wall. ProcTHOR walls are faces without
/// thickness; 10 cm is a common interior wall and, centred on the face line,
/// takes 5 cm from each room, which leaves ProcTHOR's ~1 m doors walkable.
pub const WALL_THICKNESS: f32 = 0.1;

/// How far a hole may reach past its wall's end before it is an error rather
/// than rounding (ProcTHOR writes hole corners with float noise).
const HOLE_TOLERANCE: f64 = 0.05;

/// One face, as seen from the merged wall it belongs to.
#[derive(Debug, Clone, Copy)]
struct Face {
    wall: usize,
    /// The face runs b -> a of the merged wall.
    reversed: bool,
    length: f64,
    height: f64,
}

/// The merged walls of a house and where each ProcTHOR face went.
#[derive(Debug, Default)]
pub(super) struct WallSet {
    pub walls: Vec<Wall>,
    faces: HashMap<String, Face>,
}

type Key = ((i64, i64), (i64, i64));

fn quantise(p: [f64; 2]) -> (i64, i64) {
    ((p[0] * 1000.0).round() as i64, (p[1] * 1000.0).round() as i64)
}

/// Plan end points and height of a face: `polygon[0]` to the next vertex at
/// another plan position (normally `polygon[1]`), height from the y range.
fn face_geometry(polygon: &[Vec3], field: &str) -> Result<([f64; 2], [f64; 2], f64), FieldError> {
    if let Some(i) = polygon
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
    {
        return Err(FieldError::new(
            format!("{field}.polygon[{i}]"),
            "coordinate is not a finite number",
        ));
    }
    let first = polygon
        .first()
        .ok_or_else(|| FieldError::new(format!("{field}.polygon"), "is empty; a wall needs 4 vertices"))?;
    let a = [first.x, first.z];
    let b = polygon
        .iter()
        .map(|p| [p.x, p.z])
        .find(|p| (p[0] - a[0]).hypot(p[1] - a[1]) > 1e-4)
        .ok_or_else(|| {
            FieldError::new(
                format!("{field}.polygon"),
                "all vertices share one plan point; the wall has no length",
            )
        })?;
    let (lo, hi) = polygon.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p.y), hi.max(p.y))
    });
    if hi - lo <= 1e-4 {
        return Err(FieldError::new(
            format!("{field}.polygon"),
            "all vertices are at one height; the wall has no height",
        ));
    }
    Ok((a, b, hi - lo))
}

impl WallSet {
    /// Merge the faces of `walls[]` into our walls.
    pub fn build(faces: &[HouseWall]) -> Result<WallSet, FieldError> {
        let mut set = WallSet::default();
        // merged wall index and the quantised `a` of its first face
        let mut by_key: HashMap<Key, (usize, (i64, i64))> = HashMap::new();
        for (i, face) in faces.iter().enumerate() {
            let field = format!("walls[{i}]");
            if set.faces.contains_key(&face.id) {
                return Err(FieldError::new(
                    format!("{field}.id"),
                    format!("duplicate wall id '{}'", face.id),
                ));
            }
            let (a, b, height) = face_geometry(&face.polygon, &field)?;
            let (ka, kb) = (quantise(a), quantise(b));
            let key = if ka <= kb { (ka, kb) } else { (kb, ka) };
            let length = (b[0] - a[0]).hypot(b[1] - a[1]);
            let placed = match by_key.get(&key) {
                Some(&(w, first_a)) => {
                    let wall = &mut set.walls[w];
                    wall.height = wall.height.max(height as f32);
                    Face {
                        wall: w,
                        reversed: first_a != ka,
                        length,
                        height,
                    }
                }
                None => {
                    let w = set.walls.len();
                    set.walls.push(Wall {
                        id: face.id.clone(),
                        a: [a[0] as f32, a[1] as f32],
                        b: [b[0] as f32, b[1] as f32],
                        thickness: WALL_THICKNESS,
                        height: height as f32,
                        openings: Vec::new(),
                    });
                    by_key.insert(key, (w, ka));
                    Face {
                        wall: w,
                        reversed: false,
                        length,
                        height,
                    }
                }
            };
            set.faces.insert(face.id.clone(), placed);
        }
        Ok(set)
    }

    /// Cut `opening` (the `index`-th of `doors` or `windows`, named by `list`)
    /// into the wall holding its `wall0` face.
    pub fn add_opening(
        &mut self,
        opening: &HouseOpening,
        kind: OpeningKind,
        list: &str,
        index: usize,
    ) -> Result<(), FieldError> {
        let field = format!("{list}[{index}]");
        let face = *self.faces.get(&opening.wall0).ok_or_else(|| {
            FieldError::new(
                format!("{field}.wall0"),
                format!("'{}' names unknown wall '{}'", opening.id, opening.wall0),
            )
        })?;
        if let Some(wall1) = &opening.wall1 {
            // Exterior faces are optional in ProcTHOR houses; an exterior door's
            // wall1 may name one that walls[] leaves out.
            if !self.faces.contains_key(wall1) && !wall1.starts_with("wall|exterior") {
                return Err(FieldError::new(
                    format!("{field}.wall1"),
                    format!("'{}' names unknown wall '{wall1}'", opening.id),
                ));
            }
        }
        let hole = &opening.hole_polygon;
        if hole.len() < 2 {
            return Err(FieldError::new(
                format!("{field}.holePolygon"),
                format!("has {} points; needs its two corners", hole.len()),
            ));
        }
        if let Some(i) = hole.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(FieldError::new(
                format!("{field}.holePolygon[{i}]"),
                "coordinate is not a finite number",
            ));
        }
        let (x0, x1, y0, y1) = hole.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
            |(x0, x1, y0, y1), p| (x0.min(p.x), x1.max(p.x), y0.min(p.y), y1.max(p.y)),
        );
        if x0 < -HOLE_TOLERANCE || x1 > face.length + HOLE_TOLERANCE {
            return Err(FieldError::new(
                format!("{field}.holePolygon"),
                format!(
                    "spans x {x0:.3}..{x1:.3} m but wall '{}' is {:.3} m long",
                    opening.wall0, face.length
                ),
            ));
        }
        let (x0, x1) = (x0.max(0.0), x1.min(face.length));
        if x1 - x0 < 1e-3 {
            return Err(FieldError::new(format!("{field}.holePolygon"), "has no width"));
        }
        let (start, end) = if face.reversed {
            (face.length - x1, face.length - x0)
        } else {
            (x0, x1)
        };
        let (bottom, top) = match kind {
            OpeningKind::Door => (0.0, y1.min(face.height)),
            OpeningKind::Window => (y0.max(0.0), y1.min(face.height)),
        };
        if top - bottom < 1e-3 {
            return Err(FieldError::new(
                format!("{field}.holePolygon"),
                "has no height inside the wall",
            ));
        }
        let wall = &mut self.walls[face.wall];
        wall.openings.push(Opening {
            kind,
            start: start as f32,
            end: end as f32,
            bottom: bottom as f32,
            top: top as f32,
        });
        wall.openings.sort_by(|p, q| p.start.total_cmp(&q.start));
        Ok(())
    }
}
