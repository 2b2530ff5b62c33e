//! Footprint and room layout.
//!
//! A floor is a rectangle cut into two bands of rooms; when the floor has a
//! hallway it runs between the bands (a double-loaded corridor, the plan of
//! most terraced and detached homes) and every band room opens onto it.
//! Optionally one "end room" (the living room downstairs, the main bedroom
//! upstairs) spans the whole depth at one end and the corridor leads into
//! it. All floors share the footprint and the hallway rectangle, so the
//! stairs can sit in the hallway of both floors they join.

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::config::ProceduralConfig;
use super::program::{FloorProgram, RoomSpec, extra_type, target_area};
use super::rect::{Rect, snap};
use super::stairs::{DOOR_BESIDE_LANDING, StairDims};
use crate::scene::category::RoomType;

/// Narrowest room (centre-line width, m); the clear width is one wall
/// thickness less.
pub const MIN_ROOM_WIDTH: f32 = 2.4;
/// Clear floor kept in front of a stair's bottom step and beyond its top.
pub const LANDING: f32 = 1.0;

/// One laid-out room.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanRoom {
    pub ty: RoomType,
    pub rect: Rect,
}

/// The whole house in plan: floor `k` covers `[extents[k].0, extents[k].1]
/// x [0, depth]` (upper floors may be shorter than the ground floor), rooms
/// per floor, and the stretch of hallway every floor has (where the stairs go).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub extents: Vec<(f32, f32)>,
    pub depth: f32,
    pub hall: Option<Rect>,
    pub floors: Vec<Vec<PlanRoom>>,
}

/// Hallway width range (m) when no stair sets it.
const HALL_WIDTH: std::ops::Range<f32> = 1.7..2.1;
/// A hallway holding stairs is this much wider than its stair flights and
/// one wall: room to walk past the stair (1.1 m) and a little slack (0.05 m).
const HALL_BESIDE_STAIR: f32 = 1.1;
const HALL_SLACK: f32 = 0.05;
/// Band depth ranges (m): with a hallway between the bands, and without.
const BAND_DEPTH_WITH_HALL: (f32, f32) = (3.2, 4.6);
const BAND_DEPTH_OPEN: (f32, f32) = (3.0, 5.0);
/// Filling may add at most this many rooms to the drawn count.
const FILL_EXTRA_ROOMS: usize = 2;
/// A band stretched more than this (floor length over the band's own) gets
/// one more room while the room count allows.
const FILL_STRETCH: f32 = 1.45;
/// Area bounds (m²) of a filling room: at least 4, at most its type's
/// target area but never below 6.
const FILL_MIN_AREA: f32 = 4.0;
const FILL_MIN_TARGET: f32 = 6.0;
/// A room alone in a band stretched more than this is too big for a
/// bathroom or closet and changes type.
const LONELY_STRETCH: f32 = 1.6;
/// End room width: at least this fraction of the floor's depth, within
/// [END_MIN_WIDTH, END_MAX_WIDTH] metres.
const END_DEPTH_FRACTION: f32 = 0.45;
const END_MIN_WIDTH: f32 = 3.6;
const END_MAX_WIDTH: f32 = 6.5;
/// Slack (m) added to the length the stairs need, and to the length that
/// gives an upper floor the minimum floor area.
const LENGTH_SLACK: f32 = 0.1;
/// A floor outside the configured area is scaled to 2 % inside the bound.
const AREA_TARGET_ABOVE_MIN: f32 = 1.02;
const AREA_TARGET_BELOW_MAX: f32 = 0.98;
/// Added to a floor length before snapping, so that the snap does not cut
/// below the length wanted.
const SNAP_UP: f32 = 0.024;
/// Area tolerance (m²) after snapping.
const AREA_TOLERANCE: f32 = 0.5;
/// A band room may end up this much (m) narrower than MIN_ROOM_WIDTH.
const ROOM_WIDTH_TOLERANCE: f32 = 0.2;

/// Lay out all floors; `None` when the drawn program cannot fit the
/// configured floor area (the caller draws again). The steps, in the order
/// they draw from `rng`: hallway width, band depths, the end room, bands
/// (biggest rooms first), filling stretched bands, retyping lonely small
/// rooms, fitting the floor area, placing the rooms along the bands.
pub fn lay_out(
    rng: &mut ChaCha8Rng,
    program: &mut [FloorProgram],
    cfg: &ProceduralConfig,
    thickness: f32,
    stair: Option<&StairDims>,
) -> Option<Plan> {
    let floors = program.len();
    let hallway = program[0].hallway;
    let hw = hallway_width(rng, hallway, floors, stair, thickness);
    let (dlo, dhi) = if hallway { BAND_DEPTH_WITH_HALL } else { BAND_DEPTH_OPEN };
    let depths = [snap(rng.random_range(dlo..dhi)), snap(rng.random_range(dlo..dhi))];

    let total_rooms: usize = program.iter().map(|f| f.room_count()).sum();
    let fill_limit = (total_rooms + FILL_EXTRA_ROOMS).min(cfg.rooms.max as usize);
    // End room (ground floor only; upper floors stop short of it, leaving a
    // single-storey wing): needs two other rooms for the bands.
    let end_side_west = rng.random_bool(0.5);
    let use_end = hallway && program[0].rooms.len() >= 3 && rng.random_bool(0.5);
    let end = if use_end { take_end_room(&mut program[0]) } else { None };

    let mut bands = assign_bands(program, depths)?;
    let sizing = Sizing {
        depths,
        depth: depths[0] + hw + depths[1],
        stair_len: stair
            .map(|s| s.run + 2.0 * (LANDING + DOOR_BESIDE_LANDING) + thickness + LENGTH_SLACK)
            .unwrap_or(0.0),
        // Upper floors may be shorter than the ground floor (the rest of the
        // ground floor has a roof over it), as long as they hold the stairs.
        shrink: floors > 1,
        min_floor_area: cfg.floor_area.min,
    };
    fill_stretched_bands(rng, &mut bands, &sizing, total_rooms, fill_limit);
    retype_lonely_small_rooms(&mut bands, &sizing);
    let fit = fit_floor_area(&sizing, &bands, hw, end, cfg)?;
    let hall_x0 = if fit.end_w > 0.0 && end_side_west {
        fit.end_w
    } else {
        0.0
    };
    let shortest = fit.lens.iter().copied().fold(f32::INFINITY, f32::min);
    // the stretch of hallway every floor has: where the stairs go
    let hall = hallway.then(|| Rect::new(hall_x0, fit.depths[0], hall_x0 + shortest, fit.depths[0] + hw));

    let mut plan_floors = Vec::with_capacity(floors);
    let mut extents = Vec::with_capacity(floors);
    for (k, band) in bands.iter_mut().enumerate() {
        let (hx0, hx1) = (hall_x0, hall_x0 + fit.lens[k]);
        let mut rooms = Vec::new();
        if k == 0
            && let Some(end) = end
        {
            let (x0, x1) = if end_side_west {
                (0.0, fit.end_w)
            } else {
                (fit.lens[k], fit.lens[k] + fit.end_w)
            };
            rooms.push(PlanRoom {
                ty: end.ty,
                rect: Rect::new(x0, 0.0, x1, fit.depth),
            });
        }
        if hallway {
            rooms.push(PlanRoom {
                ty: RoomType::Hallway,
                rect: Rect::new(hx0, fit.depths[0], hx1, fit.depths[0] + hw),
            });
        }
        let band_y = [(0.0, fit.depths[0]), (fit.depths[0] + hw, fit.depth)];
        for b in 0..2 {
            place_band(rng, &mut band[b], fit.depths[b], (hx0, hx1), band_y[b], &mut rooms)?;
        }
        extents.push(if k == 0 {
            (0.0, fit.lens[0] + fit.end_w)
        } else {
            (hx0, hx1)
        });
        plan_floors.push(rooms);
    }
    Some(Plan {
        extents,
        depth: fit.depth,
        hall,
        floors: plan_floors,
    })
}

/// The hallway's width: 0 without one; else a random width, or, when it
/// holds the stairs, room for one flight (two floors) or two beside it.
fn hallway_width(rng: &mut ChaCha8Rng, hallway: bool, floors: usize, stair: Option<&StairDims>, thickness: f32) -> f32 {
    if !hallway {
        return 0.0;
    }
    match (floors, stair) {
        (1, _) | (_, None) => snap(rng.random_range(HALL_WIDTH)),
        (2, Some(s)) => snap(s.width + thickness + HALL_BESIDE_STAIR + HALL_SLACK),
        (_, Some(s)) => snap(2.0 * s.width + thickness + HALL_BESIDE_STAIR + HALL_SLACK),
    }
}

/// Take the largest living room out of the ground floor's program to be
/// the end room, if there is one.
fn take_end_room(ground: &mut FloorProgram) -> Option<RoomSpec> {
    let pick = ground
        .rooms
        .iter()
        .enumerate()
        .filter(|(_, r)| r.ty == RoomType::LivingRoom)
        .max_by(|a, b| a.1.area.total_cmp(&b.1.area))
        .map(|(i, _)| i)?;
    Some(ground.rooms.remove(pick))
}

/// Width (m) of a room of a band `d` deep, before stretching.
fn width_of(r: &RoomSpec, d: f32) -> f32 {
    (r.area / d).max(MIN_ROOM_WIDTH)
}

/// Length (m) the rooms of a band `d` deep need.
fn band_len(band: &[RoomSpec], d: f32) -> f32 {
    band.iter().map(|r| width_of(r, d)).sum::<f32>()
}

/// Band assignment of every floor: biggest rooms first, each to the
/// shorter band; `None` when a band stays empty.
fn assign_bands(program: &[FloorProgram], depths: [f32; 2]) -> Option<Vec<[Vec<RoomSpec>; 2]>> {
    let mut bands = Vec::with_capacity(program.len());
    for fp in program {
        let mut rooms = fp.rooms.clone();
        rooms.sort_by(|a, b| b.area.total_cmp(&a.area));
        let mut band: [Vec<RoomSpec>; 2] = [Vec::new(), Vec::new()];
        let mut len = [0.0f32; 2];
        for r in rooms {
            let b = if len[0] <= len[1] { 0 } else { 1 };
            len[b] += width_of(&r, depths[b]);
            band[b].push(r);
        }
        if band[0].is_empty() || band[1].is_empty() {
            return None;
        }
        bands.push(band);
    }
    Some(bands)
}

/// What the floor lengths follow from, before the floor area is fitted.
struct Sizing {
    depths: [f32; 2],
    /// Both bands and the hallway.
    depth: f32,
    /// Length the stairs and their landings need (0 without stairs).
    stair_len: f32,
    /// Whether upper floors may be shorter than the ground floor.
    shrink: bool,
    min_floor_area: f32,
}

impl Sizing {
    /// Each floor's length: the ground floor's is the longest any floor
    /// needs; upper floors (when they may shrink) need their own bands,
    /// the stairs and the minimum floor area.
    fn floor_lens(&self, bands: &[[Vec<RoomSpec>; 2]]) -> Vec<f32> {
        let need: Vec<f32> = bands
            .iter()
            .map(|band| {
                band_len(&band[0], self.depths[0])
                    .max(band_len(&band[1], self.depths[1]))
                    .max(self.stair_len)
            })
            .collect();
        let longest = need.iter().copied().fold(0.0, f32::max);
        need.iter()
            .enumerate()
            .map(|(k, &n)| {
                if k == 0 || !self.shrink {
                    longest
                } else {
                    n.max(self.min_floor_area / self.depth + LENGTH_SLACK)
                }
            })
            .collect()
    }
}

/// Fill bands that would be stretched a lot with one more room each time
/// round, while the configured room count allows.
fn fill_stretched_bands(
    rng: &mut ChaCha8Rng,
    bands: &mut [[Vec<RoomSpec>; 2]],
    sizing: &Sizing,
    mut total_rooms: usize,
    fill_limit: usize,
) {
    let floors = bands.len();
    loop {
        let lens = sizing.floor_lens(bands);
        let mut grew = false;
        'fill: for (k, band) in bands.iter_mut().enumerate() {
            for b in 0..2 {
                let len = band_len(&band[b], sizing.depths[b]);
                if lens[k] / len > FILL_STRETCH && total_rooms < fill_limit {
                    let fp = FloorProgram {
                        hallway: true,
                        rooms: band.iter().flatten().copied().collect(),
                    };
                    let ty = extra_type(rng, &fp, k == 0, floors == 1);
                    let area = ((lens[k] - len) * sizing.depths[b])
                        .clamp(FILL_MIN_AREA, target_area(rng, ty, false).max(FILL_MIN_TARGET));
                    band[b].push(RoomSpec { ty, area });
                    total_rooms += 1;
                    grew = true;
                    break 'fill;
                }
            }
        }
        if !grew {
            break;
        }
    }
}

/// A small room alone in a long band would become a 20 m² bathroom or
/// closet: make it a bedroom (or office) instead, keeping one bathroom.
fn retype_lonely_small_rooms(bands: &mut [[Vec<RoomSpec>; 2]], sizing: &Sizing) {
    let lens = sizing.floor_lens(bands);
    let mut baths = bands
        .iter()
        .flatten()
        .flatten()
        .filter(|r| r.ty == RoomType::Bathroom)
        .count();
    for (k, band) in bands.iter_mut().enumerate() {
        for (rooms, &depth) in band.iter_mut().zip(&sizing.depths) {
            let stretch = lens[k] / band_len(rooms, depth);
            if rooms.len() != 1 || stretch < LONELY_STRETCH {
                continue;
            }
            let room = &mut rooms[0];
            match room.ty {
                RoomType::Bathroom if baths > 1 => {
                    room.ty = RoomType::Bedroom;
                    baths -= 1;
                }
                RoomType::Laundry | RoomType::Storage => {
                    room.ty = if k == 0 { RoomType::Office } else { RoomType::Bedroom };
                }
                _ => {}
            }
        }
    }
}

/// Floor lengths and depths that give the configured floor area.
struct Fit {
    depths: [f32; 2],
    depth: f32,
    /// Width of the end room (0 without one).
    end_w: f32,
    /// Each floor's length without the end room, snapped.
    lens: Vec<f32>,
}

/// Scale the house to the configured floor area when it falls outside;
/// `None` when no floor can then keep within it, or a band gets too shallow.
fn fit_floor_area(
    sizing: &Sizing,
    bands: &[[Vec<RoomSpec>; 2]],
    hw: f32,
    end: Option<RoomSpec>,
    cfg: &ProceduralConfig,
) -> Option<Fit> {
    let mut lens = sizing.floor_lens(bands);
    let (mut depths, mut depth) = (sizing.depths, sizing.depth);
    let mut end_w = end
        .map(|r| {
            snap(
                (r.area / depth)
                    .max(END_DEPTH_FRACTION * depth)
                    .clamp(END_MIN_WIDTH, END_MAX_WIDTH),
            )
        })
        .unwrap_or(0.0);
    let area = (lens[0] + end_w) * depth;
    let (amin, amax) = (cfg.floor_area.min, cfg.floor_area.max);
    if area < amin || area > amax {
        let target = if area < amin {
            amin * AREA_TARGET_ABOVE_MIN
        } else {
            amax * AREA_TARGET_BELOW_MAX
        };
        let s = (target / area).sqrt();
        depths = [snap(depths[0] * s), snap(depths[1] * s)];
        depth = depths[0] + hw + depths[1];
        end_w = snap(end_w * s);
        for l in lens.iter_mut() {
            *l = (*l * s).max(sizing.stair_len).max(amin / depth + LENGTH_SLACK);
        }
    }
    let lens: Vec<f32> = lens.iter().map(|&l| snap(l + SNAP_UP)).collect();
    for (k, &l) in lens.iter().enumerate() {
        let area = (l + if k == 0 { end_w } else { 0.0 }) * depth;
        if area < amin - AREA_TOLERANCE || area > amax + AREA_TOLERANCE {
            return None;
        }
    }
    if depths.iter().any(|&d| d < MIN_ROOM_WIDTH) {
        return None;
    }
    Some(Fit {
        depths,
        depth,
        end_w,
        lens,
    })
}

/// Place one band's rooms, shuffled, side by side along `[x0, x1]`, each
/// stretched alike to fill it; `None` when a room gets too narrow.
fn place_band(
    rng: &mut ChaCha8Rng,
    band: &mut [RoomSpec],
    d: f32,
    (x0, x1): (f32, f32),
    (y0, y1): (f32, f32),
    rooms: &mut Vec<PlanRoom>,
) -> Option<()> {
    band.shuffle(rng);
    let scale = (x1 - x0) / band_len(band, d);
    let mut x = x0;
    let n = band.len();
    for (i, r) in band.iter().enumerate() {
        let next = if i + 1 == n {
            x1
        } else {
            snap(x + width_of(r, d) * scale)
        };
        if next - x < MIN_ROOM_WIDTH - ROOM_WIDTH_TOLERANCE {
            return None;
        }
        rooms.push(PlanRoom {
            ty: r.ty,
            rect: Rect::new(x, y0, next, y1),
        });
        x = next;
    }
    Some(())
}
