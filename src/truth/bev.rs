//! Bird's-eye pictures of a scene's ground truth, for people to look at:
//! one panel per floor side by side, rooms coloured by type, walls dark,
//! door openings amber, stair steps drawn as treads, stairwells
//! cross-hatched, objects as labelled footprints, a legend and a scale bar.
//! With a category: its distance field as a heat map (metres, with a colour
//! bar; unreachable floor striped) and its goal regions outlined.

use ab_glyph::{FontRef, PxScale};
use image::{Rgb, RgbImage};
use imageproc::drawing::{draw_filled_rect_mut, draw_line_segment_mut, draw_polygon_mut, draw_text_mut, text_size};
use imageproc::point::Point;
use imageproc::rect::Rect;

use crate::scene::{Category, RoomType, Scene};

use super::ground::GroundTruth;

static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");

/// What to draw besides the structure.
#[derive(Debug, Clone, Default)]
pub struct BevOptions {
    /// Draw this category's distance field and goal regions.
    pub category: Option<Category>,
    /// Pixels per metre; `None` picks one so the widest floor is about
    /// 900 pixels wide.
    pub pixels_per_metre: Option<f32>,
}

const BACKGROUND: Rgb<u8> = Rgb([246, 246, 243]);
const OUTSIDE: Rgb<u8> = Rgb([226, 228, 230]);
const WALL: Rgb<u8> = Rgb([38, 40, 48]);
const DOOR: Rgb<u8> = Rgb([238, 150, 30]);
const TEXT: Rgb<u8> = Rgb([25, 25, 30]);
const STAIR: Rgb<u8> = Rgb([214, 190, 150]);
const TREAD: Rgb<u8> = Rgb([120, 90, 55]);
const WELL: Rgb<u8> = Rgb([90, 92, 100]);
const UNREACHABLE_A: Rgb<u8> = Rgb([250, 200, 205]);
const UNREACHABLE_B: Rgb<u8> = Rgb([205, 40, 60]);
const GOAL_EDGE: Rgb<u8> = Rgb([255, 255, 255]);
const GOAL_EDGE_DARK: Rgb<u8> = Rgb([10, 10, 10]);

/// Floor colour of a room type (pastels that stay apart from each other).
pub fn room_colour(t: RoomType) -> Rgb<u8> {
    match t {
        RoomType::LivingRoom => Rgb([186, 215, 164]),
        RoomType::Kitchen => Rgb([246, 214, 140]),
        RoomType::DiningRoom => Rgb([240, 180, 150]),
        RoomType::Bedroom => Rgb([176, 198, 236]),
        RoomType::Bathroom => Rgb([150, 220, 222]),
        RoomType::Hallway => Rgb([222, 214, 200]),
        RoomType::Office => Rgb([206, 186, 228]),
        RoomType::Laundry => Rgb([200, 230, 200]),
        RoomType::Storage => Rgb([206, 200, 190]),
        RoomType::Other => Rgb([230, 230, 215]),
    }
}

/// Fill colour of an object footprint, from a fixed 12-colour palette.
pub fn object_colour(c: Category) -> Rgb<u8> {
    const PALETTE: [[u8; 3]; 12] = [
        [196, 78, 82],
        [70, 120, 190],
        [60, 150, 90],
        [150, 90, 170],
        [220, 120, 50],
        [60, 160, 170],
        [170, 130, 60],
        [200, 90, 150],
        [100, 100, 110],
        [130, 170, 60],
        [80, 80, 170],
        [180, 60, 60],
    ];
    let i = Category::ALL.iter().position(|&x| x == c).unwrap_or(0);
    let [r, g, b] = PALETTE[i % PALETTE.len()];
    Rgb([r, g, b])
}

fn mix(a: Rgb<u8>, b: Rgb<u8>, t: f32) -> Rgb<u8> {
    let m = |x: u8, y: u8| (x as f32 + (y as f32 - x as f32) * t).round().clamp(0.0, 255.0) as u8;
    Rgb([m(a[0], b[0]), m(a[1], b[1]), m(a[2], b[2])])
}

/// A perceptually ordered ramp (close to viridis): 0 dark purple, 1 yellow.
pub fn heat_colour(t: f32) -> Rgb<u8> {
    const STOPS: [[f32; 3]; 6] = [
        [68.0, 1.0, 84.0],
        [65.0, 68.0, 135.0],
        [42.0, 120.0, 142.0],
        [34.0, 168.0, 132.0],
        [122.0, 209.0, 81.0],
        [253.0, 231.0, 37.0],
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    let c = |k: usize| (STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

struct Layout {
    ppm: f32,
    panel_w: u32,
    panel_h: u32,
    top: u32,
    gap: u32,
    legend_w: u32,
}

/// Draw the picture.
pub fn render(scene: &Scene, gt: &GroundTruth, options: &BevOptions) -> RgbImage {
    let font = FontRef::try_from_slice(FONT).expect("the vendored font parses");
    let g = *gt.geometry();
    let (w_m, h_m) = (g.width as f32 * g.cell, g.height as f32 * g.cell);
    let ppm = options
        .pixels_per_metre
        .unwrap_or_else(|| (900.0 / w_m.max(h_m)).clamp(15.0, 80.0));
    let lay = Layout {
        ppm,
        panel_w: (w_m * ppm).ceil() as u32,
        panel_h: (h_m * ppm).ceil() as u32,
        top: 64,
        gap: 24,
        legend_w: 250,
    };
    let floors = gt.floor_count() as u32;
    let field = options.category.map(|c| gt.distance_field(c));
    let max_d = field.as_ref().map(|f| f.max_distance().max(1.0));
    let legend_h = 560;
    let width = lay.gap + floors * (lay.panel_w + lay.gap) + lay.legend_w;
    let height = (lay.top + lay.panel_h + 48).max(legend_h);
    let mut img = RgbImage::from_pixel(width, height, BACKGROUND);

    let title = match options.category {
        Some(c) => format!("{}: geodesic distance to nearest {}", scene.id, c.name()),
        None => scene.id.clone(),
    };
    draw_text_mut(&mut img, TEXT, lay.gap as i32, 10, PxScale::from(22.0), &font, &title);

    for fi in 0..gt.floor_count() {
        let panel = FloorPanel {
            font: &font,
            scene,
            gt,
            floor: fi,
            x0: lay.gap + fi as u32 * (lay.panel_w + lay.gap),
            lay: &lay,
            category: options.category,
            heat: field.as_deref().zip(max_d),
        };
        panel.draw(&mut img);
    }
    let lx = lay.gap + floors * (lay.panel_w + lay.gap);
    draw_legend(&mut img, &font, scene, lx, lay.top, options.category, max_d);
    img
}

/// One floor's panel of the picture: where it goes and what it shows.
struct FloorPanel<'a> {
    font: &'a FontRef<'a>,
    scene: &'a Scene,
    gt: &'a GroundTruth,
    floor: usize,
    /// Left edge of the panel in the picture (its top is `lay.top`).
    x0: u32,
    lay: &'a Layout,
    /// The category whose goal regions are outlined and objects highlighted.
    category: Option<Category>,
    /// The category's distance field and the distance drawn hottest.
    heat: Option<(&'a super::DistanceField, f32)>,
}

/// Label objects smaller than this footprint (m²) only when highlighted.
const SMALL_OBJECT_M2: f32 = 0.12;
/// Tread lines: the first 12 % of each tread's depth.
const TREAD_LINE: f32 = 0.12;

impl FloorPanel<'_> {
    /// Draw the whole panel: caption, cells, objects, goal outlines, stair
    /// labels, scale bar, in that order (each on top of the one before).
    fn draw(&self, img: &mut RgbImage) {
        self.caption(img);
        self.cells(img);
        let order = self.objects_lowest_first();
        self.footprints(img, &order);
        // labels after all footprints, so no footprint covers a label
        self.object_labels(img, &order);
        if self.category.is_some() {
            self.goal_outlines(img);
        }
        self.stair_labels(img);
        self.scale_bar(img);
    }

    fn layers(&self) -> &super::layers::FloorLayers {
        self.gt.floor(self.floor)
    }

    /// Plan y of the panel's top edge.
    fn ymax(&self) -> f32 {
        let g = self.layers().geometry();
        g.origin[1] + g.height as f32 * g.cell
    }

    /// Picture position of a plan point.
    fn to_px(&self, p: [f32; 2]) -> (f32, f32) {
        let g = self.layers().geometry();
        let ppm = self.lay.ppm;
        (
            self.x0 as f32 + (p[0] - g.origin[0]) * ppm,
            self.lay.top as f32 + (self.ymax() - p[1]) * ppm,
        )
    }

    /// Plan point at the centre of panel pixel `(px, py)`.
    fn plan_at(&self, px: u32, py: u32) -> (f32, f32) {
        let g = self.layers().geometry();
        let ppm = self.lay.ppm;
        (
            g.origin[0] + (px as f32 + 0.5) / ppm,
            self.ymax() - (py as f32 + 0.5) / ppm,
        )
    }

    /// Grid cell under panel pixel `(px, py)`.
    fn cell_at(&self, px: u32, py: u32) -> Option<usize> {
        let (x, y) = self.plan_at(px, py);
        self.layers().geometry().index_of([x, y])
    }

    fn caption(&self, img: &mut RgbImage) {
        let elevation = self.layers().elevation();
        draw_text_mut(
            img,
            TEXT,
            self.x0 as i32,
            (self.lay.top - 28) as i32,
            PxScale::from(18.0),
            self.font,
            &format!("floor {}  (z = {elevation:.2} m)", self.floor),
        );
    }

    /// Every pixel of the panel from the cell under it.
    fn cells(&self, img: &mut RgbImage) {
        for py in 0..self.lay.panel_h {
            for px in 0..self.lay.panel_w {
                if let Some(i) = self.cell_at(px, py) {
                    img.put_pixel(self.x0 + px, self.lay.top + py, self.cell_colour(i, px, py));
                }
            }
        }
    }

    /// The colour of cell `i` at panel pixel `(px, py)` (stripes and
    /// hatching depend on the pixel): room (dimmed off the navigable area),
    /// heat, stair treads, stairwell, door, wall, each over the last.
    fn cell_colour(&self, i: usize, px: u32, py: u32) -> Rgb<u8> {
        let layers = self.layers();
        let nav = layers.navigable();
        let mut c = match layers.room_type_at(i) {
            Some(t) => {
                let base = room_colour(t);
                if nav[i] {
                    base
                } else {
                    mix(base, Rgb([120, 120, 120]), 0.35)
                }
            }
            None => OUTSIDE,
        };
        if let Some((f, maxd)) = self.heat {
            match f.cell(self.floor, i) {
                Some(v) => c = heat_colour(v / maxd),
                None if nav[i] => {
                    c = if ((px + py) / 4).is_multiple_of(2) {
                        UNREACHABLE_A
                    } else {
                        UNREACHABLE_B
                    }
                }
                None => {}
            }
        }
        let heat = self.heat.is_some();
        let st = layers.stairs()[i];
        if st > 0 {
            let s = &self.scene.stairs[st as usize - 1];
            let (x, y) = self.plan_at(px, py);
            let (t, _) = s.local([x, y]);
            let tread = s.run / s.steps.max(1) as f32;
            let phase = (t / tread).fract();
            let base = if heat && nav[i] { c } else { STAIR };
            c = if phase < TREAD_LINE { TREAD } else { base };
        }
        if layers.stairwell()[i] > 0 {
            c = if ((px + py) % 10) < 2 || ((px + 1000 - py) % 10) < 2 {
                WELL
            } else {
                mix(WELL, Rgb([255, 255, 255]), 0.6)
            };
        }
        if layers.doors()[i] && !layers.walls()[i] {
            c = if nav[i] || !heat { DOOR } else { mix(DOOR, c, 0.5) };
        }
        if layers.walls()[i] {
            c = WALL;
        }
        c
    }

    /// The floor's objects, lowest top first so the topmost stays visible.
    fn objects_lowest_first(&self) -> Vec<usize> {
        let floor = &self.scene.floors[self.floor];
        let mut order: Vec<usize> = (0..floor.objects.len()).collect();
        let top = |k: usize| floor.objects[k].center[2] + floor.objects[k].size[2] * 0.5;
        order.sort_by(|&a, &b| top(a).total_cmp(&top(b)));
        order
    }

    fn footprints(&self, img: &mut RgbImage, order: &[usize]) {
        let floor = &self.scene.floors[self.floor];
        for &k in order {
            let o = &floor.objects[k];
            let fp = o.footprint();
            let pts: Vec<Point<i32>> = fp
                .iter()
                .map(|&p| {
                    let (x, y) = self.to_px(p);
                    Point::new(x.round() as i32, y.round() as i32)
                })
                .collect();
            let degenerate = pts.windows(2).any(|w| w[0] == w[1]) || pts[0] == pts[3];
            let highlight = self.category == Some(o.category);
            let fill = object_colour(o.category);
            if !degenerate {
                draw_polygon_mut(
                    img,
                    &pts,
                    if highlight {
                        fill
                    } else {
                        mix(fill, Rgb([255, 255, 255]), 0.25)
                    },
                );
            }
            let edge = if highlight {
                Rgb([255, 255, 255])
            } else {
                Rgb([30, 30, 30])
            };
            for j in 0..4 {
                let a = self.to_px(fp[j]);
                let b = self.to_px(fp[(j + 1) % 4]);
                draw_line_segment_mut(img, a, b, edge);
            }
        }
    }

    fn object_labels(&self, img: &mut RgbImage, order: &[usize]) {
        let floor = &self.scene.floors[self.floor];
        for &k in order {
            let o = &floor.objects[k];
            let area = o.size[0] * o.size[1];
            let highlight = self.category == Some(o.category);
            if area < SMALL_OBJECT_M2 && !highlight {
                continue;
            }
            let (cx, cy) = self.to_px([o.center[0], o.center[1]]);
            let scale = PxScale::from(if highlight { 14.0 } else { 11.0 });
            let text = o.category.name();
            let (tw, th) = text_size(scale, self.font, text);
            let (tx, ty) = ((cx - tw as f32 * 0.5) as i32, (cy - th as f32 * 0.5) as i32);
            for (dx, dy) in [(-1, 0), (1, 0), (0, -1), (0, 1)] {
                draw_text_mut(img, Rgb([255, 255, 255]), tx + dx, ty + dy, scale, self.font, text);
            }
            draw_text_mut(img, TEXT, tx, ty, scale, self.font, text);
        }
    }

    /// Goal region outlines: a goal cell whose neighbour is not a goal
    /// cell, light, with a dark line outside it.
    fn goal_outlines(&self, img: &mut RgbImage) {
        let g = self.layers().geometry();
        let mut goal = vec![false; g.len()];
        if let Some(c) = self.category {
            for r in self
                .gt
                .goal_regions()
                .iter()
                .filter(|r| r.category == c && r.floor == self.floor)
            {
                for &i in &r.cells {
                    goal[i as usize] = true;
                }
            }
        }
        let (x0, y0) = (self.x0, self.lay.top);
        let inside = |qx: u32, qy: u32| self.cell_at(qx, qy).is_some_and(|i| goal[i]);
        for py in 1..self.lay.panel_h - 1 {
            for px in 1..self.lay.panel_w - 1 {
                if !inside(px, py) {
                    continue;
                }
                if !inside(px - 1, py) || !inside(px + 1, py) || !inside(px, py - 1) || !inside(px, py + 1) {
                    img.put_pixel(x0 + px, y0 + py, GOAL_EDGE);
                    for (dx, dy) in [(1i32, 0i32), (0, 1)] {
                        let (qx, qy) = ((x0 + px) as i32 + dx, (y0 + py) as i32 + dy);
                        if qx >= 0
                            && qy >= 0
                            && (qx as u32) < img.width()
                            && (qy as u32) < img.height()
                            && !inside(px.wrapping_add_signed(dx), py.wrapping_add_signed(dy))
                        {
                            img.put_pixel(qx as u32, qy as u32, GOAL_EDGE_DARK);
                        }
                    }
                }
            }
        }
    }

    /// "UP to n" / "DOWN to n" on each stair of this floor, and an arrow up
    /// the stairs that start here.
    fn stair_labels(&self, img: &mut RgbImage) {
        let fi = self.floor;
        for s in &self.scene.stairs {
            let label = if s.lower_floor == fi {
                format!("UP to {}", s.upper_floor)
            } else if s.upper_floor == fi {
                format!("DOWN to {}", s.lower_floor)
            } else {
                continue;
            };
            let mid = s.world(s.run * 0.5, 0.0);
            let (cx, cy) = self.to_px(mid);
            let scale = PxScale::from(12.0);
            let (tw, th) = text_size(scale, self.font, &label);
            let (tx, ty) = ((cx - tw as f32 * 0.5) as i32, (cy - th as f32 * 0.5) as i32);
            draw_filled_rect_mut(
                img,
                Rect::at(tx - 3, ty - 2).of_size(tw + 6, th + 4),
                Rgb([255, 255, 255]),
            );
            draw_text_mut(img, TEXT, tx, ty, scale, self.font, &label);
            if s.lower_floor == fi {
                let a = self.to_px(s.world(s.run * 0.15, 0.0));
                let b = self.to_px(s.world(s.run * 0.85, 0.0));
                let head_l = self.to_px(s.world(s.run * 0.85 - 0.25, 0.18));
                let head_r = self.to_px(s.world(s.run * 0.85 - 0.25, -0.18));
                for (p, q) in [(a, b), (b, head_l), (b, head_r)] {
                    for o in [-0.5f32, 0.0, 0.5] {
                        draw_line_segment_mut(img, (p.0 + o, p.1), (q.0 + o, q.1), TREAD);
                        draw_line_segment_mut(img, (p.0, p.1 + o), (q.0, q.1 + o), TREAD);
                    }
                }
            }
        }
    }

    /// Scale bar bottom left under the panel, grid size bottom right.
    fn scale_bar(&self, img: &mut RgbImage) {
        let (lay, ppm, x0) = (self.lay, self.lay.ppm, self.x0);
        let g = self.layers().geometry();
        let bar_m = if lay.panel_w as f32 / ppm > 12.0 { 2.0 } else { 1.0 };
        let bx = x0 as i32;
        let by = (lay.top + lay.panel_h + 14) as i32;
        let bw = (bar_m * ppm).round() as u32;
        draw_filled_rect_mut(img, Rect::at(bx, by).of_size(bw, 6), TEXT);
        draw_filled_rect_mut(
            img,
            Rect::at(bx + (bw / 2) as i32, by + 1).of_size(bw / 2 - 1, 4),
            Rgb([255, 255, 255]),
        );
        draw_text_mut(
            img,
            TEXT,
            bx + bw as i32 + 8,
            by - 5,
            PxScale::from(14.0),
            self.font,
            &format!("{bar_m:.0} m"),
        );
        let cells = format!("grid {} x {} @ {:.0} cm", g.width, g.height, g.cell * 100.0);
        let (tw, _) = text_size(PxScale::from(12.0), self.font, &cells);
        draw_text_mut(
            img,
            Rgb([110, 110, 110]),
            (x0 + lay.panel_w).saturating_sub(tw) as i32,
            by - 3,
            PxScale::from(12.0),
            self.font,
            &cells,
        );
    }
}

fn swatch(img: &mut RgbImage, font: &FontRef, x: u32, y: u32, c: Rgb<u8>, text: &str) {
    draw_filled_rect_mut(img, Rect::at(x as i32, y as i32).of_size(22, 14), c);
    draw_text_mut(img, TEXT, x as i32 + 30, y as i32 - 1, PxScale::from(14.0), font, text);
}

fn draw_legend(
    img: &mut RgbImage,
    font: &FontRef,
    scene: &Scene,
    x: u32,
    y: u32,
    category: Option<Category>,
    max_d: Option<f32>,
) {
    let mut yy = y;
    draw_text_mut(img, TEXT, x as i32, yy as i32 - 26, PxScale::from(16.0), font, "legend");
    let mut types: Vec<RoomType> = scene
        .floors
        .iter()
        .flat_map(|f| f.rooms.iter().map(|r| r.room_type))
        .collect();
    types.sort();
    types.dedup();
    for t in types {
        swatch(img, font, x, yy, room_colour(t), t.name());
        yy += 20;
    }
    yy += 6;
    swatch(
        img,
        font,
        x,
        yy,
        mix(room_colour(RoomType::Hallway), Rgb([120, 120, 120]), 0.35),
        "floor, too close to walk",
    );
    yy += 20;
    swatch(img, font, x, yy, WALL, "wall");
    yy += 20;
    swatch(img, font, x, yy, DOOR, "door opening");
    yy += 20;
    if !scene.stairs.is_empty() {
        // treads sample
        draw_filled_rect_mut(img, Rect::at(x as i32, yy as i32).of_size(22, 14), STAIR);
        for k in [3, 9, 15, 21] {
            draw_filled_rect_mut(img, Rect::at(x as i32 + k, yy as i32).of_size(2, 14), TREAD);
        }
        draw_text_mut(
            img,
            TEXT,
            x as i32 + 30,
            yy as i32 - 1,
            PxScale::from(14.0),
            font,
            "stair (treads)",
        );
        yy += 20;
        for dy in 0..14u32 {
            for dx in 0..22u32 {
                let c = if ((dx + dy) % 10) < 2 || ((dx + 1000 - dy) % 10) < 2 {
                    WELL
                } else {
                    mix(WELL, Rgb([255, 255, 255]), 0.6)
                };
                img.put_pixel(x + dx, yy + dy, c);
            }
        }
        draw_text_mut(
            img,
            TEXT,
            x as i32 + 30,
            yy as i32 - 1,
            PxScale::from(14.0),
            font,
            "stairwell (no floor)",
        );
        yy += 20;
    }
    swatch(
        img,
        font,
        x,
        yy,
        mix(object_colour(Category::Chair), Rgb([255, 255, 255]), 0.25),
        "object (category)",
    );
    yy += 28;

    if let (Some(c), Some(maxd)) = (category, max_d) {
        draw_text_mut(
            img,
            TEXT,
            x as i32,
            yy as i32,
            PxScale::from(15.0),
            font,
            &format!("metres to {}", c.name()),
        );
        yy += 22;
        let bar_h = 160u32;
        for k in 0..bar_h {
            let t = 1.0 - k as f32 / (bar_h - 1) as f32;
            draw_filled_rect_mut(img, Rect::at(x as i32, (yy + k) as i32).of_size(22, 1), heat_colour(t));
        }
        for q in 0..=4 {
            let t = q as f32 / 4.0;
            let ty = yy + ((1.0 - t) * (bar_h - 1) as f32) as u32;
            draw_filled_rect_mut(img, Rect::at(x as i32 + 22, ty as i32).of_size(6, 1), TEXT);
            draw_text_mut(
                img,
                TEXT,
                x as i32 + 32,
                ty as i32 - 7,
                PxScale::from(13.0),
                font,
                &format!("{:.1}", t * maxd),
            );
        }
        yy += bar_h + 12;
        for dy in 0..14u32 {
            for dx in 0..22u32 {
                img.put_pixel(
                    x + dx,
                    yy + dy,
                    if ((dx + dy) / 4) % 2 == 0 {
                        UNREACHABLE_A
                    } else {
                        UNREACHABLE_B
                    },
                );
            }
        }
        draw_text_mut(
            img,
            TEXT,
            x as i32 + 30,
            yy as i32 - 1,
            PxScale::from(14.0),
            font,
            "unreachable",
        );
        yy += 20;
        draw_filled_rect_mut(img, Rect::at(x as i32, yy as i32).of_size(22, 14), heat_colour(0.0));
        draw_filled_rect_mut(img, Rect::at(x as i32 + 2, yy as i32 + 2).of_size(18, 10), GOAL_EDGE);
        draw_filled_rect_mut(
            img,
            Rect::at(x as i32 + 4, yy as i32 + 4).of_size(14, 6),
            heat_colour(0.0),
        );
        draw_text_mut(
            img,
            TEXT,
            x as i32 + 30,
            yy as i32 - 1,
            PxScale::from(14.0),
            font,
            "goal region (within 1 m)",
        );
    }
}
