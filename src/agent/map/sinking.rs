//! Connected regions of sinking cells: where the floor drops away (a
//! stairwell seen from above, a sunken floor, the outside beyond a
//! balcony). The agent offers the edge of one as a way down when no
//! detected stair covers it (`perceive.rs`, `stairs::sinking_entry`).

use super::FloorMap;

/// One 4-connected region of sinking cells (marked stair cells excluded:
/// they belong to a detected stair).
#[derive(Debug, Clone, PartialEq)]
pub struct SinkingRegion {
    /// Flat indices of its cells, in scan order of the flood fill.
    pub cells: Vec<usize>,
    /// Of them, the cells with an explored navigable 4-neighbour: its edge
    /// onto floor the robot can stand on.
    pub edge: Vec<usize>,
}

impl FloorMap {
    /// The sinking regions of at least `min_cells` cells whose edge borders
    /// explored navigable floor, largest first (ties: the first cell's
    /// index). A region no navigable floor touches cannot be walked into
    /// and is left out.
    pub fn sinking_regions(&self, min_cells: usize) -> Vec<SinkingRegion> {
        let g = self.geometry;
        let sinking = |i: usize| self.is_sinking(i) && !self.is_stair(i);
        let mut seen = vec![false; g.len()];
        let mut regions = Vec::new();
        let mut stack = Vec::new();
        for start in 0..g.len() {
            if seen[start] || !sinking(start) {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let mut cells = Vec::new();
            let mut edge = Vec::new();
            while let Some(i) = stack.pop() {
                cells.push(i);
                let (c, r) = g.col_row(i);
                let mut borders_floor = false;
                for (dc, dr) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                    let (nc, nr) = (c as i64 + dc, r as i64 + dr);
                    if nc < 0 || nr < 0 || nc >= g.width as i64 || nr >= g.height as i64 {
                        continue;
                    }
                    let j = g.index(nc as usize, nr as usize);
                    if sinking(j) {
                        if !seen[j] {
                            seen[j] = true;
                            stack.push(j);
                        }
                    } else if self.is_explored(j) && self.is_navigable(j) {
                        borders_floor = true;
                    }
                }
                if borders_floor {
                    edge.push(i);
                }
            }
            if cells.len() >= min_cells && !edge.is_empty() {
                regions.push(SinkingRegion { cells, edge });
            }
        }
        regions.sort_by(|a, b| b.cells.len().cmp(&a.cells.len()).then(a.cells[0].cmp(&b.cells[0])));
        regions
    }
}

#[cfg(test)]
mod tests {
    use super::super::flag;
    use super::*;
    use crate::agent::config::AgentConfig;

    fn map() -> FloorMap {
        FloorMap::new(
            0.0,
            [0.0, 0.0],
            &AgentConfig {
                map_size: 6.0,
                ..AgentConfig::default()
            },
        )
    }

    /// Cells of the plan rectangle `[x0, x1] x [y0, y1]` (centres inside).
    fn rect(m: &FloorMap, x0: f32, y0: f32, x1: f32, y1: f32) -> Vec<usize> {
        let g = *m.geometry();
        (0..g.len())
            .filter(|&i| {
                let p = g.center_of_index(i);
                (x0..=x1).contains(&p[0]) && (y0..=y1).contains(&p[1])
            })
            .collect()
    }

    #[test]
    fn agent_maps_sinking_regions_are_connected_sized_and_touch_the_floor() {
        let mut m = map();
        // explored floor over the left half
        let floor = rect(&m, -2.5, -2.5, 0.0, 2.5);
        m.test_mark_explored(floor);
        // a 0.5 x 0.3 m drop right beside it (60 cells), two cells of one
        // beside it too, and a 40-cell hole off in unexplored space
        let well = rect(&m, 0.01, 0.0, 0.5, 0.3);
        let tiny = rect(&m, 0.01, -1.0, 0.05, -0.9);
        let away = rect(&m, 1.5, 1.5, 1.8, 1.7);
        m.test_mark_flags(well.iter().chain(&tiny).chain(&away).copied(), flag::SINKING);
        let regions = m.sinking_regions(4);
        assert_eq!(
            regions.len(),
            1,
            "{:?}",
            regions.iter().map(|r| r.cells.len()).collect::<Vec<_>>()
        );
        let r = &regions[0];
        assert_eq!(r.cells.len(), well.len());
        // its edge is the column next to the floor: x in (0, 0.05]
        assert_eq!(r.edge.len(), 6);
        assert!(r.edge.iter().all(|&i| m.center(i)[0] < 0.05), "{:?}", r.edge);
        // with a lower minimum the two-cell drop counts too; the unexplored hole never
        assert_eq!(m.sinking_regions(1).len(), 2);
        assert!(m.sinking_regions(well.len() + 1).is_empty());
        // stair cells are a detected stair's, not a sinking region's
        m.mark_stair_cells(well.iter().copied());
        assert!(m.sinking_regions(4).is_empty());
    }
}
