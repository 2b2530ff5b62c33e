//! Goal regions: where the agent counts as having found an object.

use crate::scene::{Category, Object};

use super::layers::FloorLayers;
use super::raster::paint_polygon;
use super::walls::WallPiece;
use crate::grid::{GridGeometry, SummedArea};

/// The goal region of one object instance: navigable cells on its floor
/// within `goal_radius` (horizontal) of its footprint that see the footprint
/// along a straight line crossing no wall.
#[derive(Debug, Clone)]
pub struct GoalRegion {
    /// Floor the object stands on.
    pub floor: usize,
    /// The object's category.
    pub category: Category,
    /// Flat cell indices on `floor`'s grid, ascending.
    pub cells: Vec<u32>,
}

impl GoalRegion {
    /// No navigable cell sees the object from close enough.
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
}

/// An oriented footprint rectangle, for distance and containment tests.
struct Footprint {
    c: [f32; 2],
    cos: f32,
    sin: f32,
    hx: f32,
    hy: f32,
}

impl Footprint {
    fn of(o: &Object) -> Footprint {
        let (sin, cos) = o.yaw.sin_cos();
        Footprint {
            c: [o.center[0], o.center[1]],
            cos,
            sin,
            hx: o.size[0] * 0.5,
            hy: o.size[1] * 0.5,
        }
    }

    fn to_local(&self, p: [f32; 2]) -> [f32; 2] {
        let q = [p[0] - self.c[0], p[1] - self.c[1]];
        [q[0] * self.cos + q[1] * self.sin, -q[0] * self.sin + q[1] * self.cos]
    }

    /// Closest footprint point (world) and its distance.
    fn closest(&self, p: [f32; 2]) -> ([f32; 2], f32) {
        let l = self.to_local(p);
        let cl = [l[0].clamp(-self.hx, self.hx), l[1].clamp(-self.hy, self.hy)];
        let d = ((l[0] - cl[0]).powi(2) + (l[1] - cl[1]).powi(2)).sqrt();
        let w = [
            self.c[0] + cl[0] * self.cos - cl[1] * self.sin,
            self.c[1] + cl[0] * self.sin + cl[1] * self.cos,
        ];
        (w, d)
    }
}

/// What a floor's walls let a goal region see: their exact pieces, and a
/// summed-area table of the cells within one cell of any piece, so a sight
/// line whose cell box holds none of those cells is clear without a test.
/// (A segment meeting a piece passes through a cell whose square meets the
/// piece; that cell's centre is within one cell of the piece, inside the
/// segment's cell box.)
pub(crate) struct WallSight {
    near: SummedArea,
}

/// A piece whose solid holds the sight line's footprint end (to this many
/// metres) has the object standing in it.
const EMBEDDED_EPS: f32 = 1e-4;

impl WallSight {
    pub fn new(layers: &FloorLayers) -> WallSight {
        let g = layers.geometry();
        let mut near = vec![false; g.len()];
        for piece in layers.wall_pieces() {
            paint_polygon(g, &piece.corners(g.cell), &mut near, true);
        }
        WallSight {
            near: SummedArea::new(g.width, g.height, |i| near[i]),
        }
    }

    /// No cell near a wall in the cell box spanned by cell `from` and point `to`.
    fn open_box(&self, g: &GridGeometry, from: (usize, usize), to: [f32; 2]) -> bool {
        let Some((tc, tr)) = g.cell_of(to) else { return false };
        self.near
            .count(from.0.min(tc), from.1.min(tr), from.0.max(tc), from.1.max(tr))
            == 0
    }
}

/// Does the straight line from `p` to the footprint point `q` nearest to it
/// cross no wall? Tested against the walls' exact pieces. An object standing
/// partly inside a wall (ProcTHOR's furniture is placed against faces that
/// have no thickness, so ours overlap it by up to half the wall) has its
/// nearest point `q` inside that piece; the piece then blocks only lines
/// from the far side of its centre line, the side the object is not on.
fn sees(pieces: &[&WallPiece], p: [f32; 2], q: [f32; 2], centre: [f32; 2]) -> bool {
    pieces.iter().all(|w| {
        if !w.meets_segment(p, q) {
            return true;
        }
        let embedded = w.contains(q, EMBEDDED_EPS);
        let (side_p, side_o) = (w.across(p), w.across(centre));
        embedded && side_p * side_o >= 0.0
    })
}

/// The goal region of `object` standing on `layers`' floor: navigable cells
/// within `goal_radius` of its footprint whose straight line to the nearest
/// footprint point crosses no wall (see [`sees`]). Also returns its
/// approach: the navigable cells next to the region (8-neighbours) that lie
/// beyond `goal_radius` but see the object, each with the metres from its
/// centre to the region's edge, `|centre, footprint| - goal_radius`. The
/// edge runs between cell centres; a distance field seeded with these
/// measures to the edge itself instead of to the nearest goal cell centre
/// (up to a cell more).
pub(crate) fn goal_region(
    floor: usize,
    object: &Object,
    layers: &FloorLayers,
    sight: &WallSight,
    goal_radius: f32,
) -> (GoalRegion, Vec<(u32, f32)>) {
    let g = layers.geometry();
    let fp = Footprint::of(object);
    let (min, max) = reach_box(object, goal_radius + 2.0 * g.cell);
    let pieces = pieces_near(layers, min, max, g.cell);
    let nav = layers.navigable();
    // metres from a navigable cell to the footprint when it sees it
    let seen = |c: usize, r: usize| -> Option<f32> {
        if !nav[g.index(c, r)] {
            return None;
        }
        let p = g.center(c, r);
        let (q, d) = fp.closest(p);
        (sight.open_box(g, (c, r), q) || sees(&pieces, p, q, fp.c)).then_some(d)
    };
    let mut cells = Vec::new();
    if let Some((c0, r0, c1, r1)) = g.cell_box(min, max) {
        for r in r0..=r1 {
            for c in c0..=c1 {
                if seen(c, r).is_some_and(|d| d <= goal_radius) {
                    cells.push(g.index(c, r) as u32);
                }
            }
        }
    }
    let mut approach = Vec::new();
    for &i in &cells {
        let (c, r) = (i as usize % g.width, i as usize / g.width);
        for (dc, dr) in [(-1, -1), (0, -1), (1, -1), (-1, 0), (1, 0), (-1, 1), (0, 1), (1, 1)] {
            let (nc, nr) = (c.wrapping_add_signed(dc), r.wrapping_add_signed(dr));
            if nc >= g.width || nr >= g.height {
                continue;
            }
            let j = g.index(nc, nr) as u32;
            if cells.binary_search(&j).is_ok() {
                continue;
            }
            if let Some(d) = seen(nc, nr).filter(|&d| d > goal_radius) {
                approach.push((j, d - goal_radius));
            }
        }
    }
    approach.sort_by_key(|&(j, _)| j);
    approach.dedup_by_key(|&mut (j, _)| j);
    let region = GoalRegion {
        floor,
        category: object.category,
        cells,
    };
    (region, approach)
}

/// Plan box of every point within `goal_radius` of the object's footprint.
fn reach_box(object: &Object, goal_radius: f32) -> ([f32; 2], [f32; 2]) {
    let mut min = [f32::INFINITY; 2];
    let mut max = [f32::NEG_INFINITY; 2];
    for p in object.footprint() {
        for k in 0..2 {
            min[k] = min[k].min(p[k] - goal_radius);
            max[k] = max[k].max(p[k] + goal_radius);
        }
    }
    (min, max)
}

/// The wall pieces that come within `pad` of the box `min`..`max`.
fn pieces_near(layers: &FloorLayers, min: [f32; 2], max: [f32; 2], pad: f32) -> Vec<&WallPiece> {
    layers
        .wall_pieces()
        .iter()
        .filter(|w| {
            let (lo, hi) = w.bounds(pad);
            lo[0] <= max[0] && hi[0] >= min[0] && lo[1] <= max[1] && hi[1] >= min[1]
        })
        .collect()
}
