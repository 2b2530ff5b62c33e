//! A walking graph over the free cells of one or more grid layers, for the
//! bucket-queue Dijkstra in [`super::dial`].
//!
//! Every layer shares one [`GridGeometry`]; a node is a cell of a layer.
//! Cells join their 32 chamfer neighbours on the same layer (see
//! [`super::chamfer`]). On top of that a caller may give cells a *cost class*
//! (their moves cost more, e.g. a stair whose steps also rise) and add
//! *links*, extra edges between any two cells of any layers (e.g. a stair's
//! top joining the floor above). Ground truth builds its multi-floor graph
//! this way; an agent builds a single-layer graph from its own map with
//! [`ChamferGraph::from_mask`].
//!
//! A move spans up to three cells and only its end cell is tested, so it
//! can pass blocked cells its line crosses: obstacles must be at least three
//! cells thick (or a move jumps them), and at a bare square corner a path
//! may cut the corner's cells (less than a cell; about 2 % of a path bending
//! round it). A mask eroded by a body radius (see [`super::erode`]) is
//! thick enough and rounds its corners, where the cut is far smaller.

use std::collections::HashMap;

use super::GridGeometry;
use super::chamfer::{
    CELLS_PER_UNIT, COST, DIST_SHIFT, MOVE_COUNT, MOVES, PAD, PARENT_MASK, Packed, SPECIAL, TILE_NODES, Tiling,
    UNREACHED_DIST,
};
use super::summed::SummedArea;

/// Flag bit: the node has links.
pub(crate) const HAS_LINKS: u8 = 0x80;
/// Flag bit: a blocked cell, the grid's edge or a cell of a cost class lies
/// within [`REACH`] cells, so shortest paths may bend here and the node
/// relaxes all moves (see `ChamferGraph::windows`).
pub(crate) const NEAR_BLOCKED: u8 = 0x40;
/// Cells a move spans at most: a node whose neighbourhood this far holds
/// nothing but plain open floor relaxes only three moves.
pub(crate) const REACH: usize = 3;
/// Low flag bits: cost class (0 plain, k: the k-th added class).
pub(crate) const CLASS_BITS: u8 = 0x3f;
/// Most cost classes a graph may have besides the plain one.
pub const MAX_COST_CLASSES: usize = CLASS_BITS as usize;
/// Largest source label a search may carry.
pub const MAX_LABEL: u32 = u32::MAX - 1;

/// Collects a graph's cells, cost classes and links; [`GraphBuilder::build`]
/// lays them out for the search.
#[derive(Debug, Clone)]
pub struct GraphBuilder {
    geometry: GridGeometry,
    layers: usize,
    navigable: Vec<bool>,
    flags: Vec<u8>,
    class_costs: Vec<[u32; MOVE_COUNT]>,
    /// Links by row-major global cell (`layer * cells + index`).
    links: HashMap<u32, Vec<(u32, u32)>>,
    max_cost: u32,
}

impl GraphBuilder {
    /// A builder over `navigable`, the free cells of every layer one after
    /// the other (`layer * geometry.len() + index`). Panics unless its length
    /// is a positive multiple of the grid's size.
    pub fn new(geometry: GridGeometry, navigable: Vec<bool>) -> GraphBuilder {
        let n = geometry.len();
        assert!(
            n > 0 && !navigable.is_empty() && navigable.len().is_multiple_of(n),
            "the mask must hold whole layers of the grid"
        );
        GraphBuilder {
            geometry,
            layers: navigable.len() / n,
            flags: vec![0; navigable.len()],
            navigable,
            class_costs: Vec::new(),
            links: HashMap::new(),
            max_cost: *COST.iter().max().unwrap_or(&1),
        }
    }

    /// Number of layers.
    pub fn layers(&self) -> usize {
        self.layers
    }

    /// Metres per cost unit of the graph being built.
    pub fn metres_per_unit(&self) -> f32 {
        CELLS_PER_UNIT * self.geometry.cell
    }

    /// Add a cost class: from a cell of this class, the move by `(dx, dy)`
    /// cells costs its chamfer cost times `walk_length(dx, dy) / |(dx, dy)|`,
    /// so `walk_length` is the length (in cells) actually walked for that
    /// plan step. Returns the class number for [`GraphBuilder::set_class`],
    /// or `None` when [`MAX_COST_CLASSES`] are already in use.
    pub fn add_cost_class(&mut self, walk_length: impl Fn(f32, f32) -> f32) -> Option<u8> {
        if self.class_costs.len() >= MAX_COST_CLASSES {
            return None;
        }
        let costs = MOVES.map(|(dx, dy, k)| {
            let plan = ((dx * dx + dy * dy) as f32).sqrt();
            let walk = walk_length(dx as f32, dy as f32);
            ((COST[k] as f32) * walk / plan).round() as u32
        });
        self.max_cost = self.max_cost.max(*costs.iter().max().unwrap_or(&1));
        self.class_costs.push(costs);
        Some(self.class_costs.len() as u8)
    }

    /// Give cell `index` of `layer` a cost class (0: plain moves).
    pub fn set_class(&mut self, layer: usize, index: usize, class: u8) {
        let i = layer * self.geometry.len() + index;
        self.flags[i] = (self.flags[i] & !CLASS_BITS) | (class & CLASS_BITS);
    }

    /// Join two cells (`(layer, index)`) both ways by an edge `metres` long
    /// (rounded to cost units, at least one). Returns false, adding nothing,
    /// when either cell is not navigable.
    pub fn link(&mut self, a: (usize, usize), b: (usize, usize), metres: f32) -> bool {
        let n = self.geometry.len();
        let (ga, gb) = (a.0 * n + a.1, b.0 * n + b.1);
        if !self.navigable[ga] || !self.navigable[gb] {
            return false;
        }
        let cost = ((metres / self.metres_per_unit()).round() as u32).max(1);
        self.max_cost = self.max_cost.max(cost);
        self.links.entry(ga as u32).or_default().push((gb as u32, cost));
        self.links.entry(gb as u32).or_default().push((ga as u32, cost));
        self.flags[ga] |= HAS_LINKS;
        self.flags[gb] |= HAS_LINKS;
        true
    }

    /// Lay the graph out for searching.
    pub fn build(self) -> ChamferGraph {
        let GraphBuilder {
            geometry,
            layers,
            navigable,
            mut flags,
            class_costs,
            links,
            max_cost,
        } = self;
        let (w, h) = (geometry.width, geometry.height);
        let n = geometry.len();
        // nodes whose 7 x 7 neighbourhood is not uniform open floor: a blocked
        // cell, the grid's edge or a cell of a cost class lies within REACH cells
        for layer in 0..layers {
            let base = layer * n;
            let blocked = SummedArea::new(w, h, |i| !navigable[base + i]);
            let costly = SummedArea::new(w, h, |i| flags[base + i] & CLASS_BITS != 0);
            for r in 0..h {
                for c in 0..w {
                    let i = base + r * w + c;
                    if !navigable[i] {
                        continue;
                    }
                    let edge = c < REACH || r < REACH || c + REACH >= w || r + REACH >= h;
                    let (c0, r0) = (c.saturating_sub(REACH), r.saturating_sub(REACH));
                    let (c1, r1) = ((c + REACH).min(w - 1), (r + REACH).min(h - 1));
                    if edge || blocked.count(c0, r0, c1, r1) > 0 || costly.count(c0, r0, c1, r1) > 0 {
                        flags[i] |= NEAR_BLOCKED;
                    }
                }
            }
        }
        // from row-major cells to tiled nodes
        let tiling = Tiling::new(w, h);
        let total = tiling.layer_nodes * layers;
        let mut t_nav = vec![false; total];
        let mut t_flags = vec![0u8; total];
        for g in 0..navigable.len() {
            let node = tiling.node(g / n, g % n);
            t_nav[node] = navigable[g];
            t_flags[node] = flags[g];
        }
        let to_node = |g: u32| tiling.node(g as usize / n, g as usize % n) as u32;
        let links: HashMap<u32, Vec<(u32, u32)>> = links
            .into_iter()
            .map(|(a, to)| (to_node(a), to.into_iter().map(|(b, c)| (to_node(b), c)).collect()))
            .collect();
        let moves = tiling.move_table();
        check_border(&tiling, &moves, &t_nav, (w, h, layers));
        let reverse = MOVES.map(|(dx, dy, _)| {
            MOVES
                .iter()
                .position(|&(ex, ey, _)| ex == -dx && ey == -dy)
                .unwrap_or(0)
        });
        let mut by_angle: Vec<usize> = (0..MOVE_COUNT).collect();
        let angle = |k: usize| (MOVES[k].1 as f32).atan2(MOVES[k].0 as f32);
        by_angle.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)));
        let mut windows = [[0usize; 3]; MOVE_COUNT];
        for (pos, &k) in by_angle.iter().enumerate() {
            windows[k] = [
                by_angle[(pos + MOVE_COUNT - 1) % MOVE_COUNT],
                k,
                by_angle[(pos + 1) % MOVE_COUNT],
            ];
        }
        let initial = t_nav
            .iter()
            .zip(&t_flags)
            .map(|(&nav, &f)| match (nav, f) {
                (false, _) => 0,
                (true, 0) => (UNREACHED_DIST << DIST_SHIFT) | PARENT_MASK,
                (true, _) => (UNREACHED_DIST << DIST_SHIFT) | SPECIAL | PARENT_MASK,
            })
            .collect();
        const { assert!(PAD >= REACH) };
        ChamferGraph {
            geometry,
            layers,
            navigable: t_nav,
            initial,
            flags: t_flags,
            tiling,
            moves,
            reverse,
            plain_costs: MOVES.map(|(_, _, k)| COST[k]),
            windows,
            class_costs,
            links,
            buckets: (max_cost as usize + 1).next_power_of_two(),
            metres_per_unit: CELLS_PER_UNIT * geometry.cell,
        }
    }
}

/// Check, for the graph being built, what the search's unchecked indexing
/// relies on (`PAD`'s const assert only says the pad is wide enough): every
/// move from a cell within [`REACH`] cells of the grid's edge lands on a node of
/// the same layer, on the node of the cell it reaches when that cell is on
/// the grid, else on a blocked pad node. Interior cells' moves stay on the
/// grid, so the edge band is all that needs checking (a few thousand
/// nodes, next to the millions the layout above touches).
fn check_border(
    tiling: &Tiling,
    moves: &[[isize; MOVE_COUNT]],
    navigable: &[bool],
    (w, h, layers): (usize, usize, usize),
) {
    let band = |c: usize, r: usize| c < REACH || r < REACH || c + REACH >= w || r + REACH >= h;
    for layer in 0..layers {
        let nodes = layer * tiling.layer_nodes..(layer + 1) * tiling.layer_nodes;
        for r in 0..h {
            for c in (0..w).filter(|&c| band(c, r)) {
                let node = tiling.node(layer, r * w + c);
                for (k, &(dx, dy, _)) in MOVES.iter().enumerate() {
                    let to = node.checked_add_signed(moves[node % TILE_NODES][k]);
                    let (tc, tr) = (c as i64 + i64::from(dx), r as i64 + i64::from(dy));
                    let on_grid = (0..w as i64).contains(&tc) && (0..h as i64).contains(&tr);
                    let ok = match to {
                        Some(to) if nodes.contains(&to) => {
                            if on_grid {
                                to == tiling.node(layer, tr as usize * w + tc as usize)
                            } else {
                                !navigable[to]
                            }
                        }
                        _ => false,
                    };
                    assert!(
                        ok,
                        "move ({dx}, {dy}) from cell ({c}, {r}) of layer {layer} leaves the graph's blocked border"
                    );
                }
            }
        }
    }
}

/// The walking graph, laid out for [`ChamferGraph::search`]. Nodes are
/// opaque numbers from [`ChamferGraph::node`] (cells are stored in 8 x 8
/// tiles with a blocked border, not row-major).
#[derive(Debug, Clone)]
pub struct ChamferGraph {
    pub(crate) geometry: GridGeometry,
    pub(crate) layers: usize,
    pub(crate) navigable: Vec<bool>,
    /// The Dial's starting state: 0 for blocked nodes, unreached (with the
    /// `SPECIAL` bit where `flags` is not 0) for navigable ones.
    pub(crate) initial: Vec<Packed>,
    /// Cost class in the low bits, `HAS_LINKS`, `NEAR_BLOCKED`.
    pub(crate) flags: Vec<u8>,
    pub(crate) tiling: Tiling,
    /// Node offset of each move, by the node's position in its tile.
    pub(crate) moves: Vec<[isize; MOVE_COUNT]>,
    /// The move going back along each move.
    pub(crate) reverse: [usize; MOVE_COUNT],
    pub(crate) plain_costs: [u32; MOVE_COUNT],
    /// For a node reached by move `k`, the moves worth trying in open
    /// space: `k` and its two angular neighbours among the 32. In free space
    /// every chamfer-shortest path uses only the two moves bounding its
    /// direction (they form a unimodular basis and the weights are convex),
    /// so it never turns by more than one step of the angular order: a
    /// sharper turn `k` then `j` at node `n` is matched by a path from `n`'s
    /// predecessor inside `n`'s 7 x 7 neighbourhood. Where that neighbourhood
    /// is not uniform open floor (`NEAR_BLOCKED`: a blocked cell, the edge or
    /// costlier cells) paths may bend, and all 32 moves are tried.
    pub(crate) windows: [[usize; 3]; MOVE_COUNT],
    pub(crate) class_costs: Vec<[u32; MOVE_COUNT]>,
    pub(crate) links: HashMap<u32, Vec<(u32, u32)>>,
    pub(crate) buckets: usize,
    pub(crate) metres_per_unit: f32,
}

impl ChamferGraph {
    /// The single-layer graph of a free-cell mask (row-major over
    /// `geometry`), plain chamfer moves only.
    pub fn from_mask(geometry: GridGeometry, navigable: &[bool]) -> ChamferGraph {
        assert_eq!(navigable.len(), geometry.len(), "mask size does not match the grid");
        GraphBuilder::new(geometry, navigable.to_vec()).build()
    }

    /// The grid every layer shares.
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Number of layers.
    pub fn layers(&self) -> usize {
        self.layers
    }

    /// Number of nodes (search states are this long).
    pub fn node_count(&self) -> usize {
        self.navigable.len()
    }

    /// Metres per cost unit.
    pub fn metres_per_unit(&self) -> f32 {
        self.metres_per_unit
    }

    /// Node of cell `index` (row-major) of `layer`.
    pub fn node(&self, layer: usize, index: usize) -> usize {
        self.tiling.node(layer, index)
    }

    /// Is a node navigable? Unknown nodes are not.
    pub fn is_navigable(&self, node: usize) -> bool {
        self.navigable.get(node).copied().unwrap_or(false)
    }

    /// Number of links (each counted once per direction).
    pub fn link_count(&self) -> usize {
        self.links.values().map(Vec::len).sum()
    }

    /// Cost (units) of every move from `node` by move number.
    pub(crate) fn costs_of(&self, node: usize) -> &[u32; MOVE_COUNT] {
        match (self.flags[node] & CLASS_BITS) as usize {
            0 => &self.plain_costs,
            c => &self.class_costs[c - 1],
        }
    }

    /// Links leaving a node: `(node, cost)`.
    pub(crate) fn links_of(&self, node: usize) -> &[(u32, u32)] {
        if self.flags[node] & HAS_LINKS == 0 {
            return &[];
        }
        self.links.get(&(node as u32)).map(Vec::as_slice).unwrap_or(&[])
    }

    /// Call `edge(to, cost)` for every edge leaving a navigable node (moves
    /// to navigable neighbours, then links), costs in units. This is the
    /// graph the search explores; a reference search can walk it directly.
    pub fn for_each_edge(&self, node: usize, mut edge: impl FnMut(usize, u32)) {
        if !self.is_navigable(node) {
            return;
        }
        let offsets = &self.moves[node & (TILE_NODES - 1)];
        let costs = self.costs_of(node);
        for k in 0..MOVE_COUNT {
            let m = node.wrapping_add_signed(offsets[k]);
            if self.navigable[m] {
                edge(m, costs[k]);
            }
        }
        for &(m, c) in self.links_of(node) {
            edge(m as usize, c);
        }
    }

    /// Connected components: a component id per node (`u32::MAX` for
    /// blocked nodes) and each component's size.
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
                self.for_each_edge(n, |m, _| {
                    if comp[m] == u32::MAX {
                        comp[m] = id;
                        stack.push(m);
                    }
                });
            }
            sizes.push(size);
        }
        (comp, sizes)
    }
}
