//! Goal regions: where the agent counts as having found an object.

use crate::scene::{Category, Object};

use super::layers::FloorLayers;
use crate::grid::SummedArea;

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

    fn contains(&self, p: [f32; 2], pad: f32) -> bool {
        let l = self.to_local(p);
        l[0].abs() <= self.hx + pad && l[1].abs() <= self.hy + pad
    }
}

/// The goal region of `object` standing on `layers`' floor.
/// `walls` counts the floor's wall cells: a cell whose straight line to the
/// footprint has no wall cell in its bounding box sees it without a walk.
pub(crate) fn goal_region(
    floor: usize,
    object: &Object,
    layers: &FloorLayers,
    walls_sat: &SummedArea,
    goal_radius: f32,
) -> GoalRegion {
    let g = layers.geometry();
    let fp = Footprint::of(object);
    let corners = object.footprint();
    let mut min = [f32::INFINITY; 2];
    let mut max = [f32::NEG_INFINITY; 2];
    for p in corners {
        for k in 0..2 {
            min[k] = min[k].min(p[k] - goal_radius);
            max[k] = max[k].max(p[k] + goal_radius);
        }
    }
    let mut cells = Vec::new();
    let Some((c0, r0, c1, r1)) = g.cell_box(min, max) else {
        return GoalRegion {
            floor,
            category: object.category,
            cells,
        };
    };
    let nav = layers.navigable();
    let walls = layers.walls();
    let any_wall = walls_sat.count(c0, r0, c1, r1) > 0;
    let step = g.cell * 0.5;
    for r in r0..=r1 {
        for c in c0..=c1 {
            let i = g.index(c, r);
            if !nav[i] {
                continue;
            }
            let p = g.center(c, r);
            let (q, d) = fp.closest(p);
            if d > goal_radius {
                continue;
            }
            if any_wall
                && !no_wall_near(g, walls_sat, (c, r), q)
                && !clear_line(p, q, step, |s| {
                    g.index_of(s).is_some_and(|j| walls[j]) && !fp.contains(s, g.cell * 0.5)
                })
            {
                continue;
            }
            cells.push(i as u32);
        }
    }
    GoalRegion {
        floor,
        category: object.category,
        cells,
    }
}

/// No wall cell in the cell box spanned by cell `from` and point `to`.
fn no_wall_near(g: &super::GridGeometry, walls_sat: &SummedArea, from: (usize, usize), to: [f32; 2]) -> bool {
    let Some((tc, tr)) = g.cell_of(to) else { return false };
    walls_sat.count(from.0.min(tc), from.1.min(tr), from.0.max(tc), from.1.max(tr)) == 0
}

/// Walk from `a` to `b` in steps of at most `step`; false if `blocked` holds
/// at any sample.
fn clear_line(a: [f32; 2], b: [f32; 2], step: f32, blocked: impl Fn([f32; 2]) -> bool) -> bool {
    let dx = b[0] - a[0];
    let dy = b[1] - a[1];
    let len = (dx * dx + dy * dy).sqrt();
    let n = (len / step).ceil() as usize;
    (1..=n).all(|k| {
        let t = k as f32 / n as f32;
        !blocked([a[0] + dx * t, a[1] + dy * t])
    })
}
