//! Per-floor BEV layers: what is where on each floor's grid.

use crate::scene::{RoomType, Scene};

use super::config::{TruthConfig, TruthError};
use super::graph::{MAX_LABEL, MAX_STAIRS};
use super::raster::{paint_polygon, segment_rect};
use super::walls::{WallPiece, door_cuts, wall_pieces};
use crate::grid::GridGeometry;

/// Width of the fence drawn along stair sides and stairwell edges, in cells.
const FENCE_CELLS: f32 = 1.0;
/// Depth of the no-walk band past a stair's top on its lower floor, in
/// cells: wider than the longest grid move so no path steps off the top.
const TOP_BAND_CELLS: f32 = 3.0;
/// Navigable cells keep this many cells from the grid border: the erosion
/// does not count the outside of the grid as blocked, and a point near the
/// edge of the plan is never one the agent should stand on.
pub(crate) const BORDER_CELLS: usize = 2;

/// The BEV layers of one floor. Every layer is a row-major array over
/// [`FloorLayers::geometry`].
#[derive(Debug, Clone)]
pub struct FloorLayers {
    geometry: GridGeometry,
    elevation: f32,
    navigable: Vec<bool>,
    walls: Vec<bool>,
    wall_pieces: Vec<WallPiece>,
    doors: Vec<bool>,
    objects: Vec<u32>,
    rooms: Vec<u16>,
    room_types: Vec<RoomType>,
    stairs: Vec<u16>,
    stairwell: Vec<u16>,
}

impl FloorLayers {
    /// The grid all layers of the scene share.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// z of this floor's walking surface.
    pub fn elevation(&self) -> f32 {
        self.elevation
    }

    /// Cells where the agent's centre may stand: floor inside a room, door
    /// opening or stair footprint, off walls and objects, eroded by the agent
    /// radius; stairwells excluded.
    pub fn navigable(&self) -> &[bool] {
        &self.navigable
    }

    /// Cells covered by walls at floor level (door openings cut out).
    pub fn walls(&self) -> &[bool] {
        &self.walls
    }

    /// The walls' exact solid pieces (what the `walls` layer rasterises).
    pub(crate) fn wall_pieces(&self) -> &[WallPiece] {
        &self.wall_pieces
    }

    /// Cells inside a door opening.
    pub fn doors(&self) -> &[bool] {
        &self.doors
    }

    /// Instance id (1-based position in `Scene::objects()`) of the topmost
    /// object whose footprint covers the cell; 0 for none.
    pub fn objects(&self) -> &[u32] {
        &self.objects
    }

    /// Room index + 1 (into this floor's `rooms`) of the room covering the
    /// cell; 0 outside every room.
    pub fn rooms(&self) -> &[u16] {
        &self.rooms
    }

    /// Type of the room covering a cell.
    pub fn room_type_at(&self, index: usize) -> Option<RoomType> {
        match self.rooms.get(index).copied() {
            Some(r) if r > 0 => self.room_types.get(r as usize - 1).copied(),
            _ => None,
        }
    }

    /// Stair index + 1 where this floor holds a stair's steps; 0 elsewhere.
    pub fn stairs(&self) -> &[u16] {
        &self.stairs
    }

    /// Stair index + 1 where this floor has a stairwell (a hole over the
    /// steps of a stair coming up from below); 0 elsewhere.
    pub fn stairwell(&self) -> &[u16] {
        &self.stairwell
    }

    /// Is the plan point navigable on this floor? Off the grid is not.
    pub fn is_navigable(&self, p: [f32; 2]) -> bool {
        self.geometry.index_of(p).is_some_and(|i| self.navigable[i])
    }

    /// Navigable area, square metres.
    pub fn navigable_area(&self) -> f32 {
        let n = self.navigable.iter().filter(|&&b| b).count();
        n as f32 * self.geometry.cell * self.geometry.cell
    }
}

/// Check the scene's numbers and build the shared grid and every floor.
pub(crate) fn build_floors(
    scene: &Scene,
    config: &TruthConfig,
) -> Result<(GridGeometry, Vec<FloorLayers>), TruthError> {
    validate_scene(scene)?;
    let geometry = grid_for(scene, config)?;
    let mut floors = Vec::with_capacity(scene.floors.len());
    let mut first_instance = 1u32;
    for f in 0..scene.floors.len() {
        floors.push(build_floor(scene, f, geometry, config, first_instance));
        first_instance += scene.floors[f].objects.len() as u32;
    }
    Ok((geometry, floors))
}

fn scene_error(scene: &Scene, item: String, field: &'static str, reason: impl Into<String>) -> TruthError {
    TruthError::Scene {
        scene: scene.id.clone(),
        item,
        field,
        reason: reason.into(),
    }
}

fn finite(v: &[f32]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn validate_scene(scene: &Scene) -> Result<(), TruthError> {
    if scene.floors.is_empty() {
        return Err(scene_error(scene, "scene".into(), "floors", "has no floors"));
    }
    if scene.floors.len() > u8::MAX as usize {
        return Err(scene_error(scene, "scene".into(), "floors", "more than 255 floors"));
    }
    if scene.stairs.len() > MAX_STAIRS {
        return Err(scene_error(
            scene,
            "scene".into(),
            "stairs",
            format!("more than {MAX_STAIRS} stairs"),
        ));
    }
    let objects: usize = scene.floors.iter().map(|f| f.objects.len()).sum();
    if objects >= MAX_LABEL as usize {
        return Err(scene_error(
            scene,
            "scene".into(),
            "objects",
            format!("more than {} objects", MAX_LABEL - 1),
        ));
    }
    for (fi, floor) in scene.floors.iter().enumerate() {
        if !floor.elevation.is_finite() {
            return Err(scene_error(
                scene,
                format!("floor {fi}"),
                "elevation",
                "is not a finite number",
            ));
        }
        if floor.rooms.len() >= u16::MAX as usize {
            return Err(scene_error(scene, format!("floor {fi}"), "rooms", "too many rooms"));
        }
        for room in &floor.rooms {
            let item = format!("floor {fi} room '{}'", room.id);
            if room.polygon.len() < 3 {
                return Err(scene_error(scene, item, "polygon", "needs at least three vertices"));
            }
            if !room.polygon.iter().all(|p| finite(p)) {
                return Err(scene_error(scene, item, "polygon", "has a non-finite coordinate"));
            }
        }
        for wall in &floor.walls {
            let item = format!("floor {fi} wall '{}'", wall.id);
            if !finite(&wall.a) || !finite(&wall.b) {
                return Err(scene_error(scene, item, "a/b", "has a non-finite coordinate"));
            }
            if !(wall.thickness.is_finite() && wall.thickness >= 0.0) {
                return Err(scene_error(scene, item, "thickness", "must be a finite number >= 0"));
            }
            for o in &wall.openings {
                if !(o.start.is_finite() && o.end.is_finite() && o.bottom.is_finite() && o.top.is_finite()) {
                    return Err(scene_error(scene, item, "openings", "has a non-finite number"));
                }
            }
        }
        for obj in &floor.objects {
            let item = format!("floor {fi} object '{}'", obj.id);
            if !finite(&obj.center) || !finite(&obj.size) || !obj.yaw.is_finite() {
                return Err(scene_error(scene, item, "center/size/yaw", "has a non-finite number"));
            }
            if obj.size.iter().any(|&s| s < 0.0) {
                return Err(scene_error(scene, item, "size", "has a negative extent"));
            }
        }
    }
    for s in &scene.stairs {
        let item = format!("stair '{}'", s.id);
        let n = scene.floors.len();
        if s.lower_floor >= n || s.upper_floor >= n || s.lower_floor == s.upper_floor {
            return Err(scene_error(
                scene,
                item,
                "lower_floor/upper_floor",
                format!("must be two different floors below {n}"),
            ));
        }
        let sane = finite(&s.bottom)
            && s.yaw.is_finite()
            && s.width.is_finite()
            && s.width > 0.0
            && s.run.is_finite()
            && s.run > 0.0
            && s.rise.is_finite();
        if !sane {
            return Err(scene_error(
                scene,
                item,
                "bottom/yaw/width/run/rise",
                "must be finite, width and run positive",
            ));
        }
    }
    Ok(())
}

/// The grid over the plan bounds of every room, wall and stair, plus margin.
fn grid_for(scene: &Scene, config: &TruthConfig) -> Result<GridGeometry, TruthError> {
    let mut min = [f32::INFINITY; 2];
    let mut max = [f32::NEG_INFINITY; 2];
    let mut add = |p: [f32; 2]| {
        for k in 0..2 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    };
    for floor in &scene.floors {
        floor.rooms.iter().flat_map(|r| r.polygon.iter()).for_each(|&p| add(p));
        for w in &floor.walls {
            add(w.a);
            add(w.b);
        }
    }
    for s in &scene.stairs {
        s.footprint().iter().for_each(|&p| add(p));
    }
    if !min[0].is_finite() {
        return Err(scene_error(
            scene,
            "scene".into(),
            "rooms",
            "no floor has a room, wall or stair",
        ));
    }
    let g = GridGeometry::covering(min, max, config.cell, config.margin);
    if g.len() > config.max_cells_per_floor {
        return Err(scene_error(
            scene,
            "scene".into(),
            "rooms/walls",
            format!(
                "plan is {:.1} x {:.1} m: {} cells a floor, more than the limit {}",
                max[0] - min[0],
                max[1] - min[1],
                g.len(),
                config.max_cells_per_floor
            ),
        ));
    }
    Ok(g)
}

fn build_floor(scene: &Scene, fi: usize, g: GridGeometry, config: &TruthConfig, first_instance: u32) -> FloorLayers {
    let floor = &scene.floors[fi];
    let n = g.len();
    let cell = g.cell;

    let mut rooms = vec![0u16; n];
    for (ri, room) in floor.rooms.iter().enumerate() {
        paint_polygon(&g, &room.polygon, &mut rooms, ri as u16 + 1);
    }
    let mut free: Vec<bool> = rooms.iter().map(|&r| r > 0).collect();

    // walls (doors cut out, joined ends capped), and door openings as free floor
    let pieces = wall_pieces(&floor.walls);
    let mut walls = vec![false; n];
    for piece in &pieces {
        paint_polygon(&g, &piece.corners(0.0), &mut walls, true);
    }
    let mut doors = vec![false; n];
    for wall in &floor.walls {
        let len = wall.length();
        if len <= 1e-6 {
            continue;
        }
        let along = |t: f32| {
            let k = t / len;
            [
                wall.a[0] + (wall.b[0] - wall.a[0]) * k,
                wall.a[1] + (wall.b[1] - wall.a[1]) * k,
            ]
        };
        for (c0, c1) in door_cuts(wall, len) {
            if let Some(r) = segment_rect(along(c0), along(c1), wall.thickness.max(cell), 0.0, 0.0) {
                paint_polygon(&g, &r, &mut doors, true);
            }
        }
    }
    for i in 0..n {
        if doors[i] {
            free[i] = true;
        }
    }

    // stairs: steps on their lower floor, wells on their upper floor
    let mut stairs = vec![0u16; n];
    let mut stairwell = vec![0u16; n];
    let mut fence = vec![false; n];
    let mut top_band = vec![false; n];
    let fw = FENCE_CELLS * cell;
    for (si, s) in scene.stairs.iter().enumerate() {
        let (run, hw) = (s.run, s.half_width());
        if s.lower_floor == fi {
            paint_polygon(&g, &s.footprint(), &mut stairs, si as u16 + 1);
            paint_polygon(&g, &s.rect(0.0, run, hw, hw + fw), &mut fence, true);
            paint_polygon(&g, &s.rect(0.0, run, -hw - fw, -hw), &mut fence, true);
            let band = TOP_BAND_CELLS * cell;
            paint_polygon(
                &g,
                &s.rect(run, run + band, -hw - 2.0 * fw, hw + 2.0 * fw),
                &mut top_band,
                true,
            );
        }
        if s.upper_floor == fi {
            paint_polygon(&g, &s.footprint(), &mut stairwell, si as u16 + 1);
            paint_polygon(&g, &s.rect(0.0, run, hw - fw, hw), &mut fence, true);
            paint_polygon(&g, &s.rect(0.0, run, -hw, -hw + fw), &mut fence, true);
            paint_polygon(&g, &s.rect(0.0, fw, -hw, hw), &mut fence, true);
        }
    }
    for i in 0..n {
        if stairs[i] > 0 || stairwell[i] > 0 {
            free[i] = true;
        }
    }

    // objects, topmost last so it wins the instance layer
    let mut objects = vec![0u32; n];
    let mut blocking = vec![false; n];
    let mut order: Vec<usize> = (0..floor.objects.len()).collect();
    let top = |k: usize| floor.objects[k].center[2] + floor.objects[k].size[2] * 0.5;
    order.sort_by(|&a, &b| top(a).total_cmp(&top(b)));
    for k in order {
        let o = &floor.objects[k];
        let fp = o.footprint();
        paint_polygon(&g, &fp, &mut objects, first_instance + k as u32);
        let bottom = o.center[2] - o.size[2] * 0.5 - floor.elevation;
        let top = o.center[2] + o.size[2] * 0.5 - floor.elevation;
        if bottom < config.agent_height && top > 0.0 {
            paint_polygon(&g, &fp, &mut blocking, true);
        }
    }

    // erode free space by the agent radius
    let clear: Vec<bool> = (0..n)
        .map(|i| free[i] && !walls[i] && !blocking[i] && !fence[i])
        .collect();
    let mut navigable = crate::grid::erode(&clear, &g, config.agent_radius);
    // A cell whose centre lies exactly on a stair's top edge belongs to the
    // stair's footprint, to its stairwell on the upper floor and to the band
    // past its top: the stair keeps it, or neither floor could walk across
    // the edge.
    for (i, nav) in navigable.iter_mut().enumerate() {
        *nav = *nav && stairwell[i] == 0 && (!top_band[i] || stairs[i] > 0);
    }
    for r in 0..g.height {
        for c in 0..g.width {
            if r < BORDER_CELLS || c < BORDER_CELLS || r + BORDER_CELLS >= g.height || c + BORDER_CELLS >= g.width {
                navigable[r * g.width + c] = false;
            }
        }
    }

    FloorLayers {
        geometry: g,
        elevation: floor.elevation,
        navigable,
        walls,
        wall_pieces: pieces,
        doors,
        objects,
        rooms,
        room_types: floor.rooms.iter().map(|r| r.room_type).collect(),
        stairs,
        stairwell,
    }
}
