//! The walking graph over every floor's navigable cells and the bucket-queue
//! Dijkstra (Dial) that computes geodesic distances on it.
//!
//! Nodes are cells of all floors in one flat array (`floor * cells + index`).
//! Each node joins its 16 neighbours (the 8 around it and the 8 knight
//! moves), with integer costs 21 / 30 / 47 for straight / diagonal / knight
//! steps: the 5x5 chamfer weights that keep the grid distance within 1.4 %
//! of the Euclidean length in every direction (plain 8-connected steps are
//! off by up to 8 %). Costs on stair cells include the rise, and the top row
//! of a stair's cells joins the upper floor's cells past its top edge.
//!
//! Blocked cells hold distance 0 in the work array, so "is the neighbour
//! navigable" and "is the new distance shorter" are one comparison, and
//! navigable cells keep two cells from the grid border so no move needs a
//! bounds test.

use std::collections::HashMap;

use crate::scene::Scene;

use super::grid::GridGeometry;
use super::layers::{FloorLayers, BORDER_CELLS};
use super::stairs::StairFrame;

/// Chamfer costs of a straight, diagonal and knight step.
const COST: [u32; 3] = [21, 30, 47];
/// Length in cells of one cost unit: makes the chamfer metric's worst
/// under- and over-estimates equal (about -1.38 % / +1.38 %).
const CELLS_PER_UNIT: f32 = 0.046_962_652;
/// Flag bit: the node has extra edges (a stair's top joins the upper floor).
const HAS_LINKS: u8 = 0x80;

/// The 16 moves as `(dx, dy, cost class)`.
const MOVES: [(i32, i32, usize); 16] = [
    (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0),
    (1, 1, 1), (1, -1, 1), (-1, 1, 1), (-1, -1, 1),
    (2, 1, 2), (2, -1, 2), (-2, 1, 2), (-2, -1, 2),
    (1, 2, 2), (1, -2, 2), (-1, 2, 2), (-1, -2, 2),
];

/// Distances from [`NavGraph::dial`], in cost units; `u32::MAX` unreached.
pub(crate) struct DialResult {
    pub dist: Vec<u32>,
    /// Label of the source each node was reached from.
    pub label: Vec<u32>,
}

pub(crate) struct NavGraph {
    geometry: GridGeometry,
    floors: usize,
    navigable: Vec<bool>,
    /// 0: plain cell. Low 7 bits: stair index + 1 (costs include the rise).
    /// `HAS_LINKS`: look up `links`.
    flags: Vec<u8>,
    offsets: [isize; 16],
    plain_costs: [u32; 16],
    stair_costs: Vec<[u32; 16]>,
    links: HashMap<u32, Vec<(u32, u32)>>,
    /// Number of top-edge links of each stair.
    stair_links: Vec<usize>,
    buckets: usize,
    metres_per_unit: f32,
}

impl NavGraph {
    pub fn build(scene: &Scene, floors: &[FloorLayers]) -> NavGraph {
        let geometry = *floors[0].geometry();
        let n = geometry.len();
        let w = geometry.width as isize;
        let mut navigable = Vec::with_capacity(n * floors.len());
        for f in floors {
            navigable.extend_from_slice(f.navigable());
        }
        let mut flags = vec![0u8; navigable.len()];
        let offsets = MOVES.map(|(dx, dy, _)| dy as isize * w + dx as isize);
        let plain_costs = MOVES.map(|(_, _, k)| COST[k]);
        let metres_per_unit = CELLS_PER_UNIT * geometry.cell;
        let mut stair_costs = Vec::new();
        let mut links: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
        let mut stair_links = vec![0usize; scene.stairs.len()];
        let mut max_cost = *COST.iter().max().unwrap_or(&1);
        for (si, s) in scene.stairs.iter().enumerate() {
            let fr = StairFrame::of(s);
            let costs = MOVES.map(|(dx, dy, k)| {
                let plan = ((dx * dx + dy * dy) as f32).sqrt();
                let walk = fr.step_length(dx as f32, dy as f32);
                ((COST[k] as f32) * walk / plan).round() as u32
            });
            max_cost = max_cost.max(*costs.iter().max().unwrap_or(&1));
            stair_costs.push(costs);
            let lower = &floors[s.lower_floor];
            let upper = &floors[s.upper_floor];
            let base_l = s.lower_floor * n;
            let base_u = s.upper_floor * n;
            for (i, &st) in lower.stairs().iter().enumerate() {
                if st as usize == si + 1 && lower.navigable()[i] {
                    flags[base_l + i] = (si + 1) as u8;
                }
            }
            // join the top row of steps to the landing past the top edge
            let cell = geometry.cell;
            let reach = 2.5 * cell;
            for (i, &st) in lower.stairs().iter().enumerate() {
                if st as usize != si + 1 || !lower.navigable()[i] {
                    continue;
                }
                let p = geometry.center_of_index(i);
                let (t, _) = fr.local(p);
                if t < fr.run - 2.0 * cell {
                    continue;
                }
                let Some((c0, r0, c1, r1)) = geometry.cell_box([p[0] - reach, p[1] - reach], [p[0] + reach, p[1] + reach]) else {
                    continue;
                };
                for r in r0..=r1 {
                    for c in c0..=c1 {
                        let j = geometry.index(c, r);
                        if !upper.navigable()[j] {
                            continue;
                        }
                        let q = geometry.center(c, r);
                        let (tq, _) = fr.local(q);
                        let plan = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
                        if tq < fr.run || plan > reach {
                            continue;
                        }
                        let climb = (fr.run - t).max(0.0) * fr.slope;
                        let metres = (plan * plan + climb * climb).sqrt();
                        let cost = ((metres / metres_per_unit).round() as u32).max(1);
                        max_cost = max_cost.max(cost);
                        let (a, b) = ((base_l + i) as u32, (base_u + j) as u32);
                        links.entry(a).or_default().push((b, cost));
                        links.entry(b).or_default().push((a, cost));
                        flags[a as usize] |= HAS_LINKS;
                        flags[b as usize] |= HAS_LINKS;
                        stair_links[si] += 1;
                    }
                }
            }
        }
        debug_assert!(BORDER_CELLS >= 2);
        NavGraph {
            geometry,
            floors: floors.len(),
            navigable,
            flags,
            offsets,
            plain_costs,
            stair_costs,
            links,
            stair_links,
            buckets: (max_cost as usize + 1).next_power_of_two(),
            metres_per_unit,
        }
    }

    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    pub fn floors(&self) -> usize {
        self.floors
    }

    /// Metres per cost unit.
    pub fn metres_per_unit(&self) -> f32 {
        self.metres_per_unit
    }

    /// Number of stair-top links (each counted once per direction).
    pub fn link_count(&self) -> usize {
        self.links.values().map(Vec::len).sum()
    }

    /// Links joining stair `si`'s top to its upper floor.
    pub fn stair_links(&self, si: usize) -> usize {
        self.stair_links.get(si).copied().unwrap_or(0)
    }

    /// Is a global node navigable?
    pub fn is_navigable(&self, node: usize) -> bool {
        self.navigable.get(node).copied().unwrap_or(false)
    }

    /// Global node of a floor's cell.
    pub fn node(&self, floor: usize, index: usize) -> usize {
        floor * self.geometry.len() + index
    }

    /// Shortest distances (cost units) from `sources` (`(node, label)`; non
    /// navigable ones are ignored) to every node. With `stop_at`, stops as
    /// soon as that node's distance is final.
    pub fn dial(&self, sources: &[(u32, u32)], stop_at: Option<u32>) -> DialResult {
        let mut dist: Vec<u32> = self.navigable.iter().map(|&b| if b { u32::MAX } else { 0 }).collect();
        let mut label = vec![0u32; dist.len()];
        let nb = self.buckets;
        let mask = nb - 1;
        let mut buckets: Vec<Vec<u32>> = (0..nb).map(|_| Vec::new()).collect();
        let mut pending = 0usize;
        for &(s, l) in sources {
            let s = s as usize;
            if self.is_navigable(s) && dist[s] != 0 {
                dist[s] = 0;
                label[s] = l;
                buckets[0].push(s as u32);
                pending += 1;
            }
        }
        let offsets = self.offsets;
        let costs = self.plain_costs;
        let mut level: u32 = 0;
        while pending > 0 {
            let b = level as usize & mask;
            let mut items = std::mem::take(&mut buckets[b]);
            pending -= items.len();
            for &node in &items {
                let n = node as usize;
                if dist[n] != level {
                    continue; // stale: improved after being queued
                }
                if stop_at == Some(node) {
                    return DialResult { dist, label };
                }
                let lab = label[n];
                let flag = self.flags[n];
                if flag == 0 {
                    for k in 0..16 {
                        let m = n.wrapping_add_signed(offsets[k]);
                        let nd = level + costs[k];
                        // `n` is navigable, so it lies at least BORDER_CELLS
                        // inside its floor's grid and `m` is on the same floor.
                        let dm = &mut dist[m];
                        if nd < *dm {
                            *dm = nd;
                            label[m] = lab;
                            buckets[nd as usize & mask].push(m as u32);
                            pending += 1;
                        }
                    }
                } else {
                    let stair = (flag & !HAS_LINKS) as usize;
                    let cs = if stair > 0 { &self.stair_costs[stair - 1] } else { &costs };
                    for k in 0..16 {
                        let m = n.wrapping_add_signed(offsets[k]);
                        let nd = level + cs[k];
                        if nd < dist[m] {
                            dist[m] = nd;
                            label[m] = lab;
                            buckets[nd as usize & mask].push(m as u32);
                            pending += 1;
                        }
                    }
                    if flag & HAS_LINKS != 0 {
                        for &(m, c) in self.links.get(&node).map(Vec::as_slice).unwrap_or(&[]) {
                            let m = m as usize;
                            let nd = level + c;
                            if nd < dist[m] {
                                dist[m] = nd;
                                label[m] = lab;
                                buckets[nd as usize & mask].push(m as u32);
                                pending += 1;
                            }
                        }
                    }
                }
            }
            items.clear();
            buckets[b] = items;
            level += 1;
        }
        DialResult { dist, label }
    }

    /// Connected components of the walking graph: a component id per node
    /// (`u32::MAX` for non-navigable nodes) and each component's size.
    pub fn components(&self) -> (Vec<u32>, Vec<usize>) {
        let mut comp = vec![u32::MAX; self.navigable.len()];
        let mut sizes = Vec::new();
        let mut stack = Vec::new();
        for start in 0..self.navigable.len() {
            if !self.navigable[start] || comp[start] != u32::MAX {
                continue;
            }
            let id = sizes.len() as u32;
            let mut size = 0usize;
            comp[start] = id;
            stack.push(start);
            while let Some(n) = stack.pop() {
                size += 1;
                for &off in &self.offsets {
                    let m = n.wrapping_add_signed(off);
                    if self.navigable[m] && comp[m] == u32::MAX {
                        comp[m] = id;
                        stack.push(m);
                    }
                }
                if self.flags[n] & HAS_LINKS != 0 {
                    for &(m, _) in self.links.get(&(n as u32)).map(Vec::as_slice).unwrap_or(&[]) {
                        let m = m as usize;
                        if comp[m] == u32::MAX {
                            comp[m] = id;
                            stack.push(m);
                        }
                    }
                }
            }
            sizes.push(size);
        }
        (comp, sizes)
    }
}
