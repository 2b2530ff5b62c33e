//! Plan-polygon helpers for floors and ceilings: triangulating room polygons,
//! cutting stairwell holes out of them and slicing them into floor tiles.

/// A convex plan polygon, counter-clockwise.
pub type Convex = Vec<[f32; 2]>;

fn cross(o: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Signed area (positive when counter-clockwise): the scene's own definition.
pub use crate::scene::geometry::signed_area;

/// Ear-clipping triangulation of a simple polygon (either orientation). The
/// triangles are counter-clockwise. Degenerate input yields fewer triangles,
/// never a panic.
pub fn triangulate(poly: &[[f32; 2]]) -> Vec<[[f32; 2]; 3]> {
    let mut pts: Vec<[f32; 2]> = Vec::with_capacity(poly.len());
    for &p in poly {
        if pts
            .last()
            .is_none_or(|q: &[f32; 2]| (q[0] - p[0]).abs() + (q[1] - p[1]).abs() > 1e-6)
        {
            pts.push(p);
        }
    }
    if pts.len() > 1 {
        let (f, l) = (pts[0], pts[pts.len() - 1]);
        if (f[0] - l[0]).abs() + (f[1] - l[1]).abs() <= 1e-6 {
            pts.pop();
        }
    }
    if signed_area(&pts) < 0.0 {
        pts.reverse();
    }
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 && guard < 10_000 {
        guard += 1;
        let n = idx.len();
        let mut clipped = false;
        for k in 0..n {
            let (ia, ib, ic) = (idx[(k + n - 1) % n], idx[k], idx[(k + 1) % n]);
            let (a, b, c) = (pts[ia], pts[ib], pts[ic]);
            let turn = cross(a, b, c);
            if turn <= 1e-9 {
                if turn.abs() <= 1e-9 {
                    // collinear vertex: drop it without emitting a triangle
                    idx.remove(k);
                    clipped = true;
                    break;
                }
                continue;
            }
            let blocked = idx.iter().any(|&j| {
                j != ia && j != ib && j != ic && {
                    let p = pts[j];
                    cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
                }
            });
            if !blocked {
                out.push([a, b, c]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 {
        let (a, b, c) = (pts[idx[0]], pts[idx[1]], pts[idx[2]]);
        if cross(a, b, c) > 1e-9 {
            out.push([a, b, c]);
        }
    }
    out
}

/// Keep the part of a convex polygon on the left of the directed line a->b
/// (`keep_left`) or on its right.
pub fn clip_half_plane(poly: &[[f32; 2]], a: [f32; 2], b: [f32; 2], keep_left: bool) -> Convex {
    let side = |p: [f32; 2]| {
        let s = cross(a, b, p);
        if keep_left { s } else { -s }
    };
    let mut out = Vec::with_capacity(poly.len() + 2);
    let n = poly.len();
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let (sp, sq) = (side(p), side(q));
        if sp >= 0.0 {
            out.push(p);
        }
        if (sp >= 0.0) != (sq >= 0.0) {
            let t = sp / (sp - sq);
            out.push([p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t]);
        }
    }
    out
}

/// `poly` minus the convex counter-clockwise `hole`, as convex pieces.
pub fn subtract_convex(poly: &[[f32; 2]], hole: &[[f32; 2]]) -> Vec<Convex> {
    let mut pieces = Vec::new();
    let mut rest: Convex = poly.to_vec();
    let n = hole.len();
    for i in 0..n {
        if rest.len() < 3 {
            break;
        }
        let (a, b) = (hole[i], hole[(i + 1) % n]);
        let outside = clip_half_plane(&rest, a, b, false);
        if outside.len() >= 3 && signed_area(&outside).abs() > 1e-8 {
            pieces.push(outside);
        }
        rest = clip_half_plane(&rest, a, b, true);
    }
    pieces
}

/// The bounding box of a point set: `[min, max]`.
pub fn bounds(poly: &[[f32; 2]]) -> [[f32; 2]; 2] {
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    for p in poly {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    [lo, hi]
}

/// Is `p` inside the simple polygon (even-odd rule)? The scene's own test,
/// in this module's argument order.
pub fn contains(poly: &[[f32; 2]], p: [f32; 2]) -> bool {
    crate::scene::geometry::point_in_polygon(p, poly)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(tris: &[[[f32; 2]; 3]]) -> f32 {
        tris.iter().map(|t| signed_area(t)).sum()
    }

    #[test]
    fn render_l_shape_triangulates_to_its_area() {
        let l = [[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
        let tris = triangulate(&l);
        assert_eq!(tris.len(), 4);
        assert!((area(&tris) - 6.0).abs() < 1e-5);
        let mut cw = l;
        cw.reverse();
        assert!((area(&triangulate(&cw)) - 6.0).abs() < 1e-5);
    }

    #[test]
    fn render_subtracting_a_hole_removes_its_area() {
        let sq = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]];
        let hole = [[1.0, 1.0], [2.0, 1.0], [2.0, 3.0], [1.0, 3.0]];
        let pieces = subtract_convex(&sq, &hole);
        let total: f32 = pieces.iter().map(|p| signed_area(p)).sum();
        assert!((total - 14.0).abs() < 1e-5);
        // a hole outside leaves the polygon whole
        let far = [[10.0, 10.0], [11.0, 10.0], [11.0, 11.0], [10.0, 11.0]];
        let pieces = subtract_convex(&sq, &far);
        let total: f32 = pieces.iter().map(|p| signed_area(p)).sum();
        assert!((total - 16.0).abs() < 1e-5);
    }
}
