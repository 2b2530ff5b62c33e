//! A quick spread of standing poses over a scene, for benchmarks, tests and
//! contact sheets. This is a heuristic (inside a room, clear of walls and
//! object footprints), not the ground-truth navigable map.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::camera::Pose;
use super::polygon;
use crate::scene::Scene;

/// Clearance kept from wall faces and object footprints, metres.
const CLEARANCE: f32 = 0.3;

fn segment_distance(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> f32 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (a[0] + dx * t - p[0], a[1] + dy * t - p[1]);
    (qx * qx + qy * qy).sqrt()
}

/// Is a standing camera at plan point `p` on `floor` clear of walls, objects
/// and stairwells?
pub fn is_clear(scene: &Scene, floor: usize, p: [f32; 2]) -> bool {
    let Some(f) = scene.floors.get(floor) else { return false };
    if !f.rooms.iter().any(|r| polygon::contains(&r.polygon, p)) {
        return false;
    }
    if f.walls
        .iter()
        .any(|w| segment_distance(p, w.a, w.b) < w.thickness * 0.5 + CLEARANCE)
    {
        return false;
    }
    let blocked = f.objects.iter().any(|o| {
        let fp = o.footprint();
        polygon::contains(&fp, p) || (0..4).any(|i| segment_distance(p, fp[i], fp[(i + 1) % 4]) < CLEARANCE)
    });
    if blocked {
        return false;
    }
    // no standing in a stairwell or on a stair
    !scene.stairs.iter().any(|s| {
        (s.upper_floor == floor || s.lower_floor == floor) && {
            let fp = s.footprint();
            polygon::contains(&fp, p) || (0..4).any(|i| segment_distance(p, fp[i], fp[(i + 1) % 4]) < CLEARANCE)
        }
    })
}

fn centroid(poly: &[[f32; 2]]) -> [f32; 2] {
    let n = poly.len() as f32;
    [
        poly.iter().map(|p| p[0]).sum::<f32>() / n,
        poly.iter().map(|p| p[1]).sum::<f32>() / n,
    ]
}

/// `count` standing poses spread over every floor's rooms (rooms drawn in
/// proportion to area), looking roughly across their room, deterministic
/// for `seed`. Fewer are returned if the
/// scene has almost no clear floor.
pub fn viewpoints(scene: &Scene, count: usize, seed: u64) -> Vec<Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rooms: Vec<(usize, &Vec<[f32; 2]>, f32)> = scene
        .floors
        .iter()
        .enumerate()
        .flat_map(|(k, f)| {
            f.rooms
                .iter()
                .map(move |r| (k, &r.polygon, polygon::signed_area(&r.polygon).abs()))
        })
        .filter(|r| r.1.len() >= 3 && r.2 > 0.0)
        .collect();
    let total: f32 = rooms.iter().map(|r| r.2).sum();
    let mut out = Vec::with_capacity(count);
    if rooms.is_empty() {
        return out;
    }
    let mut tries = 0;
    while out.len() < count && tries < count * 400 {
        tries += 1;
        let mut pick = rng.random::<f32>() * total;
        let mut chosen = &rooms[rooms.len() - 1];
        for r in &rooms {
            if pick < r.2 {
                chosen = r;
                break;
            }
            pick -= r.2;
        }
        let [lo, hi] = polygon::bounds(chosen.1);
        let p = [rng.random_range(lo[0]..=hi[0]), rng.random_range(lo[1]..=hi[1])];
        if !polygon::contains(chosen.1, p) || !is_clear(scene, chosen.0, p) {
            continue;
        }
        // look roughly across the room (towards its centre, +-70 degrees),
        // as an agent exploring it would
        let c = centroid(chosen.1);
        let to_centre = (c[1] - p[1]).atan2(c[0] - p[0]);
        let yaw = to_centre + rng.random_range(-1.2f32..1.2);
        if let Some(pose) = Pose::standing(scene, chosen.0, p[0], p[1], yaw) {
            out.push(pose);
        }
    }
    out
}

/// Does a wall segment (ignoring its openings) cross the plan segment p-q?
fn wall_between(scene: &Scene, floor: usize, p: [f32; 2], q: [f32; 2]) -> bool {
    let cross = |o: [f32; 2], a: [f32; 2], b: [f32; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    scene.floors[floor].walls.iter().any(|w| {
        let (d1, d2) = (cross(w.a, w.b, p), cross(w.a, w.b, q));
        let (d3, d4) = (cross(p, q, w.a), cross(p, q, w.b));
        (d1 > 0.0) != (d2 > 0.0) && (d3 > 0.0) != (d4 > 0.0)
    })
}

/// A standing pose on the object's floor that looks at object `index` (in
/// `Scene::objects()` order) from in front of it (its local +y side), 1.4 to
/// 3 m away in the object's room with no wall between, tilted down a little
/// for low objects. `None` if no clear spot sees it.
pub fn looking_at(scene: &Scene, index: usize) -> Option<Pose> {
    let (floor, object) = scene.objects().nth(index)?;
    let front = object.yaw + std::f32::consts::FRAC_PI_2;
    let reach = 0.5 * object.size[0].max(object.size[1]);
    let centre = [object.center[0], object.center[1]];
    let room = scene.floors[floor]
        .rooms
        .iter()
        .find(|r| polygon::contains(&r.polygon, centre))?;
    for distance in [1.6f32, 2.0, 2.5, 1.3, 3.0] {
        for turn in [0.0f32, 0.35, -0.35, 0.7, -0.7, 1.05, -1.05] {
            let a = front + turn;
            let d = distance + reach;
            let p = [object.center[0] + d * a.cos(), object.center[1] + d * a.sin()];
            if !polygon::contains(&room.polygon, p)
                || !is_clear(scene, floor, p)
                || wall_between(scene, floor, p, centre)
            {
                continue;
            }
            let yaw = (object.center[1] - p[1]).atan2(object.center[0] - p[0]);
            let mut pose = Pose::standing(scene, floor, p[0], p[1], yaw)?;
            let top = object.center[2] + object.size[2] * 0.5 - pose.z;
            if top < 1.0 {
                pose.pitch = -18f32.to_radians();
            }
            return Some(pose);
        }
    }
    None
}

/// How far one can walk from `p` along `yaw` on `floor` before leaving clear
/// floor, probing every 5 cm up to `max` metres.
fn free_run(scene: &Scene, floor: usize, p: [f32; 2], yaw: f32, max: f32) -> f32 {
    let (s, c) = yaw.sin_cos();
    let mut d = 0.0;
    while d + 0.05 <= max {
        let q = [p[0] + c * (d + 0.05), p[1] + s * (d + 0.05)];
        if !is_clear(scene, floor, q) {
            break;
        }
        d += 0.05;
    }
    d
}

/// A short deterministic walk for looking at a house frame by frame: from
/// `start`, move `step` metres forward per frame along clear floor; when the
/// way ahead is shorter than a step, turn to the most open of the directions
/// 30..330 degrees away (never straight back unless nothing else is open).
/// A picture helper on the same clearance rule as [`viewpoints`], not the
/// simulator's motion model.
pub fn wander(scene: &Scene, start: Pose, frames: usize, step: f32) -> Vec<Pose> {
    let mut pose = start;
    let mut out = Vec::with_capacity(frames);
    let mut turned = false;
    for _ in 0..frames {
        out.push(pose);
        let p = [pose.x, pose.y];
        let ahead = free_run(scene, pose.floor, p, pose.yaw, 3.0);
        // a full step when the way is open; after a turn, whatever is open
        let advance = if ahead >= step + 0.3 {
            step
        } else if turned && ahead > 0.4 {
            (ahead - 0.3).min(step)
        } else {
            0.0
        };
        if advance == 0.0 {
            let turn = (1..12)
                .map(|k| {
                    let a = k as f32 * 30f32.to_radians();
                    let back_penalty = if k == 6 { 0.5 } else { 0.0 };
                    (free_run(scene, pose.floor, p, pose.yaw + a, 3.0) - back_penalty, a)
                })
                .fold((f32::NEG_INFINITY, 0.0), |best, x| if x.0 > best.0 { x } else { best });
            pose.yaw += turn.1;
            turned = true;
            continue;
        }
        turned = false;
        let (s, c) = pose.yaw.sin_cos();
        if let Some(next) = Pose::standing(scene, pose.floor, pose.x + c * advance, pose.y + s * advance, pose.yaw) {
            pose = Pose {
                pitch: start.pitch,
                ..next
            };
        }
    }
    out
}
