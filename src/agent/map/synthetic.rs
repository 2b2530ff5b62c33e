//! Analytic depth images of rooms made of boxes, for the map tests and
//! `pigeon bench agent`.
//!
//! A [`BoxWorld`] is a set of solid axis-aligned boxes (walls, floor slabs,
//! furniture) above a ground plane; a depth pixel is the nearest ray-box or
//! ray-plane hit. It stands in for a depth camera without depending on the
//! simulator, so the maps can be tested and timed on their own.

use crate::agent::observation::{Body, CameraPose, Intrinsics};

/// A solid axis-aligned box, world metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solid {
    pub min: [f32; 3],
    pub max: [f32; 3],
}

impl Solid {
    pub fn new(min: [f32; 3], max: [f32; 3]) -> Solid {
        Solid { min, max }
    }

    /// Whether a plan point lies inside the box's footprint.
    pub fn covers(&self, p: [f32; 2]) -> bool {
        (self.min[0]..=self.max[0]).contains(&p[0]) && (self.min[1]..=self.max[1]).contains(&p[1])
    }
}

/// Boxes above an infinite ground plane.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxWorld {
    pub solids: Vec<Solid>,
    /// World z of the ground plane under everything.
    pub ground_z: f32,
}

/// Wall height of the built-in layouts, metres.
const WALL_H: f32 = 2.5;
/// Wall thickness of the built-in layouts, metres.
const WALL_T: f32 = 0.1;

impl BoxWorld {
    /// One empty room `[0, sx] x [0, sy]` with walls around it, its floor at z = 0.
    pub fn room(sx: f32, sy: f32) -> BoxWorld {
        BoxWorld {
            solids: outer_walls(sx, sy),
            ground_z: 0.0,
        }
    }

    /// Two rooms side by side (10 x 7 m): a wall at x = 5 with a 1 m door at
    /// y in [3, 4], a table, a low box and a tall cabinet, and a 1.5 x 1.3 m
    /// well going down 1.5 m (a stairwell seen from its rim) at the far corner
    /// of the second room. The floor (z = 0) is the top of a solid slab whose
    /// hole ends on the ground plane at z = -1.5.
    pub fn two_rooms() -> BoxWorld {
        let (sx, sy) = (10.0, 7.0);
        let mut solids = outer_walls(sx, sy);
        // Inner wall with a door.
        solids.push(Solid::new(
            [5.0 - WALL_T / 2.0, 0.0, 0.0],
            [5.0 + WALL_T / 2.0, 3.0, WALL_H],
        ));
        solids.push(Solid::new(
            [5.0 - WALL_T / 2.0, 4.0, 0.0],
            [5.0 + WALL_T / 2.0, sy, WALL_H],
        ));
        // Furniture.
        solids.push(Solid::new([1.5, 5.0, 0.0], [2.5, 5.6, 0.75]));
        solids.push(Solid::new([7.0, 1.5, 0.0], [7.5, 2.0, 0.4]));
        solids.push(Solid::new([WALL_T, 1.0, 0.0], [0.6, 2.5, 1.8]));
        // Floor slab (top at z = 0) around the well [8, 9.5] x [5.5, 6.8].
        let (hx0, hx1, hy0, hy1) = (8.0, 9.5, 5.5, 6.8);
        let slab = |x0: f32, y0: f32, x1: f32, y1: f32| Solid::new([x0, y0, -1.5], [x1, y1, 0.0]);
        solids.push(slab(-0.5, -0.5, sx + 0.5, hy0));
        solids.push(slab(-0.5, hy1, sx + 0.5, sy + 0.5));
        solids.push(slab(-0.5, hy0, hx0, hy1));
        solids.push(slab(hx1, hy0, sx + 0.5, hy1));
        BoxWorld { solids, ground_z: -1.5 }
    }

    /// `nx x ny` square rooms of side `room` metres, with a 1 m door in the
    /// middle of every inner wall: a big house for planning benchmarks.
    pub fn room_grid(nx: usize, ny: usize, room: f32) -> BoxWorld {
        let (sx, sy) = (nx as f32 * room, ny as f32 * room);
        let mut solids = outer_walls(sx, sy);
        let h = WALL_T / 2.0;
        for i in 1..nx {
            let x = i as f32 * room;
            for j in 0..ny {
                let (y0, y1) = (j as f32 * room, (j + 1) as f32 * room);
                let mid = 0.5 * (y0 + y1);
                solids.push(Solid::new([x - h, y0, 0.0], [x + h, mid - 0.5, WALL_H]));
                solids.push(Solid::new([x - h, mid + 0.5, 0.0], [x + h, y1, WALL_H]));
            }
        }
        for j in 1..ny {
            let y = j as f32 * room;
            for i in 0..nx {
                let (x0, x1) = (i as f32 * room, (i + 1) as f32 * room);
                let mid = 0.5 * (x0 + x1);
                solids.push(Solid::new([x0, y - h, 0.0], [mid - 0.5, y + h, WALL_H]));
                solids.push(Solid::new([mid + 0.5, y - h, 0.0], [x1, y + h, WALL_H]));
            }
        }
        BoxWorld { solids, ground_z: 0.0 }
    }

    /// Whether a plan point is inside some box that rises above `z`.
    pub fn occupied(&self, p: [f32; 2], z: f32) -> bool {
        self.solids.iter().any(|s| s.max[2] > z && s.covers(p))
    }

    /// Render planar depth into `out` (resized to `width * height`): the
    /// nearest hit per pixel centre, 0 where nothing is hit within the
    /// sensor's range.
    pub fn render_depth(&self, k: &Intrinsics, pose: &CameraPose, out: &mut Vec<f32>) {
        let (w, h) = (k.width as usize, k.height as usize);
        out.clear();
        out.resize(w * h, 0.0);
        let a = pose.axes();
        let o = pose.position;
        for row in 0..h {
            let v = (row as f32 + 0.5 - k.cy) / k.fy;
            for col in 0..w {
                let u = (col as f32 + 0.5 - k.cx) / k.fx;
                // Ray with unit forward component: its parameter is planar depth.
                let d: [f32; 3] = std::array::from_fn(|i| a.forward[i] + a.right[i] * u + a.down[i] * v);
                let t = self.hit(o, d);
                out[row * w + col] = if t >= k.depth_min && t <= k.depth_max { t } else { 0.0 };
            }
        }
    }

    /// Nearest positive ray parameter hitting a box or the ground.
    fn hit(&self, o: [f32; 3], d: [f32; 3]) -> f32 {
        let inv: [f32; 3] = std::array::from_fn(|i| 1.0 / d[i]);
        let mut best = if d[2] < 0.0 {
            (self.ground_z - o[2]) / d[2]
        } else {
            f32::INFINITY
        };
        'solids: for s in &self.solids {
            let mut t0 = 0.0f32;
            let mut t1 = best;
            for i in 0..3 {
                let a = (s.min[i] - o[i]) * inv[i];
                let b = (s.max[i] - o[i]) * inv[i];
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
                if t0 > t1 {
                    continue 'solids;
                }
            }
            if t0 > 0.0 {
                best = t0;
            }
        }
        best
    }
}

/// A loop through both rooms of [`BoxWorld::two_rooms`], clear of its
/// furniture and well: the benchmark's trajectory.
pub const TWO_ROOMS_TOUR: [[f32; 2]; 9] = [
    [2.5, 3.5],
    [5.8, 3.5],
    [8.5, 4.0],
    [8.6, 1.0],
    [6.2, 1.0],
    [5.8, 3.5],
    [3.5, 4.5],
    [1.2, 3.5],
    [2.5, 1.0],
];

/// Camera poses of a robot with `body`'s discrete actions: a full turn in
/// place at the first waypoint, then round the loop of waypoints (turning
/// toward the next one when off by more than half a turn, else stepping
/// forward), for `steps` poses in all. The camera looks level.
pub fn tour(waypoints: &[[f32; 2]], steps: usize, body: &Body) -> Vec<CameraPose> {
    let turn = body.turn_angle_deg.to_radians();
    let mut p = waypoints[0];
    let mut yaw = 0.0f32;
    let mut out = Vec::with_capacity(steps);
    let pose = |p: [f32; 2], yaw: f32| CameraPose {
        position: [p[0], p[1], body.camera_height],
        yaw,
        pitch: 0.0,
    };
    let spin = (std::f32::consts::TAU / turn).round() as usize;
    for _ in 0..spin.min(steps) {
        out.push(pose(p, yaw));
        yaw += turn;
    }
    let mut next = 1 % waypoints.len();
    while out.len() < steps {
        let w = waypoints[next];
        let (dx, dy) = (w[0] - p[0], w[1] - p[1]);
        let d = (dx * dx + dy * dy).sqrt();
        if d < 0.2 {
            next = (next + 1) % waypoints.len();
            continue;
        }
        let err = (dy.atan2(dx) - yaw + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        if err.abs() > 0.5 * turn {
            yaw += turn * err.signum();
        } else {
            let s = body.forward_step.min(d);
            p = [p[0] + s * yaw.cos(), p[1] + s * yaw.sin()];
        }
        out.push(pose(p, yaw));
    }
    out
}

fn outer_walls(sx: f32, sy: f32) -> Vec<Solid> {
    let t = WALL_T;
    vec![
        Solid::new([-t, -t, 0.0], [sx + t, 0.0, WALL_H]),
        Solid::new([-t, sy, 0.0], [sx + t, sy + t, WALL_H]),
        Solid::new([-t, 0.0, 0.0], [0.0, sy, WALL_H]),
        Solid::new([sx, 0.0, 0.0], [sx + t, sy, WALL_H]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agent_maps_synthetic_depth_sees_the_floor_and_a_wall() {
        let world = BoxWorld::room(6.0, 4.0);
        let k = Intrinsics::from_hfov(64, 48, 79.0, 0.5, 6.0);
        let pose = CameraPose {
            position: [1.0, 2.0, 0.88],
            yaw: 0.0,
            pitch: 0.0,
        };
        let mut depth = Vec::new();
        world.render_depth(&k, &pose, &mut depth);
        // Centre pixel row just below the horizon looks at the wall x = 6, 5 m away.
        let centre = depth[23 * 64 + 32];
        assert!((centre - 5.0).abs() < 0.01, "{centre}");
        // Bottom row sees the floor: lifted, the point is at z = 0.
        let (c, r) = (32, 47);
        let p = k.back_project(&pose, c, r, depth[r as usize * 64 + c as usize]);
        assert!(p[2].abs() < 1e-3, "{p:?}");
        // The footprint test tells walls from open floor.
        assert!(world.occupied([6.05, 2.0], 1.0) && !world.occupied([3.0, 2.0], 0.1));
    }
}
