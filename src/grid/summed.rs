//! Summed-area tables: how many cells of a mask are set in any box, in O(1).
//!
//! Ground truth uses them to ask "is there a wall between these two cells"
//! and the walking graph to ask "is any blocked cell near this one".

/// Counts of set cells over any axis-aligned box of a mask in O(1): a
/// summed-area table with a zero row and column in front.
#[derive(Debug, Clone)]
pub struct SummedArea {
    width: usize,
    sums: Vec<u32>,
}

impl SummedArea {
    /// The table of a `width x height` row-major mask given as a predicate
    /// on flat indices (so callers can count a condition without building a
    /// `Vec<bool>` first).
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

    /// Set cells in columns `c0..=c1`, rows `r0..=r1` (inclusive, inside the grid).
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
    fn grid_summed_area_counts_boxes() {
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
}
