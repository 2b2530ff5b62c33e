//! The plan grid every BEV layer of a scene shares.
//!
//! All floors of a scene use one grid (same origin, cell and size), so a plan
//! cell index means the same `(x, y)` on every floor: a stair's top edge on
//! the lower floor and the landing on the upper floor are the same cells.

use serde::Serialize;

/// Geometry of a BEV grid: cell `(col, row)` covers
/// `[origin + col*cell, origin + (col+1)*cell)` in x and likewise in y, so
/// rows grow with +y. Flat arrays are row-major: `index = row * width + col`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GridGeometry {
    /// World plan position of the grid's lower-left corner (min x, min y).
    pub origin: [f32; 2],
    /// Cell edge length, metres.
    pub cell: f32,
    /// Number of columns (along +x).
    pub width: usize,
    /// Number of rows (along +y).
    pub height: usize,
}

impl GridGeometry {
    /// A grid covering `[min, max]` plus `margin` metres on every side.
    pub fn covering(min: [f32; 2], max: [f32; 2], cell: f32, margin: f32) -> GridGeometry {
        let origin = [min[0] - margin, min[1] - margin];
        let width = (((max[0] - min[0]) + 2.0 * margin) / cell).ceil().max(1.0) as usize;
        let height = (((max[1] - min[1]) + 2.0 * margin) / cell).ceil().max(1.0) as usize;
        GridGeometry {
            origin,
            cell,
            width,
            height,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// True for a grid without cells (never built by ground truth).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The cell holding a plan point, or `None` outside the grid.
    pub fn cell_of(&self, p: [f32; 2]) -> Option<(usize, usize)> {
        let fx = (p[0] - self.origin[0]) / self.cell;
        let fy = (p[1] - self.origin[1]) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (c, r) = (fx as usize, fy as usize);
        (c < self.width && r < self.height).then_some((c, r))
    }

    /// Flat index of the cell holding a plan point.
    pub fn index_of(&self, p: [f32; 2]) -> Option<usize> {
        self.cell_of(p).map(|(c, r)| r * self.width + c)
    }

    /// Flat index of `(col, row)`.
    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.width + col
    }

    /// `(col, row)` of a flat index.
    pub fn col_row(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// World plan position of a cell's centre.
    pub fn center(&self, col: usize, row: usize) -> [f32; 2] {
        [
            self.origin[0] + (col as f32 + 0.5) * self.cell,
            self.origin[1] + (row as f32 + 0.5) * self.cell,
        ]
    }

    /// Centre of the cell with this flat index.
    pub fn center_of_index(&self, index: usize) -> [f32; 2] {
        let (c, r) = self.col_row(index);
        self.center(c, r)
    }

    /// Inclusive cell range `(c0, r0, c1, r1)` whose centres may lie in the
    /// plan box `[min, max]`, clamped to the grid; `None` if it misses the grid.
    pub fn cell_box(&self, min: [f32; 2], max: [f32; 2]) -> Option<(usize, usize, usize, usize)> {
        let lo = |v: f32, o: f32| ((v - o) / self.cell - 0.5).ceil();
        let hi = |v: f32, o: f32| ((v - o) / self.cell - 0.5).floor();
        let c0 = lo(min[0], self.origin[0]).max(0.0);
        let r0 = lo(min[1], self.origin[1]).max(0.0);
        let c1 = hi(max[0], self.origin[0]).min(self.width as f32 - 1.0);
        let r1 = hi(max[1], self.origin[1]).min(self.height as f32 - 1.0);
        if c1 < c0 || r1 < r0 || !(c0.is_finite() && r0.is_finite() && c1.is_finite() && r1.is_finite()) {
            return None;
        }
        Some((c0 as usize, r0 as usize, c1 as usize, r1 as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn world_and_cells_agree() {
        let g = GridGeometry::covering([0.0, 0.0], [2.0, 1.0], 0.05, 0.5);
        assert_eq!(g.width, 60);
        assert_eq!(g.height, 40);
        let (c, r) = g.cell_of([0.01, 0.01]).unwrap();
        let p = g.center(c, r);
        assert!((p[0] - 0.025).abs() < 1e-4 && (p[1] - 0.025).abs() < 1e-4);
        assert_eq!(g.cell_of([-0.6, 0.0]), None);
        assert_eq!(g.cell_box([0.0, 0.0], [0.1, 0.1]), Some((c, r, c + 1, r + 1)));
    }
}
