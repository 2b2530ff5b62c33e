//! The building: floors with per-room patterns, ceilings, walls cut around
//! their openings, door and window frames, stairs, stairwell holes and the
//! ground outside. All of it has instance id 0; a stair's steps carry its
//! stair id for the stair layer.

use glam::Vec3;

use super::mesh::{MeshBuilder, Obb};
use super::palette::{self, FloorPattern};
use super::polygon::{self, Convex};
use crate::scene::{Floor, OpeningKind, RoomType, Scene, Wall};

/// Frame members: width along the wall, how far they stand proud of each
/// wall face.
const FRAME_WIDTH: f32 = 0.06;
const FRAME_PROUD: f32 = 0.015;
/// Two wall ends closer than this are one corner.
const CORNER_EPS: f32 = 0.02;

pub(crate) fn add_structure(b: &mut MeshBuilder, scene: &Scene) {
    for (f, floor) in scene.floors.iter().enumerate() {
        let holes_below: Vec<Convex> = scene
            .stairs
            .iter()
            .filter(|s| s.upper_floor == f)
            .map(|s| s.footprint().to_vec())
            .collect();
        let holes_above: Vec<Convex> = scene
            .stairs
            .iter()
            .filter(|s| s.lower_floor == f)
            .map(|s| s.footprint().to_vec())
            .collect();
        for room in &floor.rooms {
            if room.polygon.len() < 3 {
                continue;
            }
            let pieces = cut_holes(&room.polygon, &holes_below);
            b.begin();
            add_floor(b, &pieces, floor.elevation, palette::floor_pattern(room.room_type));
            b.end();
            let pieces = cut_holes(&room.polygon, &holes_above);
            b.begin();
            let z = floor.elevation + floor.ceiling_height;
            for piece in &pieces {
                let p: Vec<Vec3> = piece.iter().map(|q| Vec3::new(q[0], q[1], z)).collect();
                b.polygon(&p, -Vec3::Z, palette::CEILING, 0);
            }
            b.end();
        }
        for wall in &floor.walls {
            b.begin();
            add_wall(b, floor, wall);
            b.end();
        }
    }
    for (si, stair) in scene.stairs.iter().enumerate() {
        let (Some(lower), Some(upper)) = (scene.floors.get(stair.lower_floor), scene.floors.get(stair.upper_floor))
        else {
            continue;
        };
        b.begin();
        let first = b.triangle_count();
        add_stair(b, stair, lower.elevation);
        b.mark_stair(first, si);
        add_stairwell_sides(b, stair, lower.elevation + lower.ceiling_height, upper.elevation);
        b.end();
    }
    add_ground(b, scene);
}

/// Triangulate a room polygon and remove stairwell footprints from it.
fn cut_holes(room: &[[f32; 2]], holes: &[Convex]) -> Vec<Convex> {
    let mut pieces: Vec<Convex> = polygon::triangulate(room).into_iter().map(|t| t.to_vec()).collect();
    for hole in holes {
        let mut hole = hole.clone();
        if polygon::signed_area(&hole) < 0.0 {
            hole.reverse();
        }
        pieces = pieces.iter().flat_map(|p| polygon::subtract_convex(p, &hole)).collect();
    }
    pieces
}

fn add_floor(b: &mut MeshBuilder, pieces: &[Convex], z: f32, pattern: FloorPattern) {
    for piece in pieces {
        match pattern {
            FloorPattern::Plain(c) => lay(b, piece, z, c),
            FloorPattern::Tiles { size, a, b: c2 } => {
                let [lo, hi] = polygon::bounds(piece);
                let (ix0, ix1) = ((lo[0] / size).floor() as i64, (hi[0] / size).ceil() as i64);
                let (iy0, iy1) = ((lo[1] / size).floor() as i64, (hi[1] / size).ceil() as i64);
                for ix in ix0..ix1 {
                    for iy in iy0..iy1 {
                        let (x0, x1) = (ix as f32 * size, (ix + 1) as f32 * size);
                        let (y0, y1) = (iy as f32 * size, (iy + 1) as f32 * size);
                        let mut cell = polygon::clip_half_plane(piece, [x0, 0.0], [x0, 1.0], false);
                        cell = polygon::clip_half_plane(&cell, [x1, 0.0], [x1, 1.0], true);
                        cell = polygon::clip_half_plane(&cell, [0.0, y0], [1.0, y0], true);
                        cell = polygon::clip_half_plane(&cell, [0.0, y1], [1.0, y1], false);
                        let colour = if (ix + iy).rem_euclid(2) == 0 { a } else { c2 };
                        lay(b, &cell, z, colour);
                    }
                }
            }
            FloorPattern::Planks { width, a, b: c2 } => {
                let [lo, hi] = polygon::bounds(piece);
                let (iy0, iy1) = ((lo[1] / width).floor() as i64, (hi[1] / width).ceil() as i64);
                for iy in iy0..iy1 {
                    let (y0, y1) = (iy as f32 * width, (iy + 1) as f32 * width);
                    let mut strip = polygon::clip_half_plane(piece, [0.0, y0], [1.0, y0], true);
                    strip = polygon::clip_half_plane(&strip, [0.0, y1], [1.0, y1], false);
                    let colour = if iy.rem_euclid(2) == 0 { a } else { c2 };
                    lay(b, &strip, z, colour);
                }
            }
        }
    }
}

fn lay(b: &mut MeshBuilder, piece: &[[f32; 2]], z: f32, colour: [u8; 3]) {
    if piece.len() < 3 || polygon::signed_area(piece).abs() < 1e-7 {
        return;
    }
    let p: Vec<Vec3> = piece.iter().map(|q| Vec3::new(q[0], q[1], z)).collect();
    b.polygon(&p, Vec3::Z, colour, 0);
}

/// The room type on each side of a wall at distance `u` along it:
/// (right of a->b, left of a->b).
fn sides(floor: &Floor, wall: &Wall, u: f32) -> (Option<RoomType>, Option<RoomType>) {
    let len = wall.length().max(1e-6);
    let d = [(wall.b[0] - wall.a[0]) / len, (wall.b[1] - wall.a[1]) / len];
    let n = [-d[1], d[0]];
    let off = wall.thickness * 0.5 + 0.05;
    let at = |s: f32| {
        let p = [
            wall.a[0] + d[0] * u + n[0] * off * s,
            wall.a[1] + d[1] * u + n[1] * off * s,
        ];
        floor
            .rooms
            .iter()
            .find(|r| polygon::contains(&r.polygon, p))
            .map(|r| r.room_type)
    };
    (at(-1.0), at(1.0))
}

/// How far to extend a wall end so it closes the corner with another wall
/// ending at the same point.
fn end_extension(floor: &Floor, wall: &Wall, end: [f32; 2]) -> f32 {
    let near = |p: [f32; 2]| (p[0] - end[0]).abs() < CORNER_EPS && (p[1] - end[1]).abs() < CORNER_EPS;
    let meets = floor
        .walls
        .iter()
        .any(|w| !std::ptr::eq(w, wall) && (near(w.a) || near(w.b)));
    if meets { wall.thickness * 0.5 } else { 0.0 }
}

fn add_wall(b: &mut MeshBuilder, floor: &Floor, wall: &Wall) {
    let len = wall.length();
    if len < 1e-4 || wall.thickness <= 0.0 || wall.height <= 0.0 {
        return;
    }
    let dir = Vec3::new((wall.b[0] - wall.a[0]) / len, (wall.b[1] - wall.a[1]) / len, 0.0);
    let yaw = dir.y.atan2(dir.x);
    let a = Vec3::new(wall.a[0], wall.a[1], floor.elevation);
    let (h, t) = (wall.height, wall.thickness);
    let ext_a = end_extension(floor, wall, wall.a);
    let ext_b = end_extension(floor, wall, wall.b);

    let mut openings: Vec<_> = wall
        .openings
        .iter()
        .map(|o| {
            (
                o.kind,
                o.start.clamp(0.0, len),
                o.end.clamp(0.0, len),
                o.bottom.clamp(0.0, h),
                o.top.clamp(0.0, h),
            )
        })
        .filter(|o| o.2 - o.1 > 1e-3 && o.4 - o.3 > 1e-3)
        .collect();
    openings.sort_by(|x, y| x.1.total_cmp(&y.1));

    let piece = |b: &mut MeshBuilder, u0: f32, u1: f32, h0: f32, h1: f32| {
        if u1 - u0 < 1e-4 || h1 - h0 < 1e-4 {
            return;
        }
        let mid = ((u0 + u1) * 0.5).clamp(0.0, len);
        let (right, left) = sides(floor, wall, mid);
        let (cr, cl) = (palette::wall_colour(right), palette::wall_colour(left));
        let reveal = palette::mix(cr, cl, 0.5);
        let centre = a + dir * ((u0 + u1) * 0.5) + Vec3::Z * ((h0 + h1) * 0.5);
        let obb = Obb {
            centre,
            half: Vec3::new((u1 - u0) * 0.5, t * 0.5, (h1 - h0) * 0.5),
            yaw,
        };
        b.cuboid_faces(obb, [reveal, reveal, cr, cl, reveal, palette::CEILING], 0);
    };

    let mut cursor = -ext_a;
    for &(_, s, e, bottom, top) in &openings {
        if s > cursor {
            piece(b, cursor, s, 0.0, h);
        }
        let s0 = s.max(cursor);
        if e > s0 {
            piece(b, s0, e, 0.0, bottom);
            piece(b, s0, e, top, h);
        }
        cursor = cursor.max(e);
    }
    piece(b, cursor, len + ext_b, 0.0, h);

    for &(kind, s, e, bottom, top) in &openings {
        add_frame(b, a, dir, yaw, t, h, kind, [s, e, bottom, top]);
    }
}

/// Trim around an opening: jambs and a head for doors; a full frame, a sill
/// and a cross of glazing bars for windows.
#[allow(clippy::too_many_arguments)]
fn add_frame(b: &mut MeshBuilder, a: Vec3, dir: Vec3, yaw: f32, t: f32, h: f32, kind: OpeningKind, o: [f32; 4]) {
    let [s, e, bottom, top] = o;
    let w = FRAME_WIDTH;
    let depth = t * 0.5 + FRAME_PROUD;
    let colour = match kind {
        OpeningKind::Door => palette::DOOR_FRAME,
        OpeningKind::Window => palette::WINDOW_FRAME,
    };
    let part = |b: &mut MeshBuilder, u0: f32, u1: f32, h0: f32, h1: f32, half_depth: f32| {
        let (h0, h1) = (h0.max(0.0), h1.min(h));
        if u1 - u0 < 1e-4 || h1 - h0 < 1e-4 {
            return;
        }
        let centre = a + dir * ((u0 + u1) * 0.5) + Vec3::Z * ((h0 + h1) * 0.5);
        b.cuboid(
            Obb {
                centre,
                half: Vec3::new((u1 - u0) * 0.5, half_depth, (h1 - h0) * 0.5),
                yaw,
            },
            colour,
            0,
        );
    };
    let head_top = (top + w).min(h);
    part(
        b,
        s - w,
        s,
        bottom - if kind == OpeningKind::Window { w } else { 0.0 },
        head_top,
        depth,
    );
    part(
        b,
        e,
        e + w,
        bottom - if kind == OpeningKind::Window { w } else { 0.0 },
        head_top,
        depth,
    );
    part(b, s - w, e + w, top, head_top, depth);
    if kind == OpeningKind::Window {
        part(b, s - w - 0.03, e + w + 0.03, bottom - w, bottom, depth + 0.04);
        let (mu, mh) = ((s + e) * 0.5, (bottom + top) * 0.5);
        let bar = 0.025;
        part(b, mu - bar, mu + bar, bottom, top, 0.02);
        part(b, s, e, mh - bar, mh + bar, 0.02);
    }
}

fn add_stair(b: &mut MeshBuilder, stair: &crate::scene::Stair, elevation: f32) {
    if stair.steps == 0 || stair.run <= 0.0 || stair.width <= 0.0 {
        return;
    }
    let d = stair.direction();
    let dir = Vec3::new(d[0], d[1], 0.0);
    let tread = stair.run / stair.steps as f32;
    let riser = stair.rise / stair.steps as f32;
    let base = Vec3::new(stair.bottom[0], stair.bottom[1], elevation);
    for i in 0..stair.steps {
        let top = riser * (i + 1) as f32;
        let centre = base + dir * (tread * (i as f32 + 0.5)) + Vec3::Z * (top * 0.5);
        let obb = Obb {
            centre,
            half: Vec3::new(tread * 0.5, stair.width * 0.5, top * 0.5),
            yaw: stair.yaw,
        };
        let side = palette::scale(palette::STAIR, 0.9);
        b.cuboid_faces(obb, [palette::STAIR_NOSE, side, side, side, side, palette::STAIR], 0);
    }
}

/// The edge of the upper floor's slab around a stairwell, when the slab has
/// thickness (upper elevation above the lower ceiling).
fn add_stairwell_sides(b: &mut MeshBuilder, stair: &crate::scene::Stair, ceiling: f32, upper: f32) {
    if upper - ceiling < 1e-3 {
        return;
    }
    let fp = stair.footprint();
    let centre = Vec3::new(
        fp.iter().map(|p| p[0]).sum::<f32>() / 4.0,
        fp.iter().map(|p| p[1]).sum::<f32>() / 4.0,
        0.0,
    );
    for i in 0..4 {
        let (p, q) = (fp[i], fp[(i + 1) % 4]);
        let quad = [
            Vec3::new(p[0], p[1], ceiling),
            Vec3::new(q[0], q[1], ceiling),
            Vec3::new(q[0], q[1], upper),
            Vec3::new(p[0], p[1], upper),
        ];
        let mid = (quad[0] + quad[1]) * 0.5;
        let inward = Vec3::new(centre.x - mid.x, centre.y - mid.y, 0.0);
        b.polygon(&quad, inward, palette::CEILING, 0);
    }
}

/// Grass around the house, a little below the lowest floor, seen through
/// windows and doors to the outside.
fn add_ground(b: &mut MeshBuilder, scene: &Scene) {
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    let mut z = f32::INFINITY;
    for floor in &scene.floors {
        z = z.min(floor.elevation);
        for p in floor.rooms.iter().flat_map(|r| r.polygon.iter()) {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    if !z.is_finite() || !lo[0].is_finite() {
        return;
    }
    let m = 40.0;
    let z = z - 0.05;
    let quad = [
        Vec3::new(lo[0] - m, lo[1] - m, z),
        Vec3::new(hi[0] + m, lo[1] - m, z),
        Vec3::new(hi[0] + m, hi[1] + m, z),
        Vec3::new(lo[0] - m, hi[1] + m, z),
    ];
    b.begin();
    b.polygon(&quad, Vec3::Z, palette::GROUND, 0);
    b.end();
}
