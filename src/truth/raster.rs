//! Rasterising plan shapes onto the grid and the exact Euclidean distance
//! transform used to erode free space by the agent radius.
//!
//! A cell belongs to a shape when its centre lies inside it, so shapes that
//! share an edge (rooms meeting at a wall centre line) never both claim a cell
//! twice and never leave a gap.

use crate::grid::GridGeometry;

/// Call `span(row, c0, c1)` for every run of cells (inclusive columns) whose
/// centres lie inside the polygon (even-odd rule, any orientation).
pub fn fill_polygon(g: &GridGeometry, poly: &[[f32; 2]], mut span: impl FnMut(usize, usize, usize)) {
    if poly.len() < 3 {
        return;
    }
    let (mut ymin, mut ymax) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in poly {
        ymin = ymin.min(p[1]);
        ymax = ymax.max(p[1]);
    }
    if !(ymin.is_finite() && ymax.is_finite()) {
        return;
    }
    let r0 = (((ymin - g.origin[1]) / g.cell) - 0.5).ceil().max(0.0) as usize;
    let r1f = (((ymax - g.origin[1]) / g.cell) - 0.5).floor();
    if r1f < 0.0 {
        return;
    }
    let r1 = (r1f as usize).min(g.height.saturating_sub(1));
    let mut xs: Vec<f32> = Vec::with_capacity(8);
    for row in r0..=r1 {
        let y = g.origin[1] + (row as f32 + 0.5) * g.cell;
        xs.clear();
        for i in 0..poly.len() {
            let a = poly[i];
            let b = poly[(i + 1) % poly.len()];
            // half-open rule on y so a vertex on the scan line counts once
            if (a[1] <= y) != (b[1] <= y) {
                let t = (y - a[1]) / (b[1] - a[1]);
                xs.push(a[0] + t * (b[0] - a[0]));
            }
        }
        xs.sort_by(|p, q| p.total_cmp(q));
        for pair in xs.chunks_exact(2) {
            let lo = (((pair[0] - g.origin[0]) / g.cell) - 0.5).ceil().max(0.0);
            let hi = (((pair[1] - g.origin[0]) / g.cell) - 0.5).floor();
            if hi < lo || hi < 0.0 {
                continue;
            }
            let c0 = lo as usize;
            let c1 = (hi as usize).min(g.width.saturating_sub(1));
            if c0 <= c1 {
                span(row, c0, c1);
            }
        }
    }
}

/// Set `mask[i] = value` for every cell inside the polygon.
pub fn paint_polygon<T: Copy>(g: &GridGeometry, poly: &[[f32; 2]], mask: &mut [T], value: T) {
    fill_polygon(g, poly, |row, c0, c1| {
        let base = row * g.width;
        mask[base + c0..=base + c1].fill(value);
    });
}

/// The four corners of the rectangle around segment `a`-`b` with full
/// `thickness`, extended by `extend_a`/`extend_b` metres past each end.
pub fn segment_rect(a: [f32; 2], b: [f32; 2], thickness: f32, extend_a: f32, extend_b: f32) -> Option<[[f32; 2]; 4]> {
    let dx = b[0] - a[0];
    let dy = b[1] - a[1];
    let len = (dx * dx + dy * dy).sqrt();
    if len.is_nan() || len <= 1e-6 {
        return None;
    }
    let d = [dx / len, dy / len];
    let n = [-d[1] * thickness * 0.5, d[0] * thickness * 0.5];
    let a = [a[0] - d[0] * extend_a, a[1] - d[1] * extend_a];
    let b = [b[0] + d[0] * extend_b, b[1] + d[1] * extend_b];
    Some([
        [a[0] - n[0], a[1] - n[1]],
        [b[0] - n[0], b[1] - n[1]],
        [b[0] + n[0], b[1] + n[1]],
        [a[0] + n[0], a[1] + n[1]],
    ])
}

/// Squared Euclidean distance, in cells, from every cell to the nearest
/// `obstacle` cell (exact; Felzenszwalb-Huttenlocher lower envelopes, first
/// along columns then along rows). Cells farther than any obstacle get a
/// large finite value.
pub fn squared_distance_to(width: usize, height: usize, obstacle: &[bool]) -> Vec<f32> {
    const FAR: f32 = 1e10;
    let mut grid: Vec<f32> = obstacle.iter().map(|&o| if o { 0.0 } else { FAR }).collect();
    let n = width.max(height);
    let mut f = vec![0f32; n];
    let mut d = vec![0f32; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0f32; n + 1];
    // columns
    for c in 0..width {
        for r in 0..height {
            f[r] = grid[r * width + c];
        }
        envelope(&f[..height], &mut d[..height], &mut v, &mut z);
        for r in 0..height {
            grid[r * width + c] = d[r];
        }
    }
    // rows
    for r in 0..height {
        let row = &mut grid[r * width..(r + 1) * width];
        f[..width].copy_from_slice(row);
        envelope(&f[..width], &mut d[..width], &mut v, &mut z);
        row.copy_from_slice(&d[..width]);
    }
    grid
}

/// 1-D squared distance transform of sampled function `f` into `d`
/// (`v`, `z`: scratch of length `n` and `n + 1`).
fn envelope(f: &[f32], d: &mut [f32], v: &mut [usize], z: &mut [f32]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    // intersection of the parabolas rooted at p and q; written so that two
    // equal far values cancel exactly
    let meet = |p: usize, q: usize| {
        let (pf, qf) = (p as f32, q as f32);
        ((f[q] - f[p]) + (qf * qf - pf * pf)) / (2.0 * (qf - pf))
    };
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f32::NEG_INFINITY;
    z[1] = f32::INFINITY;
    for q in 1..n {
        let mut s = meet(v[k], q);
        while s <= z[k] {
            k -= 1;
            s = meet(v[k], q);
        }
        k += 1;
        v[k] = q;
        z[k] = s;
        z[k + 1] = f32::INFINITY;
    }
    k = 0;
    for (q, out) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f32 {
            k += 1;
        }
        let p = v[k];
        let dq = q as f32 - p as f32;
        *out = dq * dq + f[p];
    }
}

/// Counts of set cells over any axis-aligned box of a mask in O(1): a
/// summed-area table with a zero row and column in front.
pub struct SummedArea {
    width: usize,
    sums: Vec<u32>,
}

impl SummedArea {
    pub fn new(width: usize, height: usize, mask: impl Fn(usize) -> bool) -> SummedArea {
        let w1 = width + 1;
        let mut sums = vec![0u32; w1 * (height + 1)];
        for r in 0..height {
            let mut run = 0u32;
            for c in 0..width {
                run += u32::from(mask(r * width + c));
                sums[(r + 1) * w1 + c + 1] = sums[r * w1 + c + 1] + run;
            }
        }
        SummedArea { width, sums }
    }

    /// Set cells in columns `c0..=c1`, rows `r0..=r1`.
    pub fn count(&self, c0: usize, r0: usize, c1: usize, r1: usize) -> u32 {
        let w1 = self.width + 1;
        let at = |c: usize, r: usize| self.sums[r * w1 + c];
        at(c1 + 1, r1 + 1) + at(c0, r0) - at(c0, r1 + 1) - at(c1 + 1, r0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_fills_the_cells_whose_centres_it_holds() {
        let g = GridGeometry {
            origin: [0.0, 0.0],
            cell: 1.0,
            width: 10,
            height: 10,
        };
        let mut m = vec![false; 100];
        paint_polygon(&g, &[[2.0, 2.0], [5.0, 2.0], [5.0, 4.0], [2.0, 4.0]], &mut m, true);
        assert_eq!(m.iter().filter(|&&b| b).count(), 6);
        assert!(m[2 * 10 + 2] && m[3 * 10 + 4] && !m[4 * 10 + 2]);
    }

    #[test]
    fn summed_area_counts_boxes() {
        let (w, h) = (13, 9);
        let mask: Vec<bool> = (0..w * h).map(|i| (i * 37 + 5) % 7 == 0).collect();
        let sat = SummedArea::new(w, h, |i| mask[i]);
        for (c0, r0, c1, r1) in [(0, 0, 12, 8), (3, 2, 3, 2), (1, 4, 10, 7), (5, 0, 12, 3)] {
            let want = (r0..=r1)
                .flat_map(|r| (c0..=c1).map(move |c| r * w + c))
                .filter(|&i| mask[i])
                .count();
            assert_eq!(sat.count(c0, r0, c1, r1) as usize, want);
        }
    }

    #[test]
    fn distance_transform_is_exact_against_brute_force() {
        let (w, h) = (23, 17);
        let mut obs = vec![false; w * h];
        for (i, o) in obs.iter_mut().enumerate() {
            *o = (i * 7919 + 13) % 31 == 0;
        }
        let d = squared_distance_to(w, h, &obs);
        for r in 0..h {
            for c in 0..w {
                let mut best = f32::INFINITY;
                for rr in 0..h {
                    for cc in 0..w {
                        if obs[rr * w + cc] {
                            let dx = c as f32 - cc as f32;
                            let dy = r as f32 - rr as f32;
                            best = best.min(dx * dx + dy * dy);
                        }
                    }
                }
                assert_eq!(d[r * w + c], best, "cell {c},{r}");
            }
        }
    }
}
