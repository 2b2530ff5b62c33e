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

/// Lay out all floors; `None` when the drawn program cannot fit the
/// configured floor area (the caller draws again).
pub fn lay_out(
    rng: &mut ChaCha8Rng,
    program: &mut [FloorProgram],
    cfg: &ProceduralConfig,
    thickness: f32,
    stair: Option<&StairDims>,
) -> Option<Plan> {
    let floors = program.len();
    let hallway = program[0].hallway;
    let hw = if !hallway {
        0.0
    } else {
        match (floors, stair) {
            (1, _) | (_, None) => snap(rng.random_range(1.7..2.1)),
            (2, Some(s)) => snap(s.width + thickness + 1.1 + 0.05),
            (_, Some(s)) => snap(2.0 * s.width + thickness + 1.1 + 0.05),
        }
    };
    let (dlo, dhi) = if hallway { (3.2, 4.6) } else { (3.0, 5.0) };
    let mut depths = [snap(rng.random_range(dlo..dhi)), snap(rng.random_range(dlo..dhi))];

    let mut total_rooms: usize = program.iter().map(|f| f.room_count()).sum();
    // filling may add at most two rooms to the drawn count
    let fill_limit = (total_rooms + 2).min(cfg.rooms.max as usize);
    // End room (ground floor only; upper floors stop short of it, leaving a
    // single-storey wing): needs two other rooms for the bands.
    let end_side_west = rng.random_bool(0.5);
    let use_end = hallway && program[0].rooms.len() >= 3 && rng.random_bool(0.5);
    let mut ends: Vec<Option<RoomSpec>> = vec![None; floors];
    if use_end {
        for (k, fp) in program.iter_mut().enumerate().take(1) {
            let want = RoomType::LivingRoom;
            let pick = fp
                .rooms
                .iter()
                .enumerate()
                .filter(|(_, r)| r.ty == want)
                .max_by(|a, b| a.1.area.total_cmp(&b.1.area))
                .map(|(i, _)| i);
            if let Some(i) = pick {
                ends[k] = Some(fp.rooms.remove(i));
            }
        }
    }

    // Band assignment: biggest rooms first, each to the shorter band.
    let width_of = |r: &RoomSpec, d: f32| (r.area / d).max(MIN_ROOM_WIDTH);
    let mut bands: Vec<[Vec<RoomSpec>; 2]> = Vec::with_capacity(floors);
    for fp in program.iter() {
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
    let band_len = |band: &[RoomSpec], d: f32| band.iter().map(|r| width_of(r, d)).sum::<f32>();
    let stair_len = stair
        .map(|s| s.run + 2.0 * (LANDING + DOOR_BESIDE_LANDING) + thickness + 0.1)
        .unwrap_or(0.0);

    let depth = depths[0] + hw + depths[1];
    // Upper floors may be shorter than the ground floor (the rest of the
    // ground floor has a roof over it), as long as they hold the stairs.
    let shrink = floors > 1;
    let floor_lens = |bands: &[[Vec<RoomSpec>; 2]], depths: &[f32; 2]| -> Vec<f32> {
        let need: Vec<f32> = bands
            .iter()
            .map(|band| {
                band_len(&band[0], depths[0])
                    .max(band_len(&band[1], depths[1]))
                    .max(stair_len)
            })
            .collect();
        let longest = need.iter().copied().fold(0.0, f32::max);
        need.iter()
            .enumerate()
            .map(|(k, &n)| {
                if k == 0 || !shrink {
                    longest
                } else {
                    n.max(cfg.floor_area.min / depth + 0.1)
                }
            })
            .collect()
    };

    // Fill bands that would be stretched a lot with one more room, while the
    // configured room count allows.
    loop {
        let lens = floor_lens(&bands, &depths);
        let mut grew = false;
        'fill: for (k, band) in bands.iter_mut().enumerate() {
            for b in 0..2 {
                let len = band_len(&band[b], depths[b]);
                if lens[k] / len > 1.45 && total_rooms < fill_limit {
                    let fp = FloorProgram {
                        hallway: true,
                        rooms: band.iter().flatten().copied().collect(),
                    };
                    let ty = extra_type(rng, &fp, k == 0, floors == 1);
                    let area = ((lens[k] - len) * depths[b]).clamp(4.0, target_area(rng, ty, false).max(6.0));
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

    let mut lens = floor_lens(&bands, &depths);
    // A small room alone in a long band would become a 20 m^2 bathroom or
    // closet: make it a bedroom (or office) instead, keeping one bathroom.
    let mut baths = bands
        .iter()
        .flatten()
        .flatten()
        .filter(|r| r.ty == RoomType::Bathroom)
        .count();
    for (k, band) in bands.iter_mut().enumerate() {
        for b in 0..2 {
            let stretch = lens[k] / band_len(&band[b], depths[b]);
            if band[b].len() != 1 || stretch < 1.6 {
                continue;
            }
            let room = &mut band[b][0];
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
    lens = floor_lens(&bands, &depths);
    let mut depth = depth;
    let mut end_w = ends[0]
        .map(|r| snap((r.area / depth).max(0.45 * depth).clamp(3.6, 6.5)))
        .unwrap_or(0.0);
    if ends.iter().any(Option::is_some) && end_w == 0.0 {
        end_w = snap(3.6);
    }
    let area = (lens[0] + end_w) * depth;
    let (amin, amax) = (cfg.floor_area.min, cfg.floor_area.max);
    if area < amin || area > amax {
        let target = if area < amin { amin * 1.02 } else { amax * 0.98 };
        let s = (target / area).sqrt();
        depths = [snap(depths[0] * s), snap(depths[1] * s)];
        depth = depths[0] + hw + depths[1];
        end_w = snap(end_w * s);
        for l in lens.iter_mut() {
            *l = (*l * s).max(stair_len).max(amin / depth + 0.1);
        }
    }
    let lens: Vec<f32> = lens.iter().map(|&l| snap(l + 0.024)).collect();
    let width = lens[0] + end_w;
    for (k, &l) in lens.iter().enumerate() {
        let area = (l + if k == 0 { end_w } else { 0.0 }) * depth;
        if area < amin - 0.5 || area > amax + 0.5 {
            return None;
        }
    }
    if depths.iter().any(|&d| d < MIN_ROOM_WIDTH) {
        return None;
    }
    let band_y = [(0.0, depths[0]), (depths[0] + hw, depth)];
    let hall_x0 = if end_w > 0.0 && end_side_west { end_w } else { 0.0 };
    let shortest = lens.iter().copied().fold(f32::INFINITY, f32::min);
    // the stretch of hallway every floor has: where the stairs go
    let hall = hallway.then(|| Rect::new(hall_x0, depths[0], hall_x0 + shortest, depths[0] + hw));

    let mut plan_floors = Vec::with_capacity(floors);
    let mut extents = Vec::with_capacity(floors);
    for (k, band) in bands.iter_mut().enumerate() {
        let (hx0, hx1) = (hall_x0, hall_x0 + lens[k]);
        let mut rooms = Vec::new();
        if let Some(end) = ends[k] {
            let (x0, x1) = if end_side_west {
                (0.0, end_w)
            } else {
                (lens[k], lens[k] + end_w)
            };
            rooms.push(PlanRoom {
                ty: end.ty,
                rect: Rect::new(x0, 0.0, x1, depth),
            });
        }
        if hallway {
            rooms.push(PlanRoom {
                ty: RoomType::Hallway,
                rect: Rect::new(hx0, depths[0], hx1, depths[0] + hw),
            });
        }
        for b in 0..2 {
            band[b].shuffle(rng);
            let d = depths[b];
            let len = band_len(&band[b], d);
            let scale = (hx1 - hx0) / len;
            let mut x = hx0;
            let n = band[b].len();
            for (i, r) in band[b].iter().enumerate() {
                let next = if i + 1 == n {
                    hx1
                } else {
                    snap(x + width_of(r, d) * scale)
                };
                if next - x < MIN_ROOM_WIDTH - 0.2 {
                    return None;
                }
                rooms.push(PlanRoom {
                    ty: r.ty,
                    rect: Rect::new(x, band_y[b].0, next, band_y[b].1),
                });
                x = next;
            }
        }
        extents.push(if k == 0 { (0.0, width) } else { (hx0, hx1) });
        plan_floors.push(rooms);
    }
    Some(Plan {
        extents,
        depth,
        hall,
        floors: plan_floors,
    })
}
