//! Rasterising plan shapes onto the grid (the erosion by the agent radius
//! is `crate::grid::erode`).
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
}
