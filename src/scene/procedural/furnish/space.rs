//! Free space of one room while it is being furnished.
//!
//! A candidate piece is accepted only if it stays inside the room's clear
//! floor, keeps off door approach zones, stairs and the clearance zones of
//! pieces already there, and leaves the room walkable: every door (and stair
//! landing) stays connected on a 10 cm grid eroded by a radius larger than
//! the agent's, and every piece keeps a reachable cell near it with a clear
//! line of sight (the goal-region rule of ground truth, made stricter).

use std::collections::VecDeque;

use super::super::rect::Rect;
use crate::scene::category::Category;

/// Grid cell size of the walkability check, metres.
const CELL: f32 = 0.1;
/// Erosion radius of the check: the agent's 0.18 m plus slack for the finer
/// 5 cm ground-truth grid and for diagonal squeezes.
const RADIUS: f32 = 0.24;
/// A piece must have a reachable cell within this distance of its footprint.
const REACH: f32 = 0.8;

/// Which way an object's front faces (its local +y, see `docs/scenes.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Facing {
    PosY,
    NegY,
    PosX,
    NegX,
}

impl Facing {
    pub fn yaw(self) -> f32 {
        use std::f32::consts::{FRAC_PI_2, PI};
        match self {
            Facing::PosY => 0.0,
            Facing::NegY => PI,
            Facing::PosX => -FRAC_PI_2,
            Facing::NegX => FRAC_PI_2,
        }
    }

    pub fn vector(self) -> [f32; 2] {
        match self {
            Facing::PosY => [0.0, 1.0],
            Facing::NegY => [0.0, -1.0],
            Facing::PosX => [1.0, 0.0],
            Facing::NegX => [-1.0, 0.0],
        }
    }

    pub fn opposite(self) -> Facing {
        match self {
            Facing::PosY => Facing::NegY,
            Facing::NegY => Facing::PosY,
            Facing::PosX => Facing::NegX,
            Facing::NegX => Facing::PosX,
        }
    }

    /// Whether the front is along y (then `along` spans x).
    pub fn along_x(self) -> bool {
        matches!(self, Facing::PosY | Facing::NegY)
    }

    /// Turned a quarter counter-clockwise.
    pub fn left(self) -> Facing {
        match self {
            Facing::PosY => Facing::NegX,
            Facing::NegX => Facing::NegY,
            Facing::NegY => Facing::PosX,
            Facing::PosX => Facing::PosY,
        }
    }
}

/// A local frame on the plan: `back` is a point on a wall face (or any
/// point), `facing` the way into the room.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub back: [f32; 2],
    pub facing: Facing,
}

impl Frame {
    /// The point `a` to the left and `b` forward of `back`.
    pub fn point(&self, a: f32, b: f32) -> [f32; 2] {
        let v = self.facing.vector();
        let l = self.facing.left().vector();
        [self.back[0] + l[0] * a + v[0] * b, self.back[1] + l[1] * a + v[1] * b]
    }
}

/// A piece of furniture in plan, before it gets an id and a z.
#[derive(Debug, Clone, PartialEq)]
pub struct Piece {
    pub category: Category,
    /// Width along the front, depth front-to-back, height.
    pub along: f32,
    pub depth: f32,
    pub height: f32,
    pub facing: Facing,
    pub center: [f32; 2],
    /// Height above the floor of the box bottom (0 for standing pieces).
    pub lift: f32,
    pub source_type: &'static str,
    /// Zones that must stay free for the piece to be usable (in front of a
    /// wardrobe, beside a bed, ...).
    pub reserve: Vec<Rect>,
}

impl Piece {
    /// A piece of the given size whose back-centre sits at `back`.
    pub fn from_back(
        category: Category,
        source_type: &'static str,
        [along, depth, height]: [f32; 3],
        facing: Facing,
        back: [f32; 2],
    ) -> Piece {
        let v = facing.vector();
        let center = [back[0] + v[0] * depth * 0.5, back[1] + v[1] * depth * 0.5];
        Piece {
            category,
            along,
            depth,
            height,
            facing,
            center,
            lift: 0.0,
            source_type,
            reserve: Vec::new(),
        }
    }

    /// The piece's local frame, with its origin at the centre of its back.
    pub fn frame(&self) -> Frame {
        let v = self.facing.vector();
        Frame {
            back: [
                self.center[0] - v[0] * self.depth * 0.5,
                self.center[1] - v[1] * self.depth * 0.5,
            ],
            facing: self.facing,
        }
    }

    /// A rectangle in the piece's frame: `a` across (positive to the piece's
    /// left), `b` from the back towards the front.
    pub fn local_rect(&self, a0: f32, a1: f32, b0: f32, b1: f32) -> Rect {
        let f = self.frame();
        let p = f.point(a0, b0);
        let q = f.point(a1, b1);
        Rect::new(p[0], p[1], q[0], q[1])
    }

    /// The plan footprint.
    pub fn rect(&self) -> Rect {
        if self.facing.along_x() {
            Rect::centered(self.center[0], self.center[1], self.along, self.depth)
        } else {
            Rect::centered(self.center[0], self.center[1], self.depth, self.along)
        }
    }

    /// The strip of depth `d` in front of the piece, as wide as it is.
    pub fn front_zone(&self, d: f32) -> Rect {
        self.zone_beside(self.facing, d, self.along)
    }

    /// The strip of depth `d` on side `side` of the piece, `len` long and
    /// centred on that side.
    pub fn zone_beside(&self, side: Facing, d: f32, len: f32) -> Rect {
        let r = self.rect();
        let c = r.center();
        match side {
            Facing::PosY => Rect::new(c[0] - len * 0.5, r.y1, c[0] + len * 0.5, r.y1 + d),
            Facing::NegY => Rect::new(c[0] - len * 0.5, r.y0 - d, c[0] + len * 0.5, r.y0),
            Facing::PosX => Rect::new(r.x1, c[1] - len * 0.5, r.x1 + d, c[1] + len * 0.5),
            Facing::NegX => Rect::new(r.x0 - d, c[1] - len * 0.5, r.x0, c[1] + len * 0.5),
        }
    }

    /// Reserve the strip of depth `d` in front.
    pub fn with_front(mut self, d: f32) -> Piece {
        if d > 0.0 {
            let z = self.front_zone(d);
            self.reserve.push(z);
        }
        self
    }
}

/// The room being furnished.
pub struct Space {
    pub clear: Rect,
    /// Zones no piece may cover (door approaches, stairs and landings).
    keepout: Vec<Rect>,
    /// Solid things that are not pieces (stair flights, stairwells).
    obstacles: Vec<Rect>,
    /// Points that must stay mutually reachable (doors, stair landings).
    seeds: Vec<[f32; 2]>,
    pub pieces: Vec<Piece>,
    nx: usize,
    ny: usize,
}

impl Space {
    pub fn new(clear: Rect, keepout: Vec<Rect>, obstacles: Vec<Rect>, seeds: Vec<[f32; 2]>) -> Space {
        let nx = (clear.width() / CELL).ceil().max(1.0) as usize;
        let ny = (clear.height() / CELL).ceil().max(1.0) as usize;
        Space {
            clear,
            keepout,
            obstacles,
            seeds,
            pieces: Vec::new(),
            nx,
            ny,
        }
    }

    /// Place `group` (pieces that belong together, e.g. a desk and its
    /// chair) if all of them fit; returns whether they were placed.
    pub fn try_place(&mut self, group: Vec<Piece>) -> bool {
        if !self.fits(&group) {
            return false;
        }
        let before = self.pieces.len();
        self.pieces.extend(group);
        if self.walkable() {
            true
        } else {
            self.pieces.truncate(before);
            false
        }
    }

    /// Remove the pieces placed after the first `n`.
    pub fn truncate(&mut self, n: usize) {
        self.pieces.truncate(n);
    }

    fn fits(&self, group: &[Piece]) -> bool {
        for (k, p) in group.iter().enumerate() {
            let r = p.rect();
            if !self.clear.contains(&r, 1e-4) {
                return false;
            }
            if self.keepout.iter().chain(&self.obstacles).any(|z| z.overlaps(&r, 1e-4)) {
                return false;
            }
            for q in self.pieces.iter().chain(group[..k].iter()) {
                let qr = q.rect();
                if qr.overlaps(&r, 1e-4) || q.reserve.iter().any(|z| z.overlaps(&r, 1e-4)) {
                    return false;
                }
            }
            for z in &p.reserve {
                if !self.clear.contains(z, 1e-4) || self.obstacles.iter().any(|o| o.overlaps(z, 1e-4)) {
                    return false;
                }
                if self
                    .pieces
                    .iter()
                    .chain(group.iter())
                    .any(|q| q.rect().overlaps(z, 1e-4))
                {
                    return false;
                }
            }
        }
        true
    }

    fn cell_center(&self, i: usize, j: usize) -> [f32; 2] {
        [
            self.clear.x0 + (i as f32 + 0.5) * CELL,
            self.clear.y0 + (j as f32 + 0.5) * CELL,
        ]
    }

    /// Whether doors stay connected and every piece reachable.
    fn walkable(&self) -> bool {
        let (nx, ny) = (self.nx, self.ny);
        let inner = self.clear.inset(RADIUS);
        let mut free = vec![false; nx * ny];
        for j in 0..ny {
            for i in 0..nx {
                free[j * nx + i] = inner.contains_point(self.cell_center(i, j));
            }
        }
        let solids: Vec<Rect> = self
            .pieces
            .iter()
            .map(|p| p.rect())
            .chain(self.obstacles.iter().copied())
            .collect();
        for s in &solids {
            let g = s.inset(-RADIUS);
            let i0 = (((g.x0 - self.clear.x0) / CELL).floor().max(0.0) as usize).min(nx);
            let i1 = (((g.x1 - self.clear.x0) / CELL).ceil().max(0.0) as usize).min(nx);
            let j0 = (((g.y0 - self.clear.y0) / CELL).floor().max(0.0) as usize).min(ny);
            let j1 = (((g.y1 - self.clear.y0) / CELL).ceil().max(0.0) as usize).min(ny);
            for j in j0..j1 {
                for i in i0..i1 {
                    if s.distance_to_point(self.cell_center(i, j)) < RADIUS {
                        free[j * nx + i] = false;
                    }
                }
            }
        }
        // Start from the free cell nearest to the first seed.
        let seed_cell = |p: [f32; 2]| -> Option<usize> {
            let ci = ((p[0] - self.clear.x0) / CELL).floor() as i64;
            let cj = ((p[1] - self.clear.y0) / CELL).floor() as i64;
            let mut best: Option<(f32, usize)> = None;
            for dj in -4..=4 {
                for di in -4..=4 {
                    let (i, j) = (ci + di, cj + dj);
                    if i < 0 || j < 0 || i >= nx as i64 || j >= ny as i64 {
                        continue;
                    }
                    let idx = j as usize * nx + i as usize;
                    if !free[idx] {
                        continue;
                    }
                    let c = self.cell_center(i as usize, j as usize);
                    let d = (c[0] - p[0]).hypot(c[1] - p[1]);
                    if d <= 0.35 && best.is_none_or(|b| d < b.0) {
                        best = Some((d, idx));
                    }
                }
            }
            best.map(|b| b.1)
        };
        let mut reached = vec![false; nx * ny];
        let mut queue = VecDeque::new();
        let starts: Vec<Option<usize>> = self.seeds.iter().map(|&p| seed_cell(p)).collect();
        if starts.iter().any(Option::is_none) {
            return false;
        }
        let first = match starts.first() {
            Some(Some(c)) => *c,
            _ => {
                // a room without doors cannot be checked from a door; start
                // anywhere free so pieces still need space around them
                match free.iter().position(|&f| f) {
                    Some(c) => c,
                    None => return self.pieces.is_empty(),
                }
            }
        };
        reached[first] = true;
        queue.push_back(first);
        while let Some(c) = queue.pop_front() {
            let (i, j) = (c % nx, c / nx);
            let mut visit = |ni: usize, nj: usize| {
                let n = nj * nx + ni;
                if free[n] && !reached[n] {
                    reached[n] = true;
                    queue.push_back(n);
                }
            };
            if i > 0 {
                visit(i - 1, j);
            }
            if i + 1 < nx {
                visit(i + 1, j);
            }
            if j > 0 {
                visit(i, j - 1);
            }
            if j + 1 < ny {
                visit(i, j + 1);
            }
        }
        if starts.iter().flatten().any(|&c| !reached[c]) {
            return false;
        }
        // Every piece needs a reached cell near it, with a clear line.
        for (k, p) in self.pieces.iter().enumerate() {
            let r = p.rect();
            let g = r.inset(-REACH);
            let i0 = (((g.x0 - self.clear.x0) / CELL).floor().max(0.0) as usize).min(nx);
            let i1 = (((g.x1 - self.clear.x0) / CELL).ceil().max(0.0) as usize).min(nx);
            let j0 = (((g.y0 - self.clear.y0) / CELL).floor().max(0.0) as usize).min(ny);
            let j1 = (((g.y1 - self.clear.y0) / CELL).ceil().max(0.0) as usize).min(ny);
            let mut ok = false;
            'cells: for j in j0..j1 {
                for i in i0..i1 {
                    if !reached[j * nx + i] {
                        continue;
                    }
                    let c = self.cell_center(i, j);
                    if r.distance_to_point(c) > REACH {
                        continue;
                    }
                    let target = r.closest_point(c);
                    if self.line_clear(c, target, k, &solids) {
                        ok = true;
                        break 'cells;
                    }
                }
            }
            if !ok {
                return false;
            }
        }
        true
    }

    /// Whether the segment from `a` to `b` misses every solid but piece `own`.
    fn line_clear(&self, a: [f32; 2], b: [f32; 2], own: usize, solids: &[Rect]) -> bool {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let steps = (len / 0.05).ceil().max(1.0) as usize;
        for s in 0..steps {
            let t = s as f32 / steps as f32;
            let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
            for (k, r) in solids.iter().enumerate() {
                if k != own && r.inset(0.01).contains_point(p) {
                    return false;
                }
            }
        }
        true
    }
}
