//! Furniture placement by room type.
//!
//! Each room type has a recipe ([`recipes`]): the pieces it must have (a bed
//! in a bedroom, toilet in a bathroom, sofa facing a TV in a living room,
//! ...) and optional ones drawn with the configured clutter. Pieces stand
//! against walls with their back to the wall, or around a table, and are
//! accepted by [`space::Space`] only if the room stays walkable.

pub mod recipes;
pub mod space;

use rand::Rng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::rect::Rect;
use space::{Facing, Frame};

/// Frames on the room's walls where a piece `along` wide could stand with its
/// back to the wall: both corners of every wall plus `random` spots, shuffled.
pub fn wall_spots(rng: &mut ChaCha8Rng, clear: &Rect, along: f32, random: usize) -> Vec<Frame> {
    let mut out = Vec::new();
    let walls = [
        (Facing::PosY, clear.x0, clear.x1, clear.y0),
        (Facing::NegY, clear.x0, clear.x1, clear.y1),
        (Facing::PosX, clear.y0, clear.y1, clear.x0),
        (Facing::NegX, clear.y0, clear.y1, clear.x1),
    ];
    for (facing, lo, hi, c) in walls {
        let (lo, hi) = (lo + along * 0.5, hi - along * 0.5);
        if hi < lo {
            continue;
        }
        let mut us = vec![lo, hi];
        for _ in 0..random {
            us.push(rng.random_range(lo..=hi));
        }
        for u in us {
            let back = if facing.along_x() { [u, c] } else { [c, u] };
            out.push(Frame { back, facing });
        }
    }
    out.shuffle(rng);
    out
}

/// `x` jittered by up to `frac` of itself, rounded to centimetres.
pub fn jitter(rng: &mut ChaCha8Rng, x: f32, frac: f32) -> f32 {
    let v = x * (1.0 + rng.random_range(-frac..=frac));
    (v * 100.0).round() / 100.0
}
