//! Where to step onto a stair, and which way to walk on it.
//!
//! A stair seen by the detector is a cloud of 3D points (treads, risers,
//! its sides, and from below or behind its back). The highest point over
//! each small plan bin is the walking surface there: a side face reaches up
//! to the treads beside it, a riser to its tread. Those surface points rise
//! along the run, so their plane's slope gives the run's direction. The agent
//! enters at the end where the surface meets its own floor: the low end
//! seen from below, the top edge seen from above. An end whose surface is
//! far from the floor (the back of a stair, seen from under its top) is no
//! entry: until the right end has been seen the stair gets no PoI, and the
//! robot does not walk into the stair's back or side.
//!
//! A sinking region (floor that drops away by more than `h_floor`) whose
//! edge meets explored floor is a way down too, when no detected stair
//! covers it: [`sinking_entry`] faces it across that edge, by the same rule
//! as a detected stair's top edge ([`well_entry`]).

use super::map::{FloorMap, SinkingRegion};
use super::poi::dist;

/// How far past the stair's end an entry cell may lie, metres.
const ENTRY_REACH: f32 = 1.2;

/// Cells this close to an end (along the run) speak for its height, metres.
const END_BAND: f32 = 0.6;

/// Plan bins over which the highest tread point is the surface, metres.
const SURFACE_BIN: f32 = 0.1;

/// An end is an entry only if its surface is this close to the floor, metres
/// (the lowest 0.6 m of a 35-degree stair rises about 0.4 m).
const ENTRY_HEIGHT_TOLERANCE: f32 = 0.45;

/// The stair's surface this far above (below) the floor: it goes up (down).
const CLIMB_HEIGHT: f32 = 0.25;

/// Surface points this close to a candidate slope plane are on it, metres
/// (the treads' saw-tooth lies within about half a riser of the plane).
const SLOPE_INLIER: f32 = 0.12;

/// Plane slopes (rise over run) a stair may have: 17 to 56 degrees.
const SLOPE_RANGE: std::ops::RangeInclusive<f32> = 0.3..=1.5;

/// Candidate planes tried by [`on_slope`].
const SLOPE_TRIES: usize = 96;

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

/// The highest point over each `SURFACE_BIN` plan bin of `points`.
pub fn surface(points: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let key = |p: &[f32; 3]| ((p[0] / SURFACE_BIN).floor() as i64, (p[1] / SURFACE_BIN).floor() as i64);
    let mut sorted: Vec<[f32; 3]> = points
        .iter()
        .copied()
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    sorted.sort_by_key(key);
    let mut out: Vec<[f32; 3]> = Vec::new();
    let mut last = None;
    for p in sorted {
        let k = key(&p);
        if last == Some(k) {
            let top = out.last_mut().expect("a bin was started");
            if p[2] > top[2] {
                *top = p;
            }
        } else {
            out.push(p);
            last = Some(k);
        }
    }
    out
}

/// The surface points that lie on the stair's slope, or all of them when no
/// slope holds at least 40 % of them (a stair seen only by its level top
/// edge).
///
/// A stair's mask also catches points that are not its walking surface:
/// pixels at the mask's rim take the depth of the wall behind, and from
/// below a scissor stair the flight above shows through the well and fuses
/// into the same object. Those points spread the patch metres across and
/// tilt a least-squares slope by tens of degrees, which sends the climb into
/// the stair's side. The slope plane with most points within
/// `SLOPE_INLIER` (candidates through point triples picked by a fixed
/// stride, so the result is deterministic) keeps only the stair's own
/// surface.
pub fn on_slope(points: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let n = points.len();
    if n < 6 {
        return points.to_vec();
    }
    let mut best: Option<(usize, [f32; 3])> = None;
    for k in 0..SLOPE_TRIES {
        let (i, j, l) = (k * 7 % n, (k * 31 + n / 3) % n, (k * 101 + 2 * n / 3) % n);
        let (p, q, r) = (points[i], points[j], points[l]);
        let u = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
        let v = [r[0] - p[0], r[1] - p[1], r[2] - p[2]];
        let normal = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        // a plan triangle of at least 0.02 m2, or the plane is ill-defined
        if normal[2].abs() < 0.04 {
            continue;
        }
        let (a, b) = (-normal[0] / normal[2], -normal[1] / normal[2]);
        if !SLOPE_RANGE.contains(&(a * a + b * b).sqrt()) {
            continue;
        }
        let plane = [a, b, p[2] - a * p[0] - b * p[1]];
        let count = points
            .iter()
            .filter(|p| (p[2] - plane[0] * p[0] - plane[1] * p[1] - plane[2]).abs() <= SLOPE_INLIER)
            .count();
        if best.is_none_or(|(c, _)| count > c) {
            best = Some((count, plane));
        }
    }
    match best {
        Some((count, plane)) if count >= 6 && count * 5 >= n * 2 => points
            .iter()
            .copied()
            .filter(|p| (p[2] - plane[0] * p[0] - plane[1] * p[1] - plane[2]).abs() <= SLOPE_INLIER)
            .collect(),
        _ => points.to_vec(),
    }
}

/// The entry of a stair whose 3D points are `treads`, seen from the floor
/// at `level`; `None` when the patch is too small, the end that meets this
/// floor has not been seen, or no explored cell lies beyond it.
pub fn stair_entry(map: &FloorMap, treads: &[[f32; 3]], level: f32, here: [f32; 2]) -> Option<StairEntry> {
    let top = on_slope(&surface(treads));
    if top.len() < 6 {
        return None;
    }
    let cells: Vec<[f32; 2]> = top.iter().map(|p| [p[0], p[1]]).collect();
    let cells = cells.as_slice();
    let (center, long_axis) = principal_axis(cells)?;
    // The surface's slope says which way the run goes better than the
    // patch's shape, which is only the part of the stair in view.
    let slope = uphill(&top);
    let mean_z = top.iter().map(|p| p[2]).sum::<f32>() / top.len() as f32;
    if slope.is_none() && (mean_z - level).abs() <= CLIMB_HEIGHT {
        return top_edge_entry(map, cells, center, long_axis, here);
    }
    let axis = slope.unwrap_or(long_axis);
    let along = |p: [f32; 2]| (p[0] - center[0]) * axis[0] + (p[1] - center[1]) * axis[1];
    let across = |p: [f32; 2]| (p[0] - center[0]) * -axis[1] + (p[1] - center[1]) * axis[0];
    let (tmin, tmax) = cells.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &p| {
        let t = along(p);
        (a.min(t), b.max(t))
    });
    let half_width = cells.iter().map(|&p| across(p).abs()).fold(0.0f32, f32::max).max(0.3);
    // the median surface height near an end
    let end_height = |t_end: f32| -> Option<f32> {
        let mut h: Vec<f32> = top
            .iter()
            .filter(|p| (along([p[0], p[1]]) - t_end).abs() <= END_BAND)
            .map(|p| p[2])
            .collect();
        h.sort_by(f32::total_cmp);
        h.get(h.len() / 2).copied()
    };
    let point_at = |t: f32| [center[0] + axis[0] * t, center[1] + axis[1] * t];
    // (end, outward sign): with a measured slope the entry is the low end
    // for a stair that goes up from here and the high end for one that goes
    // down; without one, whichever end lies nearer the floor.
    let end = match slope {
        Some(_) if mean_z > level + CLIMB_HEIGHT => (tmin, -1.0f32),
        Some(_) if mean_z < level - CLIMB_HEIGHT => (tmax, 1.0f32),
        _ => {
            let gap = |t: f32| end_height(t).map_or(f32::INFINITY, |h| (h - level).abs());
            if gap(tmin) <= gap(tmax) {
                (tmin, -1.0)
            } else {
                (tmax, 1.0)
            }
        }
    };
    let (t_end, outward) = end;
    tracing::debug!(
        bins = top.len(),
        ?center,
        ?axis,
        sloped = slope.is_some(),
        tmin,
        tmax,
        half_width,
        mean_z,
        end_low = ?end_height(tmin),
        end_high = ?end_height(tmax),
        "stair entry"
    );
    if !end_height(t_end).is_some_and(|h| (h - level).abs() <= ENTRY_HEIGHT_TOLERANCE) {
        return None;
    }
    let point = entry_cell(
        map,
        |p| (along(p) - t_end) * outward,
        |p| across(p).abs(),
        half_width,
        here,
    )?;
    Some(StairEntry {
        point,
        axis_origin: point_at(t_end),
        direction: [-axis[0] * outward, -axis[1] * outward],
        run: tmax - tmin,
    })
}

/// A stair going down, seen from above with the camera level: its treads
/// fall away more steeply than the lowest ray of the view, so all that shows
/// is the top edge, a level strip at the floor's height, with the stairwell
/// (sinking cells: the floor below seen over the edge) on one side. The run
/// leaves the edge square to it, toward the well; the entry is on the other
/// side, facing the well across the edge's middle ([`well_entry`]). `None`
/// while no well is seen beside the edge.
fn top_edge_entry(
    map: &FloorMap,
    cells: &[[f32; 2]],
    center: [f32; 2],
    edge: [f32; 2],
    here: [f32; 2],
) -> Option<StairEntry> {
    let normal = [-edge[1], edge[0]];
    let along = |p: [f32; 2]| (p[0] - center[0]) * edge[0] + (p[1] - center[1]) * edge[1];
    let out = |p: [f32; 2]| (p[0] - center[0]) * normal[0] + (p[1] - center[1]) * normal[1];
    let half_length = cells.iter().map(|&p| along(p).abs()).fold(0.0f32, f32::max).max(0.3);
    // sinking cells on either side of the edge, up to a metre from it
    let g = *map.geometry();
    let r = 1.2f32.max(half_length);
    let (mut minus, mut plus) = (0u32, 0u32);
    if let Some((c0, r0, c1, r1)) = g.cell_box([center[0] - r, center[1] - r], [center[0] + r, center[1] + r]) {
        for row in r0..=r1 {
            for col in c0..=c1 {
                let i = g.index(col, row);
                let p = g.center(col, row);
                if !map.is_sinking(i) || map.is_stair(i) || along(p).abs() > half_length {
                    continue;
                }
                let o = out(p);
                if (0.1..=1.0).contains(&o) {
                    plus += 1;
                } else if (-1.0..=-0.1).contains(&o) {
                    minus += 1;
                }
            }
        }
    }
    // a fifth of a square metre of well, at least
    const MIN_WELL_CELLS: u32 = 80;
    let sign = if plus >= minus { 1.0f32 } else { -1.0 };
    if plus.max(minus) < MIN_WELL_CELLS {
        return None;
    }
    tracing::debug!(plus, minus, half_length, "stair top edge");
    well_entry(map, center, edge, sign, half_length, here)
}

/// The way down from a level edge into a well of sinking cells: the edge's
/// middle at `center`, running along the unit `edge`, `half_length` metres
/// to either side, the well on the `sign` side of it (along `sign` times
/// the edge's left normal). The run leaves the edge square to it, toward
/// the well, or along the well's own axis when the well near the edge is
/// elongated (a stairwell runs along its stair); the entry is the explored
/// navigable cell on the other side of the edge nearest the run's centre
/// line, then nearest the robot ([`entry_cell`]), facing the well. The one
/// rule behind a detected stair seen by its top edge ([`top_edge_entry`])
/// and the edge of a sinking region no detection covers
/// ([`sinking_entry`]).
fn well_entry(
    map: &FloorMap,
    center: [f32; 2],
    edge: [f32; 2],
    sign: f32,
    half_length: f32,
    here: [f32; 2],
) -> Option<StairEntry> {
    let normal = [-edge[1], edge[0]];
    let along = |p: [f32; 2]| (p[0] - center[0]) * edge[0] + (p[1] - center[1]) * edge[1];
    let out = |p: [f32; 2]| (p[0] - center[0]) * normal[0] + (p[1] - center[1]) * normal[1];
    let g = *map.geometry();
    // The well beyond the edge is as wide as the stair and runs along it:
    // its cells say where the middle is and which way the run goes better
    // than a partly seen edge (a few degrees off over a 4 m run is the
    // stair's side).
    let mut well: Vec<[f32; 2]> = Vec::new();
    let reach = 2.0f32;
    if let Some((c0, r0, c1, r1)) = g.cell_box(
        [center[0] - reach, center[1] - reach],
        [center[0] + reach, center[1] + reach],
    ) {
        for row in r0..=r1 {
            for col in c0..=c1 {
                let i = g.index(col, row);
                let p = g.center(col, row);
                let o = out(p) * sign;
                if map.is_sinking(i) && !map.is_stair(i) && (0.05..=reach).contains(&o) && along(p).abs() <= 1.0 {
                    well.push(p);
                }
            }
        }
    }
    let mut direction = [normal[0] * sign, normal[1] * sign];
    let mut origin = center;
    if let Some((c, a)) = principal_axis(&well)
        && elongation(&well, c, a) > 2.0
    {
        // the run leaves the edge: the well's axis, pointing away from it
        let a = if a[0] * direction[0] + a[1] * direction[1] >= 0.0 {
            a
        } else {
            [-a[0], -a[1]]
        };
        // the centre line through the well's centroid, where it meets the edge
        let t = (center[0] - c[0]) * a[0] + (center[1] - c[1]) * a[1];
        origin = [c[0] + a[0] * t, c[1] + a[1] * t];
        direction = a;
    }
    let d = direction;
    let beyond = |p: [f32; 2]| -((p[0] - origin[0]) * d[0] + (p[1] - origin[1]) * d[1]);
    let lateral = |p: [f32; 2]| ((p[0] - origin[0]) * -d[1] + (p[1] - origin[1]) * d[0]).abs();
    let point = entry_cell(map, beyond, lateral, half_length.max(0.45), here)?;
    tracing::debug!(
        ?origin,
        ?direction,
        half_length,
        well = well.len(),
        "stair entry into a well"
    );
    Some(StairEntry {
        point,
        axis_origin: origin,
        direction,
        run: 0.0,
    })
}

/// Edge cells of a sinking region this close to the one nearest the robot
/// make the stretch of edge the entry faces, metres.
const SINKING_EDGE_REACH: f32 = 1.0;

/// The way down into a sinking region no detected stair covers: the
/// stretch of its edge within [`SINKING_EDGE_REACH`] of the edge cell
/// nearest the robot is the level edge, the region's cells beyond it the
/// well ([`well_entry`]); the entry is navigable floor just before that
/// stretch, facing into the region. `None` when no explored navigable cell
/// lies before it.
pub fn sinking_entry(map: &FloorMap, region: &SinkingRegion, here: [f32; 2]) -> Option<StairEntry> {
    let g = *map.geometry();
    let nearest = region
        .edge
        .iter()
        .map(|&i| g.center_of_index(i))
        .min_by(|a, b| dist(*a, here).total_cmp(&dist(*b, here)))?;
    let stretch: Vec<[f32; 2]> = region
        .edge
        .iter()
        .map(|&i| g.center_of_index(i))
        .filter(|&p| dist(p, nearest) <= SINKING_EDGE_REACH)
        .collect();
    let n = stretch.len() as f32;
    let center = stretch
        .iter()
        .fold([0.0f32; 2], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    // into the region: toward its cells near the stretch, away from the floor
    let near: Vec<[f32; 2]> = region
        .cells
        .iter()
        .map(|&i| g.center_of_index(i))
        .filter(|&p| dist(p, center) <= SINKING_EDGE_REACH + 0.5)
        .collect();
    let m = near.len().max(1) as f32;
    let inner = near.iter().fold([0.0f32; 2], |a, p| [a[0] + p[0] / m, a[1] + p[1] / m]);
    let mut into = [inner[0] - center[0], inner[1] - center[1]];
    if into[0].hypot(into[1]) < 0.5 * g.cell {
        // a region no deeper than its edge: away from the floor beside the edge
        into = [0.0, 0.0];
        for &i in &region.edge {
            let p = g.center_of_index(i);
            if dist(p, nearest) > SINKING_EDGE_REACH {
                continue;
            }
            let (c, r) = g.col_row(i);
            for (dc, dr) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                let (nc, nr) = (c as i64 + dc, r as i64 + dr);
                if nc < 0 || nr < 0 || nc >= g.width as i64 || nr >= g.height as i64 {
                    continue;
                }
                let j = g.index(nc as usize, nr as usize);
                if map.is_explored(j) && map.is_navigable(j) {
                    into = [into[0] - dc as f32, into[1] - dr as f32];
                }
            }
        }
    }
    let norm = into[0].hypot(into[1]);
    if norm < 1e-6 {
        return None;
    }
    let into = [into[0] / norm, into[1] / norm];
    // the edge runs square to `into`; `into` is its left normal
    let edge = [into[1], -into[0]];
    let half_length = stretch
        .iter()
        .map(|p| ((p[0] - center[0]) * edge[0] + (p[1] - center[1]) * edge[1]).abs())
        .fold(0.0f32, f32::max)
        .max(0.3);
    tracing::debug!(
        cells = region.cells.len(),
        edge = stretch.len(),
        ?center,
        ?into,
        "sinking region edge"
    );
    well_entry(map, center, edge, 1.0, half_length, here)
}

/// Spread along `axis` over spread across it (standard deviations) of
/// points around `c`.
fn elongation(points: &[[f32; 2]], c: [f32; 2], axis: [f32; 2]) -> f32 {
    let (mut a, mut b) = (0.0f32, 0.0f32);
    for p in points {
        let (x, y) = (p[0] - c[0], p[1] - c[1]);
        let t = x * axis[0] + y * axis[1];
        let u = -x * axis[1] + y * axis[0];
        a += t * t;
        b += u * u;
    }
    (a / b.max(1e-6)).sqrt()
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
    fn agent_stairs_on_slope_drops_what_is_not_the_stairs_surface() {
        // a 1 m wide stair rising along -x at 0.7, treads 0.25 m deep
        let mut pts = Vec::new();
        for i in 0..16 {
            for j in 0..10 {
                let x = 5.0 - i as f32 * 0.25;
                pts.push([x, 5.0 + j as f32 * 0.1, i as f32 * 0.175]);
            }
        }
        let stair = pts.len();
        // the wall behind the mask's rim, and the flight above climbing the
        // other way (seen through the well)
        for k in 0..40 {
            pts.push([3.0 + k as f32 * 0.05, 3.0, 2.0 + (k % 5) as f32 * 0.1]);
            pts.push([1.5 + k as f32 * 0.1, 7.2, 2.85 + k as f32 * 0.07]);
        }
        let kept = on_slope(&pts);
        assert!(kept.len() >= stair * 9 / 10, "{} of {stair}", kept.len());
        assert!(
            kept.iter().all(|p| (4.9..=6.0).contains(&p[1])),
            "a point off the stair was kept"
        );
        let d = uphill(&kept).unwrap();
        assert!(d[0] < -0.99, "{d:?}");
        // a level strip has no slope: all of it stays
        let level: Vec<[f32; 3]> = (0..20).map(|k| [k as f32 * 0.1, 0.0, 2.9]).collect();
        assert_eq!(on_slope(&level).len(), level.len());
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
