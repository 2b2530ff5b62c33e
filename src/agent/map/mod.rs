//! The agent's online maps of one floor, built from depth and pose only.
//!
//! A [`FloorMap`] is a square grid (`AgentConfig::map_size` metres a side,
//! `AgentConfig::cell` cells) centred where the agent first stood on that
//! floor. Per cell it keeps a byte of flags (obstacle, explored, stair,
//! banned, collision, sinking, frontier), the highest point seen below the
//! robot's height, and a count of blocking cells within the robot's radius
//! (the inflated obstacle map, updated incrementally when a cell starts or
//! stops blocking). Every update touches only the cells the camera saw, so a
//! warm map allocates nothing and costs well under a millisecond per step
//! (docs/agent-maps.md has the figures).

mod cellbox;
mod integrate;
mod picture;
mod sinking;
pub mod synthetic;

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

pub use cellbox::CellBox;
pub(crate) use cellbox::disk_offsets;
use cellbox::{include, merge};
pub use sinking::SinkingRegion;

use super::config::AgentConfig;
use super::frontier::{Frontier, FrontierIndex};
use crate::grid::GridGeometry;

/// Bits of [`FloorMap`]'s per-cell flag byte.
pub(crate) mod flag {
    /// A depth point between the obstacle heights fell in the cell.
    pub const OBSTACLE: u8 = 1;
    /// The camera saw the floor here (or the space between it and the floor it saw).
    pub const EXPLORED: u8 = 2;
    /// Marked as stairs by the agent: no obstacle whatever its height, but
    /// off-limits to the floor planner (see [`FloorMap::traversal`]).
    pub const STAIR: u8 = 4;
    /// Inside a banned disk.
    pub const BANNED: u8 = 8;
    /// The robot bumped into something here.
    pub const COLLISION: u8 = 16;
    /// The highest point seen is below the floor by more than `h_floor`.
    pub const SINKING: u8 = 32;
    /// An explored free cell next to unknown space.
    pub const FRONTIER: u8 = 64;
    /// Became a frontier cell since the last depth update began.
    pub const NEW_FRONTIER: u8 = 128;
    /// Anything that makes a cell known (not unknown) for the frontier rule.
    pub const SEEN: u8 = OBSTACLE | EXPLORED | COLLISION | SINKING;
}

/// Whether a flag byte makes its cell a hard obstacle for the robot.
#[inline]
pub(crate) fn blocking(f: u8) -> bool {
    (f & flag::OBSTACLE != 0 && f & flag::STAIR == 0) || f & flag::COLLISION != 0
}

/// How the planner may use a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Traversal {
    /// Explored free floor: plan through it at full speed.
    Free,
    /// Never seen: plan through it optimistically, at a penalty.
    Unknown,
    /// Within the robot's radius of an obstacle, banned, sinking, or a marked
    /// stair: never entered from a free cell; only left when the robot
    /// already stands in it.
    Restricted,
    /// An obstacle or collision cell: never entered.
    Blocked,
}

/// What one update changed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MapUpdate {
    /// Cells that became explored.
    pub newly_explored: u32,
    /// Bounding box of every cell whose layers changed (inflation included).
    pub changed: Option<CellBox>,
    /// The obstacle, stair, ban or sinking layer changed, so
    /// [`FloorMap::revision`] moved on and cached paths are stale.
    pub blocking_changed: bool,
    /// Kept frontier clusters holding a cell that became frontier in this
    /// update (their [`Frontier::touched`] is set).
    pub touched_frontiers: usize,
}

/// Source of [`FloorMap`] identities, so a planner notices a floor change.
static NEXT_MAP_ID: AtomicU64 = AtomicU64::new(1);

/// The online maps of one floor.
#[derive(Debug, Clone)]
pub struct FloorMap {
    id: u64,
    geometry: GridGeometry,
    level_z: f32,
    flags: Vec<u8>,
    /// Highest point seen per cell below the robot's height (world z); NaN: none.
    height: Vec<f32>,
    /// Blocking cells whose centre lies within the robot's radius.
    inflation: Vec<u16>,
    inflate_disk: Vec<(i32, i32)>,
    inflate_radius: usize,
    agent_radius: f32,
    /// Sinking threshold, world z (level_z + h_floor).
    sink_z: f32,
    explored_cells: u32,
    explored_box: Option<CellBox>,
    /// Bounding box of the cells ever explored or blocking.
    seen_box: Option<CellBox>,
    revision: u64,
    bans: Vec<([f32; 2], f32)>,
    /// Cells changed since the current update began.
    pending: Option<CellBox>,
    pending_blocking: bool,
    /// Where NEW_FRONTIER bits may be set.
    new_frontier_box: Option<CellBox>,
    frontiers: FrontierIndex,
    /// Time the last update spent on frontiers (flags and clusters).
    frontier_time: Duration,
    scratch: integrate::Scratch,
}

impl FloorMap {
    /// An empty map of the floor at height `level_z` (world z of the floor the
    /// robot stands on), centred on `center`.
    pub fn new(level_z: f32, center: [f32; 2], config: &AgentConfig) -> FloorMap {
        let n = (config.map_size / config.cell).round().max(1.0) as usize;
        let half = n as f32 * config.cell * 0.5;
        let geometry = GridGeometry {
            origin: [center[0] - half, center[1] - half],
            cell: config.cell,
            width: n,
            height: n,
        };
        let radius_cells = config.agent_radius / config.cell;
        let len = geometry.len();
        FloorMap {
            id: NEXT_MAP_ID.fetch_add(1, Ordering::Relaxed),
            geometry,
            level_z,
            flags: vec![0; len],
            height: vec![f32::NAN; len],
            inflation: vec![0; len],
            inflate_disk: disk_offsets(radius_cells),
            inflate_radius: radius_cells.floor() as usize,
            agent_radius: config.agent_radius,
            sink_z: level_z + config.h_floor,
            explored_cells: 0,
            explored_box: None,
            seen_box: None,
            revision: 0,
            bans: Vec::new(),
            pending: None,
            pending_blocking: false,
            new_frontier_box: None,
            frontiers: FrontierIndex::new(len, config.min_frontier_cells),
            frontier_time: Duration::ZERO,
            scratch: integrate::Scratch::default(),
        }
    }

    /// Identity of this map (unique in the process): a planner that sees a
    /// different id drops its cached path.
    pub fn id(&self) -> u64 {
        self.id
    }

    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// World z of the floor this map is of.
    pub fn level_z(&self) -> f32 {
        self.level_z
    }

    /// Flat index of the cell holding a plan point.
    pub fn cell_of(&self, p: [f32; 2]) -> Option<usize> {
        self.geometry.index_of(p)
    }

    /// World plan position of a cell's centre.
    pub fn center(&self, i: usize) -> [f32; 2] {
        self.geometry.center_of_index(i)
    }

    /// A hard obstacle: seen obstacle points (off marked stairs) or a collision.
    pub fn is_obstacle(&self, i: usize) -> bool {
        blocking(self.flags[i])
    }

    pub fn is_explored(&self, i: usize) -> bool {
        self.flags[i] & flag::EXPLORED != 0
    }

    /// Within the robot's radius of a hard obstacle (the obstacle itself included).
    pub fn is_inflated(&self, i: usize) -> bool {
        self.inflation[i] > 0
    }

    /// Whether the planner may enter the cell from free floor: explored free
    /// or unknown, not inflated, banned, sinking or a marked stair.
    pub fn is_navigable(&self, i: usize) -> bool {
        matches!(self.traversal(i), Traversal::Free | Traversal::Unknown)
    }

    /// How the planner may use a cell.
    #[inline]
    pub fn traversal(&self, i: usize) -> Traversal {
        let f = self.flags[i];
        if blocking(f) {
            return Traversal::Blocked;
        }
        // A stair is walked only along its run, by the climb (navigator.rs),
        // never by the planner: a path across it meets the stair's side,
        // which the robot cannot step onto once the treads rise above its
        // climb limit (the simulator blocks it), and one into a stairwell
        // from above meets the rail. So marked stairs are restricted like
        // inflation: never entered from free floor, only left.
        if self.inflation[i] > 0 || f & (flag::BANNED | flag::SINKING | flag::STAIR) != 0 {
            return Traversal::Restricted;
        }
        if f & flag::EXPLORED != 0 {
            Traversal::Free
        } else {
            Traversal::Unknown
        }
    }

    /// Highest point seen in the cell below the robot's height (world z).
    pub fn height(&self, i: usize) -> Option<f32> {
        let h = self.height[i];
        h.is_finite().then_some(h)
    }

    /// Lower than the floor by more than `h_floor`: a way down or a drop-off.
    pub fn is_sinking(&self, i: usize) -> bool {
        self.flags[i] & flag::SINKING != 0
    }

    pub fn is_stair(&self, i: usize) -> bool {
        self.flags[i] & flag::STAIR != 0
    }

    pub fn is_frontier_cell(&self, i: usize) -> bool {
        self.flags[i] & flag::FRONTIER != 0
    }

    /// S: cells ever marked explored on this floor.
    pub fn explored_cells(&self) -> u32 {
        self.explored_cells
    }

    /// L: frontier cells in the kept clusters (those of at least
    /// `min_frontier_cells` cells).
    pub fn frontier_cells(&self) -> u32 {
        self.frontiers.kept_cells()
    }

    /// The kept frontier clusters, as of the last update.
    pub fn frontiers(&self) -> &[Frontier] {
        self.frontiers.list()
    }

    /// Whether a kept frontier cell lies within `tolerance` metres of `point`.
    pub fn is_frontier(&self, point: [f32; 2], tolerance: f32) -> bool {
        self.frontiers
            .is_frontier(&self.flags, &self.geometry, point, tolerance)
    }

    /// Bumps whenever a cell's traversability class may have changed through
    /// the obstacle, collision, stair, ban or sinking layers.
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// Bounding box of the explored cells.
    pub fn explored_box(&self) -> Option<CellBox> {
        self.explored_box
    }

    /// Bounding box of the cells ever explored or blocking: what a picture
    /// of the map should show.
    pub fn seen_box(&self) -> Option<CellBox> {
        self.seen_box
    }

    /// Whether the cell lies in a banned disk (its centre does).
    pub fn is_banned_cell(&self, i: usize) -> bool {
        self.flags[i] & flag::BANNED != 0
    }

    /// Make every cell within `radius` of `center` restricted, and remember the disk.
    pub fn ban_disk(&mut self, center: [f32; 2], radius: f32) -> MapUpdate {
        self.bans.push((center, radius));
        let before = self.begin();
        self.for_disk(center, radius, |map, i| map.set_flags(i, flag::BANNED, 0));
        self.finish(before)
    }

    /// Lift every ban: its cells are again what the sensors made them.
    pub fn clear_bans(&mut self) -> MapUpdate {
        let before = self.begin();
        for (center, radius) in std::mem::take(&mut self.bans) {
            self.for_disk(center, radius, |map, i| map.set_flags(i, 0, flag::BANNED));
        }
        self.finish(before)
    }

    /// Whether a plan point lies in a banned disk.
    pub fn is_banned(&self, point: [f32; 2]) -> bool {
        self.bans.iter().any(|&(c, r)| {
            let (dx, dy) = (point[0] - c[0], point[1] - c[1]);
            dx * dx + dy * dy <= r * r
        })
    }

    /// The banned disks, in the order they were banned.
    pub fn bans(&self) -> &[([f32; 2], f32)] {
        &self.bans
    }

    /// Mark cells (flat indices) as stairs: traversable whatever their height,
    /// and obstacle points on them are forgotten. Indices outside the grid are
    /// ignored.
    pub fn mark_stair_cells(&mut self, cells: impl IntoIterator<Item = usize>) -> MapUpdate {
        let before = self.begin();
        let len = self.flags.len();
        for i in cells.into_iter().filter(|&i| i < len) {
            self.set_flags(i, flag::STAIR, flag::OBSTACLE);
        }
        self.finish(before)
    }

    /// The robot tried to move forward from `position` facing `yaw` and did
    /// not move: mark a short segment across its heading, `distance` metres
    /// ahead, as collision cells (hard obstacles, inflated like any other).
    /// The segment is as wide as the robot's radius, so a door frame grazed
    /// by one shoulder does not close the whole door.
    pub fn mark_blocked_ahead(&mut self, position: [f32; 2], yaw: f32, distance: f32) -> MapUpdate {
        let before = self.begin();
        let (s, c) = yaw.sin_cos();
        let ahead = [position[0] + c * distance, position[1] + s * distance];
        let half = 0.5 * self.agent_radius;
        let steps = ((2.0 * half) / (0.5 * self.geometry.cell)).ceil() as i32;
        for k in 0..=steps {
            let t = -half + 2.0 * half * k as f32 / steps.max(1) as f32;
            let p = [ahead[0] - s * t, ahead[1] + c * t];
            if let Some(i) = self.geometry.index_of(p) {
                self.set_flags(i, flag::COLLISION, 0);
            }
        }
        self.finish(before)
    }

    /// Time the last update spent refreshing frontier flags and clusters
    /// (the benchmark reports its share of the update).
    pub fn last_frontier_time(&self) -> Duration {
        self.frontier_time
    }

    /// Total bytes reserved by the map's buffers (grids and scratch): constant
    /// once the map is warm, which the benchmark reports as a check that
    /// updates do not grow any buffer.
    pub fn reserved_bytes(&self) -> usize {
        self.flags.capacity()
            + 4 * self.height.capacity()
            + 2 * self.inflation.capacity()
            + 8 * self.inflate_disk.capacity()
            + 12 * self.bans.capacity()
            + self.frontiers.reserved_bytes()
            + self.scratch.reserved_bytes()
    }

    // ---- update machinery ----

    /// Start an update: remember the explored count so `finish` can report it.
    fn begin(&mut self) -> u32 {
        self.pending = None;
        self.pending_blocking = false;
        self.explored_cells
    }

    /// End an update: bump the revision if blocking changed, refresh the
    /// frontier flags around what changed and re-cluster if any moved.
    fn finish(&mut self, explored_before: u32) -> MapUpdate {
        let mut update = MapUpdate {
            newly_explored: self.explored_cells - explored_before,
            changed: self.pending,
            blocking_changed: self.pending_blocking,
            touched_frontiers: 0,
        };
        if self.pending_blocking {
            self.revision += 1;
        }
        let t = Instant::now();
        if let Some(region) = self.pending {
            let region = region.expanded(1, &self.geometry);
            let new_cells = self
                .frontiers
                .refresh_flags(&mut self.flags, &self.inflation, &self.geometry, region);
            if new_cells.changed {
                if new_cells.added {
                    merge(&mut self.new_frontier_box, region);
                }
                if let Some(within) = self.explored_box {
                    self.frontiers.recluster(&self.flags, &self.geometry, within);
                }
            }
        }
        update.touched_frontiers = self.frontiers.list().iter().filter(|f| f.touched).count();
        self.frontier_time = t.elapsed();
        update
    }

    /// Clear the "became frontier" bits of the previous depth update.
    fn clear_new_frontiers(&mut self) {
        self.frontiers.clear_touched();
        if let Some(b) = self.new_frontier_box.take() {
            for r in b.r0..=b.r1 {
                let row = &mut self.flags[r * self.geometry.width + b.c0..=r * self.geometry.width + b.c1];
                for f in row {
                    *f &= !flag::NEW_FRONTIER;
                }
            }
        }
    }

    /// Note a changed cell.
    #[inline]
    fn touch(&mut self, col: usize, row: usize) {
        include(&mut self.pending, col, row);
    }

    /// Set and clear flag bits of one cell, keeping the inflation counts, the
    /// revision and the changed box in step.
    fn set_flags(&mut self, i: usize, set: u8, clear: u8) {
        let old = self.flags[i];
        let new = (old | set) & !clear;
        if new == old {
            return;
        }
        self.flags[i] = new;
        let (c, r) = self.geometry.col_row(i);
        self.touch(c, r);
        if new & flag::EXPLORED != 0 && old & flag::EXPLORED == 0 {
            self.explored_cells += 1;
            include(&mut self.explored_box, c, r);
        }
        let (was, is) = (blocking(old), blocking(new));
        if is && !was || new & flag::EXPLORED != 0 && old & flag::EXPLORED == 0 {
            include(&mut self.seen_box, c, r);
        }
        if was != is {
            self.inflate(c, r, is);
        }
        if was != is || (old ^ new) & (flag::STAIR | flag::BANNED | flag::SINKING) != 0 {
            self.pending_blocking = true;
        }
    }

    /// Add (or remove) one blocking cell's disk to the inflation counts.
    fn inflate(&mut self, col: usize, row: usize, add: bool) {
        let (w, h) = (self.geometry.width as i32, self.geometry.height as i32);
        for &(dc, dr) in &self.inflate_disk {
            let (c, r) = (col as i32 + dc, row as i32 + dr);
            if c < 0 || r < 0 || c >= w || r >= h {
                continue;
            }
            let j = (r * w + c) as usize;
            if add {
                self.inflation[j] += 1;
            } else {
                self.inflation[j] -= 1;
            }
        }
        let k = self.inflate_radius;
        let b = CellBox::cell(col, row).expanded(k, &self.geometry);
        merge(&mut self.pending, b);
    }

    /// Call `f` on every cell whose centre lies within `radius` of `center`.
    fn for_disk(&mut self, center: [f32; 2], radius: f32, mut f: impl FnMut(&mut FloorMap, usize)) {
        let min = [center[0] - radius, center[1] - radius];
        let max = [center[0] + radius, center[1] + radius];
        let Some((c0, r0, c1, r1)) = self.geometry.cell_box(min, max) else {
            return;
        };
        for r in r0..=r1 {
            for c in c0..=c1 {
                let p = self.geometry.center(c, r);
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                if dx * dx + dy * dy <= radius * radius {
                    let i = self.geometry.index(c, r);
                    f(self, i);
                }
            }
        }
    }

    /// Mark a cell as an obstacle directly (tests build maps by hand).
    #[cfg(test)]
    pub(crate) fn test_mark_obstacles(&mut self, cells: impl IntoIterator<Item = usize>) -> MapUpdate {
        let before = self.begin();
        for i in cells {
            self.set_flags(i, flag::OBSTACLE, 0);
        }
        self.finish(before)
    }

    /// Set flag bits of cells directly (tests build maps by hand).
    #[cfg(test)]
    pub(crate) fn test_mark_flags(&mut self, cells: impl IntoIterator<Item = usize>, set: u8) -> MapUpdate {
        let before = self.begin();
        for i in cells {
            self.set_flags(i, set, 0);
        }
        self.finish(before)
    }

    /// Mark cells explored directly (tests build maps by hand).
    #[cfg(test)]
    pub(crate) fn test_mark_explored(&mut self, cells: impl IntoIterator<Item = usize>) -> MapUpdate {
        let before = self.begin();
        for i in cells {
            if !blocking(self.flags[i]) {
                self.set_flags(i, flag::EXPLORED, 0);
            }
        }
        self.finish(before)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_config() -> AgentConfig {
        AgentConfig {
            map_size: 10.0,
            ..AgentConfig::default()
        }
    }

    #[test]
    fn agent_maps_new_map_is_centred_and_unknown() {
        let m = FloorMap::new(0.0, [3.0, -2.0], &small_config());
        let g = *m.geometry();
        assert_eq!((g.width, g.height), (200, 200));
        assert!((g.origin[0] + 2.0).abs() < 1e-5 && (g.origin[1] + 7.0).abs() < 1e-5);
        let i = m.cell_of([3.0, -2.0]).unwrap();
        assert_eq!(m.traversal(i), Traversal::Unknown);
        assert!(m.is_navigable(i) && !m.is_explored(i) && m.height(i).is_none());
        assert_eq!((m.explored_cells(), m.frontier_cells(), m.revision()), (0, 0, 0));
    }

    #[test]
    fn agent_maps_obstacle_inflates_and_stair_clears_it() {
        let mut m = FloorMap::new(0.0, [0.0, 0.0], &small_config());
        let i = m.cell_of([0.0, 0.0]).unwrap();
        let u = m.test_mark_obstacles([i]);
        assert!(u.blocking_changed && m.revision() == 1);
        assert!(m.is_obstacle(i) && m.traversal(i) == Traversal::Blocked);
        // 0.15 m away: inside the 0.18 m radius; 0.25 m away: outside.
        let near = m.cell_of([0.15, 0.0]).unwrap();
        let far = m.cell_of([0.25, 0.0]).unwrap();
        assert_eq!(m.traversal(near), Traversal::Restricted);
        assert_eq!(m.traversal(far), Traversal::Unknown);
        let b = u.changed.unwrap();
        assert!(b.size().0 >= 7, "changed box covers the inflation: {b:?}");
        m.mark_stair_cells([i]);
        assert!(!m.is_obstacle(i) && m.is_stair(i) && m.revision() == 2);
        assert_eq!(m.traversal(near), Traversal::Unknown);
        // no obstacle, but the planner keeps off it: stairs are climbed, not crossed
        assert_eq!(m.traversal(i), Traversal::Restricted);
    }

    #[test]
    fn agent_maps_ban_disk_restricts_and_is_remembered() {
        let mut m = FloorMap::new(0.0, [0.0, 0.0], &small_config());
        m.ban_disk([1.0, 1.0], 0.5);
        assert!(m.is_banned([1.3, 1.3]) && !m.is_banned([1.4, 1.4]));
        let i = m.cell_of([1.2, 1.0]).unwrap();
        assert_eq!(m.traversal(i), Traversal::Restricted);
        assert_eq!(m.revision(), 1);
        assert_eq!(m.bans().len(), 1);
    }

    #[test]
    fn agent_maps_blocked_ahead_marks_a_collision_in_front() {
        let mut m = FloorMap::new(0.0, [0.0, 0.0], &small_config());
        let u = m.mark_blocked_ahead([0.0, 0.0], std::f32::consts::FRAC_PI_2, 0.25);
        assert!(u.blocking_changed);
        assert!(m.is_obstacle(m.cell_of([0.0, 0.25]).unwrap()));
        assert!(!m.is_obstacle(m.cell_of([0.25, 0.0]).unwrap()));
        assert!(!m.is_obstacle(m.cell_of([0.0, -0.25]).unwrap()));
    }
}
