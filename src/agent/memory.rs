//! Memory complement (docs/agent.md): every step's image with its capture pose, and
//! the greedy maximum-coverage pick of the few views that best show a region
//! (a PoI's surroundings, a whole floor).
//!
//! A view's bird's-eye frustum is not stored: it is recast at query time
//! against the obstacle map as it is then, because the map keeps improving
//! and a frustum drawn through a wall that was not yet mapped would claim to
//! see what is behind it.

use std::sync::Arc;

use image::RgbImage;

use super::observation::{CameraPose, Colour, ColourSource, Intrinsics, Observation};
use crate::grid::GridGeometry;

/// Views (and objects) within this many metres of height of the asked floor
/// level count as on it: well under a storey (about 2.5 m), well over the
/// jitter of a floor estimate.
pub const LEVEL_TOLERANCE: f32 = 1.0;

/// Rays cast across the field of view, at most; the count used makes the gap
/// between neighbouring rays at full range about one cell.
pub const MAX_RAYS: usize = 400;

/// One recorded step: what the camera saw and from where.
#[derive(Debug, Clone)]
pub struct View {
    pub step: u32,
    pub pose: CameraPose,
    /// Intrinsics of the view's colour image (what markers are drawn on).
    pub intrinsics: Intrinsics,
    /// The agent's floor level estimate when the view was captured.
    pub level_z: f32,
    pub pixels: ViewPixels,
    pub width: u32,
    pub height: u32,
}

/// A view's colour image as kept: the pixels, or the source that draws them.
#[derive(Debug, Clone)]
pub enum ViewPixels {
    /// `width * height * 3` bytes, row-major, top row first; shared, so
    /// handing a view to a decision copies nothing.
    Stored(Arc<[u8]>),
    /// Drawn from the view's pose when the image is asked for.
    OnRequest(Arc<dyn ColourSource>),
}

impl View {
    /// Plan position of the camera.
    pub fn plan_position(&self) -> [f32; 2] {
        [self.pose.position[0], self.pose.position[1]]
    }

    /// The image as an owned picture, ready to draw markers on.
    pub fn image(&self) -> RgbImage {
        let raw = match &self.pixels {
            ViewPixels::Stored(rgb) => rgb.to_vec(),
            ViewPixels::OnRequest(source) => source.render(&self.pose),
        };
        RgbImage::from_raw(self.width, self.height, raw)
            .expect("a view's buffer is width * height * 3 bytes (checked when recorded)")
    }

    /// Farthest plan distance any ray of the frustum reaches: the depth limit
    /// at the edge of the field of view.
    pub fn reach(&self) -> f32 {
        self.intrinsics.depth_max / (self.intrinsics.hfov() * 0.5).cos().max(0.05)
    }

    /// Cells of the view's bird's-eye frustum against the obstacle map as it
    /// is now, sorted, without repeats. See [`cast_frustum`].
    pub fn frustum(&self, geometry: &GridGeometry, is_obstacle: &dyn Fn(usize) -> bool) -> Vec<usize> {
        let mut cells = Vec::new();
        cast_frustum(
            geometry,
            is_obstacle,
            self.plan_position(),
            self.pose.yaw,
            self.intrinsics.hfov(),
            self.intrinsics.depth_max,
            &mut |i| cells.push(i),
        );
        cells.sort_unstable();
        cells.dedup();
        cells
    }
}

/// Every view of an episode, in step order.
#[derive(Debug, Clone, Default)]
pub struct Memory {
    views: Vec<View>,
}

impl Memory {
    pub fn new() -> Memory {
        Memory::default()
    }

    /// Keep this step's image and pose; returns the view's index. Costs one
    /// copy of the RGB buffer (0.92 MB at 640 x 480) when the observation
    /// holds pixels, nothing when they are drawn on request.
    ///
    /// # Panics
    /// If the RGB buffer is not `width * height * 3` bytes of the colour
    /// intrinsics (a broken observation, which every later image use would
    /// trip on).
    pub fn record(&mut self, obs: &Observation, step: u32, level_z: f32) -> usize {
        let intrinsics = obs.rgb.intrinsics();
        let (w, h) = (intrinsics.width, intrinsics.height);
        let pixels = match obs.rgb {
            Colour::Pixels { rgb, .. } => {
                assert_eq!(
                    rgb.len(),
                    (w * h * 3) as usize,
                    "observation rgb is not width * height * 3 bytes"
                );
                ViewPixels::Stored(Arc::from(rgb))
            }
            Colour::OnRequest(source) => ViewPixels::OnRequest(source.clone()),
        };
        self.views.push(View {
            step,
            pose: obs.pose,
            intrinsics,
            level_z,
            pixels,
            width: w,
            height: h,
        });
        self.views.len() - 1
    }

    pub fn views(&self) -> &[View] {
        &self.views
    }

    pub fn get(&self, index: usize) -> Option<&View> {
        self.views.get(index)
    }

    pub fn len(&self) -> usize {
        self.views.len()
    }

    pub fn is_empty(&self) -> bool {
        self.views.is_empty()
    }

    /// Indices of views on floor `level_z` that could see some cell of the
    /// plan box `[min, max]` (camera within its reach of the box), newest first.
    pub fn views_near(&self, level_z: f32, min: [f32; 2], max: [f32; 2]) -> Vec<usize> {
        (0..self.views.len())
            .rev()
            .filter(|&i| {
                let v = &self.views[i];
                let p = v.plan_position();
                let dx = (min[0] - p[0]).max(p[0] - max[0]).max(0.0);
                let dy = (min[1] - p[1]).max(p[1] - max[1]).max(0.0);
                (v.level_z - level_z).abs() <= LEVEL_TOLERANCE && (dx * dx + dy * dy).sqrt() <= v.reach()
            })
            .collect()
    }

    /// Up to `k` view indices whose frustums together cover the most of
    /// `targets` (grid cell indices), by the greedy maximum-coverage rule
    /// ([`greedy_max_coverage`]), in pick order. Only views on floor
    /// `level_z` whose camera is within reach of the targets' bounding box
    /// are cast. On a tie the newer view wins (its image is closer to the
    /// map as it is now). Stops early when no view adds coverage, so the
    /// result is empty when nothing sees any target.
    pub fn cover(
        &self,
        geometry: &GridGeometry,
        is_obstacle: &dyn Fn(usize) -> bool,
        targets: &[usize],
        k: usize,
        level_z: f32,
    ) -> Vec<usize> {
        if k == 0 {
            return Vec::new();
        }
        let (views, sets) = self.coverage(geometry, is_obstacle, targets, level_z);
        greedy_max_coverage(&sets, k).into_iter().map(|ci| views[ci]).collect()
    }

    /// What each view that might see `targets` covers of them: the views
    /// (those [`Memory::cover`] chooses from, newest first) and, for each,
    /// the targets its frustum reaches as target numbers, `targets[i]`'s
    /// number being how many distinct cells come before its first
    /// appearance (so `targets[0]` is 0). For a caller that must know which
    /// views see one particular cell before it picks among them.
    pub fn coverage(
        &self,
        geometry: &GridGeometry,
        is_obstacle: &dyn Fn(usize) -> bool,
        targets: &[usize],
        level_z: f32,
    ) -> (Vec<usize>, Vec<Vec<u32>>) {
        if targets.is_empty() {
            return (Vec::new(), Vec::new());
        }
        let lookup = TargetLookup::new(geometry, targets);
        let (min, max) = lookup.plan_box(geometry);
        let candidates = self.views_near(level_z, min, max);
        let mut stamp = vec![u32::MAX; lookup.count];
        let sets: Vec<Vec<u32>> = candidates
            .iter()
            .enumerate()
            .map(|(ci, &vi)| {
                let v = &self.views[vi];
                let mut set = Vec::new();
                cast_frustum_in(
                    geometry,
                    is_obstacle,
                    v.plan_position(),
                    v.pose.yaw,
                    v.intrinsics.hfov(),
                    v.intrinsics.depth_max,
                    Some((min, max)),
                    &mut |cell| {
                        if let Some(t) = lookup.get(geometry, cell)
                            && stamp[t as usize] != ci as u32
                        {
                            stamp[t as usize] = ci as u32;
                            set.push(t);
                        }
                    },
                );
                set
            })
            .collect();
        (candidates, sets)
    }
}

/// Maps grid cells to dense target numbers through an array over the
/// targets' cell bounding box (cheap to build, no hashing per ray step).
struct TargetLookup {
    c0: usize,
    r0: usize,
    cols: usize,
    rows: usize,
    slots: Vec<u32>,
    count: usize,
}

impl TargetLookup {
    fn new(geometry: &GridGeometry, targets: &[usize]) -> TargetLookup {
        let (mut c0, mut r0, mut c1, mut r1) = (usize::MAX, usize::MAX, 0, 0);
        for &t in targets {
            let (c, r) = geometry.col_row(t);
            c0 = c0.min(c);
            r0 = r0.min(r);
            c1 = c1.max(c);
            r1 = r1.max(r);
        }
        let (cols, rows) = (c1 - c0 + 1, r1 - r0 + 1);
        let mut slots = vec![u32::MAX; cols * rows];
        let mut count = 0;
        for &t in targets {
            let (c, r) = geometry.col_row(t);
            let s = &mut slots[(r - r0) * cols + (c - c0)];
            if *s == u32::MAX {
                *s = count as u32;
                count += 1;
            }
        }
        TargetLookup {
            c0,
            r0,
            cols,
            rows,
            slots,
            count,
        }
    }

    fn get(&self, geometry: &GridGeometry, cell: usize) -> Option<u32> {
        let (c, r) = geometry.col_row(cell);
        let (dc, dr) = (c.wrapping_sub(self.c0), r.wrapping_sub(self.r0));
        if dc >= self.cols || dr >= self.rows {
            return None;
        }
        let s = self.slots[dr * self.cols + dc];
        (s != u32::MAX).then_some(s)
    }

    /// World plan box spanned by the target cells.
    fn plan_box(&self, geometry: &GridGeometry) -> ([f32; 2], [f32; 2]) {
        let lo = geometry.center(self.c0, self.r0);
        let hi = geometry.center(self.c0 + self.cols - 1, self.r0 + self.rows - 1);
        let h = geometry.cell * 0.5;
        ([lo[0] - h, lo[1] - h], [hi[0] + h, hi[1] + h])
    }
}

/// Visit the cells of a bird's-eye frustum: rays from `position` spread
/// evenly across the horizontal field of view `hfov` around `yaw`, each
/// walked cell by cell (an exact grid traversal, so no cell on its path is
/// skipped) out to the planar depth limit `depth_max` (`depth_max / cos` of
/// its angle off the axis) and stopped at the first obstacle cell, which is
/// visited (its face is seen). The camera's own cell never blocks. Cells are
/// visited once per ray that crosses them, so near cells repeat. Camera
/// pitch is ignored: the frustum is what the camera sweeps in plan. Nothing
/// is visited when `position` is off the grid.
pub fn cast_frustum(
    geometry: &GridGeometry,
    is_obstacle: &dyn Fn(usize) -> bool,
    position: [f32; 2],
    yaw: f32,
    hfov: f32,
    depth_max: f32,
    visit: &mut dyn FnMut(usize),
) {
    cast_frustum_in(geometry, is_obstacle, position, yaw, hfov, depth_max, None, visit);
}

/// [`cast_frustum`], optionally only as far as matters for the plan box
/// `clip`: a ray that misses the box is not walked, and one that crosses it
/// stops where it leaves it. The cells visited inside the box are the same.
#[allow(clippy::too_many_arguments)]
fn cast_frustum_in(
    geometry: &GridGeometry,
    is_obstacle: &dyn Fn(usize) -> bool,
    position: [f32; 2],
    yaw: f32,
    hfov: f32,
    depth_max: f32,
    clip: Option<([f32; 2], [f32; 2])>,
    visit: &mut dyn FnMut(usize),
) {
    if geometry.cell_of(position).is_none() || depth_max.is_nan() || depth_max <= 0.0 {
        return;
    }
    let half = (hfov * 0.5).clamp(0.0, 1.5);
    let reach = depth_max / half.cos();
    let rays = ((2.0 * half * reach / geometry.cell).ceil() as usize + 1).clamp(2, MAX_RAYS);
    for i in 0..rays {
        let off = -half + 2.0 * half * i as f32 / (rays - 1) as f32;
        let mut range = depth_max / off.cos();
        let (s, c) = (yaw + off).sin_cos();
        if let Some((min, max)) = clip {
            match slab([position, [c, s]], min, max) {
                Some((t0, t1)) if t0 <= range => range = range.min(t1),
                _ => continue,
            }
        }
        cast_ray(geometry, is_obstacle, position, [c, s], range, visit);
    }
}

/// Where the ray `start + t * dir` (t >= 0) is inside the box `[min, max]`:
/// `(t_enter, t_exit)`, or `None` if it misses.
fn slab([start, dir]: [[f32; 2]; 2], min: [f32; 2], max: [f32; 2]) -> Option<(f32, f32)> {
    let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
    for k in 0..2 {
        if dir[k].abs() < 1e-9 {
            if start[k] < min[k] || start[k] > max[k] {
                return None;
            }
            continue;
        }
        let a = (min[k] - start[k]) / dir[k];
        let b = (max[k] - start[k]) / dir[k];
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t0 <= t1).then_some((t0, t1))
}

/// Walk one ray through the grid (Amanatides and Woo's traversal), so no cell on its path is skipped: `step`
/// gets each cell index and the ray parameter (metres) where the ray enters it, the start cell first (at 0),
/// and returns false to stop. Stops by itself past `range` or off the grid.
fn walk(geometry: &GridGeometry, start: [f32; 2], dir: [f32; 2], range: f32, step: &mut dyn FnMut(usize, f32) -> bool) {
    let Some((c, r)) = geometry.cell_of(start) else {
        return;
    };
    let (mut col, mut row) = (c as i64, r as i64);
    let cell = geometry.cell;
    let inc = [dir[0].signum() as i64, dir[1].signum() as i64];
    let local = [
        (start[0] - geometry.origin[0]) / cell,
        (start[1] - geometry.origin[1]) / cell,
    ];
    let axis = |k: usize, pos: i64| -> (f32, f32) {
        if dir[k].abs() < 1e-9 {
            return (f32::INFINITY, f32::INFINITY);
        }
        let next = if dir[k] > 0.0 { pos as f32 + 1.0 } else { pos as f32 };
        ((next - local[k]) * cell / dir[k], cell / dir[k].abs())
    };
    let (mut t_max_x, dt_x) = axis(0, col);
    let (mut t_max_y, dt_y) = axis(1, row);
    if !step(geometry.index(c, r), 0.0) {
        return;
    }
    loop {
        let t = if t_max_x < t_max_y {
            col += inc[0];
            let t = t_max_x;
            t_max_x += dt_x;
            t
        } else {
            row += inc[1];
            let t = t_max_y;
            t_max_y += dt_y;
            t
        };
        if t > range || col < 0 || row < 0 || col >= geometry.width as i64 || row >= geometry.height as i64 {
            return;
        }
        if !step(geometry.index(col as usize, row as usize), t) {
            return;
        }
    }
}

/// One frustum ray: visit cells until the first obstacle (visited too); the start cell never blocks.
fn cast_ray(
    geometry: &GridGeometry,
    is_obstacle: &dyn Fn(usize) -> bool,
    start: [f32; 2],
    dir: [f32; 2],
    range: f32,
    visit: &mut dyn FnMut(usize),
) {
    walk(geometry, start, dir, range, &mut |i, t| {
        visit(i);
        t == 0.0 || !is_obstacle(i)
    });
}

/// Can a camera at `from` see the floor point `to` in plan? True when no
/// obstacle cell lies on the segment between them, ignoring the camera's own
/// cell and the last `clearance` metres before `to` (a PoI next to a wall, a
/// stair edge mapped as obstacle, or an object's own cells must not hide
/// the point they mark). False when `from` is off the grid.
pub fn line_of_sight(
    geometry: &GridGeometry,
    is_obstacle: &dyn Fn(usize) -> bool,
    from: [f32; 2],
    to: [f32; 2],
    clearance: f32,
) -> bool {
    if geometry.cell_of(from).is_none() {
        return false;
    }
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let len = (dx * dx + dy * dy).sqrt();
    let range = len - clearance;
    if range <= 0.0 {
        return true;
    }
    let mut clear = true;
    walk(geometry, from, [dx / len, dy / len], range, &mut |i, t| {
        if t > 0.0 && is_obstacle(i) {
            clear = false;
        }
        clear
    });
    clear
}

/// Greedy maximum coverage: up to `k` indices into `sets`, each pick the set
/// adding the most elements not yet covered (the lowest index on a tie),
/// stopping when no set adds anything. This is the classic
/// (1 - 1/e)-approximation; it is exact for `k = 1`. Elements are dense
/// small numbers (a bitmap of `max + 1` entries is used); repeats inside a
/// set count once.
pub fn greedy_max_coverage(sets: &[Vec<u32>], k: usize) -> Vec<usize> {
    let universe = sets.iter().flatten().max().map_or(0, |&m| m as usize + 1);
    let mut covered = vec![false; universe];
    let mut stamp = vec![usize::MAX; universe];
    let mut chosen = vec![false; sets.len()];
    let mut picks = Vec::new();
    let mut eval = 0usize;
    while picks.len() < k {
        let mut best: Option<(usize, usize)> = None;
        for (i, set) in sets.iter().enumerate() {
            if chosen[i] {
                continue;
            }
            let mut gain = 0;
            for &e in set {
                let e = e as usize;
                if !covered[e] && stamp[e] != eval {
                    stamp[e] = eval;
                    gain += 1;
                }
            }
            eval += 1;
            if gain > 0 && best.is_none_or(|(_, g)| gain > g) {
                best = Some((i, gain));
            }
        }
        let Some((i, _)) = best else {
            break;
        };
        chosen[i] = true;
        picks.push(i);
        for &e in &sets[i] {
            covered[e as usize] = true;
        }
    }
    picks
}

/// Grid cells whose centres lie within `radius` metres of `center`: a PoI's
/// surroundings, to ask [`Memory::cover`] for.
pub fn disk_cells(geometry: &GridGeometry, center: [f32; 2], radius: f32) -> Vec<usize> {
    let Some((c0, r0, c1, r1)) = geometry.cell_box(
        [center[0] - radius, center[1] - radius],
        [center[0] + radius, center[1] + radius],
    ) else {
        return Vec::new();
    };
    let mut cells = Vec::new();
    for r in r0..=r1 {
        for c in c0..=c1 {
            let p = geometry.center(c, r);
            if (p[0] - center[0]).powi(2) + (p[1] - center[1]).powi(2) <= radius * radius {
                cells.push(geometry.index(c, r));
            }
        }
    }
    cells
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn covered(sets: &[Vec<u32>], picks: &[usize]) -> usize {
        let mut all: Vec<u32> = picks.iter().flat_map(|&i| sets[i].iter().copied()).collect();
        all.sort_unstable();
        all.dedup();
        all.len()
    }

    /// Best coverage of any `k` sets, by trying every subset.
    fn brute_force(sets: &[Vec<u32>], k: usize) -> usize {
        let n = sets.len();
        (0u32..1 << n)
            .filter(|m| m.count_ones() as usize <= k)
            .map(|m| {
                let picks: Vec<usize> = (0..n).filter(|i| m & (1 << i) != 0).collect();
                covered(sets, &picks)
            })
            .max()
            .unwrap_or(0)
    }

    #[test]
    fn agent_memory_greedy_is_within_one_minus_one_over_e_of_optimum() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let bound = 1.0 - (-1.0f64).exp();
        for case in 0..600 {
            let n = rng.random_range(1..=9);
            let universe = rng.random_range(1..=14u32);
            let sets: Vec<Vec<u32>> = (0..n)
                .map(|_| {
                    let len = rng.random_range(0..=universe as usize + 2);
                    (0..len).map(|_| rng.random_range(0..universe)).collect()
                })
                .collect();
            let k = rng.random_range(1..=4);
            let picks = greedy_max_coverage(&sets, k);
            assert!(picks.len() <= k);
            let mut uniq = picks.clone();
            uniq.sort_unstable();
            uniq.dedup();
            assert_eq!(uniq.len(), picks.len(), "case {case}: a set picked twice");
            let got = covered(&sets, &picks);
            let best = brute_force(&sets, k);
            assert!(got as f64 >= bound * best as f64, "case {case}: {got} < (1-1/e) {best}");
            if k == 1 {
                assert_eq!(got, best, "case {case}: k = 1 is exact");
            }
            // Every pick adds something; stopping early means nothing more can be added.
            if picks.len() < k {
                assert_eq!(got, covered(&sets, &(0..n).collect::<Vec<_>>()), "case {case}");
            }
        }
    }

    #[test]
    fn agent_memory_greedy_stops_without_gain() {
        let sets = vec![vec![0, 1, 2], vec![1, 2], vec![], vec![0]];
        assert_eq!(greedy_max_coverage(&sets, 4), vec![0]);
        assert_eq!(greedy_max_coverage(&[vec![], vec![]], 3), Vec::<usize>::new());
        assert_eq!(greedy_max_coverage(&sets, 0), Vec::<usize>::new());
    }

    fn grid() -> GridGeometry {
        GridGeometry::covering([0.0, 0.0], [10.0, 10.0], 0.05, 0.0)
    }

    fn view(x: f32, y: f32, yaw: f32, step: u32) -> View {
        View {
            step,
            pose: CameraPose {
                position: [x, y, 0.88],
                yaw,
                pitch: 0.0,
            },
            intrinsics: Intrinsics::from_hfov(4, 3, 79.0, 0.5, 5.0),
            level_z: 0.0,
            pixels: ViewPixels::Stored(Arc::from(vec![0u8; 36])),
            width: 4,
            height: 3,
        }
    }

    #[test]
    fn agent_memory_frustum_is_a_cone_clipped_by_walls() {
        let g = grid();
        // A wall at x in [3.0, 3.05) with no gap.
        let wall = |i: usize| (3.0..3.05).contains(&g.center_of_index(i)[0]);
        let v = view(1.0, 5.0, 0.0, 0);
        let open = v.frustum(&g, &|_| false);
        let clipped = v.frustum(&g, &wall);
        let at = |p: [f32; 2]| g.index_of(p).unwrap();
        assert!(
            open.binary_search(&at([5.5, 5.0])).is_ok(),
            "5.5 m ahead, on the axis (planar 4.5 m)"
        );
        assert!(open.binary_search(&at([6.5, 5.0])).is_err(), "beyond 5 m");
        assert!(open.binary_search(&at([0.5, 5.0])).is_err(), "behind the camera");
        assert!(
            open.binary_search(&at([2.0, 7.0])).is_err(),
            "outside the 79 degree cone"
        );
        assert!(
            open.binary_search(&at([4.0, 7.0])).is_ok(),
            "inside the cone (34 degrees off)"
        );
        assert!(clipped.binary_search(&at([2.9, 5.0])).is_ok());
        assert!(
            clipped.binary_search(&at([3.02, 5.0])).is_ok(),
            "the wall's face is seen"
        );
        assert!(clipped.binary_search(&at([3.5, 5.0])).is_err(), "behind the wall");
        // No gaps at range: every cell of a 4.5 m arc segment near the axis is hit.
        for dy in -10..=10 {
            let p = [
                1.0 + (4.5f32.powi(2) - (dy as f32 * 0.05).powi(2)).sqrt(),
                5.0 + dy as f32 * 0.05,
            ];
            assert!(open.binary_search(&at(p)).is_ok(), "gap at {p:?}");
        }
    }

    #[test]
    fn agent_memory_cover_picks_views_that_see_the_targets() {
        let g = grid();
        let mut memory = Memory::new();
        // 0: looks east at the target; 1: looks away; 2: looks at it through a wall;
        // 3: on another floor; 4: looks north at it.
        memory.views.push(view(1.0, 5.0, 0.0, 0));
        memory.views.push(view(1.0, 5.0, std::f32::consts::PI, 1));
        memory.views.push(view(8.0, 5.0, std::f32::consts::PI, 2));
        let mut upstairs = view(1.0, 5.0, 0.0, 3);
        upstairs.level_z = 2.8;
        memory.views.push(upstairs);
        memory.views.push(view(4.0, 2.0, std::f32::consts::FRAC_PI_2, 4));
        let wall = |i: usize| {
            let p = g.center_of_index(i);
            (5.5..5.55).contains(&p[0])
        };
        let targets = disk_cells(&g, [4.0, 5.0], 0.5);
        assert!(!targets.is_empty());
        let picks = memory.cover(&g, &wall, &targets, 4, 0.0);
        assert!(!picks.is_empty() && !picks.contains(&1) && !picks.contains(&2) && !picks.contains(&3));
        assert!(picks.iter().all(|&p| p == 0 || p == 4), "{picks:?}");
        assert_eq!(memory.cover(&g, &wall, &targets, 0, 0.0), Vec::<usize>::new());
        assert_eq!(memory.cover(&g, &wall, &[], 3, 0.0), Vec::<usize>::new());
        assert_eq!(memory.cover(&g, &wall, &targets, 3, 5.6), Vec::<usize>::new());
    }

    #[test]
    fn agent_memory_cover_matches_full_frustums() {
        // The clipped casting inside cover() must see exactly what whole frustums see.
        let g = grid();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let obstacles: Vec<bool> = (0..g.len()).map(|_| rng.random_bool(0.02)).collect();
        let is_obstacle = |i: usize| obstacles[i];
        let mut memory = Memory::new();
        for s in 0..60 {
            let v = view(
                rng.random_range(0.5..9.5),
                rng.random_range(0.5..9.5),
                rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
                s,
            );
            memory.views.push(v);
        }
        for case in 0..20 {
            let c = [rng.random_range(1.0..9.0), rng.random_range(1.0..9.0)];
            let targets = disk_cells(&g, c, rng.random_range(0.2..2.0));
            let k = rng.random_range(1..=5);
            // Slow way: every view's full frustum, newest first like cover().
            let order: Vec<usize> = (0..memory.len()).rev().collect();
            let sets: Vec<Vec<u32>> = order
                .iter()
                .map(|&vi| {
                    let f = memory.views()[vi].frustum(&g, &is_obstacle);
                    targets
                        .iter()
                        .enumerate()
                        .filter(|(_, t)| f.binary_search(t).is_ok())
                        .map(|(i, _)| i as u32)
                        .collect()
                })
                .collect();
            let slow: Vec<usize> = greedy_max_coverage(&sets, k).into_iter().map(|i| order[i]).collect();
            assert_eq!(memory.cover(&g, &is_obstacle, &targets, k, 0.0), slow, "case {case}");
        }
    }

    #[test]
    fn agent_memory_line_of_sight_stops_at_walls_but_not_at_the_goal() {
        let g = grid();
        let wall = |i: usize| (5.0..5.05).contains(&g.center_of_index(i)[0]);
        assert!(line_of_sight(&g, &wall, [1.0, 1.0], [4.0, 3.0], 0.15));
        assert!(!line_of_sight(&g, &wall, [1.0, 1.0], [7.0, 3.0], 0.15));
        assert!(
            line_of_sight(&g, &wall, [1.0, 1.0], [5.1, 1.0], 0.15),
            "a point just past the wall face"
        );
        assert!(!line_of_sight(&g, &wall, [1.0, 1.0], [5.3, 1.0], 0.15));
        assert!(
            line_of_sight(&g, &wall, [5.02, 1.0], [9.0, 1.0], 0.0),
            "the start cell never blocks"
        );
        assert!(!line_of_sight(&g, &wall, [-1.0, 1.0], [4.0, 1.0], 0.0), "off the grid");
    }

    #[test]
    fn agent_memory_disk_cells_are_within_radius() {
        let g = grid();
        let cells = disk_cells(&g, [2.0, 2.0], 0.3);
        // pi r^2 / cell^2 = 113 cells, give or take the boundary.
        assert!((100..=125).contains(&cells.len()), "{}", cells.len());
        assert!(cells.iter().all(|&i| {
            let p = g.center_of_index(i);
            (p[0] - 2.0).hypot(p[1] - 2.0) <= 0.3
        }));
        assert!(disk_cells(&g, [-5.0, -5.0], 1.0).is_empty());
    }

    #[test]
    fn agent_memory_record_copies_the_image() {
        let k = Intrinsics::from_hfov(4, 2, 79.0, 0.5, 5.0);
        let rgb: Vec<u8> = (0..24).collect();
        let obs = Observation {
            rgb: Colour::Pixels {
                rgb: &rgb,
                intrinsics: k,
            },
            depth: &[0.0; 8],
            pose: CameraPose {
                position: [1.0, 2.0, 0.88],
                yaw: 0.3,
                pitch: 0.0,
            },
            intrinsics: k,
            detections: &[],
        };
        let mut m = Memory::new();
        assert_eq!(m.record(&obs, 7, 0.0), 0);
        let v = m.get(0).unwrap();
        assert_eq!((v.step, v.width, v.height, v.plan_position()), (7, 4, 2, [1.0, 2.0]));
        assert_eq!(v.image().get_pixel(1, 1).0, [15, 16, 17]);
    }

    /// Timing of `cover` at episode scale: 500 views around a 10 x 10 m
    /// house with random clutter, covering a 1.5 m disk and then a whole
    /// floor. Run with `cargo test --release --lib agent_memory_cover_timing -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn agent_memory_cover_timing() {
        let g = grid();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let obstacles: Vec<bool> = (0..g.len()).map(|_| rng.random_bool(0.01)).collect();
        let is_obstacle = |i: usize| obstacles[i];
        let mut memory = Memory::new();
        for s in 0..500 {
            let v = view(
                rng.random_range(1.0..9.0),
                rng.random_range(1.0..9.0),
                rng.random_range(-std::f32::consts::PI..std::f32::consts::PI),
                s,
            );
            memory.views.push(v);
        }
        let poi = disk_cells(&g, [5.0, 5.0], 1.5);
        let floor: Vec<usize> = (0..g.len()).filter(|&i| !obstacles[i]).collect();
        for (name, targets, k) in [("poi disk r=1.5 m", &poi, 4), ("whole floor", &floor, 6)] {
            let t = std::time::Instant::now();
            let picks = memory.cover(&g, &is_obstacle, targets, k, 0.0);
            let dt = t.elapsed();
            println!(
                "cover {name}: {} targets, 500 views, k={k}: {:.1} ms, picked {picks:?}",
                targets.len(),
                dt.as_secs_f64() * 1e3
            );
            assert_eq!(picks.len(), k);
        }
    }
}
