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

use super::layers::{BORDER_CELLS, FloorLayers};
use super::raster::SummedArea;
use super::stairs::StairFrame;
use crate::grid::GridGeometry;

/// Chamfer costs of a straight, diagonal and knight step.
const COST: [u32; 3] = [21, 30, 47];
/// Length in cells of one cost unit: makes the chamfer metric's worst
/// under- and over-estimates equal (about -1.38 % / +1.38 %).
const CELLS_PER_UNIT: f32 = 0.046_962_652;
/// Flag bit: the node has extra edges (a stair's top joins the upper floor).
const HAS_LINKS: u8 = 0x80;
/// Flag bit: a blocked cell lies within two cells, so paths may bend here
/// and the node relaxes all 16 moves.
const NEAR_BLOCKED: u8 = 0x40;
/// Low flag bits: stair index + 1 (costs include the rise).
const STAIR_BITS: u8 = 0x3f;
/// Most stairs a scene may have (the flag bits hold the index).
pub(crate) const MAX_STAIRS: usize = STAIR_BITS as usize;
/// Largest source label (object index + 1) a distance field may carry.
pub(crate) const MAX_LABEL: u32 = u32::MAX - 1;

/// The 16 moves as `(dx, dy, cost class)`.
const MOVES: [(i32, i32, usize); 16] = [
    (1, 0, 0),
    (-1, 0, 0),
    (0, 1, 0),
    (0, -1, 0),
    (1, 1, 1),
    (1, -1, 1),
    (-1, 1, 1),
    (-1, -1, 1),
    (2, 1, 2),
    (2, -1, 2),
    (-2, 1, 2),
    (-2, -1, 2),
    (1, 2, 2),
    (1, -2, 2),
    (-1, 2, 2),
    (-1, -2, 2),
];

/// One node's Dial state packed in a 32-bit word: the distance (cost units)
/// in the high 26 bits; a `SPECIAL` bit for nodes that must try all moves
/// (near a blocked cell, on a stair, with stair links); in the low 5 bits
/// the move that last improved it (`FROM_SOURCE` for a source, `FROM_LINK`
/// over a stair link). A blocked node is 0 (no distance is smaller); an
/// unreached one holds `UNREACHED_DIST`. The moves let the nearest source be
/// found by walking back, so the hot loop touches one word per neighbour.
pub(crate) type Packed = u32;

const PARENT_BITS: u32 = 5;
const PARENT_MASK: u32 = (1 << PARENT_BITS) - 1;
const SPECIAL: u32 = 1 << PARENT_BITS;
const DIST_SHIFT: u32 = PARENT_BITS + 1;
const LOW_MASK: u32 = (1 << DIST_SHIFT) - 1;
const UNREACHED_DIST: u32 = u32::MAX >> DIST_SHIFT;
const FROM_SOURCE: u32 = 16;
const FROM_LINK: u32 = 17;

/// `dist` with `parent`, keeping the `SPECIAL` bit of the node's old state.
#[inline(always)]
fn pack(dist: u32, old: Packed, parent: u32) -> Packed {
    (dist << DIST_SHIFT) | (old & SPECIAL) | parent
}

/// The smallest state a candidate distance must beat: equal distances do
/// not count as an improvement.
#[inline(always)]
fn beats(dist: u32, old: Packed) -> bool {
    ((dist << DIST_SHIFT) | LOW_MASK) < old
}

/// Distance (cost units) of a packed state.
#[inline(always)]
pub(crate) fn packed_dist(p: Packed) -> u32 {
    p >> DIST_SHIFT
}

/// Does a packed state hold a reached node?
#[inline(always)]
pub(crate) fn is_reached(p: Packed) -> bool {
    p != 0 && packed_dist(p) != UNREACHED_DIST
}

/// The result of [`NavGraph::dial`]: a packed state per node, and the
/// sources (sorted by node) with their labels.
pub(crate) struct DialResult {
    pub state: Vec<Packed>,
    pub sources: Vec<(u32, u32)>,
}

impl DialResult {
    /// Distance in cost units of a reached node.
    pub fn dist(&self, node: usize) -> Option<u32> {
        let p = *self.state.get(node)?;
        is_reached(p).then(|| packed_dist(p))
    }
}

/// Cells per tile edge: nodes are stored in 8 x 8 tiles (row-major inside a
/// tile, tiles row-major), so the cells a move reaches share cache lines and
/// pages far more often than in a row-major grid.
const TILE: usize = 8;
const TILE_NODES: usize = TILE * TILE;

/// Where a floor cell lives among the graph's nodes.
#[derive(Debug, Clone, Copy)]
struct Tiling {
    width: usize,
    tiles_x: usize,
    /// Nodes per floor (whole tiles; cells past the grid's edge are blocked).
    floor_nodes: usize,
}

impl Tiling {
    fn new(width: usize, height: usize) -> Tiling {
        let tiles_x = width.div_ceil(TILE);
        let tiles_y = height.div_ceil(TILE);
        Tiling {
            width,
            tiles_x,
            floor_nodes: tiles_x * tiles_y * TILE_NODES,
        }
    }

    fn node(&self, floor: usize, index: usize) -> usize {
        let (c, r) = (index % self.width, index / self.width);
        floor * self.floor_nodes + ((r / TILE) * self.tiles_x + c / TILE) * TILE_NODES + (r % TILE) * TILE + c % TILE
    }

    /// For each position in a tile, the node offset of each move.
    fn move_table(&self) -> Vec<[isize; 16]> {
        (0..TILE_NODES)
            .map(|pos| {
                let (lx, ly) = ((pos % TILE) as isize, (pos / TILE) as isize);
                MOVES.map(|(dx, dy, _)| {
                    let (x, y) = (lx + dx as isize, ly + dy as isize);
                    let (tx, ty) = (x.div_euclid(TILE as isize), y.div_euclid(TILE as isize));
                    let (nx, ny) = (x.rem_euclid(TILE as isize), y.rem_euclid(TILE as isize));
                    (ty * self.tiles_x as isize + tx) * TILE_NODES as isize + ny * TILE as isize + nx
                        - (ly * TILE as isize + lx)
                })
            })
            .collect()
    }
}

pub(crate) struct NavGraph {
    geometry: GridGeometry,
    floors: usize,
    navigable: Vec<bool>,
    /// The Dial's starting state: 0 for blocked nodes, unreached (with the
    /// `SPECIAL` bit where `flags` is not 0) for navigable ones.
    initial: Vec<Packed>,
    /// 0: plain cell. Low 7 bits: stair index + 1 (costs include the rise).
    /// `HAS_LINKS`: look up `links`.
    flags: Vec<u8>,
    tiling: Tiling,
    /// Node offset of each move, by the node's position in its tile.
    moves: Vec<[isize; 16]>,
    /// The move going back along each move.
    reverse: [usize; 16],
    plain_costs: [u32; 16],
    /// For a node reached by move `k`, the moves worth trying in open
    /// space: `k` and its two angular neighbours among the 16. In free space
    /// every chamfer-shortest path uses only the two moves bounding its
    /// direction (they form a unimodular basis and the weights are convex),
    /// so it never turns by more than one step of the angular order; where
    /// an obstacle makes it bend (`NEAR_BLOCKED`) all 16 moves are tried.
    windows: [[usize; 3]; 16],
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
        let mut navigable = Vec::with_capacity(n * floors.len());
        for f in floors {
            navigable.extend_from_slice(f.navigable());
        }
        let mut flags = vec![0u8; navigable.len()];
        let plain_costs = MOVES.map(|(_, _, k)| COST[k]);
        let mut by_angle: Vec<usize> = (0..16).collect();
        let angle = |k: usize| (MOVES[k].1 as f32).atan2(MOVES[k].0 as f32);
        by_angle.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)));
        let mut windows = [[0usize; 3]; 16];
        for (pos, &k) in by_angle.iter().enumerate() {
            windows[k] = [by_angle[(pos + 15) % 16], k, by_angle[(pos + 1) % 16]];
        }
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
                    flags[base_l + i] = (si + 1) as u8 & STAIR_BITS;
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
                let Some((c0, r0, c1, r1)) =
                    geometry.cell_box([p[0] - reach, p[1] - reach], [p[0] + reach, p[1] + reach])
                else {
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
        // nodes with a blocked cell in their 5 x 5 neighbourhood
        for (fi, _) in floors.iter().enumerate() {
            let base = fi * n;
            let blocked = SummedArea::new(geometry.width, geometry.height, |i| !navigable[base + i]);
            for r in 0..geometry.height {
                for c in 0..geometry.width {
                    let i = base + r * geometry.width + c;
                    if !navigable[i] {
                        continue;
                    }
                    let (c0, r0) = (c.saturating_sub(2), r.saturating_sub(2));
                    let (c1, r1) = ((c + 2).min(geometry.width - 1), (r + 2).min(geometry.height - 1));
                    if blocked.count(c0, r0, c1, r1) > 0 {
                        flags[i] |= NEAR_BLOCKED;
                    }
                }
            }
        }
        // from row-major cells to tiled nodes
        let tiling = Tiling::new(geometry.width, geometry.height);
        let total = tiling.floor_nodes * floors.len();
        let mut t_nav = vec![false; total];
        let mut t_flags = vec![0u8; total];
        for g in 0..navigable.len() {
            let node = tiling.node(g / n, g % n);
            t_nav[node] = navigable[g];
            t_flags[node] = flags[g];
        }
        let links: HashMap<u32, Vec<(u32, u32)>> = links
            .into_iter()
            .map(|(a, to)| {
                let a = tiling.node(a as usize / n, a as usize % n) as u32;
                let to = to
                    .into_iter()
                    .map(|(b, c)| (tiling.node(b as usize / n, b as usize % n) as u32, c))
                    .collect();
                (a, to)
            })
            .collect();
        let (navigable, flags) = (t_nav, t_flags);
        let moves = tiling.move_table();
        let reverse = MOVES.map(|(dx, dy, _)| {
            MOVES
                .iter()
                .position(|&(ex, ey, _)| ex == -dx && ey == -dy)
                .unwrap_or(0)
        });
        let initial = navigable
            .iter()
            .zip(&flags)
            .map(|(&nav, &f)| match (nav, f) {
                (false, _) => 0,
                (true, 0) => (UNREACHED_DIST << DIST_SHIFT) | PARENT_MASK,
                (true, _) => (UNREACHED_DIST << DIST_SHIFT) | SPECIAL | PARENT_MASK,
            })
            .collect();
        const { assert!(BORDER_CELLS >= 2) };
        NavGraph {
            geometry,
            floors: floors.len(),
            navigable,
            initial,
            flags,
            tiling,
            moves,
            reverse,
            plain_costs,
            windows,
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

    /// Global node of a floor's cell (flat row-major `index`).
    pub fn node(&self, floor: usize, index: usize) -> usize {
        self.tiling.node(floor, index)
    }

    /// Shortest distances (cost units) from `sources` (`(node, label)`,
    /// labels below `MAX_LABEL`; non-navigable sources are ignored) to every
    /// node. With `stop_at`, stops as soon as that node's distance is final.
    pub fn dial(&self, sources: &[(u32, u32)], stop_at: Option<u32>) -> DialResult {
        self.dial_with(sources, stop_at, true)
    }

    /// [`NavGraph::dial`], optionally without the open-space pruning (the
    /// plain 16-move relaxation, kept as the reference in tests).
    pub fn dial_with(&self, sources: &[(u32, u32)], stop_at: Option<u32>, prune: bool) -> DialResult {
        let mut state: Vec<Packed> = self.initial.clone();
        let nb = self.buckets;
        let mask = nb - 1;
        let mut buckets: Vec<Vec<u32>> = (0..nb).map(|_| Vec::with_capacity(1024)).collect();
        let mut pending = 0usize;
        let mut kept: Vec<(u32, u32)> = Vec::with_capacity(sources.len());
        for &(s, l) in sources {
            let i = s as usize;
            if self.is_navigable(i) && !is_reached(state[i]) {
                state[i] = pack(0, state[i], FROM_SOURCE);
                kept.push((s, l));
                buckets[0].push(s);
                pending += 1;
            }
        }
        kept.sort_unstable();
        let moves = &self.moves[..];
        let costs = self.plain_costs;
        let windows = self.windows;
        let len = state.len();
        let mut level: u32 = 0;
        while pending > 0 && level < UNREACHED_DIST - 1024 {
            let b = level as usize & mask;
            let mut items = std::mem::take(&mut buckets[b]);
            pending -= items.len();
            for &node in &items {
                let n = node as usize;
                let here = state[n];
                if packed_dist(here) != level {
                    continue; // stale: improved after being queued
                }
                if stop_at == Some(node) {
                    return DialResult { state, sources: kept };
                }
                let parent = here & PARENT_MASK;
                let offsets = &moves[n & (TILE_NODES - 1)];
                if prune && here & SPECIAL == 0 && parent < FROM_SOURCE {
                    for &k in &windows[parent as usize] {
                        let m = n.wrapping_add_signed(offsets[k]);
                        debug_assert!(m < len);
                        // SAFETY: `n` is navigable, and navigable cells lie
                        // at least BORDER_CELLS (2) cells inside their floor's
                        // grid (layers::build_floor clears the border), while
                        // a move spans at most 2 cells: `m` is a node of a
                        // cell of the same floor, inside `state`.
                        let old = unsafe { *state.get_unchecked(m) };
                        let nd = level + costs[k];
                        if beats(nd, old) {
                            // SAFETY: as above.
                            unsafe { *state.get_unchecked_mut(m) = pack(nd, old, k as u32) };
                            buckets[nd as usize & mask].push(m as u32);
                            pending += 1;
                        }
                    }
                    continue;
                }
                let flag = self.flags[n];
                let stair = (flag & STAIR_BITS) as usize;
                let cs = if stair > 0 {
                    &self.stair_costs[stair - 1]
                } else {
                    &costs
                };
                for k in 0..16 {
                    let m = n.wrapping_add_signed(offsets[k]);
                    let old = state[m];
                    let nd = level + cs[k];
                    if beats(nd, old) {
                        state[m] = pack(nd, old, k as u32);
                        buckets[nd as usize & mask].push(m as u32);
                        pending += 1;
                    }
                }
                if flag & HAS_LINKS != 0 {
                    for &(m, c) in self.links.get(&node).map(Vec::as_slice).unwrap_or(&[]) {
                        let m = m as usize;
                        let old = state[m];
                        let nd = level + c;
                        if beats(nd, old) {
                            // arriving over a link: try every move next
                            state[m] = pack(nd, old, FROM_LINK);
                            buckets[nd as usize & mask].push(m as u32);
                            pending += 1;
                        }
                    }
                }
            }
            items.clear();
            buckets[b] = items;
            level += 1;
        }
        DialResult { state, sources: kept }
    }

    /// The source a reached node's shortest path starts from, found by
    /// walking the recorded moves back.
    pub fn source_of(&self, state: &[Packed], node: usize) -> Option<u32> {
        let mut n = node;
        // a path never revisits a node, so this bounds the walk
        for _ in 0..state.len() {
            let p = *state.get(n)?;
            if !is_reached(p) {
                return None;
            }
            let parent = p & PARENT_MASK;
            match parent {
                FROM_SOURCE => return Some(n as u32),
                FROM_LINK => {
                    let d = packed_dist(p);
                    let links = self.links.get(&(n as u32))?;
                    let &(m, _) = links.iter().find(|&&(m, c)| {
                        let q = state[m as usize];
                        is_reached(q) && packed_dist(q) + c == d
                    })?;
                    n = m as usize;
                }
                k if (k as usize) < 16 => {
                    let back = self.reverse[k as usize];
                    n = n.wrapping_add_signed(self.moves[n & (TILE_NODES - 1)][back]);
                }
                _ => return None,
            }
        }
        None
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
                for &off in &self.moves[n & (TILE_NODES - 1)] {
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
