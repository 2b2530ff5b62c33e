//! Small plan-geometry helpers shared by scene validation and the generator.

/// Twice the signed area is avoided: this is the signed area itself,
/// positive for counter-clockwise polygons.
pub fn signed_area(poly: &[[f32; 2]]) -> f32 {
    let n = poly.len();
    let mut acc = 0.0f64;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        acc += f64::from(a[0]) * f64::from(b[1]) - f64::from(b[0]) * f64::from(a[1]);
    }
    (acc * 0.5) as f32
}

fn cross(o: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f64 {
    (f64::from(a[0]) - f64::from(o[0])) * (f64::from(b[1]) - f64::from(o[1]))
        - (f64::from(a[1]) - f64::from(o[1])) * (f64::from(b[0]) - f64::from(o[0]))
}

fn on_segment(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> bool {
    p[0] >= a[0].min(b[0]) && p[0] <= a[0].max(b[0]) && p[1] >= a[1].min(b[1]) && p[1] <= a[1].max(b[1])
}

/// Whether closed segments `p1-p2` and `q1-q2` share a point.
pub fn segments_intersect(p1: [f32; 2], p2: [f32; 2], q1: [f32; 2], q2: [f32; 2]) -> bool {
    let d1 = cross(q1, q2, p1);
    let d2 = cross(q1, q2, p2);
    let d3 = cross(p1, p2, q1);
    let d4 = cross(p1, p2, q2);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && on_segment(p1, q1, q2))
        || (d2 == 0.0 && on_segment(p2, q1, q2))
        || (d3 == 0.0 && on_segment(q1, p1, p2))
        || (d4 == 0.0 && on_segment(q2, p1, p2))
}

/// The first pair of non-adjacent edges `(i, j)` of a closed polygon that
/// touch or cross, if any (edge `i` runs from vertex `i` to `i + 1`).
pub fn self_intersection(poly: &[[f32; 2]]) -> Option<(usize, usize)> {
    let n = poly.len();
    if n < 4 {
        return None;
    }
    for i in 0..n {
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through the closing edge
            }
            if segments_intersect(poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]) {
                return Some((i, j));
            }
        }
    }
    None
}

/// Distance from `p` to the segment `a-b`.
pub fn point_segment_distance(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
    (ex * ex + ey * ey).sqrt()
}

/// Even-odd point-in-polygon test (boundary points may go either way).
pub fn point_in_polygon(p: [f32; 2], poly: &[[f32; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Inside the polygon, or within `tol` of its boundary.
pub fn point_in_polygon_tol(p: [f32; 2], poly: &[[f32; 2]], tol: f32) -> bool {
    if point_in_polygon(p, poly) {
        return true;
    }
    let n = poly.len();
    (0..n).any(|i| point_segment_distance(p, poly[i], poly[(i + 1) % n]) <= tol)
}

/// Whether two convex polygons (e.g. object footprints) overlap by more than
/// `tol` along every separating-axis candidate.
pub fn convex_overlap(a: &[[f32; 2]], b: &[[f32; 2]], tol: f32) -> bool {
    for poly in [a, b] {
        let n = poly.len();
        for i in 0..n {
            let p = poly[i];
            let q = poly[(i + 1) % n];
            let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
            let len = (ex * ex + ey * ey).sqrt();
            if len == 0.0 {
                continue;
            }
            let axis = [-ey / len, ex / len];
            let proj = |pts: &[[f32; 2]]| {
                pts.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                    let d = v[0] * axis[0] + v[1] * axis[1];
                    (lo.min(d), hi.max(d))
                })
            };
            let (alo, ahi) = proj(a);
            let (blo, bhi) = proj(b);
            if ahi - tol <= blo || bhi - tol <= alo {
                return false;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bow_tie_self_intersects_and_square_does_not() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert_eq!(self_intersection(&square), None);
        assert!((signed_area(&square) - 1.0).abs() < 1e-6);
        let bow = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]];
        assert!(self_intersection(&bow).is_some());
    }

    #[test]
    fn overlap_respects_tolerance() {
        let a = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let b = [[0.99, 0.0], [2.0, 0.0], [2.0, 1.0], [0.99, 1.0]];
        assert!(convex_overlap(&a, &b, 0.0));
        assert!(!convex_overlap(&a, &b, 0.02));
    }
}
