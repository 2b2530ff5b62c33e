//! Doors and windows.
//!
//! Doors join rooms so that every room is reachable: a minimum spanning tree
//! over the room adjacency graph, with edge weights that encode how homes are
//! organised (rooms open onto the hallway; bathrooms only onto the hallway or
//! a bedroom; kitchen, dining and living room flow into each other), plus a
//! few extra doors between day rooms. The ground floor gets an exterior door
//! (hallway end, else living room or kitchen); exterior walls get windows.

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::layout::PlanRoom;
use super::walls::Segment;
use crate::scene::category::RoomType;
use crate::scene::model::OpeningKind;

/// An opening on a segment, in absolute plan coordinates along its axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlacedOpening {
    pub segment: usize,
    pub kind: OpeningKind,
    pub u0: f32,
    pub u1: f32,
    pub bottom: f32,
    pub top: f32,
}

/// Distance kept between a door and the end of its wall segment, on top of
/// half the wall thickness (room for the frame and the meeting wall).
const END_MARGIN: f32 = 0.15;

/// How much a door between rooms of types `a` and `b` is avoided (lower is
/// preferred; `None` = never). `shared_bath`: the floor has one bathroom,
/// which should then open onto a common room rather than a bedroom.
fn pair_weight(a: RoomType, b: RoomType, shared_bath: bool) -> Option<f32> {
    use RoomType::*;
    let (a, b) = if a <= b { (a, b) } else { (b, a) };
    let w = match (a, b) {
        (Bedroom, Bathroom) if shared_bath => 5.0,
        (_, Hallway) | (Hallway, _) => 1.0,
        (LivingRoom, Kitchen) | (LivingRoom, DiningRoom) | (Kitchen, DiningRoom) => 1.3,
        (Kitchen, Laundry) | (Kitchen, Storage) => 2.0,
        (Bedroom, Bathroom) => 2.5,
        (LivingRoom, Office) | (LivingRoom, Bedroom) | (Bedroom, Office) => 3.0,
        (LivingRoom, Bathroom) => 4.0,
        (LivingRoom, _) | (DiningRoom, _) => 4.5,
        (Kitchen, Bathroom) => return None,
        (Bathroom, Bathroom) => return None,
        _ => 6.0,
    };
    Some(w)
}

/// Where on `seg` a door of width `dw` may start, avoiding `blocked` spans.
fn door_start(rng: &mut ChaCha8Rng, seg: &Segment, dw: f32, thickness: f32, blocked: &[(f32, f32)]) -> Option<f32> {
    let lo = seg.lo + thickness * 0.5 + END_MARGIN;
    let hi = seg.hi - thickness * 0.5 - END_MARGIN - dw;
    if hi < lo {
        return None;
    }
    let free = |s: f32| blocked.iter().all(|&(b0, b1)| s + dw <= b0 || s >= b1);
    for attempt in 0..16 {
        let s = match attempt {
            0..=5 => {
                // homes put doors near a corner more often than centred
                let jitter = rng.random_range(0.0..0.3f32).min(hi - lo);
                if rng.random_bool(0.5) { lo + jitter } else { hi - jitter }
            }
            _ => rng.random_range(lo..=hi),
        };
        let s = (s / 0.05).round() * 0.05;
        let s = s.clamp(lo, hi);
        if free(s) {
            return Some(s);
        }
    }
    // Scan as a last resort, so a door that fits is always found.
    let mut s = lo;
    while s <= hi {
        if free(s) {
            return Some(s);
        }
        s += 0.05;
    }
    None
}

fn find(parent: &mut [usize], i: usize) -> usize {
    let mut r = i;
    while parent[r] != r {
        r = parent[r];
    }
    let mut k = i;
    while parent[k] != r {
        let next = parent[k];
        parent[k] = r;
        k = next;
    }
    r
}

/// Doors of one floor. `blocked(seg)` gives spans of a segment where no door
/// may go (stairs). `None` if the rooms cannot all be joined.
pub fn place_doors(
    rng: &mut ChaCha8Rng,
    rooms: &[PlanRoom],
    segs: &[Segment],
    thickness: f32,
    exterior_door: bool,
    blocked: &dyn Fn(&Segment) -> Vec<(f32, f32)>,
) -> Option<Vec<PlacedOpening>> {
    let mut candidates: Vec<(f32, usize)> = Vec::new();
    let shared_bath = rooms.iter().filter(|r| r.ty == RoomType::Bathroom).count() == 1;
    for (si, s) in segs.iter().enumerate() {
        if let Some(b) = s.b
            && let Some(w) = pair_weight(rooms[s.a].ty, rooms[b].ty, shared_bath)
        {
            candidates.push((w + rng.random_range(0.0..0.4), si));
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut parent: Vec<usize> = (0..rooms.len()).collect();
    let mut doors = Vec::new();
    let mut used = vec![false; segs.len()];
    let make_door = |rng: &mut ChaCha8Rng, si: usize, exterior: bool| -> Option<PlacedOpening> {
        let seg = &segs[si];
        let dw = if exterior {
            rng.random_range(0.9..1.0f32)
        } else {
            rng.random_range(0.8..0.92f32)
        };
        let dw = (dw / 0.05).round() * 0.05;
        let start = door_start(rng, seg, dw, thickness, &blocked(seg))?;
        let top = if exterior {
            2.1
        } else {
            (rng.random_range(2.0..2.1f32) / 0.05).round() * 0.05
        };
        Some(PlacedOpening {
            segment: si,
            kind: OpeningKind::Door,
            u0: start,
            u1: start + dw,
            bottom: 0.0,
            top,
        })
    };
    for &(_, si) in &candidates {
        let s = &segs[si];
        let b = s.b.unwrap_or(s.a);
        let (ra, rb) = (find(&mut parent, s.a), find(&mut parent, b));
        if ra == rb {
            continue;
        }
        if let Some(door) = make_door(rng, si, false) {
            parent[ra] = rb;
            used[si] = true;
            doors.push(door);
        }
    }
    let root = find(&mut parent, 0);
    if (0..rooms.len()).any(|i| find(&mut parent, i) != root) {
        return None;
    }
    // Extra doors between day rooms make loops, as real homes have.
    for &(_, si) in &candidates {
        let s = &segs[si];
        let Some(b) = s.b else { continue };
        use RoomType::*;
        let day = |t: RoomType| matches!(t, LivingRoom | Kitchen | DiningRoom | Hallway);
        let (ta, tb) = (rooms[s.a].ty, rooms[b].ty);
        let extra = day(ta) && day(tb) && !(ta == Hallway && tb == Hallway);
        if !used[si]
            && extra
            && rng.random_bool(0.6)
            && let Some(door) = make_door(rng, si, false)
        {
            used[si] = true;
            doors.push(door);
        }
    }
    if exterior_door {
        let prefer = [
            RoomType::Hallway,
            RoomType::LivingRoom,
            RoomType::Kitchen,
            RoomType::DiningRoom,
        ];
        let mut placed = false;
        for ty in prefer {
            let mut outside: Vec<usize> = (0..segs.len())
                .filter(|&si| segs[si].b.is_none() && rooms[segs[si].a].ty == ty)
                .collect();
            // a hallway's front door goes in its end wall
            outside.sort_by(|&x, &y| segs[x].length().total_cmp(&segs[y].length()));
            if ty != RoomType::Hallway {
                outside.shuffle(rng);
            }
            for si in outside {
                if let Some(door) = make_door(rng, si, true) {
                    doors.push(door);
                    placed = true;
                    break;
                }
            }
            if placed {
                break;
            }
        }
        if !placed {
            return None;
        }
    }
    Some(doors)
}

/// Windows on the exterior walls, clear of exterior doors.
pub fn place_windows(
    rng: &mut ChaCha8Rng,
    rooms: &[PlanRoom],
    segs: &[Segment],
    thickness: f32,
    doors: &[PlacedOpening],
    wall_height: f32,
) -> Vec<PlacedOpening> {
    let mut out = Vec::new();
    for (si, seg) in segs.iter().enumerate() {
        if seg.b.is_some() {
            continue;
        }
        let ty = rooms[seg.a].ty;
        if matches!(ty, RoomType::Storage) || (ty == RoomType::Hallway && rng.random_bool(0.5)) {
            continue;
        }
        let usable = seg.length() - thickness - 0.6;
        if usable < 0.6 {
            continue;
        }
        let (ww, bottom, top) = match ty {
            RoomType::Bathroom | RoomType::Laundry => (0.6, 1.4, 2.0),
            _ => (
                rng.random_range(0.9..1.5f32).min(usable),
                0.85,
                2.05f32.min(wall_height - 0.3),
            ),
        };
        let ww = ((ww / 0.05).round() * 0.05).max(0.6);
        let count = ((usable / (ww + 1.6)).floor() as usize).clamp(1, 3);
        let pitch = (seg.length()) / count as f32;
        for k in 0..count {
            let mid = seg.lo + pitch * (k as f32 + 0.5);
            let (u0, u1) = (mid - ww * 0.5, mid + ww * 0.5);
            let clash = doors
                .iter()
                .any(|d| d.segment == si && u0 < d.u1 + 0.3 && d.u0 - 0.3 < u1);
            if !clash && u0 >= seg.lo + thickness * 0.5 + 0.2 && u1 <= seg.hi - thickness * 0.5 - 0.2 {
                out.push(PlacedOpening {
                    segment: si,
                    kind: OpeningKind::Window,
                    u0,
                    u1,
                    bottom,
                    top,
                });
            }
        }
    }
    out
}
