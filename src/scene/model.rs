//! The scene model: multi-floor houses in our internal frame.
//!
//! Frame (docs/scenes.md): metres, right-handed, z up (ROS REP 103); yaw is measured
//! counter-clockwise from +x, in radians. Plan coordinates `(x, y)` are shared by
//! all floors; a floor sits at its own `elevation` (z of its walking surface).
//!
//! Everything that reaches the rest of the program (ground truth, renderer,
//! importers, native JSON) goes through these types, so they carry no caches and
//! no derived data: ground truth computes its BEV layers from them.

use serde::{Deserialize, Serialize};

use super::category::{Category, RoomType};

/// Version of the native scene format written in `Scene::format_version`.
pub const SCENE_FORMAT_VERSION: u32 = 1;

/// A house: one or more floors joined by stairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Native format version; readers refuse versions newer than they know.
    pub format_version: u32,
    /// Stable identifier, used in shard rows, episode files and splits.
    pub id: String,
    /// Where the scene came from, kept so a corpus can be traced back.
    pub source: SceneSource,
    /// Floors from the lowest up; `floors[i]` is floor index `i` everywhere.
    pub floors: Vec<Floor>,
    /// Staircases; each joins `lower_floor` to `upper_floor`.
    #[serde(default)]
    pub stairs: Vec<Stair>,
}

/// Provenance of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SceneSource {
    /// Our procedural generator, reproducible from the seed.
    Procedural { seed: u64, generator_version: String },
    /// A ProcTHOR house; `house` is its index in the file or its id.
    Procthor { file: String, house: String },
    /// Written by hand or by another tool in our native format.
    Native,
}

/// One storey of a house.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Floor {
    /// z of the walking surface, metres.
    pub elevation: f32,
    /// Floor-to-ceiling height, metres.
    pub ceiling_height: f32,
    /// Typed room polygons; together they make the floor's walkable surface.
    pub rooms: Vec<Room>,
    /// Wall segments with their door and window openings.
    pub walls: Vec<Wall>,
    /// Furniture and other objects standing on this floor.
    pub objects: Vec<Object>,
}

/// A room: a simple polygon (counter-clockwise, not closed: the last vertex
/// joins the first) with a type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Room {
    pub id: String,
    pub room_type: RoomType,
    /// Plan vertices `[x, y]`, at least three.
    pub polygon: Vec<[f32; 2]>,
}

/// A straight wall from `a` to `b` (plan coordinates, centre line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    pub id: String,
    pub a: [f32; 2],
    pub b: [f32; 2],
    /// Full thickness, centred on the a-b line.
    pub thickness: f32,
    /// Height above the floor's elevation.
    pub height: f32,
    /// Door and window holes, in wall-local coordinates.
    #[serde(default)]
    pub openings: Vec<Opening>,
}

impl Wall {
    /// Length of the centre line.
    pub fn length(&self) -> f32 {
        let dx = self.b[0] - self.a[0];
        let dy = self.b[1] - self.a[1];
        (dx * dx + dy * dy).sqrt()
    }
}

/// A hole in a wall. `start`/`end` are distances along the wall from `a`;
/// `bottom`/`top` are heights above the floor. A door has `bottom == 0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Opening {
    pub kind: OpeningKind,
    pub start: f32,
    pub end: f32,
    pub bottom: f32,
    pub top: f32,
}

/// What an opening is: only doors can be walked through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpeningKind {
    Door,
    Window,
}

/// An object as an oriented 3D box standing on its floor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    /// Unique within the scene.
    pub id: String,
    pub category: Category,
    /// World position of the box centre `[x, y, z]` (z absolute, not floor-relative).
    pub center: [f32; 3],
    /// Full extents `[along local x, along local y, height]`.
    pub size: [f32; 3],
    /// Rotation about z, radians, counter-clockwise from +x. The object's
    /// front (a bed's foot, a sofa's seat, a TV's screen) faces its local +y.
    pub yaw: f32,
    /// How the renderer should draw it; `None` means the category's usual shape.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<ShapeKind>,
    /// The source's own type name (e.g. ProcTHOR's `objectType`), for tracing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_type: Option<String>,
}

impl Object {
    /// Centre, size and yaw in one list: the numbers that must all be finite.
    pub fn numbers(&self) -> [f32; 7] {
        let ([x, y, z], [sx, sy, sz]) = (self.center, self.size);
        [x, y, z, sx, sy, sz, self.yaw]
    }

    /// The four plan corners of the footprint, counter-clockwise.
    pub fn footprint(&self) -> [[f32; 2]; 4] {
        let (s, c) = self.yaw.sin_cos();
        let hx = self.size[0] * 0.5;
        let hy = self.size[1] * 0.5;
        let corner = |lx: f32, ly: f32| [self.center[0] + lx * c - ly * s, self.center[1] + lx * s + ly * c];
        [corner(-hx, -hy), corner(hx, -hy), corner(hx, hy), corner(-hx, hy)]
    }
}

/// The renderer's shape vocabulary. Each kind is a small set of boxes that
/// reads as the thing to a person (a bed has a headboard and pillows, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShapeKind {
    Box,
    Bed,
    Sofa,
    Chair,
    Toilet,
    Tv,
    Plant,
    Table,
    Cabinet,
    Sink,
    Refrigerator,
    Counter,
    Bathtub,
    Shelf,
    Lamp,
    Stool,
    Ball,
}

/// A straight staircase. Its plan footprint is the rectangle that starts at
/// `bottom` (centre of the first step's front edge, on `lower_floor`) and runs
/// `run` metres along `yaw`, `width` wide, rising `rise` metres in `steps`
/// equal steps to the top edge, where it meets `upper_floor`. The upper floor
/// has a stairwell over the footprint (no walkable floor there).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stair {
    pub id: String,
    pub lower_floor: usize,
    pub upper_floor: usize,
    pub bottom: [f32; 2],
    pub yaw: f32,
    pub width: f32,
    pub run: f32,
    pub rise: f32,
    pub steps: u32,
}

/// A stair's plan frame: progress `t` (along) in the climbing direction,
/// 0 at the bottom edge and `run` at the top edge, and lateral offset `u`
/// (positive to the left, seen climbing). Ground truth's stair cells and
/// fences, motion's ramp and the renderer's standing height all read this
/// one geometry, so they cannot disagree about where a stair is.
impl Stair {
    /// Unit vector of the climbing direction in plan.
    pub fn direction(&self) -> [f32; 2] {
        let (s, c) = self.yaw.sin_cos();
        [c, s]
    }

    /// Unit vector to the left of the climbing direction.
    pub fn left(&self) -> [f32; 2] {
        let d = self.direction();
        [-d[1], d[0]]
    }

    /// Half the width: the footprint spans `u` in `[-half_width, half_width]`.
    pub fn half_width(&self) -> f32 {
        self.width * 0.5
    }

    /// Rise per metre of run (0 for a stair without run).
    pub fn slope(&self) -> f32 {
        if self.run > 0.0 { self.rise / self.run } else { 0.0 }
    }

    /// `(t, u)` of a plan point: metres along the run from the bottom edge,
    /// and signed metres to the left of the centre line.
    pub fn local(&self, p: [f32; 2]) -> (f32, f32) {
        let d = self.direction();
        let q = [p[0] - self.bottom[0], p[1] - self.bottom[1]];
        (q[0] * d[0] + q[1] * d[1], -q[0] * d[1] + q[1] * d[0])
    }

    /// Plan point of `(t, u)`.
    pub fn world(&self, t: f32, u: f32) -> [f32; 2] {
        let (d, l) = (self.direction(), self.left());
        [
            self.bottom[0] + d[0] * t + l[0] * u,
            self.bottom[1] + d[1] * t + l[1] * u,
        ]
    }

    /// The plan rectangle `t0..t1` by `u0..u1`, counter-clockwise when
    /// `t0 < t1` and `u0 < u1`.
    pub fn rect(&self, t0: f32, t1: f32, u0: f32, u1: f32) -> [[f32; 2]; 4] {
        [
            self.world(t0, u0),
            self.world(t1, u0),
            self.world(t1, u1),
            self.world(t0, u1),
        ]
    }

    /// Is the plan point on the footprint (edges included)?
    pub fn contains(&self, p: [f32; 2]) -> bool {
        let (t, u) = self.local(p);
        (0.0..=self.run).contains(&t) && u.abs() <= self.half_width()
    }

    /// How far up the run a plan point is, from 0 at the bottom edge to 1 at
    /// the top edge (clamped; 1 for a stair without run).
    pub fn progress(&self, p: [f32; 2]) -> f32 {
        if self.run > 0.0 {
            (self.local(p).0 / self.run).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Height of the walking surface over plan point `p`, given the two
    /// floors' elevations: it rises linearly along the run from `lower_z` to
    /// `upper_z`, so it meets the upper floor exactly at the top edge.
    pub fn height_at(&self, p: [f32; 2], lower_z: f32, upper_z: f32) -> f32 {
        lower_z + (upper_z - lower_z) * self.progress(p)
    }

    /// Walking length of a plan step `(dx, dy)` taken on the stair: the part
    /// along the climbing direction also rises.
    pub fn step_length(&self, dx: f32, dy: f32) -> f32 {
        let d = self.direction();
        let rise = (dx * d[0] + dy * d[1]) * self.slope();
        (dx * dx + dy * dy + rise * rise).sqrt()
    }

    /// Centre of the top edge, where the stair meets the upper floor.
    pub fn top(&self) -> [f32; 2] {
        let d = self.direction();
        [self.bottom[0] + d[0] * self.run, self.bottom[1] + d[1] * self.run]
    }

    /// The four plan corners of the footprint, counter-clockwise, starting at
    /// the bottom-right corner (seen climbing): `rect(0, run, -hw, hw)`.
    pub fn footprint(&self) -> [[f32; 2]; 4] {
        let hw = self.half_width();
        self.rect(0.0, self.run, -hw, hw)
    }

    /// Walking length along the stair's centre line (slope, not plan).
    pub fn slope_length(&self) -> f32 {
        (self.run * self.run + self.rise * self.rise).sqrt()
    }
}

impl Scene {
    /// Every object of every floor with its floor index.
    pub fn objects(&self) -> impl Iterator<Item = (usize, &Object)> {
        self.floors
            .iter()
            .enumerate()
            .flat_map(|(i, f)| f.objects.iter().map(move |o| (i, o)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stair_footprint_runs_along_yaw() {
        let s = Stair {
            id: "s".into(),
            lower_floor: 0,
            upper_floor: 1,
            bottom: [1.0, 2.0],
            yaw: std::f32::consts::FRAC_PI_2,
            width: 1.0,
            run: 3.0,
            rise: 2.0,
            steps: 10,
        };
        let t = s.top();
        assert!((t[0] - 1.0).abs() < 1e-5 && (t[1] - 5.0).abs() < 1e-5);
        let fp = s.footprint();
        // climbing +y, the right-hand side is +x
        assert!((fp[0][0] - 1.5).abs() < 1e-5 && (fp[0][1] - 2.0).abs() < 1e-5);
        assert!((fp[2][0] - 0.5).abs() < 1e-5 && (fp[2][1] - 5.0).abs() < 1e-5);
        assert!((s.slope_length() - 13f32.sqrt()).abs() < 1e-5);
    }

    #[test]
    fn stair_frame_round_trips_and_heights_run_from_floor_to_floor() {
        let s = Stair {
            id: "s".into(),
            lower_floor: 0,
            upper_floor: 1,
            bottom: [1.0, 2.0],
            yaw: 0.4,
            width: 1.2,
            run: 3.0,
            rise: 2.7,
            steps: 15,
        };
        let p = s.world(1.5, -0.3);
        let (t, u) = s.local(p);
        assert!((t - 1.5).abs() < 1e-5 && (u + 0.3).abs() < 1e-5);
        assert!(s.contains(p) && !s.contains(s.world(1.5, 0.61)) && !s.contains(s.world(-0.01, 0.0)));
        assert!((s.height_at(p, 0.0, 2.7) - 1.35).abs() < 1e-5);
        assert_eq!(s.height_at(s.world(4.0, 0.0), 0.0, 2.7), 2.7);
        assert_eq!(s.height_at(s.world(-1.0, 0.0), 0.0, 2.7), 0.0);
        // climbing straight up the run: walked length is the slope's
        let d = s.direction();
        assert!((s.step_length(d[0], d[1]) - (1.0f32 + 0.81).sqrt()).abs() < 1e-5);
        // across the run: no rise
        let l = s.left();
        assert!((s.step_length(l[0], l[1]) - 1.0).abs() < 1e-5);
        assert_eq!(s.footprint(), s.rect(0.0, 3.0, -0.6, 0.6));
        let top = s.top();
        let w = s.world(3.0, 0.0);
        assert!((top[0] - w[0]).abs() < 1e-6 && (top[1] - w[1]).abs() < 1e-6);
    }

    #[test]
    fn object_footprint_rotates_about_centre() {
        let o = Object {
            id: "o".into(),
            category: Category::Bed,
            center: [0.0, 0.0, 0.3],
            size: [2.0, 1.0, 0.6],
            yaw: std::f32::consts::FRAC_PI_2,
            shape: None,
            source_type: None,
        };
        let fp = o.footprint();
        assert!((fp[0][0] - 0.5).abs() < 1e-5 && (fp[0][1] + 1.0).abs() < 1e-5);
    }
}
