//! The exact plan geometry of a floor's walls: the solid pieces left between
//! door openings, with the corners where walls meet closed.
//!
//! Both the wall raster and the goal regions' line of sight read these
//! pieces, so a sight line is tested against the same walls the agent
//! bumps into, at their real size rather than at the cells a footprint
//! happens to cover.

use crate::scene::geometry::point_segment_distance;
use crate::scene::{OpeningKind, Wall};

/// Two wall ends closer than this (metres) to the other wall's centre line
/// segment meet: ProcTHOR and hand-written scenes put joined walls' end
/// points on the same corner, to float noise.
const JOIN_TOLERANCE: f32 = 0.01;

/// One solid stretch of a wall: the rectangle `s0..s1` along the unit
/// direction `d` from `a`, `-h..h` across it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct WallPiece {
    a: [f32; 2],
    d: [f32; 2],
    s0: f32,
    s1: f32,
    h: f32,
}

impl WallPiece {
    /// `p` in the piece's frame: (along `d` from `a`, across to the left).
    fn local(&self, p: [f32; 2]) -> [f32; 2] {
        let q = [p[0] - self.a[0], p[1] - self.a[1]];
        [
            q[0] * self.d[0] + q[1] * self.d[1],
            -q[0] * self.d[1] + q[1] * self.d[0],
        ]
    }

    fn world(&self, s: f32, v: f32) -> [f32; 2] {
        [
            self.a[0] + s * self.d[0] - v * self.d[1],
            self.a[1] + s * self.d[1] + v * self.d[0],
        ]
    }

    /// The rectangle's corners, grown by `pad` metres on every side.
    pub fn corners(&self, pad: f32) -> [[f32; 2]; 4] {
        let (s0, s1, h) = (self.s0 - pad, self.s1 + pad, self.h + pad);
        [
            self.world(s0, -h),
            self.world(s1, -h),
            self.world(s1, h),
            self.world(s0, h),
        ]
    }

    /// Axis-aligned bounds `(min, max)` of the rectangle grown by `pad`.
    pub fn bounds(&self, pad: f32) -> ([f32; 2], [f32; 2]) {
        let mut min = [f32::INFINITY; 2];
        let mut max = [f32::NEG_INFINITY; 2];
        for p in self.corners(pad) {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        (min, max)
    }

    /// Is `p` inside the closed rectangle (to `eps` metres)?
    pub fn contains(&self, p: [f32; 2], eps: f32) -> bool {
        let l = self.local(p);
        l[0] >= self.s0 - eps && l[0] <= self.s1 + eps && l[1].abs() <= self.h + eps
    }

    /// Signed distance of `p` from the wall's centre line (positive to the
    /// left of `d`).
    pub fn across(&self, p: [f32; 2]) -> f32 {
        self.local(p)[1]
    }

    /// Does the closed segment `p`-`q` meet the closed rectangle?
    /// (Liang-Barsky clipping in the piece's frame.)
    pub fn meets_segment(&self, p: [f32; 2], q: [f32; 2]) -> bool {
        let (lp, lq) = (self.local(p), self.local(q));
        let (mut t0, mut t1) = (0.0f32, 1.0f32);
        for (k, lo, hi) in [(0, self.s0, self.s1), (1, -self.h, self.h)] {
            let delta = lq[k] - lp[k];
            if delta.abs() <= f32::EPSILON {
                if lp[k] < lo || lp[k] > hi {
                    return false;
                }
                continue;
            }
            let (ta, tb) = ((lo - lp[k]) / delta, (hi - lp[k]) / delta);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
            if t0 > t1 {
                return false;
            }
        }
        true
    }
}

/// Does wall `i`'s end point `p` meet another wall?
fn joined(walls: &[Wall], i: usize, p: [f32; 2]) -> bool {
    walls
        .iter()
        .enumerate()
        .any(|(j, w)| j != i && w.length() > 1e-6 && point_segment_distance(p, w.a, w.b) <= JOIN_TOLERANCE)
}

/// The solid pieces of a floor's walls. A wall is its centre-line segment
/// with its thickness, minus its door openings; an end that meets another
/// wall is capped by half the thickness, so two walls meeting in an L (or a
/// T) leave no notch at the outer side of the corner: without the cap the
/// notch is a one-cell diagonal gap in the raster, which no walking path
/// can use (the erosion closes it) but a sight line can. A free end (a wall
/// stub standing in a room) is not lengthened. Sources that lengthen their
/// segments themselves (the procedural generator) put their end points half
/// a thickness past the other wall's centre line, so they get no second cap.
pub(crate) fn wall_pieces(walls: &[Wall]) -> Vec<WallPiece> {
    let mut pieces = Vec::new();
    for (i, wall) in walls.iter().enumerate() {
        let len = wall.length();
        if len <= 1e-6 {
            continue;
        }
        let d = [(wall.b[0] - wall.a[0]) / len, (wall.b[1] - wall.a[1]) / len];
        let h = wall.thickness * 0.5;
        let cap_a = if joined(walls, i, wall.a) { h } else { 0.0 };
        let cap_b = if joined(walls, i, wall.b) { h } else { 0.0 };
        let mut piece = |s0: f32, s1: f32| {
            if s1 - s0 > 1e-4 {
                let s0 = if s0 <= 0.0 { -cap_a } else { s0 };
                let s1 = if s1 >= len { len + cap_b } else { s1 };
                pieces.push(WallPiece {
                    a: wall.a,
                    d,
                    s0,
                    s1,
                    h,
                });
            }
        };
        let mut t = 0.0f32;
        for (c0, c1) in door_cuts(wall, len) {
            if c0 > t {
                piece(t, c0);
            }
            t = t.max(c1);
        }
        piece(t, len);
    }
    pieces
}

/// A wall's door openings as `(start, end)` along it, clamped to the wall
/// and sorted (windows start above the floor and cut nothing).
pub(crate) fn door_cuts(wall: &Wall, len: f32) -> Vec<(f32, f32)> {
    let mut cuts: Vec<(f32, f32)> = wall
        .openings
        .iter()
        .filter(|o| o.kind == OpeningKind::Door)
        .map(|o| (o.start.min(o.end).clamp(0.0, len), o.start.max(o.end).clamp(0.0, len)))
        .filter(|(a, b)| b > a)
        .collect();
    cuts.sort_by(|p, q| p.0.total_cmp(&q.0));
    cuts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Opening;

    fn wall(a: [f32; 2], b: [f32; 2], doors: &[(f32, f32)]) -> Wall {
        Wall {
            id: "w".into(),
            a,
            b,
            thickness: 0.1,
            height: 2.5,
            openings: doors
                .iter()
                .map(|&(start, end)| Opening {
                    kind: OpeningKind::Door,
                    start,
                    end,
                    bottom: 0.0,
                    top: 2.0,
                })
                .collect(),
        }
    }

    #[test]
    fn truth_walls_meeting_in_an_l_close_the_outer_corner() {
        let walls = [wall([0.0, 5.0], [5.0, 5.0], &[]), wall([5.0, 5.0], [5.0, 0.0], &[])];
        let pieces = wall_pieces(&walls);
        assert_eq!(pieces.len(), 2);
        // the outer corner square (5..5.05, 5..5.05) is solid
        assert!(pieces.iter().any(|p| p.contains([5.04, 5.04], 0.0)));
        // the free ends are not lengthened
        assert!(!pieces.iter().any(|p| p.contains([-0.02, 5.0], 0.0)));
        assert!(!pieces.iter().any(|p| p.contains([5.0, -0.02], 0.0)));
        // a sight line across the corner's outside diagonal is cut
        assert!(pieces.iter().any(|p| p.meets_segment([5.3, 5.3], [4.9, 4.9])));
    }

    #[test]
    fn truth_doors_cut_pieces_without_caps_at_their_jambs() {
        let walls = [
            wall([0.0, 0.0], [4.0, 0.0], &[(1.0, 2.0)]),
            wall([4.0, 0.0], [4.0, 3.0], &[]),
        ];
        let pieces = wall_pieces(&walls);
        assert_eq!(pieces.len(), 3);
        assert!(!pieces.iter().any(|p| p.contains([1.5, 0.0], 0.0)));
        assert!(!pieces.iter().any(|p| p.contains([1.02, 0.0], 0.0)));
        assert!(pieces.iter().any(|p| p.contains([0.98, 0.0], 0.0)));
        // the joined end (4, 0) is capped, the free end (0, 0) is not
        assert!(pieces.iter().any(|p| p.contains([4.04, -0.04], 0.0)));
        assert!(!pieces.iter().any(|p| p.contains([-0.02, 0.0], 0.0)));
        // a line through the opening meets no piece
        assert!(!pieces.iter().any(|p| p.meets_segment([1.5, -1.0], [1.5, 1.0])));
    }
}
