//! One depth image into a [`FloorMap`]: obstacles, heights, sinking cells and
//! explored free space.
//!
//! Every `depth_stride`-th pixel of every `depth_stride`-th row is lifted to
//! the world. Its height above the floor sorts it: above the robot it is
//! ignored; between the obstacle heights (and not on a marked stair) it marks
//! an obstacle; more than [`DIP`] below the floor it shows the ray went over
//! an edge; otherwise it is floor. Every point below the robot's top raises
//! its cell's height, and a height below `h_floor` makes the cell sinking.
//! Obstacle samples next to each other in a row that are closer than the
//! sampling gap allows for are joined by a line of obstacle cells, so a wall
//! stays closed however sparse the sampling.
//!
//! Explored space is the floor the camera saw: for each sampled column,
//! walking up the image from the bottom, the ground ray from the camera runs
//! through the floor samples and stops at the first obstacle, at the first
//! missing reading after a valid one, or at `depth_max` metres. Where it
//! looked down over an edge, the stretch from the last floor point to the
//! last low point is sinking, not explored floor (a well, a stairway down),
//! and floor seen beyond it is explored again. Neighbouring columns' parts
//! are joined by filling the triangle camera-end-end for the level part and
//! quadrilaterals for the others (when the ends are close enough to lie on
//! one surface; across a depth jump the level part only up to the nearer
//! end), so the explored area is the field-of-view fan clipped by what
//! blocks it, with no gaps between sampled columns and nothing marked behind
//! a wall.

use super::{FloorMap, MapUpdate, flag};
use crate::agent::config::AgentConfig;
use crate::agent::observation::{Body, CameraPose, Intrinsics};

/// A point this far below the floor (metres) shows the ray went over an
/// edge: the cells it passed over are not seen floor. (Whether they are a
/// sinking region is the height map's call, against `h_floor`.) Points on
/// the walls of a well just under its rim are what this catches: they are
/// above `h_floor` but no floor lies between the rim and them.
const DIP: f32 = 0.1;

/// What a depth sample is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
enum Class {
    /// No trusted reading, or outside the map.
    #[default]
    Invalid,
    /// Floor or a marked stair.
    Floor,
    /// Lower than the floor by more than [`DIP`] (off marked stairs): the
    /// ray looked down over an edge.
    Low,
    Obstacle,
    /// Above the robot: neither blocks it nor hides the floor.
    High,
}

/// One lifted depth sample.
#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    x: f32,
    y: f32,
    /// Horizontal distance from the camera.
    r: f32,
    class: Class,
}

/// A column's ground ray in three parts: level floor from the camera to
/// `level_end`, then (when the column looked down over an edge) a sinking
/// stretch to `sink_end`, then level floor again to `end` (the far side of
/// a well). Without a drop all three points are the end of the ray.
#[derive(Debug, Clone, Copy, Default)]
struct RayEnd {
    level_end: [f32; 2],
    /// Horizontal distance of `level_end` from the camera.
    level_r: f32,
    sink_end: [f32; 2],
    end: [f32; 2],
    valid: bool,
}

impl RayEnd {
    fn sinks(&self) -> bool {
        self.sink_end != self.level_end
    }

    fn goes_on(&self) -> bool {
        self.end != self.sink_end
    }
}

/// Buffers reused across updates (sized on the first image of a size).
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    layout: (u32, u32, u32),
    /// Camera-space ray slope per sampled column (x / z) and row (y / z).
    col_u: Vec<f32>,
    row_v: Vec<f32>,
    /// Sampled rows x sampled columns, row-major.
    samples: Vec<Sample>,
    ends: Vec<RayEnd>,
}

impl Scratch {
    fn prepare(&mut self, k: &Intrinsics, stride: u32) {
        let layout = (k.width, k.height, stride);
        if self.layout == layout && !self.col_u.is_empty() {
            return;
        }
        self.layout = layout;
        let s = stride as usize;
        self.col_u.clear();
        self.col_u.extend(
            (s / 2..k.width as usize)
                .step_by(s)
                .map(|c| (c as f32 + 0.5 - k.cx) / k.fx),
        );
        self.row_v.clear();
        self.row_v.extend(
            (s / 2..k.height as usize)
                .step_by(s)
                .map(|r| (r as f32 + 0.5 - k.cy) / k.fy),
        );
        self.samples.clear();
        self.samples
            .resize(self.col_u.len() * self.row_v.len(), Sample::default());
        self.ends.clear();
        self.ends.resize(self.col_u.len(), RayEnd::default());
    }

    pub(super) fn reserved_bytes(&self) -> usize {
        4 * (self.col_u.capacity() + self.row_v.capacity())
            + std::mem::size_of::<Sample>() * self.samples.capacity()
            + std::mem::size_of::<RayEnd>() * self.ends.capacity()
    }
}

impl FloorMap {
    /// Fold one depth image (planar metres, row-major `width * height`; 0 or
    /// non-finite or outside the sensor range means no reading) taken from
    /// `pose` into the maps, then refresh the frontiers around what changed.
    ///
    /// # Panics
    /// If `depth` is shorter than the intrinsics' image.
    pub fn integrate(
        &mut self,
        depth: &[f32],
        intrinsics: &Intrinsics,
        pose: &CameraPose,
        body: &Body,
        config: &AgentConfig,
    ) -> MapUpdate {
        let (w, h) = (intrinsics.width as usize, intrinsics.height as usize);
        assert!(
            depth.len() >= w * h,
            "depth has {} values for a {w}x{h} image",
            depth.len()
        );
        self.clear_new_frontiers();
        let before = self.begin();
        let stride = config.depth_stride.max(1);
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.prepare(intrinsics, stride);
        // Heights are kept up to the robot's top (its camera, or the highest
        // obstacle height if that is set higher).
        let top = body.camera_height.max(config.max_obstacle_height);
        self.lift_samples(&mut scratch, depth, intrinsics, pose, config, top);
        self.column_ends(&mut scratch, intrinsics.depth_max, pose);
        let cam = [pose.position[0], pose.position[1]];
        self.fill_fan(&scratch, cam, stride as f32 / intrinsics.fx);
        // The robot stands here: its footprint is free floor, not a drop.
        let radius = self.agent_radius;
        self.for_disk(cam, radius, |map, i| {
            if map.flags[i] & flag::SINKING != 0
                && map.height[i].partial_cmp(&map.sink_z) != Some(std::cmp::Ordering::Less)
            {
                map.set_flags(i, 0, flag::SINKING);
            }
            map.mark_explored(i);
        });
        self.scratch = scratch;
        self.finish(before)
    }

    /// Pass 1, row-major over the samples: lift, classify, update heights and
    /// obstacles, and join neighbouring obstacle samples of a row.
    fn lift_samples(
        &mut self,
        s: &mut Scratch,
        depth: &[f32],
        k: &Intrinsics,
        pose: &CameraPose,
        config: &AgentConfig,
        top: f32,
    ) {
        let a = pose.axes();
        let o = pose.position;
        let stride = s.layout.2 as usize;
        let width = k.width as usize;
        let (min_h, max_h) = (config.min_obstacle_height, config.max_obstacle_height);
        let (dmin, dmax) = (k.depth_min, k.depth_max);
        let gap = stride as f32 / k.fx;
        let cols = s.col_u.len();
        for (j, &v) in s.row_v.iter().enumerate() {
            let row = stride / 2 + j * stride;
            // Camera-space ray of this row at u = 0, in world axes.
            let base = [
                a.forward[0] + a.down[0] * v,
                a.forward[1] + a.down[1] * v,
                a.forward[2] + a.down[2] * v,
            ];
            let mut prev: Option<[f32; 4]> = None;
            for (kk, &u) in s.col_u.iter().enumerate() {
                let col = stride / 2 + kk * stride;
                let d = depth[row * width + col];
                let slot = j * cols + kk;
                if !(d.is_finite() && d >= dmin && d <= dmax) {
                    s.samples[slot].class = Class::Invalid;
                    prev = None;
                    continue;
                }
                let p = [
                    o[0] + d * (base[0] + a.right[0] * u),
                    o[1] + d * (base[1] + a.right[1] * u),
                    o[2] + d * (base[2] + a.right[2] * u),
                ];
                let Some(i) = self.geometry.index_of([p[0], p[1]]) else {
                    s.samples[slot].class = Class::Invalid;
                    prev = None;
                    continue;
                };
                let (dx, dy) = (p[0] - o[0], p[1] - o[1]);
                let r = (dx * dx + dy * dy).sqrt();
                let above = p[2] - self.level_z;
                let stair = self.flags[i] & flag::STAIR != 0;
                let class = if above > max_h {
                    Class::High
                } else if above >= min_h && !stair {
                    Class::Obstacle
                } else if above < -DIP && !stair {
                    Class::Low
                } else {
                    Class::Floor
                };
                s.samples[slot] = Sample {
                    x: p[0],
                    y: p[1],
                    r,
                    class,
                };
                if above <= top {
                    self.raise_height(i, p[2]);
                }
                if class == Class::High {
                    prev = None;
                    continue;
                }
                if class == Class::Obstacle {
                    self.mark_obstacle(i);
                    if let Some(q) = prev {
                        let link = (2.5 * r * gap).max(0.25);
                        let dd = (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
                        if dd <= link * link {
                            self.obstacle_line([q[0], q[1]], [p[0], p[1]]);
                        }
                    }
                    prev = Some([p[0], p[1], p[2], r]);
                } else {
                    prev = None;
                }
            }
        }
    }

    /// Pass 2: where each column's ground ray ends. Walking up the column
    /// from the bottom, leading missing readings and points above the robot
    /// are skipped; the ray stops at an obstacle, at a missing reading after
    /// a valid one, or at `depth_max`. Its first low point (below `h_floor`)
    /// ends the level part at the floor point before it (at the camera if
    /// none); its last low point before level floor comes back ends the
    /// sinking stretch.
    fn column_ends(&self, s: &mut Scratch, depth_max: f32, pose: &CameraPose) {
        let cols = s.col_u.len();
        let rows = s.row_v.len();
        let cam = [pose.position[0], pose.position[1]];
        for k in 0..cols {
            let mut ray = RayEnd {
                level_end: cam,
                sink_end: cam,
                end: cam,
                ..RayEnd::default()
            };
            // 0: level so far, 1: in the sinking stretch, 2: level again.
            let mut part = 0;
            for j in (0..rows).rev() {
                let sm = s.samples[j * cols + k];
                if sm.class == Class::Invalid && ray.valid {
                    break;
                }
                if matches!(sm.class, Class::Invalid | Class::High) {
                    continue;
                }
                ray.valid = true;
                let clipped = sm.r > depth_max;
                let (p, r) = if clipped {
                    let t = depth_max / sm.r;
                    ([cam[0] + (sm.x - cam[0]) * t, cam[1] + (sm.y - cam[1]) * t], depth_max)
                } else {
                    ([sm.x, sm.y], sm.r)
                };
                match (sm.class, part) {
                    (Class::Low, 0) => {
                        part = 1;
                        ray.sink_end = p;
                    }
                    (Class::Low, 1) => ray.sink_end = p,
                    (_, 0) => {
                        ray.level_end = p;
                        ray.level_r = r;
                        ray.sink_end = p;
                    }
                    (Class::Floor, 1) => part = 2,
                    _ => {}
                }
                ray.end = p;
                if sm.class == Class::Obstacle || clipped {
                    break;
                }
            }
            s.ends[k] = ray;
        }
    }

    /// Pass 3: fill the fan of ground rays. Neighbouring columns' parts are
    /// joined (triangles from the camera for the level part, quadrilaterals
    /// for the others) when their ends are close enough to lie on one
    /// surface; otherwise the level part is filled up to the nearer end and
    /// each column's own ray drawn as a line.
    fn fill_fan(&mut self, s: &Scratch, cam: [f32; 2], gap: f32) {
        if s.ends.len() == 1 {
            let a = s.ends[0];
            if a.valid {
                self.explored_line(cam, a.level_end);
                self.sinking_line(a.level_end, a.sink_end);
                self.explored_line(a.sink_end, a.end);
            }
            return;
        }
        for pair in s.ends.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            let link = |p: [f32; 2], q: [f32; 2]| {
                let r = (p[0] - cam[0])
                    .hypot(p[1] - cam[1])
                    .max((q[0] - cam[0]).hypot(q[1] - cam[1]));
                let l = (2.5 * r * gap).max(0.25);
                (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= l * l
            };
            match (a.valid, b.valid) {
                (false, false) => continue,
                (true, false) => self.explored_line(cam, a.level_end),
                (false, true) => self.explored_line(cam, b.level_end),
                (true, true) if link(a.level_end, b.level_end) => self.explored_triangle(cam, a.level_end, b.level_end),
                (true, true) => {
                    let r = a.level_r.min(b.level_r);
                    let clip = |e: RayEnd| {
                        let t = if e.level_r > 0.0 { r / e.level_r } else { 0.0 };
                        [
                            cam[0] + (e.level_end[0] - cam[0]) * t,
                            cam[1] + (e.level_end[1] - cam[1]) * t,
                        ]
                    };
                    let (ca, cb) = (clip(a), clip(b));
                    self.explored_triangle(cam, ca, cb);
                    if a.level_r > b.level_r {
                        self.explored_line(ca, a.level_end);
                    } else {
                        self.explored_line(cb, b.level_end);
                    }
                }
            }
            if !(a.valid && b.valid) {
                continue;
            }
            if a.sinks() || b.sinks() {
                if link(a.level_end, b.level_end) && link(a.sink_end, b.sink_end) {
                    self.sinking_triangle(a.level_end, a.sink_end, b.sink_end);
                    self.sinking_triangle(a.level_end, b.sink_end, b.level_end);
                } else {
                    self.sinking_line(a.level_end, a.sink_end);
                    self.sinking_line(b.level_end, b.sink_end);
                }
            }
            if a.goes_on() || b.goes_on() {
                if link(a.sink_end, b.sink_end) && link(a.end, b.end) {
                    self.explored_triangle(a.sink_end, a.end, b.end);
                    self.explored_triangle(a.sink_end, b.end, b.sink_end);
                } else {
                    self.explored_line(a.sink_end, a.end);
                    self.explored_line(b.sink_end, b.end);
                }
            }
        }
    }

    /// Mark a cell sinking unless a point seen in it says otherwise.
    #[inline]
    fn mark_sinking(&mut self, i: usize) {
        let f = self.flags[i];
        let seen_level = self.height[i] >= self.sink_z;
        if f & (flag::SINKING | flag::OBSTACLE | flag::COLLISION) == 0 && !seen_level {
            self.set_flags(i, flag::SINKING, 0);
        }
    }

    fn sinking_line(&mut self, a: [f32; 2], b: [f32; 2]) {
        self.for_line(a, b, |m, i| m.mark_sinking(i));
    }

    fn sinking_triangle(&mut self, p0: [f32; 2], p1: [f32; 2], p2: [f32; 2]) {
        self.for_triangle(p0, p1, p2, |m, i| m.mark_sinking(i));
    }

    /// Keep the highest point below the robot per cell, and the sinking flag.
    #[inline]
    fn raise_height(&mut self, i: usize, z: f32) {
        let old = self.height[i];
        if old >= z {
            return;
        }
        self.height[i] = z;
        let sinking = z < self.sink_z;
        let was = self.flags[i] & flag::SINKING != 0;
        if old.is_nan() || sinking != was {
            let (c, r) = self.geometry.col_row(i);
            self.touch(c, r);
        }
        if sinking != was {
            if sinking {
                self.set_flags(i, flag::SINKING, 0);
            } else {
                self.set_flags(i, 0, flag::SINKING);
            }
        }
    }

    #[inline]
    fn mark_obstacle(&mut self, i: usize) {
        let f = self.flags[i];
        if f & (flag::OBSTACLE | flag::STAIR) == 0 {
            self.set_flags(i, flag::OBSTACLE, 0);
        }
    }

    #[inline]
    fn mark_explored(&mut self, i: usize) {
        let f = self.flags[i];
        if f & (flag::EXPLORED | flag::OBSTACLE | flag::COLLISION) == 0 {
            self.set_flags(i, flag::EXPLORED, 0);
        }
    }

    /// Cells along a segment, sampled every half cell (both ends included).
    fn for_line(&mut self, a: [f32; 2], b: [f32; 2], mut f: impl FnMut(&mut FloorMap, usize)) {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (len / (0.5 * self.geometry.cell)).ceil().max(1.0) as usize;
        let mut last = usize::MAX;
        for k in 0..=n {
            let t = k as f32 / n as f32;
            let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
            if let Some(i) = self.geometry.index_of(p)
                && i != last
            {
                last = i;
                f(self, i);
            }
        }
    }

    fn obstacle_line(&mut self, a: [f32; 2], b: [f32; 2]) {
        self.for_line(a, b, |m, i| m.mark_obstacle(i));
    }

    fn explored_line(&mut self, a: [f32; 2], b: [f32; 2]) {
        self.for_line(a, b, |m, i| m.mark_explored(i));
    }

    fn explored_triangle(&mut self, p0: [f32; 2], p1: [f32; 2], p2: [f32; 2]) {
        self.for_triangle(p0, p1, p2, |m, i| m.mark_explored(i));
    }

    /// Call `f` on every cell whose centre lies in the triangle (edges
    /// included), by rows of cells.
    fn for_triangle(&mut self, p0: [f32; 2], p1: [f32; 2], p2: [f32; 2], mut f: impl FnMut(&mut FloorMap, usize)) {
        let g = self.geometry;
        let to = |p: [f32; 2]| [(p[0] - g.origin[0]) / g.cell, (p[1] - g.origin[1]) / g.cell];
        let v = [to(p0), to(p1), to(p2)];
        let ymin = v[0][1].min(v[1][1]).min(v[2][1]);
        let ymax = v[0][1].max(v[1][1]).max(v[2][1]);
        let r0 = (ymin - 0.5).ceil().max(0.0) as usize;
        let r1 = (ymax - 0.5).floor().min(g.height as f32 - 1.0);
        if r1 < 0.0 {
            return;
        }
        let r1 = r1 as usize;
        for r in r0..=r1 {
            let yc = r as f32 + 0.5;
            let mut lo = f32::INFINITY;
            let mut hi = f32::NEG_INFINITY;
            for e in 0..3 {
                let (a, b) = (v[e], v[(e + 1) % 3]);
                let (ya, yb) = (a[1], b[1]);
                if (ya <= yc && yc <= yb) || (yb <= yc && yc <= ya) {
                    let x = if (yb - ya).abs() < 1e-9 {
                        lo = lo.min(a[0].min(b[0]));
                        hi = hi.max(a[0].max(b[0]));
                        continue;
                    } else {
                        a[0] + (b[0] - a[0]) * (yc - ya) / (yb - ya)
                    };
                    lo = lo.min(x);
                    hi = hi.max(x);
                }
            }
            if lo > hi {
                continue;
            }
            let c0 = (lo - 0.5).ceil().max(0.0);
            let c1 = (hi - 0.5).floor().min(g.width as f32 - 1.0);
            if c1 < c0 {
                continue;
            }
            let base = r * g.width;
            for c in c0 as usize..=c1 as usize {
                f(self, base + c);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::f32::consts::PI;

    use super::super::synthetic::{BoxWorld, Solid};
    use super::*;

    fn pose(x: f32, y: f32, yaw: f32) -> CameraPose {
        CameraPose {
            position: [x, y, 0.88],
            yaw,
            pitch: 0.0,
        }
    }

    /// A full turn in place (12 x 30 degrees) at `(x, y)`, at `w x h` pixels.
    fn turn_in_place(world: &BoxWorld, x: f32, y: f32, w: u32, h: u32) -> FloorMap {
        let config = AgentConfig::default();
        let body = Body::default();
        let k = Intrinsics::from_hfov(w, h, 79.0, 0.5, 5.0);
        let mut map = FloorMap::new(0.0, [x, y], &config);
        let mut depth = Vec::new();
        for step in 0..12 {
            let p = pose(x, y, step as f32 * PI / 6.0);
            world.render_depth(&k, &p, &mut depth);
            map.integrate(&depth, &k, &p, &body, &config);
        }
        map
    }

    /// A 12 x 8 m room with a low box 2.5 m east of its centre.
    fn room_with_box() -> BoxWorld {
        let mut world = BoxWorld::room(12.0, 8.0);
        world.solids.push(Solid::new([8.5, 3.5, 0.0], [9.0, 4.5, 0.5]));
        world
    }

    fn check_full_turn(w: u32, h: u32) {
        let world = room_with_box();
        let (x, y) = (6.0, 4.0);
        let map = turn_in_place(&world, x, y, w, h);
        let g = *map.geometry();
        let mut explored = 0;
        let (mut disc, mut disc_explored) = (0, 0);
        for i in 0..g.len() {
            let p = g.center_of_index(i);
            let r = ((p[0] - x).powi(2) + (p[1] - y).powi(2)).sqrt();
            if map.is_explored(i) {
                explored += 1;
                assert!(
                    p[0] > 0.0 && p[0] < 12.0 && p[1] > 0.0 && p[1] < 8.0,
                    "{w}x{h}: explored cell {p:?} lies beyond a wall"
                );
                assert!(!world.occupied(p, 0.1), "{w}x{h}: explored cell {p:?} inside the box");
                assert!(r <= 5.1, "{w}x{h}: explored cell {p:?} beyond the depth range");
            }
            if r <= 3.5 {
                disc += 1;
                disc_explored += usize::from(map.is_explored(i));
            }
        }
        assert_eq!(explored, map.explored_cells() as usize);
        let share = disc_explored as f32 / disc as f32;
        assert!(share > 0.93, "{w}x{h}: only {share} of the 3.5 m disc explored");
        // The walls at y = 0 and y = 8 (4 m away) are obstacles where seen.
        let mut seen = 0;
        let mut closed = 0;
        for xi in 0..100 {
            let wx = 3.5 + xi as f32 * 0.05;
            for wy in [0.0f32, 8.0] {
                seen += 1;
                let hit = [wy - 0.025, wy + 0.025]
                    .iter()
                    .any(|&yy| map.cell_of([wx, yy]).is_some_and(|i| map.is_obstacle(i)));
                closed += usize::from(hit);
            }
        }
        assert!(
            closed * 100 >= seen * 97,
            "{w}x{h}: walls closed on {closed}/{seen} columns"
        );
        // The box's face toward the agent is an obstacle; its shadow is not explored.
        let face = (0..20).filter(|&k| {
            let yy = 3.525 + k as f32 * 0.05;
            map.cell_of([8.525, yy]).is_some_and(|i| map.is_obstacle(i))
        });
        assert!(face.count() >= 18, "{w}x{h}: box face not closed");
        assert!(!map.is_explored(map.cell_of([9.3, 4.0]).unwrap()));
        // The room goes on past the depth range east and west: frontiers there.
        let f = map.frontiers();
        assert!(f.iter().any(|f| f.point[0] > 10.0), "{w}x{h}: {f:?}");
        assert!(f.iter().any(|f| f.point[0] < 2.0), "{w}x{h}: {f:?}");
        // No frontier on the walls' side of the disc.
        assert!(f.iter().all(|f| f.point[1] > 0.3 && f.point[1] < 7.7), "{w}x{h}: {f:?}");
    }

    #[test]
    fn agent_maps_full_turn_explores_a_disc_bounded_by_walls_640x480() {
        check_full_turn(640, 480);
    }

    #[test]
    fn agent_maps_full_turn_explores_a_disc_bounded_by_walls_160x120() {
        check_full_turn(160, 120);
    }

    #[test]
    fn agent_maps_same_view_twice_changes_nothing() {
        let world = room_with_box();
        let config = AgentConfig::default();
        let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
        let p = pose(6.0, 4.0, 0.3);
        let mut map = FloorMap::new(0.0, [6.0, 4.0], &config);
        let mut depth = Vec::new();
        world.render_depth(&k, &p, &mut depth);
        let first = map.integrate(&depth, &k, &p, &Body::default(), &config);
        assert!(first.newly_explored > 500 && first.blocking_changed && first.changed.is_some());
        assert!(first.touched_frontiers > 0);
        let rev = map.revision();
        let again = map.integrate(&depth, &k, &p, &Body::default(), &config);
        assert_eq!(
            (again.newly_explored, again.blocking_changed, again.changed),
            (0, false, None)
        );
        assert_eq!(map.revision(), rev);
        assert!(map.frontiers().iter().all(|f| !f.touched));
    }

    #[test]
    fn agent_maps_stairwell_is_sinking_and_not_frontier() {
        let world = BoxWorld::two_rooms();
        let config = AgentConfig::default();
        let k = Intrinsics::from_hfov(640, 480, 79.0, 0.5, 5.0);
        let mut map = FloorMap::new(0.0, [8.75, 4.0], &config);
        let mut depth = Vec::new();
        for (x, y, yaw) in [(8.75, 3.0, PI / 2.0), (8.75, 4.0, PI / 2.0)] {
            let p = pose(x, y, yaw);
            world.render_depth(&k, &p, &mut depth);
            map.integrate(&depth, &k, &p, &Body::default(), &config);
        }
        let hole = map.cell_of([8.75, 6.3]).unwrap();
        assert!(map.is_sinking(hole), "height {:?}", map.height(hole));
        assert!(!map.is_navigable(hole));
        let floor = map.cell_of([8.75, 5.0]).unwrap();
        assert!(!map.is_sinking(floor) && map.is_explored(floor));
        assert!(map.height(floor).unwrap().abs() < 0.01);
        // The rim of the well is not a frontier: what lies past it was seen (lower).
        assert!(!map.is_frontier([8.75, 5.5], 0.1));
    }

    #[test]
    fn agent_maps_marked_stairs_take_no_obstacles() {
        // Four 0.17 m steps rising along +x from x = 3.
        let mut world = BoxWorld::room(8.0, 4.0);
        for s in 0..4 {
            let x0 = 3.0 + 0.3 * s as f32;
            world
                .solids
                .push(Solid::new([x0, 1.5, 0.0], [8.0, 2.5, 0.17 * (s + 1) as f32]));
        }
        let config = AgentConfig::default();
        let k = Intrinsics::from_hfov(640, 480, 79.0, 0.5, 5.0);
        let p = pose(1.5, 2.0, 0.0);
        let mut depth = Vec::new();
        world.render_depth(&k, &p, &mut depth);
        let g = *FloorMap::new(0.0, [1.5, 2.0], &config).geometry();
        let (c0, r0, c1, r1) = g.cell_box([3.0, 1.6], [4.2, 2.4]).unwrap();
        let stairs: Vec<usize> = (r0..=r1).flat_map(|r| (c0..=c1).map(move |c| g.index(c, r))).collect();
        // Unmarked, the steps are obstacles.
        let mut plain = FloorMap::new(0.0, [1.5, 2.0], &config);
        plain.integrate(&depth, &k, &p, &Body::default(), &config);
        assert!(stairs.iter().any(|&i| plain.is_obstacle(i)));
        // Marked after the fact, their obstacles are forgotten ...
        let rev = plain.revision();
        plain.mark_stair_cells(stairs.iter().copied());
        assert!(plain.revision() > rev);
        assert!(stairs.iter().all(|&i| !plain.is_obstacle(i)));
        // ... with their inflation: the steps' parts left unmarked (beyond
        // x = 4.2, and the box's rim) still inflate the cells next to them
        let (c0, r0, c1, r1) = g.cell_box([3.0, 1.9], [3.9, 2.1]).unwrap();
        assert!((r0..=r1).all(|r| (c0..=c1).all(|c| !plain.is_inflated(g.index(c, r)))));
        // ... and marked before, they never take any.
        let mut marked = FloorMap::new(0.0, [1.5, 2.0], &config);
        marked.mark_stair_cells(stairs.iter().copied());
        marked.integrate(&depth, &k, &p, &Body::default(), &config);
        assert!(stairs.iter().all(|&i| !marked.is_obstacle(i)));
        assert!(stairs.iter().any(|&i| marked.height(i).is_some_and(|h| h > 0.3)));
    }
}
