//! An inclusive rectangle of grid cells: the unit every incremental update
//! of the online maps works on (what changed, what to re-inflate, where
//! frontiers may have moved).

use serde::Serialize;

use crate::grid::GridGeometry;

/// Cells `c0..=c1` (columns) by `r0..=r1` (rows) of a grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct CellBox {
    pub c0: usize,
    pub r0: usize,
    pub c1: usize,
    pub r1: usize,
}

impl CellBox {
    /// The box holding one cell.
    pub fn cell(col: usize, row: usize) -> CellBox {
        CellBox {
            c0: col,
            r0: row,
            c1: col,
            r1: row,
        }
    }

    /// Grow to hold a cell.
    pub fn include(&mut self, col: usize, row: usize) {
        self.c0 = self.c0.min(col);
        self.r0 = self.r0.min(row);
        self.c1 = self.c1.max(col);
        self.r1 = self.r1.max(row);
    }

    /// The smallest box holding both.
    pub fn union(self, other: CellBox) -> CellBox {
        CellBox {
            c0: self.c0.min(other.c0),
            r0: self.r0.min(other.r0),
            c1: self.c1.max(other.c1),
            r1: self.r1.max(other.r1),
        }
    }

    /// Grown by `k` cells on every side, clamped to the grid.
    pub fn expanded(self, k: usize, geometry: &GridGeometry) -> CellBox {
        CellBox {
            c0: self.c0.saturating_sub(k),
            r0: self.r0.saturating_sub(k),
            c1: (self.c1 + k).min(geometry.width - 1),
            r1: (self.r1 + k).min(geometry.height - 1),
        }
    }

    /// Number of columns and rows.
    pub fn size(&self) -> (usize, usize) {
        (self.c1 - self.c0 + 1, self.r1 - self.r0 + 1)
    }

    /// Whether a cell lies inside.
    pub fn contains(&self, col: usize, row: usize) -> bool {
        (self.c0..=self.c1).contains(&col) && (self.r0..=self.r1).contains(&row)
    }

    /// World plan rectangle `[min, max]` covered by the cells (their outer edges).
    pub fn world(&self, geometry: &GridGeometry) -> [[f32; 2]; 2] {
        let o = geometry.origin;
        let s = geometry.cell;
        [
            [o[0] + self.c0 as f32 * s, o[1] + self.r0 as f32 * s],
            [o[0] + (self.c1 + 1) as f32 * s, o[1] + (self.r1 + 1) as f32 * s],
        ]
    }
}

/// `Option<CellBox>` accumulation: start empty, include cells or boxes.
pub(crate) fn include(acc: &mut Option<CellBox>, col: usize, row: usize) {
    match acc {
        Some(b) => b.include(col, row),
        None => *acc = Some(CellBox::cell(col, row)),
    }
}

/// Merge a box into an optional accumulator.
pub(crate) fn merge(acc: &mut Option<CellBox>, b: CellBox) {
    *acc = Some(acc.map_or(b, |a| a.union(b)));
}

/// Cell offsets `(dc, dr)` whose centres lie within `radius_cells` of a
/// cell's centre, nearest first: the stamp used for inflation, bans and
/// nearest-cell searches.
pub(crate) fn disk_offsets(radius_cells: f32) -> Vec<(i32, i32)> {
    let r = radius_cells.max(0.0);
    let k = r.floor() as i32;
    let mut out: Vec<(i32, i32, i32)> = Vec::new();
    for dr in -k..=k {
        for dc in -k..=k {
            let d2 = dc * dc + dr * dr;
            if (d2 as f32) <= r * r + 1e-4 {
                out.push((d2, dc, dr));
            }
        }
    }
    out.sort_unstable();
    out.into_iter().map(|(_, dc, dr)| (dc, dr)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_maps_cellbox_grows_and_clamps() {
        let g = GridGeometry {
            origin: [0.0, 0.0],
            cell: 0.1,
            width: 10,
            height: 8,
        };
        let mut acc = None;
        include(&mut acc, 3, 4);
        include(&mut acc, 1, 6);
        let b = acc.unwrap();
        assert_eq!(
            b,
            CellBox {
                c0: 1,
                r0: 4,
                c1: 3,
                r1: 6
            }
        );
        assert_eq!(b.size(), (3, 3));
        let e = b.expanded(5, &g);
        assert_eq!(
            e,
            CellBox {
                c0: 0,
                r0: 0,
                c1: 8,
                r1: 7
            }
        );
        let w = b.world(&g);
        assert!((w[0][0] - 0.1).abs() < 1e-6 && (w[1][1] - 0.7).abs() < 1e-6);
        assert!(b.contains(2, 5) && !b.contains(0, 5));
    }

    #[test]
    fn agent_maps_disk_offsets_are_nearest_first_and_round() {
        let d = disk_offsets(3.6);
        assert_eq!(d[0], (0, 0));
        assert!(d.contains(&(3, 0)) && d.contains(&(2, 2)) && !d.contains(&(3, 3)));
        let dist = |&(a, b): &(i32, i32)| a * a + b * b;
        assert!(d.windows(2).all(|w| dist(&w[0]) <= dist(&w[1])));
        assert_eq!(disk_offsets(0.0), vec![(0, 0)]);
    }
}
