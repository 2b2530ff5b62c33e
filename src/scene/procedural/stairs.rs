//! Straight staircases in the hallway.
//!
//! A stair runs along one long wall of the hallway with a clear landing of
//! [`LANDING`] metres in front of its bottom step (on the lower floor) and
//! beyond its top step (on the upper floor); the rest of the hallway's width
//! stays free for walking past it. With three floors the second stair runs
//! along the opposite wall over the same stretch, climbing the other way (a
//! scissor arrangement), so the middle floor keeps a corridor between the
//! stairwell below and the stair above.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::layout::LANDING;
use super::rect::{Rect, snap};
use crate::scene::model::Stair;

/// Extra hallway length at each end of a flight, so that a room beside the
/// landing still gets a door onto the hallway.
pub const DOOR_BESIDE_LANDING: f32 = 0.35;

/// Size of one flight, drawn before the layout so the hallway can fit it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StairDims {
    pub width: f32,
    pub run: f32,
    pub rise: f32,
    pub steps: u32,
}

/// Draw a flight for floor-to-floor height `rise`: steps of 15-18 cm, a
/// slope of 31-36 degrees, 0.9-1.05 m wide.
pub fn draw_dims(rng: &mut ChaCha8Rng, rise: f32) -> StairDims {
    let lo = (rise / 0.18).ceil() as u32;
    let hi = (rise / 0.15).floor() as u32;
    let steps = ((rise / 0.17).round() as u32).clamp(lo, hi.max(lo));
    let angle = rng.random_range(31.0f32..36.0).to_radians();
    let run = snap(rise / angle.tan());
    let width = snap(rng.random_range(0.9..1.05));
    StairDims {
        width,
        run,
        rise,
        steps,
    }
}

/// Which long wall of the hallway a stair stands against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HallSide {
    South,
    North,
}

/// A placed stair with what the rest of the generator must keep clear.
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedStair {
    pub stair: Stair,
    pub side: HallSide,
    /// x-range of the flight along the hallway.
    pub x0: f32,
    pub x1: f32,
    /// The hallway stretch (full width) kept free of furniture on both floors.
    pub keep_clear: Rect,
}

impl PlacedStair {
    /// Whether this stair is on (or cut through) floor `k`.
    pub fn touches_floor(&self, k: usize) -> bool {
        self.stair.lower_floor == k || self.stair.upper_floor == k
    }

    /// A point on clear floor by the stair on floor `k` (before the bottom
    /// step on the lower floor, beyond the top step on the upper floor).
    pub fn landing_point(&self, k: usize) -> Option<[f32; 2]> {
        let d = self.stair.direction();
        if k == self.stair.lower_floor {
            let b = self.stair.bottom;
            Some([b[0] - d[0] * 0.5, b[1] - d[1] * 0.5])
        } else if k == self.stair.upper_floor {
            let t = self.stair.top();
            Some([t[0] + d[0] * 0.5, t[1] + d[1] * 0.5])
        } else {
            None
        }
    }
}

/// Place one flight per pair of adjacent floors in the hallway `hall`.
/// `None` if the hallway is too short.
pub fn place_stairs(
    rng: &mut ChaCha8Rng,
    hall: Rect,
    dims: &StairDims,
    floors: usize,
    thickness: f32,
) -> Option<Vec<PlacedStair>> {
    // beyond each landing, room for a door in the hallway's side walls
    let lo = hall.x0 + thickness * 0.5 + LANDING + DOOR_BESIDE_LANDING;
    let hi = hall.x1 - thickness * 0.5 - LANDING - DOOR_BESIDE_LANDING - dims.run;
    if hi < lo {
        return None;
    }
    let x0 = snap(rng.random_range(lo..=hi)).clamp(lo, hi);
    let x1 = x0 + dims.run;
    let up_east = rng.random_bool(0.5);
    let first_south = rng.random_bool(0.5);
    let offset = thickness * 0.5 + 0.03 + dims.width * 0.5;
    let keep_clear = Rect::new(x0 - LANDING - 0.1, hall.y0, x1 + LANDING + 0.1, hall.y1);
    let mut out = Vec::new();
    for lower in 0..floors.saturating_sub(1) {
        let side = if (lower % 2 == 0) == first_south {
            HallSide::South
        } else {
            HallSide::North
        };
        let y = match side {
            HallSide::South => hall.y0 + offset,
            HallSide::North => hall.y1 - offset,
        };
        let east = up_east == (lower % 2 == 0);
        let (bx, yaw) = if east { (x0, 0.0) } else { (x1, std::f32::consts::PI) };
        out.push(PlacedStair {
            stair: Stair {
                id: format!("stair_{lower}"),
                lower_floor: lower,
                upper_floor: lower + 1,
                bottom: [bx, y],
                yaw,
                width: dims.width,
                run: dims.run,
                rise: dims.rise,
                steps: dims.steps,
            },
            side,
            x0,
            x1,
            keep_clear,
        });
    }
    Some(out)
}
