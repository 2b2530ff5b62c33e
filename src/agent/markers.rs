//! Numbered markers (docs/agent.md): a PoI's map point projected into the views
//! that see it and drawn as a numbered circle, the choice of the few views
//! that together show every offered PoI, and one number per PoI across all
//! images of a decision.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use image::{Rgb, RgbImage};

use super::config::AgentConfig;
use super::memory::{Memory, View, greedy_max_coverage, line_of_sight};
use super::observation::{CameraPose, Intrinsics};
use crate::grid::GridGeometry;

/// Height above its floor at which a PoI's marker is placed, metres: on the
/// floor, lifted a little so it sits on the floor surface and not inside it.
pub const MARKER_LIFT: f32 = 0.05;

/// Obstacle cells this close to a PoI (metres) do not hide it (see
/// [`line_of_sight`]): a frontier by a wall or a stair edge is still seen.
pub const MARKER_CLEARANCE: f32 = 0.15;

/// Marker fill: a strong red, readable on the muted colours of a house.
pub const MARKER_FILL: Rgb<u8> = Rgb([214, 28, 38]);

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-Bold.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the vendored font parses"))
}

/// The world point a marker stands for: a plan point on the floor at `floor_z`.
pub fn marker_point(point: [f32; 2], floor_z: f32) -> [f32; 3] {
    [point[0], point[1], floor_z + MARKER_LIFT]
}

/// Where `world` appears in the image of a camera at `pose`, in continuous
/// pixel coordinates `(col, row)`. `None` behind the camera, outside the
/// image, or within `edge_margin` pixels of its edge (a marker cut by the
/// border is hard to read and easy to misplace).
pub fn project_marker(
    intrinsics: &Intrinsics,
    pose: &CameraPose,
    world: [f32; 3],
    edge_margin: f32,
) -> Option<(f32, f32)> {
    let (x, y, _) = intrinsics.project(pose, world)?;
    let (w, h) = (intrinsics.width as f32, intrinsics.height as f32);
    let inside = x >= edge_margin && y >= edge_margin && x <= w - edge_margin && y <= h - edge_margin;
    inside.then_some((x, y))
}

/// Where view `view` shows `world`, if it does: the point projects into the
/// image away from the edge, lies within the depth sensor's range, and no
/// mapped obstacle stands between the camera and it in plan (obstacles
/// within [`MARKER_CLEARANCE`] of the point excepted).
pub fn shows(
    view: &View,
    geometry: &GridGeometry,
    is_obstacle: &dyn Fn(usize) -> bool,
    world: [f32; 3],
    edge_margin: f32,
) -> Option<(f32, f32)> {
    let (_, _, depth) = view.intrinsics.project(&view.pose, world)?;
    if depth > view.intrinsics.depth_max {
        return None;
    }
    let px = project_marker(&view.intrinsics, &view.pose, world, edge_margin)?;
    line_of_sight(
        geometry,
        is_obstacle,
        view.plan_position(),
        [world[0], world[1]],
        MARKER_CLEARANCE,
    )
    .then_some(px)
}

/// Marker radius in pixels for an image `width` wide: 14 px at 640.
pub fn marker_radius(width: u32) -> f32 {
    (14.0 * width as f32 / 640.0).max(6.0)
}

/// Draw numbered markers: for each `(number, (col, row))` a filled red
/// circle with a white ring and a thin black rim (readable on light and dark
/// backgrounds), the number centred in white. Sized by the image width
/// ([`marker_radius`]); edges are anti-aliased.
pub fn draw_markers(img: &mut RgbImage, markers: &[(u32, (f32, f32))]) {
    let r = marker_radius(img.width());
    let s = r / 14.0;
    for &(number, (x, y)) in markers {
        fill_disk(img, x, y, r + 3.0 * s, Rgb([0, 0, 0]));
        fill_disk(img, x, y, r + 1.5 * s, Rgb([255, 255, 255]));
        fill_disk(img, x, y, r, MARKER_FILL);
        draw_centred_text(img, &number.to_string(), x, y, r);
    }
}

/// Blend a disk into `img`, coverage from the distance to the rim.
fn fill_disk(img: &mut RgbImage, x: f32, y: f32, radius: f32, colour: Rgb<u8>) {
    let (w, h) = img.dimensions();
    let x0 = (x - radius - 1.0).floor().max(0.0) as u32;
    let y0 = (y - radius - 1.0).floor().max(0.0) as u32;
    let x1 = ((x + radius + 1.0).ceil().max(0.0) as u32).min(w);
    let y1 = ((y + radius + 1.0).ceil().max(0.0) as u32).min(h);
    for py in y0..y1 {
        for px in x0..x1 {
            let d = ((px as f32 + 0.5 - x).powi(2) + (py as f32 + 0.5 - y).powi(2)).sqrt();
            let cover = (radius + 0.5 - d).clamp(0.0, 1.0);
            if cover > 0.0 {
                blend(img, px, py, colour, cover);
            }
        }
    }
}

fn blend(img: &mut RgbImage, x: u32, y: u32, colour: Rgb<u8>, alpha: f32) {
    let p = img.get_pixel_mut(x, y);
    for k in 0..3 {
        p.0[k] = (p.0[k] as f32 * (1.0 - alpha) + colour.0[k] as f32 * alpha).round() as u8;
    }
}

/// Draw `text` in white bold, its ink box centred on `(x, y)`, sized so its
/// height is about the radius and its width fits inside the disk.
fn draw_centred_text(img: &mut RgbImage, text: &str, x: f32, y: f32, radius: f32) {
    let f = font();
    let layout = |em: f32, dx: f32, dy: f32| {
        let scaled = f.as_scaled(PxScale::from(em));
        let mut pen = 0.0;
        let mut out = Vec::new();
        for ch in text.chars() {
            let id = scaled.glyph_id(ch);
            let glyph = id.with_scale_and_position(em, point(pen + dx, scaled.ascent() + dy));
            pen += scaled.h_advance(id);
            out.extend(f.outline_glyph(glyph));
        }
        out
    };
    let ink = |glyphs: &[ab_glyph::OutlinedGlyph]| {
        glyphs
            .iter()
            .map(|g| g.px_bounds())
            .fold(None, |acc: Option<ab_glyph::Rect>, b| {
                Some(match acc {
                    None => b,
                    Some(a) => ab_glyph::Rect {
                        min: point(a.min.x.min(b.min.x), a.min.y.min(b.min.y)),
                        max: point(a.max.x.max(b.max.x), a.max.y.max(b.max.y)),
                    },
                })
            })
    };
    let mut em = radius * 1.5;
    let Some(b) = ink(&layout(em, 0.0, 0.0)) else {
        return;
    };
    let max_width = radius * 1.6;
    if b.width() > max_width {
        em *= max_width / b.width();
    }
    let Some(b) = ink(&layout(em, 0.0, 0.0)) else {
        return;
    };
    let dx = x - (b.min.x + b.max.x) * 0.5;
    let dy = y - (b.min.y + b.max.y) * 0.5;
    let (w, h) = img.dimensions();
    for g in layout(em, dx, dy) {
        let pb = g.px_bounds();
        g.draw(|gx, gy, c| {
            let px = pb.min.x as i64 + gx as i64;
            let py = pb.min.y as i64 + gy as i64;
            if px >= 0 && py >= 0 && (px as u32) < w && (py as u32) < h {
                blend(img, px as u32, py as u32, Rgb([255, 255, 255]), c.min(1.0));
            }
        });
    }
}

/// One image of a decision: a memory view and the markers to draw on it.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkedView {
    /// Index into [`Memory::views`].
    pub view: usize,
    /// `(number, (col, row))` of every offered candidate the view shows.
    pub markers: Vec<(u32, (f32, f32))>,
}

/// The views of a decision and the number of each candidate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MarkerLayout {
    /// Per candidate (same order as given): its marker number, or `None`
    /// when it is dropped from the decision (shown by no view away from the
    /// image edge, unreachable on the agent's map, not among the `n_prox`
    /// nearest of the rest, or shown by no chosen view).
    pub numbers: Vec<Option<u32>>,
    /// The chosen views, in pick order, each with its markers.
    pub views: Vec<MarkedView>,
}

impl MarkerLayout {
    /// `(candidate index, number)` of every candidate kept, by number.
    pub fn numbered(&self) -> Vec<(usize, u32)> {
        let mut v: Vec<(usize, u32)> = self
            .numbers
            .iter()
            .enumerate()
            .filter_map(|(i, n)| n.map(|n| (i, n)))
            .collect();
        v.sort_by_key(|&(_, n)| n);
        v
    }

    /// The chosen views' images with their markers drawn, in pick order.
    pub fn draw(&self, memory: &Memory) -> Vec<RgbImage> {
        self.views
            .iter()
            .map(|mv| {
                let mut img = memory.views()[mv.view].image();
                draw_markers(&mut img, &mv.markers);
                img
            })
            .collect()
    }
}

/// The planner's answer to "which of these goals are reachable, nearest
/// first, at most n of them" (indices into the goals).
pub type NearestReachable<'a> = dyn FnMut(&[[f32; 2]], usize) -> Vec<usize> + 'a;

/// Choose the candidates and views of a selection decision, in the order
/// the paper's selection filters them:
///
/// 1. every memory view on floor `level_z` near the candidates (world
///    points, see [`marker_point`]) is asked which of them it [`shows`];
///    a candidate no view shows, or shows only within
///    `config.marker_edge_margin` pixels of the border, is dropped;
/// 2. `nearest(points, n)` is asked for the `config.n_prox` nearest of the
///    rest (their plan points): the agent passes its own planner on its
///    own map ([`super::planner::Planner::nearest_reachable`]), so a
///    candidate with no path is dropped and "nearest" is the planner's path
///    cost, never ground truth;
/// 3. a greedy maximum coverage over "offered candidates shown" picks up to
///    `config.max_views` views (newest first on a tie) so that each offered
///    candidate appears at least once where possible; one no chosen view
///    shows is dropped.
///
/// Filtering before taking the nearest means an unseen or unreachable
/// candidate never takes the place of a farther one that could be offered.
/// The kept ones are numbered 1, 2, ... nearest first, and every chosen
/// view carries the markers of all kept candidates it shows, so a number
/// means the same candidate in every image.
pub fn choose_views_for_markers(
    memory: &Memory,
    geometry: &GridGeometry,
    is_obstacle: &dyn Fn(usize) -> bool,
    candidates: &[[f32; 3]],
    level_z: f32,
    config: &AgentConfig,
    nearest: &mut NearestReachable<'_>,
) -> MarkerLayout {
    let mut numbers = vec![None; candidates.len()];
    if candidates.is_empty() || config.n_prox == 0 {
        return MarkerLayout { numbers, views: vec![] };
    }
    let (mut min, mut max) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for c in candidates {
        for k in 0..2 {
            min[k] = min[k].min(c[k]);
            max[k] = max[k].max(c[k]);
        }
    }
    let nearby = memory.views_near(level_z, min, max);
    // Per nearby view: (candidate, pixel) of each candidate it shows.
    let seen: Vec<Vec<(usize, (f32, f32))>> = nearby
        .iter()
        .map(|&vi| {
            let v = &memory.views()[vi];
            candidates
                .iter()
                .enumerate()
                .filter_map(|(ci, &c)| shows(v, geometry, is_obstacle, c, config.marker_edge_margin).map(|px| (ci, px)))
                .collect()
        })
        .collect();
    let mut shown = vec![false; candidates.len()];
    for &(ci, _) in seen.iter().flatten() {
        shown[ci] = true;
    }
    let visible: Vec<usize> = (0..candidates.len()).filter(|&ci| shown[ci]).collect();
    let points: Vec<[f32; 2]> = visible
        .iter()
        .map(|&ci| [candidates[ci][0], candidates[ci][1]])
        .collect();
    let mut order: Vec<usize> = Vec::with_capacity(config.n_prox);
    for k in nearest(&points, config.n_prox) {
        if let Some(&ci) = visible.get(k)
            && !order.contains(&ci)
            && order.len() < config.n_prox
        {
            order.push(ci);
        }
    }
    if order.is_empty() {
        return MarkerLayout { numbers, views: vec![] };
    }
    let mut slot_of = vec![None; candidates.len()];
    for (slot, &ci) in order.iter().enumerate() {
        slot_of[ci] = Some(slot as u32);
    }
    // Per nearby view: (offered slot, pixel) of each offered candidate it shows.
    let offered: Vec<Vec<(u32, (f32, f32))>> = seen
        .iter()
        .map(|s| {
            s.iter()
                .filter_map(|&(ci, px)| slot_of[ci].map(|slot| (slot, px)))
                .collect()
        })
        .collect();
    let sets: Vec<Vec<u32>> = offered
        .iter()
        .map(|s| s.iter().map(|&(slot, _)| slot).collect())
        .collect();
    let picks = greedy_max_coverage(&sets, config.max_views);

    let mut kept = vec![false; order.len()];
    for &p in &picks {
        for &(slot, _) in &offered[p] {
            kept[slot as usize] = true;
        }
    }
    let mut slot_number = vec![0u32; order.len()];
    let mut next = 1;
    for (slot, &ci) in order.iter().enumerate() {
        if kept[slot] {
            slot_number[slot] = next;
            numbers[ci] = Some(next);
            next += 1;
        }
    }
    let views = picks
        .iter()
        .map(|&p| MarkedView {
            view: nearby[p],
            markers: {
                let mut m: Vec<(u32, (f32, f32))> = offered[p]
                    .iter()
                    .map(|&(slot, px)| (slot_number[slot as usize], px))
                    .collect();
                m.sort_by_key(|&(number, _)| number);
                m
            },
        })
        .collect();
    MarkerLayout { numbers, views }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agent::map::FloorMap;
    use crate::agent::observation::{Colour, Observation};
    use crate::agent::planner::Planner;

    fn k() -> Intrinsics {
        Intrinsics::from_hfov(640, 480, 79.0, 0.5, 5.0)
    }

    fn pose(x: f32, y: f32, yaw: f32) -> CameraPose {
        CameraPose {
            position: [x, y, 0.88],
            yaw,
            pitch: 0.0,
        }
    }

    #[test]
    fn agent_markers_straight_ahead_projects_to_the_centre_column() {
        let p = pose(1.0, 2.0, 0.6);
        let ahead = [1.0 + 3.0 * 0.6f32.cos(), 2.0 + 3.0 * 0.6f32.sin(), 0.05];
        let (x, y) = project_marker(&k(), &p, ahead, 24.0).unwrap();
        assert!((x - 320.0).abs() < 0.01, "{x}");
        assert!(y > 240.0 && y < 480.0 - 24.0, "below the horizon: {y}");
        let behind = [1.0 - 3.0 * 0.6f32.cos(), 2.0 - 3.0 * 0.6f32.sin(), 0.05];
        assert_eq!(project_marker(&k(), &p, behind, 24.0), None);
    }

    #[test]
    fn agent_markers_near_the_edge_are_dropped() {
        let p = pose(0.0, 0.0, 0.0);
        // 3 m ahead; at the image's left edge y = 3 tan(39.5 deg) = 2.47 m.
        let near_edge = [3.0, 2.40, 0.05];
        let (x, _) = project_marker(&k(), &p, near_edge, 0.0).unwrap();
        assert!(x < 24.0, "{x}");
        assert_eq!(project_marker(&k(), &p, near_edge, 24.0), None);
        assert!(project_marker(&k(), &p, [3.0, 2.0, 0.05], 24.0).is_some());
        // Off the image entirely.
        assert_eq!(project_marker(&k(), &p, [3.0, 3.0, 0.05], 0.0), None);
        // Floor 1 m ahead is below the bottom of the image.
        assert_eq!(project_marker(&k(), &p, [1.0, 0.0, 0.05], 0.0), None);
    }

    #[test]
    fn agent_markers_drawing_changes_only_the_neighbourhood() {
        let grey = Rgb([128, 128, 128]);
        let mut img = RgbImage::from_pixel(640, 480, grey);
        draw_markers(&mut img, &[(3, (200.5, 150.5))]);
        assert_eq!(*img.get_pixel(200 + 25, 150), grey, "beyond the rim");
        assert_eq!(*img.get_pixel(10, 10), grey);
        assert_eq!(*img.get_pixel(600, 400), grey);
        // The rim is red between the digit and the white ring.
        assert_eq!(*img.get_pixel(200 + 12, 150), MARKER_FILL);
        // White ring then black rim.
        let ring = img.get_pixel(200, 150 + 15).0;
        assert!(ring.iter().all(|&c| c > 200), "{ring:?}");
        let rim = img.get_pixel(200, 150 + 16).0;
        assert!(rim.iter().all(|&c| c < 60), "{rim:?}");
        // The digit: white pixels inside the disk.
        let white = (186..215)
            .flat_map(|x| (136..165).map(move |y| (x, y)))
            .filter(|&(x, y)| {
                let p = img.get_pixel(x, y).0;
                p[1] > 230 && (x as f32 - 200.0).hypot(y as f32 - 150.0) < 13.0
            })
            .count();
        assert!(white > 25, "{white} white pixels inside");
        // Two-digit numbers and markers at the border do not panic.
        draw_markers(&mut img, &[(12, (400.0, 300.0)), (7, (0.0, 479.0))]);
    }

    #[test]
    fn agent_markers_example_png_is_legible() {
        // A house-like background: wall, floor, a dark doorway.
        let mut img = RgbImage::from_fn(640, 480, |x, y| {
            if y < 260 {
                Rgb([205, 196, 180])
            } else if (250..330).contains(&x) && y < 300 {
                Rgb([40, 36, 34])
            } else {
                Rgb([150, 110, 80])
            }
        });
        for x in 250..330 {
            for y in 120..300 {
                img.put_pixel(x, y, Rgb([40, 36, 34]));
            }
        }
        draw_markers(
            &mut img,
            &[
                (1, (120.0, 380.0)),
                (2, (290.0, 250.0)),
                (3, (520.0, 300.0)),
                (10, (420.0, 420.0)),
            ],
        );
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target");
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("agent_markers_example.png");
        img.save(&path).unwrap();
        assert_eq!(image::open(&path).unwrap().to_rgb8(), img);
        // A 6x close-up of markers 1 and 10, to judge the anti-aliasing and centring.
        let mut zoom = RgbImage::new(2 * 40 * 6, 40 * 6);
        for (k, (cx, cy)) in [(120u32, 380u32), (420, 420)].into_iter().enumerate() {
            for y in 0..40 * 6 {
                for x in 0..40 * 6 {
                    let p = *img.get_pixel(cx - 20 + x / 6, cy - 20 + y / 6);
                    zoom.put_pixel(k as u32 * 240 + x, y, p);
                }
            }
        }
        zoom.save(dir.join("agent_markers_example_zoom.png")).unwrap();
    }

    fn config(n_prox: usize) -> AgentConfig {
        AgentConfig {
            map_size: 10.0,
            n_prox,
            marker_edge_margin: 2.0,
            ..AgentConfig::default()
        }
    }

    fn record(memory: &mut Memory, p: CameraPose, step: u32) {
        let k = Intrinsics::from_hfov(64, 48, 79.0, 0.5, 5.0);
        let rgb = vec![90u8; 64 * 48 * 3];
        let depth = vec![0.0f32; 64 * 48];
        let obs = Observation {
            rgb: Colour::Pixels {
                rgb: &rgb,
                intrinsics: k,
            },
            depth: &depth,
            pose: p,
            intrinsics: k,
            detections: &[],
        };
        memory.record(&obs, step, 0.0);
    }

    /// The layout the agent would offer from `agent` on `map`: its own
    /// planner decides what is reachable and what is near.
    fn layout(
        memory: &Memory,
        map: &FloorMap,
        cands: &[[f32; 3]],
        agent: [f32; 2],
        config: &AgentConfig,
    ) -> MarkerLayout {
        let g = *map.geometry();
        let mut planner = Planner::new();
        let mut nearest = |points: &[[f32; 2]], n: usize| -> Vec<usize> {
            planner
                .nearest_reachable(map, agent, points, n)
                .into_iter()
                .map(|(k, _)| k)
                .collect()
        };
        choose_views_for_markers(memory, &g, &|i| map.is_obstacle(i), cands, 0.0, config, &mut nearest)
    }

    #[test]
    fn agent_markers_views_cover_every_candidate_with_one_number_each() {
        let config = config(3);
        let mut map = FloorMap::new(0.0, [5.0, 5.0], &config);
        let g = *map.geometry();
        // A wall at x in [6.0, 6.05) across the map, with a 20 cm window at
        // y = 5: the camera sees through it, the robot (0.18 m radius) cannot pass.
        map.test_mark_obstacles((0..g.len()).filter(|&i| {
            let c = g.center_of_index(i);
            (6.0..6.05).contains(&c[0]) && !(4.9..5.1).contains(&c[1])
        }));
        let mut memory = Memory::new();
        record(&mut memory, pose(2.0, 5.0, 0.0), 0); // east
        record(&mut memory, pose(2.0, 5.0, std::f32::consts::PI), 1); // west
        record(&mut memory, pose(2.0, 5.0, std::f32::consts::FRAC_PI_2), 2); // north
        let cands = [
            marker_point([5.0, 5.0], 0.0), // east, 3 m
            marker_point([6.8, 5.0], 0.0), // seen through the window, no path
            marker_point([2.0, 8.3], 0.0), // north, 3.3 m
            marker_point([9.5, 9.5], 0.0), // beyond the wall and the depth range: unseen
            marker_point([4.5, 5.5], 0.0), // east, nearest
            marker_point([2.0, 9.0], 0.0), // north, 4 m: fourth of the seen and reachable
        ];
        let is_obstacle = |i: usize| map.is_obstacle(i);
        let seen_through = shows(
            &memory.views()[0],
            &g,
            &is_obstacle,
            cands[1],
            config.marker_edge_margin,
        );
        assert!(
            seen_through.is_some(),
            "the east view sees candidate 1 through the window"
        );
        let layout = layout(&memory, &map, &cands, [2.0, 5.0], &config);
        assert_eq!(layout.numbers, vec![Some(2), None, Some(3), None, Some(1), None]);
        assert_eq!(layout.views.len(), 2);
        assert_eq!(layout.views[0].view, 0, "the east view shows two");
        assert_eq!(layout.views[1].view, 2);
        let nums: Vec<u32> = layout.views[0].markers.iter().map(|m| m.0).collect();
        assert_eq!(nums, vec![1, 2], "the window candidate is not drawn");
        assert_eq!(layout.numbered(), vec![(4, 1), (0, 2), (2, 3)]);
        let imgs = layout.draw(&memory);
        assert_eq!(imgs.len(), 2);
        assert_ne!(imgs[0], memory.views()[0].image(), "markers drawn");
        // No candidates: nothing offered.
        let empty = choose_views_for_markers(
            &memory,
            &g,
            &is_obstacle,
            &[],
            0.0,
            &config,
            &mut |_: &[[f32; 2]], _: usize| -> Vec<usize> { panic!("nothing to order") },
        );
        assert!(empty.views.is_empty() && empty.numbers.is_empty());
    }

    #[test]
    fn agent_markers_an_unseen_near_candidate_leaves_room_for_a_seen_far_one() {
        let config = config(2);
        let map = FloorMap::new(0.0, [5.0, 5.0], &config);
        let mut memory = Memory::new();
        record(&mut memory, pose(2.0, 5.0, 0.0), 0); // the only view, east
        let cands = [
            marker_point([2.0, 3.8], 0.0), // 1.2 m south: in no view
            marker_point([1.0, 5.0], 0.0), // 1 m behind: in no view
            marker_point([5.5, 5.0], 0.0), // 3.5 m east
            marker_point([4.0, 5.5], 0.0), // 2.1 m east
            marker_point([6.5, 4.5], 0.0), // 4.5 m east: third of the seen
        ];
        // Taking the two nearest first would offer only the two unseen ones,
        // and then nothing at all.
        let layout = layout(&memory, &map, &cands, [2.0, 5.0], &config);
        assert_eq!(layout.numbers, vec![None, None, Some(2), Some(1), None]);
        assert_eq!(layout.views.len(), 1);
        assert_eq!(layout.views[0].markers.len(), 2);
    }
}
