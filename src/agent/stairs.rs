//! Where to step onto a stair, and which way to walk on it.
//!
//! A stair seen by the detector is a cloud of 3D points on its treads. A
//! plane fitted to them gives the climbing direction (uphill); the agent
//! enters at the low end to go up and at the high end to go down, from an
//! explored, traversable cell next to the stair region.

use super::map::FloorMap;
use super::poi::dist;

/// Cells this close (in cells) to a stair point count as the stair's border.
const BORDER_CELLS: i64 = 3;

/// Entry point and heading for a stair whose tread points are `points`,
/// seen from a floor at `level`; `None` if no explored cell borders it.
pub fn stair_entry(map: &FloorMap, points: &[[f32; 3]], level: f32, here: [f32; 2]) -> Option<([f32; 2], f32)> {
    if points.len() < 3 {
        return None;
    }
    let g = *map.geometry();
    let centroid = mean(points);
    let up = uphill(points).unwrap_or_else(|| {
        let d = [centroid[0] - here[0], centroid[1] - here[1]];
        let n = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
        [d[0] / n, d[1] / n]
    });
    let going_up = centroid[2] > level;
    let heading_dir = if going_up { up } else { [-up[0], -up[1]] };
    // the end of the stair at floor level: lowest points to go up, highest to go down
    let along = |p: [f32; 2]| (p[0] - centroid[0]) * up[0] + (p[1] - centroid[1]) * up[1];
    let end = points
        .iter()
        .map(|p| along([p[0], p[1]]))
        .fold(if going_up { f32::INFINITY } else { f32::NEG_INFINITY }, |a, b| if going_up { a.min(b) } else { a.max(b) });
    let mut stair_cells = std::collections::HashSet::new();
    for p in points {
        if let Some(c) = g.cell_of([p[0], p[1]]) {
            stair_cells.insert(c);
        }
    }
    let mut best: Option<([f32; 2], f32)> = None;
    for &(c, r) in &stair_cells {
        for dr in -BORDER_CELLS..=BORDER_CELLS {
            for dc in -BORDER_CELLS..=BORDER_CELLS {
                let (cc, rr) = (c as i64 + dc, r as i64 + dr);
                if cc < 0 || rr < 0 || cc as usize >= g.width || rr as usize >= g.height {
                    continue;
                }
                let (cc, rr) = (cc as usize, rr as usize);
                if stair_cells.contains(&(cc, rr)) {
                    continue;
                }
                let i = g.index(cc, rr);
                if !map.is_explored(i) || !map.is_navigable(i) {
                    continue;
                }
                let p = g.center(cc, rr);
                // beyond the stair's end, in line with it: score by how far
                // off the end it is, then by distance from the robot
                let off_end = if going_up { end - along(p) } else { along(p) - end };
                if off_end < 0.0 {
                    continue;
                }
                let lateral = ((p[0] - centroid[0]) * -up[1] + (p[1] - centroid[1]) * up[0]).abs();
                let score = lateral + off_end + 0.05 * dist(p, here);
                if best.is_none_or(|(_, s)| score < s) {
                    best = Some((p, score));
                }
            }
        }
    }
    best.map(|(p, _)| (p, heading_dir[1].atan2(heading_dir[0])))
}

fn mean(points: &[[f32; 3]]) -> [f32; 3] {
    let n = points.len() as f32;
    let s = points.iter().fold([0.0f32; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
    [s[0] / n, s[1] / n, s[2] / n]
}

/// Unit plan direction in which the treads rise: the gradient of the
/// least-squares plane z = a x + b y + c through the points. `None` when
/// the points are (nearly) level or degenerate.
pub fn uphill(points: &[[f32; 3]]) -> Option<[f32; 2]> {
    let m = mean(points);
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for p in points {
        let (x, y, z) = ((p[0] - m[0]) as f64, (p[1] - m[1]) as f64, (p[2] - m[2]) as f64);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
        sxz += x * z;
        syz += y * z;
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() < 1e-9 {
        return None;
    }
    let a = (sxz * syy - syz * sxy) / det;
    let b = (syz * sxx - sxz * sxy) / det;
    let n = (a * a + b * b).sqrt();
    if n < 0.05 {
        return None;
    }
    Some([(a / n) as f32, (b / n) as f32])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_stairs_uphill_follows_the_rising_treads() {
        // a stair rising along +y: z = 0.6 * y
        let mut pts = Vec::new();
        for i in 0..10 {
            for j in 0..5 {
                let (x, y) = (j as f32 * 0.2, i as f32 * 0.3);
                pts.push([x, y, 0.6 * y]);
            }
        }
        let d = uphill(&pts).unwrap();
        assert!(d[1] > 0.99 && d[0].abs() < 0.05, "{d:?}");
        assert!(uphill(&pts.iter().map(|p| [p[0], p[1], 0.0]).collect::<Vec<_>>()).is_none());
    }
}
