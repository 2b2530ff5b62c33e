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
    let t = if len2 > 0.0 { (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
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
    if f.walls.iter().any(|w| segment_distance(p, w.a, w.b) < w.thickness * 0.5 + CLEARANCE) {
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

/// `count` standing poses spread over every floor's rooms (rooms drawn in
/// proportion to area), deterministic for `seed`. Fewer are returned if the
/// scene has almost no clear floor.
pub fn viewpoints(scene: &Scene, count: usize, seed: u64) -> Vec<Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rooms: Vec<(usize, &Vec<[f32; 2]>, f32)> = scene
        .floors
        .iter()
        .enumerate()
        .flat_map(|(k, f)| f.rooms.iter().map(move |r| (k, &r.polygon, polygon::signed_area(&r.polygon).abs())))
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
        let yaw = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        if let Some(pose) = Pose::standing(scene, chosen.0, p[0], p[1], yaw) {
            out.push(pose);
        }
    }
    out
}
