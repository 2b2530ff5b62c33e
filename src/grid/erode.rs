//! Eroding free space by a body radius, on any occupancy mask.
//!
//! The exact Euclidean distance transform gives every cell its distance to
//! the nearest blocked cell; a cell stays free when a disc of the body's
//! radius centred on it touches no blocked cell. Ground truth erodes its
//! rasterised floors with it, and an agent can erode its own occupancy map
//! the same way, so both agree on what "the body fits" means.

use super::GridGeometry;

/// Squared Euclidean distance, in cells, from every cell to the nearest
/// `obstacle` cell (exact; Felzenszwalb-Huttenlocher lower envelopes, first
/// along columns then along rows). Cells farther than any obstacle (or all
/// cells of a mask without obstacles) get a large finite value (1e10).
pub fn squared_distance_to(width: usize, height: usize, obstacle: &[bool]) -> Vec<f32> {
    const FAR: f32 = 1e10;
    assert_eq!(obstacle.len(), width * height, "mask size is not width x height");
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

/// Free cells where a body of `radius` metres fits: `free` cells whose
/// centre is at least `radius + cell / 2` from the centre of every blocked
/// (not free) cell, i.e. a disc of `radius` around the centre stays clear of
/// every blocked cell's nearest half. Cells outside the grid do not count as
/// blocked; a caller that wants walls there marks the border itself.
pub fn erode(free: &[bool], geometry: &GridGeometry, radius: f32) -> Vec<bool> {
    assert_eq!(free.len(), geometry.len(), "mask size does not match the grid");
    let obstacle: Vec<bool> = free.iter().map(|&f| !f).collect();
    let d2 = squared_distance_to(geometry.width, geometry.height, &obstacle);
    let clear = radius / geometry.cell + 0.5;
    let clear2 = clear * clear;
    free.iter().zip(&d2).map(|(&f, &d)| f && d >= clear2 - 1e-3).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_distance_transform_is_exact_against_brute_force() {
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

    #[test]
    fn grid_erode_keeps_cells_a_body_radius_from_blocked_ones() {
        let g = GridGeometry {
            origin: [0.0, 0.0],
            cell: 0.05,
            width: 40,
            height: 30,
        };
        let mut free = vec![true; g.len()];
        // one blocked column at col 20
        for r in 0..g.height {
            free[g.index(20, r)] = false;
        }
        let out = erode(&free, &g, 0.18);
        // clearance 0.18 m + half a cell = 4.1 cells: cols 16 and 24 are
        // 4 cells off (blocked), cols 15 and 25 are 5 off (free)
        for r in 0..g.height {
            for c in 0..g.width {
                let want = (c as i32 - 20).abs() >= 5;
                assert_eq!(out[g.index(c, r)], want, "cell {c},{r}");
            }
        }
        // no obstacle at all: nothing is eroded (the outside is not a wall)
        assert!(erode(&vec![true; g.len()], &g, 0.18).iter().all(|&b| b));
    }
}
