//! Walls between and around the laid-out rooms.
//!
//! With rectangular rooms tiling a rectangular footprint, every wall is
//! either the shared stretch of two touching rooms or a room side on the
//! footprint's outline. Walls run along the centre line (room polygons meet
//! there) and are lengthened by half a thickness at both ends so corners
//! close without notches.

use super::layout::PlanRoom;

/// Where a wall runs, before it becomes a model [`crate::scene::Wall`]:
/// along x at `y = c` (`horizontal`) or along y at `x = c`, from `lo` to `hi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub horizontal: bool,
    pub c: f32,
    pub lo: f32,
    pub hi: f32,
    /// The room(s) on either side; `b == None` for an exterior wall.
    pub a: usize,
    pub b: Option<usize>,
}

impl Segment {
    pub fn length(&self) -> f32 {
        self.hi - self.lo
    }

    /// Plan point at position `u` along the segment's axis.
    pub fn point(&self, u: f32) -> [f32; 2] {
        if self.horizontal { [u, self.c] } else { [self.c, u] }
    }

    /// Plan point at `u` along the wall, `off` away from the centre line
    /// (positive = towards +y for horizontal walls, +x for vertical ones).
    pub fn offset_point(&self, u: f32, off: f32) -> [f32; 2] {
        if self.horizontal {
            [u, self.c + off]
        } else {
            [self.c + off, u]
        }
    }
}

const EPS: f32 = 1e-3;

/// All wall segments of one floor whose rooms tile `[x0, x1] x [0, d]`.
pub fn segments(rooms: &[PlanRoom], (x0, w): (f32, f32), d: f32) -> Vec<Segment> {
    let mut out = Vec::new();
    for i in 0..rooms.len() {
        let ri = rooms[i].rect;
        for (j, rj) in rooms.iter().enumerate().skip(i + 1) {
            let rj = rj.rect;
            for (ci, cj) in [(ri.x1, rj.x0), (ri.x0, rj.x1)] {
                if (ci - cj).abs() < EPS {
                    let (lo, hi) = (ri.y0.max(rj.y0), ri.y1.min(rj.y1));
                    if hi - lo > EPS {
                        out.push(Segment {
                            horizontal: false,
                            c: ci,
                            lo,
                            hi,
                            a: i,
                            b: Some(j),
                        });
                    }
                }
            }
            for (ci, cj) in [(ri.y1, rj.y0), (ri.y0, rj.y1)] {
                if (ci - cj).abs() < EPS {
                    let (lo, hi) = (ri.x0.max(rj.x0), ri.x1.min(rj.x1));
                    if hi - lo > EPS {
                        out.push(Segment {
                            horizontal: true,
                            c: ci,
                            lo,
                            hi,
                            a: i,
                            b: Some(j),
                        });
                    }
                }
            }
        }
        let outline = [
            ((ri.x0 - x0).abs() < EPS, false, ri.x0, ri.y0, ri.y1),
            ((ri.x1 - w).abs() < EPS, false, ri.x1, ri.y0, ri.y1),
            (ri.y0.abs() < EPS, true, ri.y0, ri.x0, ri.x1),
            ((ri.y1 - d).abs() < EPS, true, ri.y1, ri.x0, ri.x1),
        ];
        for (on, horizontal, c, lo, hi) in outline {
            if on {
                out.push(Segment {
                    horizontal,
                    c,
                    lo,
                    hi,
                    a: i,
                    b: None,
                });
            }
        }
    }
    out
}
