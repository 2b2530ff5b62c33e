//! Plan geometry of a staircase in its own frame: progress `t` along the
//! climbing direction (0 at the bottom edge, `run` at the top edge) and
//! lateral offset `u` (positive to the left, seen climbing).
//!
//! Ground truth models a stair as walkable cells on the lower floor's grid,
//! fenced along both long sides, joined to the upper floor's grid across the
//! top edge; the upper floor has a hole (stairwell) over the footprint, fenced
//! on the sides and at the bottom end.

use crate::scene::Stair;

/// A stair's plan frame.
#[derive(Debug, Clone, Copy)]
pub struct StairFrame {
    pub bottom: [f32; 2],
    /// Unit climbing direction.
    pub dir: [f32; 2],
    /// Unit left normal.
    pub left: [f32; 2],
    pub run: f32,
    pub half_width: f32,
    /// Rise per metre of run.
    pub slope: f32,
}

impl StairFrame {
    pub fn of(stair: &Stair) -> StairFrame {
        let dir = stair.direction();
        StairFrame {
            bottom: stair.bottom,
            dir,
            left: [-dir[1], dir[0]],
            run: stair.run,
            half_width: stair.width * 0.5,
            slope: if stair.run > 0.0 { stair.rise / stair.run } else { 0.0 },
        }
    }

    /// `(t, u)` of a plan point.
    pub fn local(&self, p: [f32; 2]) -> (f32, f32) {
        let q = [p[0] - self.bottom[0], p[1] - self.bottom[1]];
        (
            q[0] * self.dir[0] + q[1] * self.dir[1],
            q[0] * self.left[0] + q[1] * self.left[1],
        )
    }

    /// Plan point of `(t, u)`.
    pub fn world(&self, t: f32, u: f32) -> [f32; 2] {
        [
            self.bottom[0] + self.dir[0] * t + self.left[0] * u,
            self.bottom[1] + self.dir[1] * t + self.left[1] * u,
        ]
    }

    /// The plan rectangle `t0..t1` by `u0..u1`, counter-clockwise.
    pub fn rect(&self, t0: f32, t1: f32, u0: f32, u1: f32) -> [[f32; 2]; 4] {
        [
            self.world(t0, u0),
            self.world(t1, u0),
            self.world(t1, u1),
            self.world(t0, u1),
        ]
    }

    /// Walking length of a plan step `(dx, dy)` taken on the stair: the part
    /// along the climbing direction also rises.
    pub fn step_length(&self, dx: f32, dy: f32) -> f32 {
        let along = dx * self.dir[0] + dy * self.dir[1];
        let rise = along * self.slope;
        (dx * dx + dy * dy + rise * rise).sqrt()
    }
}
