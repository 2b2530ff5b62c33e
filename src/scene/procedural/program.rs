//! The room program: which rooms each floor gets and how big they should be,
//! before any geometry. Ground floors hold the day rooms (living room,
//! kitchen, dining), upper floors the night rooms (bedrooms, bathrooms).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::config::ProceduralConfig;
use crate::scene::category::RoomType;

/// One room to lay out: its type and target floor area (m^2, centre lines).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomSpec {
    pub ty: RoomType,
    pub area: f32,
}

/// The rooms of one floor; `hallway` says whether the floor has a corridor
/// (its area comes from the layout, not from a target).
#[derive(Debug, Clone, PartialEq)]
pub struct FloorProgram {
    pub hallway: bool,
    pub rooms: Vec<RoomSpec>,
}

impl FloorProgram {
    /// Rooms including the hallway.
    pub fn room_count(&self) -> usize {
        self.rooms.len() + usize::from(self.hallway)
    }

    fn area(&self) -> f32 {
        self.rooms.iter().map(|r| r.area).sum()
    }

    fn count(&self, ty: RoomType) -> usize {
        self.rooms.iter().filter(|r| r.ty == ty).count()
    }
}

/// A target area for a room of type `ty`; `first` marks the main bedroom.
pub fn target_area(rng: &mut ChaCha8Rng, ty: RoomType, first: bool) -> f32 {
    let (lo, hi) = match ty {
        RoomType::LivingRoom => (18.0, 30.0),
        RoomType::Kitchen => (9.0, 15.0),
        RoomType::DiningRoom => (9.0, 14.0),
        RoomType::Bedroom if first => (13.0, 18.0),
        RoomType::Bedroom => (9.0, 14.0),
        RoomType::Bathroom => (4.5, 7.5),
        RoomType::Office => (7.0, 11.0),
        RoomType::Laundry => (4.0, 6.5),
        RoomType::Storage => (3.5, 5.5),
        RoomType::Hallway | RoomType::Other => (5.0, 8.0),
    };
    rng.random_range(lo..hi)
}

/// Draw the number of floors and rooms and distribute room types over floors.
pub fn draw_program(rng: &mut ChaCha8Rng, cfg: &ProceduralConfig) -> Vec<FloorProgram> {
    let mut total = rng.random_range(cfg.rooms.min..=cfg.rooms.max);
    let floors = match cfg.floors {
        Some(f) => f,
        None => {
            let max_floors = (cfg.rooms.max / 3).clamp(1, 3);
            let roll: f32 = rng.random();
            let f = if total >= 9 && roll < 0.2 {
                3
            } else if total >= 6 && roll < 0.55 {
                2
            } else {
                1
            };
            f.min(max_floors)
        }
    };
    total = total.max(3 * floors).min(cfg.rooms.max);
    let mut program: Vec<FloorProgram> = Vec::new();
    if floors == 1 {
        let hallway = total >= 7 || (total >= 5 && rng.random_bool(0.5));
        let mut rooms = vec![RoomType::LivingRoom];
        let base_left = total as usize - usize::from(hallway) - 1;
        if base_left >= 3 {
            rooms.push(RoomType::Kitchen);
        }
        rooms.push(RoomType::Bedroom);
        rooms.push(RoomType::Bathroom);
        let mut fp = FloorProgram {
            hallway,
            rooms: specs(rng, &rooms),
        };
        while fp.room_count() < total as usize {
            let ty = extra_type(rng, &fp, true, true);
            let first = ty == RoomType::Bedroom && fp.count(RoomType::Bedroom) == 0;
            fp.rooms.push(RoomSpec {
                ty,
                area: target_area(rng, ty, first),
            });
        }
        program.push(fp);
        return program;
    }
    for k in 0..floors {
        let rooms = if k == 0 {
            vec![RoomType::LivingRoom, RoomType::Kitchen]
        } else {
            vec![RoomType::Bedroom, RoomType::Bathroom]
        };
        program.push(FloorProgram {
            hallway: true,
            rooms: specs(rng, &rooms),
        });
    }
    let mut count: usize = program.iter().map(|f| f.room_count()).sum();
    while count < total as usize {
        // The floor with the least room area gets the next room, which keeps
        // floors (sharing one footprint) similarly full.
        let k = (0..program.len())
            .min_by(|&a, &b| program[a].area().total_cmp(&program[b].area()))
            .unwrap_or(0);
        let ty = extra_type(rng, &program[k], k == 0, false);
        let first = ty == RoomType::Bedroom && program.iter().all(|f| f.count(RoomType::Bedroom) == 0);
        program[k].rooms.push(RoomSpec {
            ty,
            area: target_area(rng, ty, first),
        });
        count += 1;
    }
    program
}

fn specs(rng: &mut ChaCha8Rng, types: &[RoomType]) -> Vec<RoomSpec> {
    let mut seen_bedroom = false;
    types
        .iter()
        .map(|&ty| {
            let first = ty == RoomType::Bedroom && !seen_bedroom;
            seen_bedroom |= ty == RoomType::Bedroom;
            RoomSpec {
                ty,
                area: target_area(rng, ty, first),
            }
        })
        .collect()
}

/// The next extra room for a floor, weighted by what homes usually have.
pub fn extra_type(rng: &mut ChaCha8Rng, fp: &FloorProgram, ground: bool, single: bool) -> RoomType {
    use RoomType::*;
    let beds = fp.count(Bedroom);
    let baths = fp.count(Bathroom);
    let mut pool: Vec<(RoomType, f32)> = Vec::new();
    let mut add = |ty: RoomType, w: f32, ok: bool| {
        if ok {
            pool.push((ty, w));
        }
    };
    if ground {
        add(DiningRoom, 2.0, fp.count(DiningRoom) == 0);
        add(Bathroom, 1.5, baths < 1 + usize::from(single && beds >= 3));
        add(Office, 1.0, fp.count(Office) < 1);
        add(Laundry, 0.6, fp.count(Laundry) == 0);
        add(Storage, 0.4, fp.count(Storage) == 0);
        add(Bedroom, if single { 3.0 } else { 0.8 }, true);
        add(Kitchen, 5.0, fp.count(Kitchen) == 0);
    } else {
        add(Bedroom, 3.0, true);
        add(Bathroom, 1.2, baths < 2 && baths < beds);
        add(Office, 1.0, fp.count(Office) < 1);
        add(Storage, 0.4, fp.count(Storage) == 0);
        add(Laundry, 0.3, fp.count(Laundry) == 0);
    }
    let total: f32 = pool.iter().map(|p| p.1).sum();
    let mut roll = rng.random_range(0.0..total);
    for &(ty, w) in &pool {
        if roll < w {
            return ty;
        }
        roll -= w;
    }
    Bedroom
}
