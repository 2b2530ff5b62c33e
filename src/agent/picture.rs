//! The agent's own map as a picture: for the stagnation review (a VLM reads
//! it) and for people checking what the agent believed.
//!
//! Colours: unknown grey, explored floor light, obstacles dark, frontier
//! cells cyan, stair cells purple, banned cells pink; the trajectory blue
//! (dots grow where the robot lingered), PoIs as dots (frontier yellow,
//! suspect orange, stair purple), the target green, a PoI under review red.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_line_segment_mut};

use super::decision::PoiKind;
use super::navigator::Agent;

const UNKNOWN: Rgb<u8> = Rgb([128, 128, 128]);
const FREE: Rgb<u8> = Rgb([236, 234, 224]);
const OBSTACLE: Rgb<u8> = Rgb([40, 40, 48]);
const FRONTIER: Rgb<u8> = Rgb([0, 190, 230]);
const STAIR: Rgb<u8> = Rgb([160, 90, 210]);
const BANNED: Rgb<u8> = Rgb([250, 190, 200]);
const TRAIL: Rgb<u8> = Rgb([30, 90, 240]);
const REVIEW: Rgb<u8> = Rgb([230, 20, 20]);

/// Margin around the explored area in the crop, metres.
const MARGIN: f32 = 1.0;

impl Agent {
    /// The current floor's map, cropped to what has been seen, `size` pixels
    /// square; `highlight` is drawn as a red point.
    pub fn map_picture(&self, highlight: Option<[f32; 2]>, size: u32) -> RgbImage {
        let map = self.map();
        let g = *map.geometry();
        // the cells seen so far, or the robot's cell before anything was
        let (c0, r0, c1, r1) = match map.seen_box() {
            Some(b) => (b.c0, b.r0, b.c1, b.r1),
            None => {
                let (c, r) = g.cell_of(self.here().0).unwrap_or((g.width / 2, g.height / 2));
                (c, r, c, r)
            }
        };
        let m = (MARGIN / g.cell).ceil() as usize;
        let side = (c1 - c0).max(r1 - r0) + 1 + 2 * m;
        let cx = (c0 + c1) / 2;
        let cy = (r0 + r1) / 2;
        let col0 = cx as i64 - side as i64 / 2;
        let row0 = cy as i64 - side as i64 / 2;
        let scale = size as f32 / side as f32;
        // the map cell under each pixel column and row (None: off the grid)
        let on_grid = |k: i64, n: usize| usize::try_from(k).ok().filter(|&k| k < n);
        let cols: Vec<Option<usize>> = (0..size)
            .map(|px| on_grid(col0 + (px as f32 / scale) as i64, g.width))
            .collect();
        let mut img = RgbImage::from_pixel(size, size, UNKNOWN);
        for py in 0..size {
            // image rows grow downward, map rows grow with +y: flip
            let Some(row) = on_grid(row0 + ((size - 1 - py) as f32 / scale) as i64, g.height) else {
                continue;
            };
            for (px, col) in cols.iter().enumerate() {
                let Some(col) = *col else { continue };
                let i = g.index(col, row);
                let colour = if map.is_obstacle(i) {
                    OBSTACLE
                } else if map.is_stair(i) {
                    STAIR
                } else if map.is_banned_cell(i) {
                    BANNED
                } else if map.is_frontier_cell(i) {
                    FRONTIER
                } else if map.is_explored(i) {
                    FREE
                } else {
                    continue;
                };
                img.put_pixel(px as u32, py, colour);
            }
        }
        let to_px = |p: [f32; 2]| -> (f32, f32) {
            let col = (p[0] - g.origin[0]) / g.cell - col0 as f32;
            let row = (p[1] - g.origin[1]) / g.cell - row0 as f32;
            (col * scale, size as f32 - 1.0 - row * scale)
        };
        let dot = (size as f32 / 120.0).max(2.0) as i32;
        // trajectory on this floor, dots larger where the robot stayed
        let trail: Vec<[f32; 2]> = self
            .trajectory
            .iter()
            .filter(|t| t.3 == self.floor)
            .map(|t| t.0)
            .collect();
        for w in trail.windows(2) {
            draw_line_segment_mut(&mut img, to_px(w[0]), to_px(w[1]), TRAIL);
        }
        let mut i = 0;
        while i < trail.len() {
            let mut j = i;
            while j + 1 < trail.len() && super::poi::dist(trail[j + 1], trail[i]) < 0.05 {
                j += 1;
            }
            let stay = (j - i + 1) as f32;
            let (x, y) = to_px(trail[i]);
            draw_filled_circle_mut(
                &mut img,
                (x as i32, y as i32),
                (dot as f32 * 0.5 * stay.sqrt()) as i32,
                TRAIL,
            );
            i = j + 1;
        }
        for poi in self.pois.iter().filter(|p| p.floor == self.floor) {
            let colour = match poi.kind {
                PoiKind::Frontier => Rgb([250, 210, 0]),
                PoiKind::SuspectObject => Rgb([255, 130, 0]),
                PoiKind::Stair => STAIR,
                PoiKind::FloorSummary => Rgb([255, 255, 255]),
            };
            let (x, y) = to_px(poi.point);
            draw_filled_circle_mut(&mut img, (x as i32, y as i32), dot + 1, colour);
            draw_hollow_circle_mut(&mut img, (x as i32, y as i32), dot + 1, Rgb([0, 0, 0]));
        }
        if let Some(t) = self.target.and_then(|id| self.objects.get(id)) {
            let (x, y) = to_px([t.center()[0], t.center()[1]]);
            draw_filled_circle_mut(&mut img, (x as i32, y as i32), dot + 3, Rgb([0, 200, 60]));
        }
        if let Some(p) = highlight {
            let (x, y) = to_px(p);
            draw_filled_circle_mut(&mut img, (x as i32, y as i32), dot + 3, REVIEW);
        }
        // the robot: a dot with a heading tick
        let (here, yaw) = self.here();
        let (x, y) = to_px(here);
        let tip = to_px([here[0] + 0.5 * yaw.cos(), here[1] + 0.5 * yaw.sin()]);
        draw_line_segment_mut(&mut img, (x, y), tip, Rgb([0, 0, 0]));
        draw_filled_circle_mut(&mut img, (x as i32, y as i32), dot + 1, Rgb([0, 0, 160]));
        img
    }
}
