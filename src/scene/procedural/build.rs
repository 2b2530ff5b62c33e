//! One draw of a house: program, layout, stairs, walls, doors, furniture,
//! turned into a [`Scene`] and checked.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::GENERATOR_VERSION;
use super::config::ProceduralConfig;
use super::doors::{PlacedOpening, place_doors, place_windows};
use super::furnish::recipes::{RoomJob, furnish};
use super::furnish::space::{Piece, Space};
use super::layout::{PlanRoom, lay_out};
use super::program::draw_program;
use super::rect::Rect;
use super::stairs::{HallSide, PlacedStair, draw_dims, place_stairs};
use super::walls::{Segment, segments};
use crate::scene::category::{Category, HM3D_GOALS, RoomType};
use crate::scene::model::{Floor, Object, Opening, Room, SCENE_FORMAT_VERSION, Scene, SceneSource, Wall};
use crate::scene::validate::validate;

/// Depth of the keep-clear zone on each side of a door.
const DOOR_APPROACH: f32 = 1.0;

fn round_to(v: f32, step: f32) -> f32 {
    (v / step).round() * step
}

/// Try draw number `attempt` of `seed`; `None` if it has to be discarded.
pub fn attempt(seed: u64, attempt: u64, cfg: &ProceduralConfig) -> Option<Scene> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(attempt);
    let mut program = draw_program(&mut rng, cfg);
    let floors = program.len();
    let t = round_to(rng.random_range(cfg.wall_thickness.min..=cfg.wall_thickness.max), 0.01);
    let ceiling = round_to(rng.random_range(cfg.ceiling_height.min..=cfg.ceiling_height.max), 0.05);
    let rise = ceiling + round_to(rng.random_range(0.15..0.25f32), 0.05);
    let dims = (floors > 1).then(|| draw_dims(&mut rng, rise));
    let plan = lay_out(&mut rng, &mut program, cfg, t, dims.as_ref())?;
    let stairs = match (dims, plan.hall) {
        (Some(d), Some(hall)) => {
            // a few candidate spots; keep the one that leaves the most
            // rooms a door onto the hallway
            let mut best: Option<(usize, Vec<PlacedStair>)> = None;
            for _ in 0..6 {
                let Some(cand) = place_stairs(&mut rng, hall, &d, floors, t) else {
                    continue;
                };
                let score = rooms_cut_off(&cand, &plan.floors, t);
                if best.as_ref().is_none_or(|b| score < b.0) {
                    best = Some((score, cand));
                }
            }
            best?.1
        }
        (Some(_), None) => return None,
        _ => Vec::new(),
    };
    let has_kitchen = plan.floors.iter().flatten().any(|r| r.ty == RoomType::Kitchen);

    let mut scene_floors = Vec::with_capacity(floors);
    for (k, rooms) in plan.floors.iter().enumerate() {
        let segs = segments(rooms, plan.extents[k], plan.depth);
        let blocked = |seg: &Segment| door_blocks(seg, k, rooms, plan.hall, &stairs);
        let doors = place_doors(&mut rng, rooms, &segs, t, k == 0, &blocked)?;
        let windows = place_windows(&mut rng, rooms, &segs, t, &doors, ceiling);
        let elevation = k as f32 * rise;
        let walls = build_walls(k, &segs, &doors, &windows, t, ceiling);
        let has_dining = rooms.iter().any(|r| r.ty == RoomType::DiningRoom);
        let mut objects = Vec::new();
        let mut counters: HashMap<Category, usize> = HashMap::new();
        let mut room_models = Vec::with_capacity(rooms.len());
        let mut type_counts: HashMap<RoomType, usize> = HashMap::new();
        for (ri, room) in rooms.iter().enumerate() {
            let mut space = room_space(ri, room, &segs, &doors, t, k, &stairs);
            let mut job = RoomJob {
                ty: room.ty,
                space: &mut space,
                rng: &mut rng,
                clutter: cfg.clutter,
                kitchenette: !has_kitchen && room.ty == RoomType::LivingRoom,
                eat_in: !has_dining,
            };
            if !furnish(&mut job) {
                return None;
            }
            for piece in space.pieces {
                let n = counters.entry(piece.category).or_insert(0);
                objects.push(to_object(&piece, k, *n, elevation));
                *n += 1;
            }
            let n = type_counts.entry(room.ty).or_insert(0);
            room_models.push(Room {
                id: format!("f{k}_{}_{}", room.ty.name(), *n),
                room_type: room.ty,
                polygon: room.rect.polygon(),
            });
            *n += 1;
        }
        scene_floors.push(Floor {
            elevation,
            ceiling_height: ceiling,
            rooms: room_models,
            walls,
            objects,
        });
    }
    let scene = Scene {
        format_version: SCENE_FORMAT_VERSION,
        id: format!("procedural-{seed}"),
        source: SceneSource::Procedural {
            seed,
            generator_version: GENERATOR_VERSION.to_string(),
        },
        floors: scene_floors,
        stairs: stairs.iter().map(|s| s.stair.clone()).collect(),
    };
    let has = |c: Category| scene.objects().filter(|(_, o)| o.category == c).count();
    if HM3D_GOALS.iter().any(|&c| has(c) == 0) || has(Category::Chair) < 2 {
        return None;
    }
    if let Err(err) = validate(&scene) {
        tracing::debug!("seed {seed} draw {attempt} discarded: {err}");
        return None;
    }
    Some(scene)
}

/// How many rooms the stairs leave without room for a door onto the
/// hallway (their whole shared wall is beside a flight or stairwell).
fn rooms_cut_off(stairs: &[PlacedStair], floors: &[Vec<PlanRoom>], t: f32) -> usize {
    let margin = t * 0.5 + 0.15;
    let mut count = 0;
    for s in stairs {
        for k in [s.stair.lower_floor, s.stair.upper_floor] {
            let Some(hall) = floors[k].iter().find(|r| r.ty == RoomType::Hallway).map(|r| r.rect) else {
                continue;
            };
            for room in floors[k].iter().filter(|r| r.ty != RoomType::Hallway) {
                let r = room.rect;
                let beside = match s.side {
                    HallSide::South => (r.y1 - hall.y0).abs() < 1e-3,
                    HallSide::North => (r.y0 - hall.y1).abs() < 1e-3,
                };
                let (lo, hi) = (r.x0.max(hall.x0) + margin, r.x1.min(hall.x1) - margin);
                if beside && hi > lo {
                    let before = (s.x0 - 0.1).min(hi) - lo;
                    let after = hi - (s.x1 + 0.1).max(lo);
                    if before < 0.95 && after < 0.95 {
                        count += 1;
                    }
                }
            }
        }
    }
    count
}

/// Spans of a wall segment on floor `k` where a door would open onto a stair
/// or into a stairwell.
fn door_blocks(
    seg: &Segment,
    k: usize,
    rooms: &[PlanRoom],
    hall: Option<Rect>,
    stairs: &[PlacedStair],
) -> Vec<(f32, f32)> {
    let (Some(hall), true) = (hall, seg.horizontal) else {
        return Vec::new();
    };
    let touches_hall = rooms[seg.a].ty == RoomType::Hallway || seg.b.is_some_and(|b| rooms[b].ty == RoomType::Hallway);
    if !touches_hall {
        return Vec::new();
    }
    stairs
        .iter()
        .filter(|s| s.touches_floor(k))
        .filter(|s| match s.side {
            HallSide::South => (seg.c - hall.y0).abs() < 1e-3,
            HallSide::North => (seg.c - hall.y1).abs() < 1e-3,
        })
        .map(|s| (s.x0 - 0.1, s.x1 + 0.1))
        .collect()
}

fn build_walls(
    k: usize,
    segs: &[Segment],
    doors: &[PlacedOpening],
    windows: &[PlacedOpening],
    t: f32,
    height: f32,
) -> Vec<Wall> {
    segs.iter()
        .enumerate()
        .map(|(si, seg)| {
            let start = seg.lo - t * 0.5;
            let mut openings: Vec<Opening> = doors
                .iter()
                .chain(windows)
                .filter(|o| o.segment == si)
                .map(|o| Opening {
                    kind: o.kind,
                    start: o.u0 - start,
                    end: o.u1 - start,
                    bottom: o.bottom,
                    top: o.top,
                })
                .collect();
            openings.sort_by(|a, b| a.start.total_cmp(&b.start));
            Wall {
                id: format!("f{k}_wall_{si}"),
                a: seg.point(start),
                b: seg.point(seg.hi + t * 0.5),
                thickness: t,
                height,
                openings,
            }
        })
        .collect()
}

/// The free space of room `ri`: its clear floor, door approach zones and
/// stair zones to keep free, and the points that must stay connected.
fn room_space(
    ri: usize,
    room: &PlanRoom,
    segs: &[Segment],
    doors: &[PlacedOpening],
    t: f32,
    k: usize,
    stairs: &[PlacedStair],
) -> Space {
    let clear = room.rect.inset(t * 0.5 + 0.02);
    let mut keepout = Vec::new();
    let mut seeds = Vec::new();
    for d in doors {
        let seg = &segs[d.segment];
        if seg.a != ri && seg.b != Some(ri) {
            continue;
        }
        let (lo, hi) = (d.u0 - 0.1, d.u1 + 0.1);
        let zone = if seg.horizontal {
            Rect::new(lo, seg.c - DOOR_APPROACH, hi, seg.c + DOOR_APPROACH)
        } else {
            Rect::new(seg.c - DOOR_APPROACH, lo, seg.c + DOOR_APPROACH, hi)
        };
        keepout.push(zone);
        let mid = (d.u0 + d.u1) * 0.5;
        for off in [0.45f32, -0.45] {
            let p = seg.offset_point(mid, off);
            if room.rect.contains_point(p) {
                seeds.push(p);
            }
        }
    }
    let mut obstacles = Vec::new();
    for s in stairs.iter().filter(|s| s.touches_floor(k)) {
        let fp = s.stair.footprint();
        let r = fp
            .iter()
            .fold(Rect::new(fp[0][0], fp[0][1], fp[0][0], fp[0][1]), |r, p| {
                Rect::new(r.x0.min(p[0]), r.y0.min(p[1]), r.x1.max(p[0]), r.y1.max(p[1]))
            });
        if r.overlaps(&room.rect, 0.0) {
            obstacles.push(r);
            keepout.push(s.keep_clear);
            if let Some(p) = s.landing_point(k) {
                seeds.push(p);
            }
        }
    }
    Space::new(clear, keepout, obstacles, seeds)
}

fn to_object(p: &Piece, k: usize, n: usize, elevation: f32) -> Object {
    Object {
        id: format!("f{k}_{}_{n}", p.category.name()),
        category: p.category,
        center: [p.center[0], p.center[1], elevation + p.lift + p.height * 0.5],
        size: [p.along, p.depth, p.height],
        yaw: p.facing.yaw(),
        shape: None,
        source_type: Some(p.source_type.to_string()),
    }
}
