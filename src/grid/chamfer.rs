//! The 32-neighbour chamfer metric, the tiled node layout and the packed
//! per-node search state shared by [`super::ChamferGraph`] and its Dial.
//!
//! Each cell joins its 32 neighbours in a 7 x 7 window: the 8 around it,
//! the 8 knight moves and the 16 moves by (3, 1) and (3, 2). Consecutive
//! moves are at most 18.4 degrees apart (the 16-neighbour metric's gaps
//! are 26.6 degrees). With integer costs 24 / 34 / 54 / 76 / 87 (lengths
//! 1, 1.414, 2.236, 3.162, 3.606 times 24, rounded) a straight line's grid
//! length stays within 0.72 % of its Euclidean length in every direction,
//! 0.14 % at the median over directions (16 moves: 1.4 % and about 1 %; 8
//! moves: 8 %). The costs stay small so the Dial's ring of buckets and its
//! number of levels per metre stay those of the 16-move metric.

/// Number of moves from a cell.
pub(crate) const MOVE_COUNT: usize = 32;
/// Chamfer costs of the five move kinds: straight, diagonal, knight, (3, 1), (3, 2).
/// Each is less than the sum of the two moves it lies between, so every
/// move is on the metric's convex unit ball (the pruning relies on it).
pub(crate) const COST: [u32; 5] = [24, 34, 54, 76, 87];
/// Length in cells of one cost unit: `1 / 24` scaled by 0.99277, the scale
/// that makes the median error over all directions smallest (grid lengths
/// then run from -0.72 % to +0.65 % of the straight line).
pub(crate) const CELLS_PER_UNIT: f32 = 0.041_365_42;

/// The moves as `(dx, dy, cost kind)`.
pub(crate) const MOVES: [(i32, i32, usize); MOVE_COUNT] = [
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
    (3, 1, 3),
    (3, -1, 3),
    (-3, 1, 3),
    (-3, -1, 3),
    (1, 3, 3),
    (1, -3, 3),
    (-1, 3, 3),
    (-1, -3, 3),
    (3, 2, 4),
    (3, -2, 4),
    (-3, 2, 4),
    (-3, -2, 4),
    (2, 3, 4),
    (2, -3, 4),
    (-2, 3, 4),
    (-2, -3, 4),
];

/// One node's Dial state packed in a 32-bit word: the distance (cost units)
/// in the high 26 bits; a `SPECIAL` bit for nodes that must try all moves
/// (near a blocked cell, with a cost class, with links); in the low 6 bits
/// the move that last improved it (`FROM_SOURCE` for a source, `FROM_LINK`
/// over a link). A blocked node is 0 (no distance is smaller); an
/// unreached one holds `UNREACHED_DIST`. The moves let the nearest source be
/// found by walking back, so the hot loop touches one word per neighbour.
pub(crate) type Packed = u32;

pub(crate) const PARENT_BITS: u32 = 6;
pub(crate) const PARENT_MASK: u32 = (1 << PARENT_BITS) - 1;
pub(crate) const SPECIAL: u32 = 1 << PARENT_BITS;
pub(crate) const DIST_SHIFT: u32 = PARENT_BITS + 1;
pub(crate) const LOW_MASK: u32 = (1 << DIST_SHIFT) - 1;
pub(crate) const UNREACHED_DIST: u32 = u32::MAX >> DIST_SHIFT;
pub(crate) const FROM_SOURCE: u32 = MOVE_COUNT as u32;
pub(crate) const FROM_LINK: u32 = MOVE_COUNT as u32 + 1;

/// `dist` with `parent`, keeping the `SPECIAL` bit of the node's old state.
#[inline(always)]
pub(crate) fn pack(dist: u32, old: Packed, parent: u32) -> Packed {
    (dist << DIST_SHIFT) | (old & SPECIAL) | parent
}

/// The smallest state a candidate distance must beat: equal distances do
/// not count as an improvement.
#[inline(always)]
pub(crate) fn beats(dist: u32, old: Packed) -> bool {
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

/// Cells per tile edge: nodes are stored in 8 x 8 tiles (row-major inside a
/// tile, tiles row-major), so the cells a move reaches share cache lines and
/// pages far more often than in a row-major grid.
pub(crate) const TILE: usize = 8;
pub(crate) const TILE_NODES: usize = TILE * TILE;
/// Blocked cells around every layer's grid: a move spans at most three cells,
/// so from any cell of the grid it lands on a node of the same layer and the
/// hot loop needs no bounds test, whatever the caller's mask holds.
pub(crate) const PAD: usize = 3;

/// Where a layer's cell lives among the graph's nodes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tiling {
    width: usize,
    tiles_x: usize,
    /// Nodes per layer (whole tiles over the padded grid; cells past the
    /// grid's edge are blocked).
    pub layer_nodes: usize,
}

impl Tiling {
    pub fn new(width: usize, height: usize) -> Tiling {
        let tiles_x = (width + 2 * PAD).div_ceil(TILE);
        let tiles_y = (height + 2 * PAD).div_ceil(TILE);
        Tiling {
            width,
            tiles_x,
            layer_nodes: tiles_x * tiles_y * TILE_NODES,
        }
    }

    /// Node of cell `index` (row-major over the unpadded grid) of `layer`.
    #[inline]
    pub fn node(&self, layer: usize, index: usize) -> usize {
        let (c, r) = (index % self.width + PAD, index / self.width + PAD);
        layer * self.layer_nodes + ((r / TILE) * self.tiles_x + c / TILE) * TILE_NODES + (r % TILE) * TILE + c % TILE
    }

    /// For each position in a tile, the node offset of each move.
    pub fn move_table(&self) -> Vec<[isize; MOVE_COUNT]> {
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
