//! The bucket-queue Dijkstra (Dial's algorithm) over a [`ChamferGraph`]:
//! integer edge costs bounded by a small maximum make a ring of buckets,
//! one per distance modulo the ring size, an exact priority queue in O(1).
//!
//! Blocked nodes hold distance 0 in the work array, so "is the neighbour
//! navigable" and "is the new distance shorter" are one comparison, and the
//! graph's blocked border means no move needs a bounds test.

use super::chamfer::{
    FROM_LINK, FROM_SOURCE, MOVE_COUNT, PARENT_MASK, Packed, SPECIAL, TILE_NODES, UNREACHED_DIST, beats, is_reached,
    pack, packed_dist,
};
use super::graph::{CLASS_BITS, ChamferGraph, HAS_LINKS};

/// The result of a search: a distance and a back-pointer per node, and the
/// sources that seeded it with their labels.
#[derive(Debug, Clone)]
pub struct Search {
    pub(crate) state: Vec<Packed>,
    /// Sources actually used (navigable, first of duplicates), sorted by node.
    sources: Vec<(u32, u32)>,
    metres_per_unit: f32,
}

impl Search {
    /// Distance in cost units of a reached node; `None` if blocked,
    /// unreached or not a node.
    pub fn units(&self, node: usize) -> Option<u32> {
        let p = *self.state.get(node)?;
        is_reached(p).then(|| packed_dist(p))
    }

    /// Distance in metres of a reached node.
    pub fn metres(&self, node: usize) -> Option<f32> {
        self.units(node).map(|u| u as f32 * self.metres_per_unit)
    }

    /// Is the node navigable in the searched graph (reached or not)?
    pub fn is_navigable(&self, node: usize) -> bool {
        self.state.get(node).is_some_and(|&p| p != 0)
    }

    /// Metres per cost unit of the searched graph.
    pub fn metres_per_unit(&self) -> f32 {
        self.metres_per_unit
    }

    /// Largest distance (units) of any reached node; 0 if none.
    pub fn max_units(&self) -> u32 {
        self.state
            .iter()
            .filter(|&&p| is_reached(p))
            .map(|&p| packed_dist(p))
            .max()
            .unwrap_or(0)
    }

    /// The sources used, `(node, label)`, sorted by node.
    pub fn sources(&self) -> &[(u32, u32)] {
        &self.sources
    }

    /// The source node a reached node's shortest path starts from, found by
    /// walking the recorded moves back through `graph` (the graph searched).
    pub fn source_of(&self, graph: &ChamferGraph, node: usize) -> Option<u32> {
        let state = &self.state;
        let mut n = node;
        // a path never revisits a node, so this bounds the walk
        for _ in 0..state.len() {
            let p = *state.get(n)?;
            if !is_reached(p) {
                return None;
            }
            match p & PARENT_MASK {
                FROM_SOURCE => return Some(n as u32),
                FROM_LINK => {
                    let d = packed_dist(p);
                    let &(m, _) = graph.links_of(n).iter().find(|&&(m, c)| {
                        let q = state[m as usize];
                        is_reached(q) && packed_dist(q) + c == d
                    })?;
                    n = m as usize;
                }
                k if (k as usize) < MOVE_COUNT => {
                    let back = graph.reverse[k as usize];
                    n = n.wrapping_add_signed(graph.moves[n & (TILE_NODES - 1)][back]);
                }
                _ => return None,
            }
        }
        None
    }

    /// Label of the source nearest to a reached node.
    pub fn label_of(&self, graph: &ChamferGraph, node: usize) -> Option<u32> {
        let source = self.source_of(graph, node)?;
        let k = self.sources.binary_search_by_key(&source, |&(s, _)| s).ok()?;
        Some(self.sources[k].1)
    }
}

impl ChamferGraph {
    /// Shortest distances (cost units) from `sources` (`(node, label)`,
    /// labels at most [`super::MAX_LABEL`]; blocked sources are ignored) to
    /// every node. With `stop_at`, stops as soon as that node's distance is
    /// final (other nodes may then be unfinished).
    pub fn search(&self, sources: &[(u32, u32)], stop_at: Option<u32>) -> Search {
        self.search_with(sources, stop_at, true)
    }

    /// [`ChamferGraph::search`], optionally without the open-space pruning
    /// (the plain 32-move relaxation, kept as a reference for tests).
    pub fn search_with(&self, sources: &[(u32, u32)], stop_at: Option<u32>, prune: bool) -> Search {
        let seeds: Vec<(u32, u32, u32)> = sources.iter().map(|&(s, l)| (s, l, 0)).collect();
        self.search_seeded(&seeds, stop_at, prune)
    }

    /// Shortest distances from `seeds` (`(node, label, units)`): each seed
    /// starts at its own distance instead of 0, so a search can begin at
    /// the exact distance of cells just outside a region (a goal region's
    /// edge lies between cell centres). A seed that another seed's path
    /// reaches sooner is not used.
    pub fn search_seeded(&self, seeds: &[(u32, u32, u32)], stop_at: Option<u32>, prune: bool) -> Search {
        let mut state: Vec<Packed> = self.initial.clone();
        let nb = self.buckets;
        let mask = nb - 1;
        let mut buckets: Vec<Vec<u32>> = (0..nb).map(|_| Vec::with_capacity(1024)).collect();
        let mut pending = 0usize;
        let mut kept: Vec<(u32, u32)> = Vec::with_capacity(seeds.len());
        let mut order: Vec<(u32, u32, u32)> = seeds.to_vec();
        // by distance, then in input order (a stable sort): seeds enter the
        // ring when the search reaches their level
        order.sort_by_key(|&(_, _, u)| u);
        let mut next = 0usize;
        let done = |state: Vec<Packed>, mut kept: Vec<(u32, u32)>| {
            kept.sort_unstable();
            Search {
                state,
                sources: kept,
                metres_per_unit: self.metres_per_unit,
            }
        };
        let moves = &self.moves[..];
        let costs = self.plain_costs;
        let windows = self.windows;
        let len = state.len();
        let mut level: u32 = 0;
        while (pending > 0 || next < order.len()) && level < UNREACHED_DIST - 1024 {
            let b = level as usize & mask;
            while let Some(&(s, l, u)) = order.get(next).filter(|seed| seed.2 <= level) {
                next += 1;
                let i = s as usize;
                if self.is_navigable(i) && beats(u.max(level), state[i]) {
                    state[i] = pack(level, state[i], FROM_SOURCE);
                    kept.push((s, l));
                    buckets[b].push(s);
                    pending += 1;
                }
            }
            let mut items = std::mem::take(&mut buckets[b]);
            pending -= items.len();
            for &node in &items {
                let n = node as usize;
                let here = state[n];
                if packed_dist(here) != level {
                    continue; // stale: improved after being queued
                }
                if stop_at == Some(node) {
                    return done(state, kept);
                }
                let parent = here & PARENT_MASK;
                let offsets = &moves[n & (TILE_NODES - 1)];
                if prune && here & SPECIAL == 0 && parent < FROM_SOURCE {
                    for &k in &windows[parent as usize] {
                        let m = n.wrapping_add_signed(offsets[k]);
                        debug_assert!(m < len);
                        // SAFETY: `n` is a navigable node, so a cell of its
                        // layer's grid; every layer is surrounded by PAD (3)
                        // blocked cells inside its own whole tiles and a move
                        // spans at most 3 cells, so `m` is a node of the same
                        // layer, inside `state`.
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
                let class = (flag & CLASS_BITS) as usize;
                let cs = if class > 0 {
                    &self.class_costs[class - 1]
                } else {
                    &costs
                };
                for k in 0..MOVE_COUNT {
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
        done(state, kept)
    }
}

/// Geodesic distance in metres from every cell of a single-floor free-cell
/// mask to the nearest of `sources` (row-major cell indices; blocked ones
/// are ignored), with the 32-neighbour chamfer metric; `f32::INFINITY` on
/// blocked cells and cells no source reaches. The one-call form for a map
/// built on the fly (an agent's occupancy grid).
pub fn geodesic_distances(geometry: &super::GridGeometry, navigable: &[bool], sources: &[usize]) -> Vec<f32> {
    let graph = ChamferGraph::from_mask(*geometry, navigable);
    let seeds: Vec<(u32, u32)> = sources
        .iter()
        .filter(|&&i| i < geometry.len())
        .map(|&i| (graph.node(0, i) as u32, 0))
        .collect();
    let run = graph.search(&seeds, None);
    (0..geometry.len())
        .map(|i| run.metres(graph.node(0, i)).unwrap_or(f32::INFINITY))
        .collect()
}

#[cfg(test)]
mod tests {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::super::{GraphBuilder, GridGeometry};
    use super::*;

    /// Textbook Dijkstra with a binary heap over the graph's own edges: the
    /// independent reference the bucket queue and its pruning must match.
    fn reference(graph: &ChamferGraph, sources: &[u32]) -> Vec<Option<u32>> {
        let mut dist: Vec<Option<u32>> = vec![None; graph.node_count()];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            if graph.is_navigable(s as usize) && dist[s as usize].is_none() {
                dist[s as usize] = Some(0);
                heap.push(Reverse((0u32, s as usize)));
            }
        }
        while let Some(Reverse((d, n))) = heap.pop() {
            if dist[n].is_some_and(|best| best < d) {
                continue;
            }
            graph.for_each_edge(n, |m, c| {
                let nd = d + c;
                if dist[m].is_none_or(|old| nd < old) {
                    dist[m] = Some(nd);
                    heap.push(Reverse((nd, m)));
                }
            });
        }
        dist
    }

    fn random_mask(rng: &mut ChaCha8Rng, w: usize, h: usize) -> Vec<bool> {
        // open floor with random rectangles of wall and scattered blocked cells
        let mut free = vec![true; w * h];
        for _ in 0..rng.random_range(0..8) {
            let (c0, r0) = (rng.random_range(0..w), rng.random_range(0..h));
            let (cw, rh) = (rng.random_range(1..(w / 2).max(2)), rng.random_range(1..4));
            let (cw, rh) = if rng.random_bool(0.5) {
                (cw, rh)
            } else {
                (rh, cw.min(h / 2))
            };
            for r in r0..(r0 + rh).min(h) {
                for c in c0..(c0 + cw).min(w) {
                    free[r * w + c] = false;
                }
            }
        }
        let density = rng.random_range(0.0..0.2);
        for f in free.iter_mut() {
            if rng.random_bool(density) {
                *f = false;
            }
        }
        free
    }

    #[test]
    fn grid_dial_matches_a_binary_heap_dijkstra_on_random_maps() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut compared = 0usize;
        for round in 0..60 {
            let (w, h) = (rng.random_range(3..70), rng.random_range(3..50));
            let g = GridGeometry {
                origin: [0.0, 0.0],
                cell: 0.05,
                width: w,
                height: h,
            };
            let layers = if round % 3 == 0 { 2 } else { 1 };
            let mut free = Vec::new();
            for _ in 0..layers {
                free.extend(random_mask(&mut rng, w, h));
            }
            let mut b = GraphBuilder::new(g, free.clone());
            // a costlier patch (a ramp) and a few links between random cells
            if round % 2 == 0 {
                let class = b
                    .add_cost_class(|dx, dy| (dx * dx + dy * dy + 0.5 * dx * dx).sqrt())
                    .unwrap();
                for r in 0..h / 2 {
                    for c in 0..w / 2 {
                        b.set_class(0, r * w + c, class);
                    }
                }
            }
            for _ in 0..rng.random_range(0..5) {
                let a = (rng.random_range(0..layers), rng.random_range(0..w * h));
                let z = (rng.random_range(0..layers), rng.random_range(0..w * h));
                b.link(a, z, rng.random_range(0.01..3.0));
            }
            let graph = b.build();
            let sources: Vec<u32> = (0..rng.random_range(1..4))
                .map(|_| graph.node(rng.random_range(0..layers), rng.random_range(0..w * h)) as u32)
                .collect();
            let labelled: Vec<(u32, u32)> = sources.iter().map(|&s| (s, s)).collect();
            let want = reference(&graph, &sources);
            for prune in [true, false] {
                let got = graph.search_with(&labelled, None, prune);
                for layer in 0..layers {
                    for i in 0..w * h {
                        let node = graph.node(layer, i);
                        assert_eq!(
                            got.units(node),
                            want[node],
                            "round {round} prune {prune} layer {layer} cell {i}"
                        );
                        if let Some(label) = got.label_of(&graph, node) {
                            // the path back ends at a source with this distance's origin
                            assert!(sources.contains(&label));
                        } else {
                            assert!(want[node].is_none());
                        }
                        compared += 1;
                    }
                }
            }
        }
        assert!(compared > 50_000, "compared {compared}");
    }

    #[test]
    fn grid_stop_at_finalises_the_target() {
        let g = GridGeometry {
            origin: [0.0, 0.0],
            cell: 0.05,
            width: 30,
            height: 20,
        };
        let free = vec![true; g.len()];
        let graph = ChamferGraph::from_mask(g, &free);
        let (a, z) = (graph.node(0, 0) as u32, graph.node(0, g.index(29, 19)) as u32);
        let full = graph.search(&[(a, 1)], None);
        let early = graph.search(&[(a, 1)], Some(z));
        assert_eq!(early.units(z as usize), full.units(z as usize));
    }

    #[test]
    fn grid_geodesic_distances_go_around_a_wall() {
        let g = GridGeometry {
            origin: [0.0, 0.0],
            cell: 0.1,
            width: 41,
            height: 41,
        };
        let mut free = vec![true; g.len()];
        // a wall three cells thick (cols 19-21) from row 0 to row 30: the
        // way round is past row 30 (a move spans up to three cells, so a
        // thinner wall could be jumped; eroded maps never have one)
        for r in 0..=30 {
            for c in 19..=21 {
                free[g.index(c, r)] = false;
            }
        }
        let d = geodesic_distances(&g, &free, &[g.index(10, 10)]);
        assert_eq!(d[g.index(10, 10)], 0.0);
        assert!(d[g.index(20, 5)].is_infinite());
        // straight line in open space: within the chamfer metric's 0.72 %
        let open = d[g.index(10, 30)];
        assert!((open - 2.0).abs() < 0.015, "{open}");
        // around the wall end: the taut string from the centre of cell
        // (10, 10) over the wall's corners (1.9, 3.1) and (2.2, 3.1) to the
        // centre of (30, 10). A move passes over the cells between its ends
        // unchecked, so at a bare square corner the grid path may cut the
        // corner cells (by less than a cell); eroded maps have round corners
        let around = d[g.index(30, 10)];
        let legs = 2.0 * (0.85f32.powi(2) + 2.05f32.powi(2)).sqrt() + 0.3;
        assert!(around >= legs * 0.975 && around <= legs * 1.02, "{around} vs {legs}");
    }
}
