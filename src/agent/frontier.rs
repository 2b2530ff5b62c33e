//! Frontiers of a floor's explored area: where exploring can go on.
//!
//! A frontier cell is an explored free cell (not an obstacle, not within the
//! robot's radius of one, not sinking) with a 4-neighbour that is unknown
//! (neither explored, an obstacle, a collision nor sinking). Leaving out the
//! inflated cells keeps gaps between sampled wall points from counting as
//! frontiers, as VLFM does by clipping its explored area to the navigable map.
//! Frontier cells are grouped into 8-connected clusters; clusters smaller
//! than `min_frontier_cells` are noise and dropped.
//!
//! The flags are refreshed only inside the box an update changed; clusters
//! are rebuilt (over the explored area's bounding box) only when a flag
//! moved. Both reuse their buffers, so a warm update allocates nothing.

use serde::Serialize;

use super::map::{CellBox, flag};
use crate::grid::GridGeometry;

/// One kept frontier cluster.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Frontier {
    /// Number of frontier cells in the cluster.
    pub cells: u32,
    /// The cluster's cell nearest its centroid (world plan point): on the
    /// frontier even when the cluster is curved.
    pub point: [f32; 2],
    /// Bounding box of the cluster's cells.
    pub bbox: CellBox,
    /// The cluster holds a cell that became frontier in the latest update: it
    /// appeared or grew, so a new Frontier PoI may be made from it.
    pub touched: bool,
}

/// What a flag refresh did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct FlagChange {
    /// Some cell started or stopped being frontier.
    pub changed: bool,
    /// Some cell started being frontier.
    pub added: bool,
}

/// Label of the cells of a dropped (too small) cluster.
const DROPPED: u32 = u32::MAX;

/// Frontier flags' clusters and the buffers that build them.
#[derive(Debug, Clone)]
pub(crate) struct FrontierIndex {
    list: Vec<Frontier>,
    kept_cells: u32,
    min_cells: usize,
    /// Per cell: the clustering epoch that last visited it, and its cluster
    /// (index into `list`, or DROPPED) in that epoch.
    stamp: Vec<u32>,
    label: Vec<u32>,
    epoch: u32,
    queue: Vec<u32>,
}

impl FrontierIndex {
    pub(crate) fn new(len: usize, min_cells: usize) -> FrontierIndex {
        FrontierIndex {
            list: Vec::new(),
            kept_cells: 0,
            min_cells,
            stamp: vec![0; len],
            label: vec![DROPPED; len],
            epoch: 0,
            queue: Vec::new(),
        }
    }

    pub(crate) fn list(&self) -> &[Frontier] {
        &self.list
    }

    /// Forget which clusters the previous update touched.
    pub(crate) fn clear_touched(&mut self) {
        for f in &mut self.list {
            f.touched = false;
        }
    }

    pub(crate) fn kept_cells(&self) -> u32 {
        self.kept_cells
    }

    pub(crate) fn reserved_bytes(&self) -> usize {
        std::mem::size_of::<Frontier>() * self.list.capacity()
            + 4 * (self.stamp.capacity() + self.label.capacity() + self.queue.capacity())
    }

    /// Recompute the frontier bit of every cell in `region` (which must hold
    /// every cell whose own flags, inflation or 4-neighbours changed).
    /// Cells that become frontier also get `NEW_FRONTIER`.
    pub(crate) fn refresh_flags(
        &mut self,
        flags: &mut [u8],
        inflation: &[u16],
        g: &GridGeometry,
        region: CellBox,
    ) -> FlagChange {
        let w = g.width;
        let h = g.height;
        let unknown = |f: u8| f & flag::SEEN == 0;
        let mut change = FlagChange::default();
        for r in region.r0..=region.r1 {
            for c in region.c0..=region.c1 {
                let i = r * w + c;
                let f = flags[i];
                let free = f & flag::EXPLORED != 0
                    && f & (flag::OBSTACLE | flag::COLLISION | flag::SINKING) == 0
                    && inflation[i] == 0;
                let is = free
                    && ((c > 0 && unknown(flags[i - 1]))
                        || (c + 1 < w && unknown(flags[i + 1]))
                        || (r > 0 && unknown(flags[i - w]))
                        || (r + 1 < h && unknown(flags[i + w])));
                let was = f & flag::FRONTIER != 0;
                if is && !was {
                    flags[i] = f | flag::FRONTIER | flag::NEW_FRONTIER;
                    change.changed = true;
                    change.added = true;
                } else if !is && was {
                    flags[i] = f & !(flag::FRONTIER | flag::NEW_FRONTIER);
                    change.changed = true;
                }
            }
        }
        change
    }

    /// Rebuild the clusters from the frontier bits inside `within` (the
    /// explored area's bounding box: no frontier cell lies outside it).
    pub(crate) fn recluster(&mut self, flags: &[u8], g: &GridGeometry, within: CellBox) {
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.stamp.fill(0);
            self.epoch = 1;
        }
        let epoch = self.epoch;
        self.list.clear();
        self.kept_cells = 0;
        let w = g.width;
        for r in within.r0..=within.r1 {
            let row = r * w;
            for c in within.c0..=within.c1 {
                let i = row + c;
                if flags[i] & flag::FRONTIER == 0 || self.stamp[i] == epoch {
                    continue;
                }
                self.grow_cluster(flags, g, i);
            }
        }
    }

    /// Breadth-first 8-connected growth from a seed frontier cell; keeps the
    /// cluster if large enough.
    fn grow_cluster(&mut self, flags: &[u8], g: &GridGeometry, seed: usize) {
        let epoch = self.epoch;
        let (w, h) = (g.width as i64, g.height as i64);
        self.queue.clear();
        self.queue.push(seed as u32);
        self.stamp[seed] = epoch;
        let mut head = 0;
        let (mut sc, mut sr) = (0f64, 0f64);
        let mut bbox = CellBox::cell(seed % g.width, seed / g.width);
        let mut touched = false;
        while head < self.queue.len() {
            let i = self.queue[head] as usize;
            head += 1;
            let (c, r) = ((i % g.width) as i64, (i / g.width) as i64);
            sc += c as f64;
            sr += r as f64;
            bbox.include(c as usize, r as usize);
            touched |= flags[i] & flag::NEW_FRONTIER != 0;
            for dr in -1..=1 {
                for dc in -1..=1 {
                    let (nc, nr) = (c + dc, r + dr);
                    if (dc == 0 && dr == 0) || nc < 0 || nr < 0 || nc >= w || nr >= h {
                        continue;
                    }
                    let j = (nr * w + nc) as usize;
                    if flags[j] & flag::FRONTIER != 0 && self.stamp[j] != epoch {
                        self.stamp[j] = epoch;
                        self.queue.push(j as u32);
                    }
                }
            }
        }
        let n = self.queue.len();
        if n < self.min_cells {
            for &i in &self.queue {
                self.label[i as usize] = DROPPED;
            }
            return;
        }
        let (mc, mr) = (sc / n as f64, sr / n as f64);
        let mut best = seed;
        let mut best_d = f64::INFINITY;
        let id = self.list.len() as u32;
        for &i in &self.queue {
            let i = i as usize;
            self.label[i] = id;
            let (c, r) = ((i % g.width) as f64, (i / g.width) as f64);
            let d = (c - mc).powi(2) + (r - mr).powi(2);
            if d < best_d {
                best_d = d;
                best = i;
            }
        }
        self.kept_cells += n as u32;
        self.list.push(Frontier {
            cells: n as u32,
            point: g.center_of_index(best),
            bbox,
            touched,
        });
    }

    /// Whether a cell of a kept cluster lies within `tolerance` of `point`.
    pub(crate) fn is_frontier(&self, flags: &[u8], g: &GridGeometry, point: [f32; 2], tolerance: f32) -> bool {
        let t = tolerance.max(0.0);
        let Some((c0, r0, c1, r1)) = g.cell_box([point[0] - t, point[1] - t], [point[0] + t, point[1] + t]) else {
            return false;
        };
        for r in r0..=r1 {
            for c in c0..=c1 {
                let i = g.index(c, r);
                if flags[i] & flag::FRONTIER == 0 || self.stamp[i] != self.epoch || self.label[i] == DROPPED {
                    continue;
                }
                let p = g.center(c, r);
                if (p[0] - point[0]).powi(2) + (p[1] - point[1]).powi(2) <= t * t {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use crate::agent::config::AgentConfig;
    use crate::agent::map::FloorMap;

    fn config() -> AgentConfig {
        AgentConfig {
            map_size: 10.0,
            ..AgentConfig::default()
        }
    }

    /// Cells of the square `[x0, x1] x [y0, y1]` (metres).
    fn square(m: &FloorMap, x0: f32, y0: f32, x1: f32, y1: f32) -> Vec<usize> {
        let g = *m.geometry();
        let (c0, r0, c1, r1) = g.cell_box([x0, y0], [x1, y1]).unwrap();
        (r0..=r1).flat_map(|r| (c0..=c1).map(move |c| g.index(c, r))).collect()
    }

    #[test]
    fn agent_frontier_explored_square_has_one_ring_cluster() {
        let mut m = FloorMap::new(0.0, [0.0, 0.0], &config());
        let cells = square(&m, -1.0, -1.0, 1.0, 1.0);
        let u = m.test_mark_explored(cells.iter().copied());
        let f = m.frontiers();
        assert_eq!(f.len(), 1, "{f:?}");
        // The ring of a 40 x 40 square: 4 * 40 - 4 cells.
        assert_eq!(f[0].cells, 156);
        assert_eq!(m.frontier_cells(), 156);
        assert!(f[0].touched && u.touched_frontiers == 1);
        // The point is a ring cell (not the empty centre).
        let p = f[0].point;
        assert!(p[0].abs().max(p[1].abs()) > 0.9, "{p:?}");
        assert!(m.is_frontier([1.0, 0.0], 0.1) && !m.is_frontier([0.0, 0.0], 0.5));
    }

    #[test]
    fn agent_frontier_walls_and_small_clusters_are_not_frontiers() {
        let mut m = FloorMap::new(0.0, [0.0, 0.0], &config());
        m.test_mark_explored(square(&m, -1.0, -1.0, 1.0, 1.0));
        // Wall all round except a 1 m gap on the +x side.
        let mut wall = square(&m, -1.1, -1.1, 1.1, -1.05);
        wall.extend(square(&m, -1.1, 1.05, 1.1, 1.1));
        wall.extend(square(&m, -1.1, -1.1, -1.05, 1.1));
        wall.extend(square(&m, 1.05, -1.1, 1.1, -0.5));
        wall.extend(square(&m, 1.05, 0.5, 1.1, 1.1));
        m.test_mark_obstacles(wall);
        let f = m.frontiers().to_vec();
        assert_eq!(f.len(), 1, "{f:?}");
        let p = f[0].point;
        assert!(p[0] > 0.9 && p[1].abs() < 0.4, "frontier sits in the gap: {p:?}");
        // Gap 1 m minus the robot radius on each side: ~ 0.64 m = 13 cells.
        assert!((8..=16).contains(&f[0].cells), "{f:?}");
        assert!(!m.is_frontier([-1.0, 0.0], 0.1));
        // Exploring past the gap removes this frontier and makes a new one.
        m.test_mark_explored(square(&m, 1.0, -0.5, 2.0, 0.5));
        assert!(!m.is_frontier(p, 0.05));
        assert!(m.frontiers().iter().all(|f| f.point[0] > 1.1 || f.cells < 8));
    }

    #[test]
    fn agent_frontier_tiny_blob_is_dropped() {
        let mut m = FloorMap::new(0.0, [0.0, 0.0], &config());
        let u = m.test_mark_explored(square(&m, 0.0, 0.0, 0.05, 0.05));
        assert_eq!(m.frontiers().len(), 0);
        assert_eq!((m.frontier_cells(), u.touched_frontiers), (0, 0));
        assert!(!m.is_frontier([0.02, 0.02], 0.2));
    }
}
