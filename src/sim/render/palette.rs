//! Colours: per-room-type floors and walls, per-category materials, the
//! per-instance variation, and the fixed-light shading that makes edges and
//! corners read.

use glam::Vec3;

use crate::scene::RoomType;

/// Sky seen through windows where nothing is hit.
pub const BACKGROUND: [u8; 3] = [176, 206, 232];

/// Lambert shading with two fixed lights and an ambient term. The key light
/// comes from above and one side, the fill from the other, so the four wall
/// directions (0.73, 0.67, 0.79, 0.76 of the base colour for walls facing +x,
/// -x, +y, -y), floors (0.91) and ceilings (0.8) all differ.
pub fn shade(base: [u8; 3], n: Vec3) -> [u8; 3] {
    let key = Vec3::new(0.35, 0.55, 0.76).normalize();
    let fill = Vec3::new(-0.3, -0.9, 0.3).normalize();
    let k = if n.z < -0.5 {
        // ceilings and undersides: evenly lit, a little darker than floors
        0.8
    } else {
        0.62 + 0.32 * n.dot(key).max(0.0) + 0.16 * n.dot(fill).max(0.0)
    };
    base.map(|c| (c as f32 * k).round().clamp(0.0, 255.0) as u8)
}

/// Scale a colour's brightness.
pub fn scale(c: [u8; 3], k: f32) -> [u8; 3] {
    c.map(|x| (x as f32 * k).round().clamp(0.0, 255.0) as u8)
}

/// Mix two colours, `t` of `b`.
pub fn mix(a: [u8; 3], b: [u8; 3], t: f32) -> [u8; 3] {
    [0, 1, 2].map(|i| (a[i] as f32 * (1.0 - t) + b[i] as f32 * t).round() as u8)
}

/// A stable 32-bit hash (FNV-1a then a finaliser), for per-instance variation
/// and id colours; independent of Rust's randomised hasher.
pub fn hash32(bytes: &[u8]) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for &b in bytes {
        h ^= b as u32;
        h = h.wrapping_mul(0x0100_0193);
    }
    mix32(h)
}

/// Integer finaliser (from murmur3) so neighbouring ids get unrelated bits.
pub fn mix32(mut h: u32) -> u32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    h
}

/// Vary a colour by a hash: brightness within +-12 % and a tint of +-3 %, so
/// two chairs of one category still look like two objects.
pub fn vary(c: [u8; 3], h: u32) -> [u8; 3] {
    let f = |shift: u32| ((h >> shift) & 0xff) as f32 / 255.0 - 0.5;
    let k = 1.0 + 0.24 * f(0);
    [0usize, 1, 2].map(|i| {
        let tint = 1.0 + 0.06 * f(8 + 8 * i as u32);
        (c[i] as f32 * k * tint).round().clamp(0.0, 255.0) as u8
    })
}

/// Pick one of a few colours by a hash.
pub fn pick(options: &[[u8; 3]], h: u32) -> [u8; 3] {
    options[(h as usize >> 3) % options.len()]
}

/// How a room's floor is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FloorPattern {
    /// Square tiles of `size` metres alternating two colours.
    Tiles { size: f32, a: [u8; 3], b: [u8; 3] },
    /// Strips along x, `width` metres, alternating two colours.
    Planks { width: f32, a: [u8; 3], b: [u8; 3] },
    /// One colour.
    Plain([u8; 3]),
}

/// The floor of each room type: tiles in wet rooms, wood in living spaces,
/// carpet in bedrooms, concrete in storage.
pub fn floor_pattern(room: RoomType) -> FloorPattern {
    match room {
        RoomType::LivingRoom => FloorPattern::Planks {
            width: 0.18,
            a: [168, 116, 72],
            b: [150, 102, 62],
        },
        RoomType::DiningRoom => FloorPattern::Planks {
            width: 0.18,
            a: [130, 86, 52],
            b: [116, 76, 46],
        },
        RoomType::Hallway => FloorPattern::Planks {
            width: 0.15,
            a: [182, 148, 104],
            b: [166, 134, 94],
        },
        RoomType::Office => FloorPattern::Plain([112, 118, 128]),
        RoomType::Bedroom => FloorPattern::Plain([176, 160, 138]),
        RoomType::Kitchen => FloorPattern::Tiles {
            size: 0.45,
            a: [214, 210, 200],
            b: [150, 146, 140],
        },
        RoomType::Bathroom => FloorPattern::Tiles {
            size: 0.3,
            a: [226, 232, 236],
            b: [120, 156, 184],
        },
        RoomType::Laundry => FloorPattern::Tiles {
            size: 0.4,
            a: [200, 204, 206],
            b: [170, 174, 178],
        },
        RoomType::Storage => FloorPattern::Plain([140, 138, 132]),
        RoomType::Other => FloorPattern::Plain([160, 150, 130]),
    }
}

/// Wall paint seen from inside a room of this type.
pub fn wall_colour(room: Option<RoomType>) -> [u8; 3] {
    match room {
        Some(RoomType::LivingRoom) => [226, 216, 196],
        Some(RoomType::Kitchen) => [232, 228, 206],
        Some(RoomType::DiningRoom) => [214, 200, 182],
        Some(RoomType::Bedroom) => [200, 212, 222],
        Some(RoomType::Bathroom) => [206, 226, 228],
        Some(RoomType::Hallway) => [224, 222, 216],
        Some(RoomType::Office) => [214, 222, 204],
        Some(RoomType::Laundry) => [226, 226, 226],
        Some(RoomType::Storage) => [200, 198, 192],
        Some(RoomType::Other) => [220, 214, 204],
        None => [198, 190, 178],
    }
}

pub const CEILING: [u8; 3] = [236, 236, 232];
pub const DOOR_FRAME: [u8; 3] = [246, 244, 238];
pub const WINDOW_FRAME: [u8; 3] = [250, 250, 250];
pub const STAIR: [u8; 3] = [132, 94, 62];
pub const STAIR_NOSE: [u8; 3] = [96, 68, 46];
pub const GROUND: [u8; 3] = [110, 150, 86];
pub const WOOD: [u8; 3] = [140, 96, 60];
pub const DARK_WOOD: [u8; 3] = [92, 62, 40];
pub const PORCELAIN: [u8; 3] = [240, 240, 236];
pub const METAL: [u8; 3] = [168, 170, 176];
pub const BLACK: [u8; 3] = [28, 28, 32];
pub const SCREEN: [u8; 3] = [24, 34, 52];
pub const LEAF: [u8; 3] = [64, 138, 60];
pub const TERRACOTTA: [u8; 3] = [178, 92, 58];
pub const FABRICS: [[u8; 3]; 6] = [
    [92, 102, 132],
    [128, 62, 58],
    [86, 118, 92],
    [150, 140, 120],
    [70, 74, 80],
    [168, 120, 70],
];
pub const BEDDING: [[u8; 3]; 5] = [
    [76, 110, 170],
    [180, 80, 80],
    [96, 150, 110],
    [220, 200, 150],
    [150, 110, 170],
];
