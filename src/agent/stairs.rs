//! Where to step onto a stair, and which way to walk on it.
//!
//! A stair seen by the detector is a patch of plan cells (its treads). Its
//! long axis is the run. Of the run's two ends, the one whose measured
//! heights lie nearest the agent's floor is where this floor meets the
//! stair: the bottom seen from below, the top edge seen from above. The
//! agent enters there, from an explored cell beyond that end, and walks
//! along the axis into the stair.

use super::map::FloorMap;
use super::poi::dist;

/// How far past the stair's end an entry cell may lie, metres.
const ENTRY_REACH: f32 = 1.2;

/// Cells this close to an end (along the run) speak for its height, metres.
const END_BAND: f32 = 0.6;

/// A stair's run: where the agent enters and the way it walks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StairEntry {
    /// Explored, navigable plan point just outside the stair's end.
    pub point: [f32; 2],
    /// Centre of that end on the run's axis.
    pub axis_origin: [f32; 2],
    /// Unit plan direction from the end into the stair.
    pub direction: [f32; 2],
    /// Length of the tread patch along the run, metres.
    pub run: f32,
}

impl StairEntry {
    pub fn heading(&self) -> f32 {
        self.direction[1].atan2(self.direction[0])
    }
}

/// The entry of a stair whose tread cells are `cells` (plan points), seen
/// from the floor at `level`; `None` when the patch is too small or no
/// explored cell lies beyond the end that meets this floor.
pub fn stair_entry(map: &FloorMap, treads: &[[f32; 3]], level: f32, here: [f32; 2]) -> Option<StairEntry> {
    if treads.len() < 6 {
        return None;
    }
    let cells: Vec<[f32; 2]> = treads.iter().map(|p| [p[0], p[1]]).collect();
    let cells = cells.as_slice();
    let (center, long_axis) = principal_axis(cells)?;
    // The treads' slope says which way the run goes better than the patch's
    // shape, which is only the part of the stair in view.
    let axis = uphill(treads).unwrap_or(long_axis);
    let along = |p: [f32; 2]| (p[0] - center[0]) * axis[0] + (p[1] - center[1]) * axis[1];
    let across = |p: [f32; 2]| (p[0] - center[0]) * -axis[1] + (p[1] - center[1]) * axis[0];
    let (tmin, tmax) = cells.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &p| {
        let t = along(p);
        (a.min(t), b.max(t))
    });
    let half_width = cells.iter().map(|&p| across(p).abs()).fold(0.0f32, f32::max).max(0.3);
    // how far each end's measured heights are from this floor's level
    let end_gap = |t_end: f32| -> Option<f32> {
        let gaps: Vec<f32> = treads
            .iter()
            .filter(|p| (along([p[0], p[1]]) - t_end).abs() <= END_BAND)
            .map(|p| (p[2] - level).abs())
            .collect();
        (!gaps.is_empty()).then(|| gaps.iter().sum::<f32>() / gaps.len() as f32)
    };
    let point_at = |t: f32| [center[0] + axis[0] * t, center[1] + axis[1] * t];
    let low_end_first = match (end_gap(tmin), end_gap(tmax)) {
        (Some(a), Some(b)) => a <= b,
        (Some(_), None) => true,
        (None, Some(_)) => false,
        (None, None) => dist(point_at(tmin), here) <= dist(point_at(tmax), here),
    };
    let ends = if low_end_first {
        [(tmin, -1.0f32), (tmax, 1.0)]
    } else {
        [(tmax, 1.0), (tmin, -1.0)]
    };
    for (t_end, outward) in ends {
        if let Some(point) = entry_cell(
            map,
            |p| (along(p) - t_end) * outward,
            |p| across(p).abs(),
            half_width,
            here,
        ) {
            let direction = [-axis[0] * outward, -axis[1] * outward];
            return Some(StairEntry {
                point,
                axis_origin: point_at(t_end),
                direction,
                run: tmax - tmin,
            });
        }
    }
    None
}

/// The explored navigable cell beyond an end (0 < `beyond` <= ENTRY_REACH)
/// nearest the axis, then nearest the robot.
fn entry_cell(
    map: &FloorMap,
    beyond: impl Fn([f32; 2]) -> f32,
    lateral: impl Fn([f32; 2]) -> f32,
    half_width: f32,
    here: [f32; 2],
) -> Option<[f32; 2]> {
    let g = *map.geometry();
    let mut best: Option<([f32; 2], f32)> = None;
    for i in 0..g.len() {
        // cheap reject first: most cells are far away
        let p = g.center_of_index(i);
        let b = beyond(p);
        if !(0.05..=ENTRY_REACH).contains(&b) {
            continue;
        }
        let l = lateral(p);
        if l > half_width * 0.6 || !map.is_explored(i) || !map.is_navigable(i) || map.is_stair(i) {
            continue;
        }
        let score = 2.0 * l + 0.5 * b + 0.02 * dist(p, here);
        if best.is_none_or(|(_, s)| score < s) {
            best = Some((p, score));
        }
    }
    best.map(|(p, _)| p)
}

/// Unit plan direction in which the treads rise: the gradient of the
/// least-squares plane z = a x + b y + c through the points. `None` when the
/// points are (nearly) level or degenerate.
pub fn uphill(points: &[[f32; 3]]) -> Option<[f32; 2]> {
    let n = points.len() as f64;
    let m = points.iter().fold([0.0f64; 3], |a, p| {
        [a[0] + p[0] as f64 / n, a[1] + p[1] as f64 / n, a[2] + p[2] as f64 / n]
    });
    let (mut sxx, mut sxy, mut syy, mut sxz, mut syz) = (0.0f64, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let (x, y, z) = (p[0] as f64 - m[0], p[1] as f64 - m[1], p[2] as f64 - m[2]);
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
    let slope = (a * a + b * b).sqrt();
    if slope < 0.2 {
        return None;
    }
    Some([(a / slope) as f32, (b / slope) as f32])
}

/// Centroid and unit direction of the largest spread of plan points.
pub fn principal_axis(points: &[[f32; 2]]) -> Option<([f32; 2], [f32; 2])> {
    let n = points.len() as f32;
    let c = points
        .iter()
        .fold([0.0f32; 2], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let (mut sxx, mut sxy, mut syy) = (0.0f32, 0.0f32, 0.0f32);
    for p in points {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        sxx += x * x;
        sxy += x * y;
        syy += y * y;
    }
    if sxx + syy <= 1e-6 {
        return None;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    Some((c, [angle.cos(), angle.sin()]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_stairs_principal_axis_follows_the_long_side() {
        let mut pts = Vec::new();
        for i in 0..40 {
            for j in 0..10 {
                pts.push([1.0 + j as f32 * 0.1, 2.0 + i as f32 * 0.1]);
            }
        }
        let (c, a) = principal_axis(&pts).unwrap();
        assert!((c[0] - 1.45).abs() < 1e-3 && (c[1] - 3.95).abs() < 1e-3);
        assert!(a[1].abs() > 0.999, "{a:?}");
    }

    #[test]
    fn agent_stairs_uphill_follows_the_rising_treads() {
        let mut pts = Vec::new();
        for i in 0..10 {
            for j in 0..30 {
                let (x, y) = (j as f32 * 0.1, i as f32 * 0.3);
                pts.push([x, y, 0.6 * y]);
            }
        }
        // the patch is wider than long, but the slope runs along +y
        let d = uphill(&pts).unwrap();
        assert!(d[1] > 0.99 && d[0].abs() < 0.05, "{d:?}");
        assert!(uphill(&pts.iter().map(|p| [p[0], p[1], 0.0]).collect::<Vec<_>>()).is_none());
    }
}
