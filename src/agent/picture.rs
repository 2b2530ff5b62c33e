//! The agent's own map as a picture: the map a stagnation review shows the
//! policy, and the map people look at (`--pictures`, recordings).
//!
//! Both draw the current floor cropped to what has been seen, +y up: unknown
//! grey, seen floor beige, obstacles near black, frontier cells cyan, stair
//! cells purple, banned cells pink. The robot's path on this floor is a
//! colour ramp from pale blue (its first step here) to dark blue (its
//! latest), with a dot on every cell it stood in whose size grows with the
//! steps it spent there, so a place where it lingered stands out. The robot
//! itself is a black dot with a white ring and a line toward its heading.
//!
//! The review map adds nothing else: its numbered markers are drawn by the
//! caller with [`super::markers::draw_markers`], the same markers as in the
//! camera views, from the positions [`ReviewMap::markers`] gives. The map for
//! people adds every PoI as a dot (frontier yellow, suspect orange, stair
//! purple) and the target object green.

use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_circle_mut, draw_hollow_circle_mut, draw_line_segment_mut};

use super::decision::PoiKind;
use super::navigator::Agent;
use crate::grid::GridGeometry;

const UNKNOWN: Rgb<u8> = Rgb([128, 128, 128]);
const FREE: Rgb<u8> = Rgb([236, 234, 224]);
const OBSTACLE: Rgb<u8> = Rgb([40, 40, 48]);
const FRONTIER: Rgb<u8> = Rgb([0, 190, 230]);
const STAIR: Rgb<u8> = Rgb([160, 90, 210]);
const BANNED: Rgb<u8> = Rgb([250, 190, 200]);
/// The path's colour at its first step on the floor and at its latest.
const TRAIL_FIRST: [f32; 3] = [140.0, 190.0, 255.0];
const TRAIL_LATEST: [f32; 3] = [10.0, 25.0, 150.0];
/// Rim of a path dot, so pale dots stay visible on the beige floor.
const TRAIL_RIM: Rgb<u8> = Rgb([20, 40, 110]);

/// Margin around the seen area in the crop, metres.
const MARGIN: f32 = 1.0;

/// A path dot's radius for one step in a cell, and its largest, as
/// fractions of the picture's side (3 and 15 px on a 480 px map). The
/// radius grows with the square root of the steps, so the dot's area is
/// proportional to the time spent there: 25 steps reach the largest.
const DOT_PER_SIDE: f32 = 1.0 / 160.0;
const DOT_MAX_PER_SIDE: f32 = 1.0 / 32.0;

/// Where map points land in a picture.
struct Frame {
    geometry: GridGeometry,
    /// Map cell (fractional) at the picture's bottom-left corner.
    col0: f32,
    row0: f32,
    /// Pixels per cell.
    scale: f32,
    size: u32,
}

impl Frame {
    /// Pixel `(col, row)` of a plan point (image rows grow downward, map
    /// rows with +y).
    fn px(&self, p: [f32; 2]) -> (f32, f32) {
        let g = &self.geometry;
        let col = (p[0] - g.origin[0]) / g.cell - self.col0;
        let row = (p[1] - g.origin[1]) / g.cell - self.row0;
        (col * self.scale, self.size as f32 - row * self.scale)
    }
}

/// The map of a stagnation review with nothing numbered on it yet, and the
/// pixel at which each marker is to be drawn.
#[derive(Debug, Clone)]
pub(super) struct ReviewMap {
    pub image: RgbImage,
    /// `(number, (col, row))`, in the order asked for.
    pub markers: Vec<(u32, (f32, f32))>,
}

impl Agent {
    /// The current floor's map for people, `size` pixels square: the floor,
    /// the path, every PoI, the target and the robot.
    pub fn map_picture(&self, size: u32) -> RgbImage {
        let (mut img, frame) = self.floor_picture(&[], size);
        let dot = (size as f32 / 120.0).max(2.0) as i32;
        let at = |p: [f32; 2]| {
            let (x, y) = frame.px(p);
            (x as i32, y as i32)
        };
        for poi in self.pois.iter().filter(|p| p.floor == self.floor) {
            let colour = match poi.kind {
                PoiKind::Frontier => Rgb([250, 210, 0]),
                PoiKind::SuspectObject => Rgb([255, 130, 0]),
                PoiKind::Stair => STAIR,
                PoiKind::FloorSummary => Rgb([255, 255, 255]),
            };
            draw_filled_circle_mut(&mut img, at(poi.point), dot + 1, colour);
            draw_hollow_circle_mut(&mut img, at(poi.point), dot + 1, Rgb([0, 0, 0]));
        }
        if let Some(t) = self.target.and_then(|id| self.objects.get(id)) {
            draw_filled_circle_mut(&mut img, at([t.center()[0], t.center()[1]]), dot + 3, Rgb([0, 200, 60]));
        }
        self.draw_robot(&mut img, &frame);
        img
    }

    /// The map a stagnation review shows, `size` pixels square: the floor,
    /// the path and the robot, cropped so that every point of `markers`
    /// (number, plan point) is in it, and where each marker goes.
    pub(super) fn review_map(&self, markers: &[(u32, [f32; 2])], size: u32) -> ReviewMap {
        let points: Vec<[f32; 2]> = markers.iter().map(|m| m.1).collect();
        let (mut image, frame) = self.floor_picture(&points, size);
        self.draw_robot(&mut image, &frame);
        ReviewMap {
            image,
            markers: markers.iter().map(|&(n, p)| (n, frame.px(p))).collect(),
        }
    }

    /// The floor's cells and the path on it, cropped to the seen cells and
    /// `keep` (plan points that must be in the picture) with a margin.
    fn floor_picture(&self, keep: &[[f32; 2]], size: u32) -> (RgbImage, Frame) {
        let map = self.map();
        let g = *map.geometry();
        // the cells seen so far (or the robot's cell), grown to take `keep` in
        let (c, r) = g.cell_of(self.here().0).unwrap_or((g.width / 2, g.height / 2));
        let (mut c0, mut r0, mut c1, mut r1) = map.seen_box().map_or((c, r, c, r), |b| (b.c0, b.r0, b.c1, b.r1));
        for (c, r) in keep.iter().filter_map(|&p| g.cell_of(p)) {
            (c0, r0, c1, r1) = (c0.min(c), r0.min(r), c1.max(c), r1.max(r));
        }
        let m = (MARGIN / g.cell).ceil() as usize;
        let side = (c1 - c0).max(r1 - r0) + 1 + 2 * m;
        let col0 = ((c0 + c1) / 2) as i64 - side as i64 / 2;
        let row0 = ((r0 + r1) / 2) as i64 - side as i64 / 2;
        let scale = size as f32 / side as f32;
        // the map cell under each pixel column and row (None: off the grid)
        let on_grid = |k: i64, n: usize| usize::try_from(k).ok().filter(|&k| k < n);
        let cols: Vec<Option<usize>> = (0..size)
            .map(|px| on_grid(col0 + (px as f32 / scale) as i64, g.width))
            .collect();
        let mut img = RgbImage::from_pixel(size, size, UNKNOWN);
        for py in 0..size {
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
        let frame = Frame {
            geometry: g,
            col0: col0 as f32,
            row0: row0 as f32,
            scale,
            size,
        };
        self.draw_path(&mut img, &frame);
        (img, frame)
    }

    /// The robot's path on this floor: segments coloured by time, and a dot
    /// per cell it stood in, sized by the steps spent there and coloured by
    /// the last of them (later dots drawn over earlier ones).
    fn draw_path(&self, img: &mut RgbImage, frame: &Frame) {
        let g = &frame.geometry;
        let trail: Vec<[f32; 2]> = self
            .trajectory
            .iter()
            .filter(|t| t.3 == self.floor)
            .map(|t| t.0)
            .collect();
        let last = trail.len().saturating_sub(1).max(1) as f32;
        let ramp = |k: usize| {
            let t = k as f32 / last;
            Rgb(std::array::from_fn(|i| {
                (TRAIL_FIRST[i] + (TRAIL_LATEST[i] - TRAIL_FIRST[i]) * t).round() as u8
            }))
        };
        for (k, w) in trail.windows(2).enumerate() {
            let (a, b) = (frame.px(w[0]), frame.px(w[1]));
            // three pixels wide
            for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                draw_line_segment_mut(img, (a.0 + dx, a.1 + dy), (b.0 + dx, b.1 + dy), ramp(k + 1));
            }
        }
        // (cell, step) sorted: each cell's steps together, its last one last
        let mut visits: Vec<(usize, usize)> = trail
            .iter()
            .enumerate()
            .filter_map(|(k, &p)| g.index_of(p).map(|c| (c, k)))
            .collect();
        visits.sort_unstable();
        // (last step, steps, cell)
        let mut dots: Vec<(usize, usize, usize)> = Vec::new();
        for &(cell, k) in &visits {
            match dots.last_mut() {
                Some(d) if d.2 == cell => {
                    d.0 = k;
                    d.1 += 1;
                }
                _ => dots.push((k, 1, cell)),
            }
        }
        dots.sort_unstable();
        let side = frame.size as f32;
        let (unit, largest) = ((side * DOT_PER_SIDE).max(1.5), (side * DOT_MAX_PER_SIDE).max(3.0));
        for (k, steps, cell) in dots {
            let (x, y) = frame.px(g.center_of_index(cell));
            let r = (unit * (steps as f32).sqrt()).min(largest).round() as i32;
            draw_filled_circle_mut(img, (x as i32, y as i32), r, ramp(k));
            if r >= 4 {
                draw_hollow_circle_mut(img, (x as i32, y as i32), r, TRAIL_RIM);
            }
        }
    }

    /// The robot now: a black dot in a white ring, a line toward its heading.
    fn draw_robot(&self, img: &mut RgbImage, frame: &Frame) {
        let (here, yaw) = self.here();
        let (x, y) = frame.px(here);
        let r = (frame.size as f32 / 80.0).max(3.0);
        let tip = frame.px([
            here[0] + 2.5 * r / frame.scale * frame.geometry.cell * yaw.cos(),
            here[1] + 2.5 * r / frame.scale * frame.geometry.cell * yaw.sin(),
        ]);
        for (dx, dy) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)] {
            draw_line_segment_mut(img, (x + dx, y + dy), (tip.0 + dx, tip.1 + dy), Rgb([0, 0, 0]));
        }
        draw_filled_circle_mut(img, (x as i32, y as i32), r as i32 + 2, Rgb([255, 255, 255]));
        draw_filled_circle_mut(img, (x as i32, y as i32), r as i32, Rgb([0, 0, 0]));
    }
}
