//! ProcTHOR floor polygons to our room polygons (plan, counter-clockwise).

use super::error::FieldError;
use super::schema::Vec3;

/// The plan polygon of a `floorPolygon`: `(x, z)` of each vertex, repeated
/// vertices (including an explicit closing copy of the first) dropped, turned
/// counter-clockwise. Errors when fewer than three vertices remain, when it
/// encloses no area, or when two edges cross (the outline does not close into
/// one region).
pub fn plan_polygon(points: &[Vec3], field: &str) -> Result<Vec<[f32; 2]>, FieldError> {
    if let Some(i) = points.iter().position(|p| !(p.x.is_finite() && p.z.is_finite())) {
        return Err(FieldError::new(
            format!("{field}[{i}]"),
            "coordinate is not a finite number",
        ));
    }
    let mut plan: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    for p in points {
        let q = [p.x, p.z];
        if plan.last().is_none_or(|last| !same(*last, q)) {
            plan.push(q);
        }
    }
    while plan.len() > 1 && same(plan[0], plan[plan.len() - 1]) {
        plan.pop();
    }
    if plan.len() < 3 {
        return Err(FieldError::new(
            field,
            format!("has {} distinct vertices; a room needs at least 3", plan.len()),
        ));
    }
    let area = signed_area(&plan);
    if area.abs() < 1e-6 {
        return Err(FieldError::new(field, "encloses no area (its vertices are collinear)"));
    }
    if let Some((i, j)) = crossing_edges(&plan) {
        return Err(FieldError::new(
            field,
            format!("does not close into one region: edge {i} crosses edge {j}"),
        ));
    }
    if area < 0.0 {
        plan.reverse();
    }
    Ok(plan.into_iter().map(|[x, y]| [x as f32, y as f32]).collect())
}

fn same(a: [f64; 2], b: [f64; 2]) -> bool {
    (a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6
}

/// Shoelace area, positive for counter-clockwise.
fn signed_area(p: &[[f64; 2]]) -> f64 {
    let n = p.len();
    (0..n)
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % n]);
            a[0] * b[1] - b[0] * a[1]
        })
        .sum::<f64>()
        * 0.5
}

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The first pair of non-adjacent edges that properly cross or touch.
fn crossing_edges(p: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = p.len();
    let eps = 1e-9;
    for i in 0..n {
        for j in i + 1..n {
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (a, b, c, d) = (p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]);
            let (o1, o2) = (orient(a, b, c), orient(a, b, d));
            let (o3, o4) = (orient(c, d, a), orient(c, d, b));
            let straddle = |u: f64, v: f64| (u > eps && v < -eps) || (u < -eps && v > eps);
            if straddle(o1, o2) && straddle(o3, o4) {
                return Some((i, j));
            }
            let on = |u: [f64; 2], v: [f64; 2], w: [f64; 2], o: f64| {
                o.abs() <= eps
                    && w[0] >= u[0].min(v[0]) - eps
                    && w[0] <= u[0].max(v[0]) + eps
                    && w[1] >= u[1].min(v[1]) - eps
                    && w[1] <= u[1].max(v[1]) + eps
            };
            if on(a, b, c, o1) || on(a, b, d, o2) || on(c, d, a, o3) || on(c, d, b, o4) {
                return Some((i, j));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pts(v: &[[f64; 2]]) -> Vec<Vec3> {
        v.iter().map(|&[x, z]| Vec3 { x, y: 0.0, z }).collect()
    }

    #[test]
    fn clockwise_l_shape_becomes_ccw_and_keeps_its_vertices() {
        let l = pts(&[[0.0, 0.0], [0.0, 4.0], [2.0, 4.0], [2.0, 2.0], [4.0, 2.0], [4.0, 0.0]]);
        let p = plan_polygon(&l, "f").unwrap();
        assert_eq!(p.len(), 6);
        let p64: Vec<[f64; 2]> = p.iter().map(|v| [v[0] as f64, v[1] as f64]).collect();
        assert!((signed_area(&p64) - 12.0).abs() < 1e-9);
    }

    #[test]
    fn an_explicitly_closed_polygon_loses_its_closing_vertex() {
        let sq = pts(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]);
        assert_eq!(plan_polygon(&sq, "f").unwrap().len(), 4);
    }

    #[test]
    fn degenerate_and_crossing_polygons_are_errors() {
        let two = pts(&[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]);
        assert!(plan_polygon(&two, "f").unwrap_err().message.contains("2 distinct"));
        let line = pts(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
        assert!(plan_polygon(&line, "f").unwrap_err().message.contains("no area"));
        let bow = pts(&[[0.0, 0.0], [3.0, 2.0], [3.0, 0.0], [0.0, 1.0]]);
        assert!(plan_polygon(&bow, "f").unwrap_err().message.contains("crosses"));
    }
}
