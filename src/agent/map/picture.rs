//! A floor map as a picture: for looking at what the agent believes (the
//! benchmark's `--map-png`, debugging, a bird's-eye view for a decision).

use image::{Rgb, RgbImage};

use super::{CellBox, FloorMap, flag};

/// Colours of the layers, later ones drawn over earlier ones.
const UNKNOWN: Rgb<u8> = Rgb([40, 40, 40]);
const EXPLORED: Rgb<u8> = Rgb([200, 200, 200]);
const INFLATED: Rgb<u8> = Rgb([150, 150, 170]);
const SINKING: Rgb<u8> = Rgb([80, 80, 200]);
const STAIR: Rgb<u8> = Rgb([60, 170, 170]);
const OBSTACLE: Rgb<u8> = Rgb([0, 0, 0]);
const COLLISION: Rgb<u8> = Rgb([200, 0, 200]);
const BANNED: Rgb<u8> = Rgb([140, 60, 30]);
const FRONTIER: Rgb<u8> = Rgb([230, 40, 40]);
const PATH: Rgb<u8> = Rgb([30, 160, 30]);

impl FloorMap {
    /// One pixel per cell of `region` (the whole grid if `None`), +y up, with
    /// `path` (world plan points) drawn over it.
    pub fn picture(&self, region: Option<CellBox>, path: &[[f32; 2]]) -> RgbImage {
        let g = self.geometry;
        let b = region.unwrap_or(CellBox {
            c0: 0,
            r0: 0,
            c1: g.width - 1,
            r1: g.height - 1,
        });
        let (w, h) = b.size();
        let mut img = RgbImage::from_pixel(w as u32, h as u32, UNKNOWN);
        for r in b.r0..=b.r1 {
            for c in b.c0..=b.c1 {
                let i = g.index(c, r);
                let f = self.flags[i];
                let mut px = UNKNOWN;
                if f & flag::EXPLORED != 0 {
                    px = EXPLORED;
                }
                if self.inflation[i] > 0 && f & flag::EXPLORED != 0 {
                    px = INFLATED;
                }
                if f & flag::SINKING != 0 {
                    px = SINKING;
                }
                if f & flag::STAIR != 0 {
                    px = STAIR;
                }
                if f & flag::BANNED != 0 {
                    px = BANNED;
                }
                if f & flag::OBSTACLE != 0 && f & flag::STAIR == 0 {
                    px = OBSTACLE;
                }
                if f & flag::COLLISION != 0 {
                    px = COLLISION;
                }
                if f & flag::FRONTIER != 0 {
                    px = FRONTIER;
                }
                img.put_pixel((c - b.c0) as u32, (b.r1 - r) as u32, px);
            }
        }
        for p in path {
            if let Some((c, r)) = g.cell_of(*p)
                && b.contains(c, r)
            {
                img.put_pixel((c - b.c0) as u32, (b.r1 - r) as u32, PATH);
            }
        }
        img
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::config::AgentConfig;

    #[test]
    fn agent_maps_picture_shows_obstacles_and_path_with_y_up() {
        let mut m = FloorMap::new(
            0.0,
            [0.0, 0.0],
            &AgentConfig {
                map_size: 2.0,
                ..AgentConfig::default()
            },
        );
        let top = m.cell_of([0.0, 0.9]).unwrap();
        m.test_mark_obstacles([top]);
        let img = m.picture(None, &[[-0.9, -0.9]]);
        assert_eq!(img.dimensions(), (40, 40));
        // +y is up: the obstacle near the top edge, the path point near the bottom.
        assert_eq!(*img.get_pixel(20, 40 - 1 - 38), OBSTACLE);
        assert_eq!(*img.get_pixel(2, 40 - 1 - 2), PATH);
    }
}
