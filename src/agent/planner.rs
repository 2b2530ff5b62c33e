//! Low-level motion: shortest paths on the agent's own floor map, turned
//! into one discrete command at a time.
//!
//! The search is A* over the map's cells, 8-connected (diagonal steps cost
//! sqrt 2, and never cut the corner of an obstacle cell). Explored free cells
//! cost 1 per cell, unknown cells 1.5 (optimism about what has not been seen,
//! with a preference for what has), and restricted cells (inflated, banned,
//! sinking) are entered only to get out of them when the robot already stands
//! in one (cost 5). Obstacle and collision cells are never entered. Costs are
//! integers (x100) so the search is exact and repeatable.
//!
//! The search is hand-written over one flat per-cell array reused between
//! calls, with a bucket queue as the open list: on the benchmark's ~20 m
//! paths over a 1000 x 1000 grid it is 3.5x faster than the `pathfinding`
//! crate's `astar` with the same costs ([`pathfinding_astar`], kept for that
//! comparison and for a test that the two agree); `pigeon bench agent`
//! prints both figures and docs/agent-maps.md records them.

use super::map::{FloorMap, Traversal};
use super::observation::{Body, Command};

/// Cost of a straight and a diagonal step into a free, an unknown and a
/// restricted (escape) cell.
const STEP_COST: [[u32; 2]; 3] = [[100, 141], [150, 212], [500, 707]];

/// What to do next toward a goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanStep {
    Command(Command),
    /// Within the reach radius of the goal (or of the free cell standing in
    /// for a blocked goal).
    Reached,
    /// No path on this map: the goal (and every cell within 0.5 m of it) is
    /// blocked, or walled off from the robot.
    Unreachable,
}

/// Where a search may end: the goal's own cell when the robot may enter
/// it, else any enterable cell within the tolerance of the goal point.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Goal {
    cell: usize,
    point: [f32; 2],
    /// `Some(radius)`: the goal cell is blocked, end in any navigable cell
    /// whose centre lies within `radius` metres of `point`.
    around: Option<f32>,
}

impl Goal {
    #[inline]
    fn accepts(&self, map: &FloorMap, n: usize) -> bool {
        if n == self.cell {
            return self.around.is_none();
        }
        match self.around {
            None => false,
            Some(r) => map.is_navigable(n) && dist(map.center(n), self.point) <= r,
        }
    }
}

/// Search state of one cell: cost so far, where it came from, and the
/// search that wrote them (together, so a visit touches one cache line).
#[derive(Debug, Clone, Copy, Default)]
struct Node {
    g: u32,
    parent: u32,
    stamp: u32,
}

/// Reusable A* state over one grid size.
#[derive(Debug, Clone, Default)]
struct Search {
    nodes: Vec<Node>,
    epoch: u32,
    open: Buckets,
    cells: Vec<u32>,
    /// Per goal of the last search: the cell it ended in.
    reached: Vec<Option<usize>>,
    /// Nodes expanded by the last search.
    expanded: usize,
}

/// What the path being followed was planned for.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlanKey {
    map: u64,
    revision: u64,
    goal: [f32; 2],
}

/// Follows shortest paths on a [`FloorMap`], one command per call.
#[derive(Debug, Clone)]
pub struct Planner {
    /// Distance along the path to the point the robot steers at, metres.
    pub lookahead: f32,
    /// Heading error above which the robot turns instead of moving, radians
    /// (half the turn angle: a turn then always lowers the error).
    pub turn_threshold: f32,
    /// Heading error up to which the robot still moves forward while it is
    /// within `cross_track` of the path and the step lands on navigable
    /// cells, radians (the turn angle). Without this band a path at 45
    /// degrees to the 30-degree headings would cost a turn every other step.
    pub drift_threshold: f32,
    /// Distance from the path within which drifting is allowed, metres.
    pub cross_track: f32,
    /// Heading error up to which a sidestep (below) may still step forward,
    /// radians (two turns).
    pub sidestep_limit: f32,
    /// Distance of one forward step, metres (for the landing check).
    pub forward_step: f32,
    /// Distance from the path beyond which it is planned again, metres.
    pub off_path: f32,
    /// Radius around a blocked goal searched for a free stand-in, metres.
    pub goal_tolerance: f32,
    path: Vec<[f32; 2]>,
    aim: [f32; 2],
    cursor: usize,
    key: Option<PlanKey>,
    stale: bool,
    /// The turn begun because the step along the path's heading was
    /// blocked, continued until a clear step is found (see `next`).
    sidestep: Option<Command>,
    /// A heading to turn to and step along once, when no step near the
    /// path's heading is clear.
    commit: Option<f32>,
    search: Search,
}

impl Default for Planner {
    fn default() -> Self {
        Planner::new()
    }
}

impl Planner {
    /// A planner for the default robot (0.25 m steps, 30 degree turns).
    pub fn new() -> Planner {
        Planner::for_body(&Body::default())
    }

    /// A planner tuned to a robot's step and turn angle.
    pub fn for_body(body: &Body) -> Planner {
        Planner {
            lookahead: 0.5,
            turn_threshold: (0.5 * body.turn_angle_deg).to_radians(),
            drift_threshold: body.turn_angle_deg.to_radians(),
            cross_track: 0.15,
            sidestep_limit: (2.0 * body.turn_angle_deg).to_radians(),
            forward_step: body.forward_step,
            off_path: 0.3,
            goal_tolerance: 0.5,
            path: Vec::new(),
            aim: [0.0; 2],
            cursor: 0,
            key: None,
            stale: true,
            sidestep: None,
            commit: None,
            search: Search::default(),
        }
    }

    /// The path being followed (world plan points, from where it was planned
    /// to the goal or its stand-in); empty before the first plan or after an
    /// unreachable goal.
    pub fn path(&self) -> &[[f32; 2]] {
        &self.path
    }

    /// The robot's MOVE_FORWARD did not move it: plan again on the next call
    /// (the caller marks the map with [`FloorMap::mark_blocked_ahead`]).
    pub fn note_collision(&mut self) {
        self.stale = true;
    }

    /// Drop the cached path (e.g. when the goal is abandoned).
    pub fn reset(&mut self) {
        self.path.clear();
        self.key = None;
        self.stale = true;
        self.sidestep = None;
        self.commit = None;
    }

    /// Nodes the last search expanded (for the benchmark).
    pub fn last_expanded(&self) -> usize {
        self.search.expanded
    }

    /// The next command from `position` facing `yaw` toward `goal`.
    pub fn next(
        &mut self,
        map: &FloorMap,
        position: [f32; 2],
        yaw: f32,
        goal: [f32; 2],
        reach_radius: f32,
    ) -> PlanStep {
        if dist(position, goal) <= reach_radius {
            return PlanStep::Reached;
        }
        let key = PlanKey {
            map: map.id(),
            revision: map.revision(),
            goal,
        };
        let mut replan = self.stale || self.path.is_empty() || self.key != Some(key);
        if !replan {
            replan = self.advance_cursor(position) > self.off_path;
        }
        if replan {
            self.key = Some(key);
            self.stale = false;
            if !self.plan(map, position, goal) {
                self.path.clear();
                return PlanStep::Unreachable;
            }
        }
        if dist(position, self.aim) <= reach_radius {
            return PlanStep::Reached;
        }
        let off = self.advance_cursor(position);
        let target = self.lookahead_point(position);
        let heading = (target[1] - position[1]).atan2(target[0] - position[0]);
        let err = wrap_angle(heading - yaw);
        // A step into cells the map knows are blocked (a collision marked
        // from the last bump, say) is never taken, however small the heading
        // error: the path may pass a few centimetres beside the mark, which
        // the 30-degree headings cannot follow, and pushing on would bump
        // into the same spot again and again.
        let clear = self.step_clear(map, position, yaw);
        // Turning away from a blocked step: keep turning the same way until a
        // step is clear within `sidestep_limit` of the path's heading, and
        // take it. Turning back toward the path at once would face the same
        // blocked step again, and the robot would swing between the two
        // headings for ever.
        if let Some(want) = self.commit {
            let e = wrap_angle(want - yaw);
            if e.abs() <= self.turn_threshold {
                self.commit = None;
                return PlanStep::Command(Command::MoveForward);
            }
            return PlanStep::Command(if e > 0.0 { Command::TurnLeft } else { Command::TurnRight });
        }
        if let Some(turn) = self.sidestep {
            if clear && err.abs() <= self.sidestep_limit {
                self.sidestep = None;
                return PlanStep::Command(Command::MoveForward);
            }
            if err.abs() <= self.sidestep_limit {
                return PlanStep::Command(turn);
            }
            // Every heading near the path's is blocked (a corner hemmed in
            // by collision marks): step along the clear heading nearest the
            // path's, whatever it is, and plan again from there; with none
            // clear, try the path's own heading (the map may be wrong).
            self.sidestep = None;
            let turn_angle = 2.0 * self.turn_threshold;
            let want = (0..12)
                .map(|k| wrap_angle(yaw + k as f32 * turn_angle))
                .filter(|&h| self.step_clear(map, position, h))
                .min_by(|a, b| wrap_angle(heading - a).abs().total_cmp(&wrap_angle(heading - b).abs()))
                .unwrap_or(heading);
            self.commit = Some(want);
            let e = wrap_angle(want - yaw);
            return PlanStep::Command(if e.abs() <= self.turn_threshold {
                self.commit = None;
                Command::MoveForward
            } else if e > 0.0 {
                Command::TurnLeft
            } else {
                Command::TurnRight
            });
        }
        if clear
            && (err.abs() <= self.turn_threshold
                || (err.abs() <= self.drift_threshold
                    && off <= self.cross_track
                    && self.step_lands(map, position, yaw)))
        {
            return PlanStep::Command(Command::MoveForward);
        }
        let turn = if err > 0.0 {
            Command::TurnLeft
        } else {
            Command::TurnRight
        };
        if !clear && err.abs() <= self.drift_threshold {
            self.sidestep = Some(turn);
        }
        PlanStep::Command(turn)
    }

    /// Length in metres of the shortest path on `map` from `from` to `goal`
    /// (to the nearest-by-path free cell within `goal_tolerance` of a blocked
    /// goal); `None` if unreachable. Does not touch the path being followed.
    pub fn path_length_to(&mut self, map: &FloorMap, from: [f32; 2], goal: [f32; 2]) -> Option<f32> {
        let start = map.cell_of(from)?;
        let goal = self.goal(map, goal)?;
        let (_, end) = self.search.run(map, start, &[goal], true)?;
        Some(self.search.length_to(map, start, end))
    }

    /// [`Planner::path_length_to`] for many goals with one search (Dijkstra
    /// until every goal is reached): `out[k]` is the length to `goals[k]`.
    pub fn path_lengths(&mut self, map: &FloorMap, from: [f32; 2], goals: &[[f32; 2]], out: &mut Vec<Option<f32>>) {
        out.clear();
        let Some(start) = map.cell_of(from) else {
            out.resize(goals.len(), None);
            return;
        };
        let resolved: Vec<Option<Goal>> = goals.iter().map(|&g| self.goal(map, g)).collect();
        let wanted: Vec<Goal> = resolved.iter().flatten().copied().collect();
        if !wanted.is_empty() {
            self.search.run(map, start, &wanted, false);
        }
        let mut k = 0;
        for r in resolved {
            out.push(r.and_then(|_| {
                let end = self.search.reached[k];
                k += 1;
                end.map(|e| self.search.length_to(map, start, e))
            }));
        }
    }

    /// Up to `n` of `goals` that the robot at `from` can reach on `map`,
    /// nearest first by path cost (the planner's own: unknown cells cost
    /// 1.5 a cell, free ones 1), as `(index into goals, path cost in
    /// metres)`; goals with no path never appear. One Dijkstra search that
    /// stops as soon as `n` goals are reached, so its cost is the area
    /// within the `n`-th nearest goal's cost; only when fewer than `n` are
    /// reachable does it search everything the robot can reach. Equal costs
    /// go by goal order. Does not touch the path being followed.
    pub fn nearest_reachable(
        &mut self,
        map: &FloorMap,
        from: [f32; 2],
        goals: &[[f32; 2]],
        n: usize,
    ) -> Vec<(usize, f32)> {
        let Some(start) = map.cell_of(from) else {
            return Vec::new();
        };
        let resolved: Vec<(usize, Goal)> = goals
            .iter()
            .enumerate()
            .filter_map(|(k, &g)| self.goal(map, g).map(|goal| (k, goal)))
            .collect();
        if resolved.is_empty() || n == 0 {
            return Vec::new();
        }
        let per_unit = map.geometry().cell / STEP_COST[0][0] as f32;
        self.search
            .run_nearest(map, start, &resolved, n)
            .into_iter()
            .map(|(k, cost)| (k, cost as f32 * per_unit))
            .collect()
    }

    /// Plan from `position` to `goal`; false if unreachable.
    fn plan(&mut self, map: &FloorMap, position: [f32; 2], goal: [f32; 2]) -> bool {
        self.path.clear();
        self.cursor = 0;
        let Some(start) = map.cell_of(position) else {
            return false;
        };
        let Some(target) = self.goal(map, goal) else {
            return false;
        };
        let Some((_, end)) = self.search.run(map, start, &[target], true) else {
            return false;
        };
        self.search.trace(start, end);
        self.path.push(position);
        let cells = &self.search.cells;
        for &c in cells.iter().skip(1).take(cells.len().saturating_sub(2)) {
            self.path.push(map.center(c as usize));
        }
        self.aim = if target.around.is_none() { goal } else { map.center(end) };
        self.path.push(self.aim);
        true
    }

    /// The search goal for a goal point: its cell if navigable, else the
    /// navigable cells around it (`None` if there are none, or it is off the map).
    fn goal(&self, map: &FloorMap, point: [f32; 2]) -> Option<Goal> {
        let cell = map.cell_of(point)?;
        if map.is_navigable(cell) {
            return Some(Goal {
                cell,
                point,
                around: None,
            });
        }
        let g = map.geometry();
        let r = self.goal_tolerance;
        let (c0, r0, c1, r1) = g.cell_box([point[0] - r, point[1] - r], [point[0] + r, point[1] + r])?;
        let any = (r0..=r1).any(|row| {
            (c0..=c1).any(|col| map.is_navigable(g.index(col, row)) && dist(g.center(col, row), point) <= r)
        });
        any.then_some(Goal {
            cell,
            point,
            around: Some(r),
        })
    }

    /// Whether one forward step from `position` along `yaw` stays on cells the
    /// planner may use (restricted ones only while the robot stands in one).
    fn step_lands(&self, map: &FloorMap, position: [f32; 2], yaw: f32) -> bool {
        let from_restricted = map
            .cell_of(position)
            .is_some_and(|i| map.traversal(i) == Traversal::Restricted);
        let (s, c) = yaw.sin_cos();
        (1..=4).all(|k| {
            let t = self.forward_step * k as f32 / 4.0;
            map.cell_of([position[0] + c * t, position[1] + s * t])
                .is_some_and(|i| match map.traversal(i) {
                    Traversal::Free | Traversal::Unknown => true,
                    Traversal::Restricted => from_restricted,
                    Traversal::Blocked => false,
                })
        })
    }

    /// Whether one forward step from `position` along `yaw` stays off cells
    /// the map knows are blocked (obstacles and collisions).
    fn step_clear(&self, map: &FloorMap, position: [f32; 2], yaw: f32) -> bool {
        let (s, c) = yaw.sin_cos();
        (1..=4).all(|k| {
            let t = self.forward_step * k as f32 / 4.0;
            map.cell_of([position[0] + c * t, position[1] + s * t])
                .is_some_and(|i| map.traversal(i) != Traversal::Blocked)
        })
    }

    /// Move the cursor to the path segment nearest `position` (looking a
    /// little ahead of the current one) and return the distance to it.
    fn advance_cursor(&mut self, position: [f32; 2]) -> f32 {
        let n = self.path.len();
        if n < 2 {
            self.cursor = 0;
            return self.path.first().map_or(f32::INFINITY, |&p| dist(p, position));
        }
        let last = (self.cursor + 40).min(n - 2);
        let mut best = (f32::INFINITY, self.cursor);
        for s in self.cursor..=last {
            let (d, _) = project(position, self.path[s], self.path[s + 1]);
            if d < best.0 {
                best = (d, s);
            }
        }
        self.cursor = best.1;
        best.0
    }

    /// The point `lookahead` metres along the path from the robot's
    /// projection onto the cursor's segment.
    fn lookahead_point(&self, position: [f32; 2]) -> [f32; 2] {
        let n = self.path.len();
        if n < 2 {
            return self.aim;
        }
        let s = self.cursor;
        let (_, t) = project(position, self.path[s], self.path[s + 1]);
        let a = self.path[s];
        let b = self.path[s + 1];
        let mut from = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
        let mut left = self.lookahead;
        for k in s + 1..n {
            let to = self.path[k];
            let d = dist(from, to);
            if d >= left {
                let u = left / d;
                return [from[0] + (to[0] - from[0]) * u, from[1] + (to[1] - from[1]) * u];
            }
            left -= d;
            from = to;
        }
        self.aim
    }
}

impl Search {
    fn prepare(&mut self, len: usize) {
        if self.nodes.len() != len {
            self.nodes = vec![Node::default(); len];
            self.epoch = 0;
        }
        self.epoch = self.epoch.wrapping_add(1);
        if self.epoch == 0 {
            self.nodes.fill(Node::default());
            self.epoch = 1;
        }
    }

    /// A* toward the first goal (`astar`), or Dijkstra until every goal is
    /// reached. Returns the cost and end cell of the first goal, if reached;
    /// `reached` holds every goal's end cell.
    fn run(&mut self, map: &FloorMap, start: usize, goals: &[Goal], astar: bool) -> Option<(u32, usize)> {
        let g = *map.geometry();
        self.prepare(g.len());
        self.expanded = 0;
        self.reached.clear();
        self.reached.resize(goals.len(), None);
        let epoch = self.epoch;
        let width = g.width;
        let first = goals[0];
        let (gc, gr) = ((first.cell % width) as i64, (first.cell / width) as i64);
        // An admissible, consistent heuristic: octile distance to the goal
        // cell, less the most a stand-in cell can save.
        let slack = first
            .around
            .map_or(0, |r| (STEP_COST[0][1] as f32 * (r / g.cell + 1.0)).ceil() as u32);
        // of a cell's column and row (the successors know them: no division)
        let h = |c: usize, r: usize| -> u32 {
            if !astar {
                return 0;
            }
            let dc = (c as i64 - gc).unsigned_abs() as u32;
            let dr = (r as i64 - gr).unsigned_abs() as u32;
            let (lo, hi) = (dc.min(dr), dc.max(dr));
            (STEP_COST[0][0] * (hi - lo) + STEP_COST[0][1] * lo).saturating_sub(slack)
        };
        let h_start = h(start % width, start / width);
        self.nodes[start] = Node {
            g: 0,
            parent: start as u32,
            stamp: epoch,
        };
        self.open.reset(h_start);
        self.open.push(h_start, 0, start as u32);
        let mut left = goals.len();
        while let Some((gn, n)) = self.open.pop() {
            let n = n as usize;
            if gn > self.nodes[n].g {
                continue;
            }
            self.expanded += 1;
            if astar {
                if first.accepts(map, n) {
                    self.reached[0] = Some(n);
                    return Some((gn, n));
                }
            } else {
                for (slot, goal) in self.reached.iter_mut().zip(goals) {
                    if slot.is_none() && goal.accepts(map, n) {
                        *slot = Some(n);
                        left -= 1;
                    }
                }
                if left == 0 {
                    break;
                }
            }
            for_successors(map, n, start, |j, cost, (c, r)| {
                let ng = gn + cost;
                let node = &mut self.nodes[j];
                if node.stamp != epoch || ng < node.g {
                    *node = Node {
                        g: ng,
                        parent: n as u32,
                        stamp: epoch,
                    };
                    self.open.push(ng + h(c, r), ng, j as u32);
                }
            });
        }
        self.reached[0].map(|n| (self.nodes[n].g, n))
    }

    /// Dijkstra from `start` over `goals` (`(caller's index, goal)`) until
    /// `n` of them are reached, and the goals tied with the `n`-th: the `n`
    /// cheapest as `(caller's index, cost x100)`, by cost, then index.
    fn run_nearest(&mut self, map: &FloorMap, start: usize, goals: &[(usize, Goal)], n: usize) -> Vec<(usize, u32)> {
        self.prepare(map.geometry().len());
        self.expanded = 0;
        let epoch = self.epoch;
        self.nodes[start] = Node {
            g: 0,
            parent: start as u32,
            stamp: epoch,
        };
        self.open.reset(0);
        self.open.push(0, 0, start as u32);
        let mut done = vec![false; goals.len()];
        let mut out = Vec::with_capacity(goals.len().min(n + 2));
        // The n-th goal's cost, once reached: cells costing more are not needed.
        let mut cutoff = None;
        while let Some((gn, c)) = self.open.pop() {
            let c = c as usize;
            if gn > self.nodes[c].g {
                continue;
            }
            if cutoff.is_some_and(|cut| gn > cut) {
                break;
            }
            self.expanded += 1;
            for (slot, &(k, goal)) in goals.iter().enumerate() {
                if !done[slot] && goal.accepts(map, c) {
                    done[slot] = true;
                    out.push((k, gn));
                }
            }
            if out.len() == goals.len() {
                break;
            }
            if out.len() >= n {
                cutoff.get_or_insert(gn);
                continue;
            }
            for_successors(map, c, start, |j, cost, _| {
                let ng = gn + cost;
                let node = &mut self.nodes[j];
                if node.stamp != epoch || ng < node.g {
                    *node = Node {
                        g: ng,
                        parent: c as u32,
                        stamp: epoch,
                    };
                    self.open.push(ng, ng, j as u32);
                }
            });
        }
        out.sort_unstable_by_key(|&(k, cost)| (cost, k));
        out.truncate(n);
        out
    }

    /// Cells from `start` to `end` into `cells`.
    fn trace(&mut self, start: usize, end: usize) {
        self.cells.clear();
        let mut n = end;
        self.cells.push(n as u32);
        while n != start {
            n = self.nodes[n].parent as usize;
            self.cells.push(n as u32);
        }
        self.cells.reverse();
    }

    /// Geometric length (metres) of the searched path from `start` to `end`.
    fn length_to(&self, map: &FloorMap, start: usize, end: usize) -> f32 {
        let w = map.geometry().width;
        let cell = map.geometry().cell;
        let mut n = end;
        let (mut straight, mut diagonal) = (0u32, 0u32);
        while n != start {
            let p = self.nodes[n].parent as usize;
            if p % w != n % w && p / w != n / w {
                diagonal += 1;
            } else {
                straight += 1;
            }
            n = p;
        }
        cell * (straight as f32 + diagonal as f32 * std::f32::consts::SQRT_2)
    }
}

/// Buckets of the open list in a ring: one per estimate value. With a
/// consistent heuristic the estimates popped never decrease and a pushed one
/// exceeds the current by at most a step cost plus a heuristic step, so a
/// ring of `RING` buckets holds them all (Dial's bucket queue): pushing and
/// popping cost O(1) instead of a binary heap's O(log n). Within a bucket
/// the last pushed comes first, which prefers deeper nodes among equal
/// estimates, like the usual tie-break.
#[derive(Debug, Clone, Default)]
struct Buckets {
    ring: Vec<Vec<(u32, u32)>>,
    current: u32,
    count: usize,
}

/// Ring size: above the largest step cost plus the largest heuristic step.
const RING: usize = 1024;
const _: () = assert!(RING as u32 > STEP_COST[2][1] + STEP_COST[0][1]);

impl Buckets {
    fn reset(&mut self, first: u32) {
        if self.ring.len() != RING {
            self.ring = vec![Vec::new(); RING];
        }
        if self.count > 0 {
            for b in &mut self.ring {
                b.clear();
            }
        }
        self.count = 0;
        self.current = first;
    }

    #[inline]
    fn push(&mut self, f: u32, g: u32, n: u32) {
        debug_assert!(f >= self.current && ((f - self.current) as usize) < RING);
        self.ring[f as usize % RING].push((g, n));
        self.count += 1;
    }

    /// The `(cost so far, cell)` of a smallest estimate.
    #[inline]
    fn pop(&mut self) -> Option<(u32, u32)> {
        if self.count == 0 {
            return None;
        }
        loop {
            if let Some(e) = self.ring[self.current as usize % RING].pop() {
                self.count -= 1;
                return Some(e);
            }
            self.current += 1;
        }
    }
}

/// Call `f(neighbour, step cost, (its column, its row))` for every cell the robot may step to from
/// `n` (the search started at `start`).
#[inline]
fn for_successors(map: &FloorMap, n: usize, start: usize, mut f: impl FnMut(usize, u32, (usize, usize))) {
    let g = map.geometry();
    let (w, h) = (g.width, g.height);
    let (c, r) = (n % w, n / w);
    let escaping = n == start || map.traversal(n) == Traversal::Restricted;
    const DIRS: [(i32, i32); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];
    for (d, &(dc, dr)) in DIRS.iter().enumerate() {
        let (nc, nr) = (c as i32 + dc, r as i32 + dr);
        if nc < 0 || nr < 0 || nc >= w as i32 || nr >= h as i32 {
            continue;
        }
        let j = nr as usize * w + nc as usize;
        let diagonal = d >= 4;
        if diagonal && (map.is_obstacle(r * w + nc as usize) || map.is_obstacle(nr as usize * w + c)) {
            continue;
        }
        let class = match map.traversal(j) {
            Traversal::Blocked => continue,
            Traversal::Restricted if !escaping => continue,
            Traversal::Free => 0,
            Traversal::Unknown => 1,
            Traversal::Restricted => 2,
        };
        f(j, STEP_COST[class][usize::from(diagonal)], (nc as usize, nr as usize));
    }
}

/// The `pathfinding` crate's A* with exactly the planner's moves and costs
/// between two cells: `(cost x100, cells on the path)`, or `None`. Kept so
/// the benchmark can compare it with the hand-written search and a test can
/// check that they agree.
pub fn pathfinding_astar(map: &FloorMap, from: [f32; 2], goal: [f32; 2]) -> Option<(u32, usize)> {
    let start = map.cell_of(from)?;
    let target = map.cell_of(goal)?;
    let w = map.geometry().width;
    let (gc, gr) = ((target % w) as i64, (target / w) as i64);
    let (path, cost) = pathfinding::directed::astar::astar(
        &start,
        |&n| {
            let mut succ = Vec::with_capacity(8);
            for_successors(map, n, start, |j, c, _| succ.push((j, c)));
            succ
        },
        |&i| {
            let dc = ((i % w) as i64 - gc).unsigned_abs() as u32;
            let dr = ((i / w) as i64 - gr).unsigned_abs() as u32;
            let (lo, hi) = (dc.min(dr), dc.max(dr));
            STEP_COST[0][0] * (hi - lo) + STEP_COST[0][1] * lo
        },
        |&i| i == target,
    )?;
    Some((cost, path.len()))
}

/// The hand-written search's `(cost x100, cells on the path)` for the same
/// query as [`pathfinding_astar`] (between two cells, no stand-in goal).
pub fn grid_astar(planner: &mut Planner, map: &FloorMap, from: [f32; 2], goal: [f32; 2]) -> Option<(u32, usize)> {
    let start = map.cell_of(from)?;
    let cell = map.cell_of(goal)?;
    let goal = Goal {
        cell,
        point: goal,
        around: None,
    };
    let (cost, end) = planner.search.run(map, start, &[goal], true)?;
    planner.search.trace(start, end);
    Some((cost, planner.search.cells.len()))
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Distance from `p` to segment `ab`, and the segment parameter of the
/// nearest point.
fn project(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> (f32, f32) {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + dx * t, a[1] + dy * t];
    (dist(p, q), t)
}

/// An angle in `(-pi, pi]`.
fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let mut a = a % TAU;
    if a > PI {
        a -= TAU;
    } else if a <= -PI {
        a += TAU;
    }
    a
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use crate::agent::config::AgentConfig;

    fn config() -> AgentConfig {
        AgentConfig {
            map_size: 10.0,
            ..AgentConfig::default()
        }
    }

    /// A 10 x 10 m map (centre (5, 5)) with a wall at x = 5 and doors where
    /// `door(y)` says.
    fn walled(door: impl Fn(f32) -> bool) -> FloorMap {
        let mut m = FloorMap::new(0.0, [5.0, 5.0], &config());
        let g = *m.geometry();
        let cells: Vec<usize> = (0..g.height)
            .filter(|&r| !door(g.center(0, r)[1]))
            .flat_map(|r| {
                let c = g.cell_of([5.0, 0.0]).unwrap().0;
                [g.index(c, r), g.index(c + 1, r)]
            })
            .collect();
        m.test_mark_obstacles(cells);
        m
    }

    /// Drive the planner with a kinematic robot (0.25 m steps, 30 degree
    /// turns; a step into an obstacle cell is a collision): the steps taken
    /// until `Reached`, or `None` after `limit` steps or on `Unreachable`.
    fn drive(map: &mut FloorMap, from: [f32; 2], yaw: f32, goal: [f32; 2], limit: usize) -> Option<usize> {
        let mut planner = Planner::new();
        let (mut p, mut yaw) = (from, yaw);
        for step in 0..limit {
            match planner.next(map, p, yaw, goal, 0.35) {
                PlanStep::Reached => return Some(step),
                PlanStep::Unreachable => return None,
                PlanStep::Command(Command::TurnLeft) => yaw += 30f32.to_radians(),
                PlanStep::Command(Command::TurnRight) => yaw -= 30f32.to_radians(),
                PlanStep::Command(Command::MoveForward) => {
                    let q = [p[0] + 0.25 * yaw.cos(), p[1] + 0.25 * yaw.sin()];
                    let blocked = (0..=5).any(|k| {
                        let t = k as f32 / 5.0;
                        let s = [p[0] + (q[0] - p[0]) * t, p[1] + (q[1] - p[1]) * t];
                        map.cell_of(s).is_none_or(|i| map.is_obstacle(i))
                    });
                    if blocked {
                        map.mark_blocked_ahead(p, yaw, 0.25);
                        planner.note_collision();
                    } else {
                        p = q;
                    }
                }
                PlanStep::Command(c) => panic!("unexpected {c:?}"),
            }
        }
        None
    }

    #[test]
    fn agent_planner_walks_through_the_door() {
        let mut m = walled(|y| (4.5..5.5).contains(&y));
        let steps = drive(&mut m, [2.0, 2.0], 0.0, [8.0, 8.0], 150).expect("reached the other room");
        // ~8.5 m of path = 34 forward steps, plus a few turns (a path at 45
        // degrees to the 30-degree headings must not cost a turn per step).
        assert!(steps <= 45, "{steps} steps");
    }

    #[test]
    fn agent_planner_enclosed_goal_is_unreachable() {
        let mut m = walled(|_| false);
        assert_eq!(drive(&mut m, [2.0, 2.0], 0.0, [8.0, 8.0], 50), None);
        let mut planner = Planner::new();
        assert_eq!(
            planner.next(&m, [2.0, 2.0], 0.0, [8.0, 8.0], 0.35),
            PlanStep::Unreachable
        );
        assert!(planner.path().is_empty());
        assert_eq!(planner.path_length_to(&m, [2.0, 2.0], [8.0, 8.0]), None);
    }

    #[test]
    fn agent_planner_replans_around_a_ban() {
        let mut m = walled(|y| (2.0..3.0).contains(&y) || (7.0..8.0).contains(&y));
        let mut planner = Planner::new();
        let (from, goal) = ([2.0, 2.5], [8.0, 2.5]);
        assert!(matches!(planner.next(&m, from, 0.0, goal, 0.35), PlanStep::Command(_)));
        assert!(
            planner.path().iter().all(|p| p[1] < 4.0),
            "first path uses the near door"
        );
        let short = planner.path_length_to(&m, from, goal).unwrap();
        assert!((short - 6.0).abs() < 0.3, "{short}");
        m.ban_disk([5.0, 2.5], 1.0);
        assert!(matches!(planner.next(&m, from, 0.0, goal, 0.35), PlanStep::Command(_)));
        let path = planner.path();
        assert!(path.iter().any(|p| p[1] > 6.5), "new path uses the far door");
        assert!(path.iter().all(|&p| !m.is_banned(p)));
        let long = planner.path_length_to(&m, from, goal).unwrap();
        assert!(long > short + 4.0, "{long} vs {short}");
    }

    #[test]
    fn agent_planner_blocked_goal_is_replaced_by_a_near_free_cell() {
        let mut m = walled(|y| (4.5..5.5).contains(&y));
        // A goal on the wall, reachable from the wall's face within 0.5 m.
        let goal = [5.05, 2.0];
        let mut planner = Planner::new();
        assert!(matches!(
            planner.next(&m, [2.0, 2.0], 0.0, goal, 0.35),
            PlanStep::Command(_)
        ));
        let aim = *planner.path().last().unwrap();
        assert!((aim[0] - goal[0]).abs() <= 0.5 && aim[0] < 4.85, "{aim:?}");
        assert!(drive(&mut m, [2.0, 2.0], 0.0, goal, 60).is_some());
    }

    #[test]
    fn agent_planner_path_lengths_match_single_queries() {
        let m = walled(|y| (4.5..5.5).contains(&y));
        let mut planner = Planner::new();
        let goals = [[8.0, 8.0], [3.0, 3.0], [5.05, 9.0], [9.5, 0.5]];
        let mut out = Vec::new();
        planner.path_lengths(&m, [2.0, 2.0], &goals, &mut out);
        for (g, got) in goals.iter().zip(&out) {
            let single = planner.path_length_to(&m, [2.0, 2.0], *g);
            assert_eq!(got.is_some(), single.is_some(), "{g:?}");
            if let (Some(a), Some(b)) = (got, single) {
                // Equal-cost paths may differ in their diagonal count, a little.
                assert!((a - b).abs() < 0.1, "{g:?}: {a} vs {b}");
            }
        }
        assert!(out.iter().all(Option::is_some));
    }

    #[test]
    fn agent_planner_nearest_reachable_orders_by_path_and_skips_the_walled_off() {
        // A wall at x = 5 with a door at y in [8, 9]; a closed box round (2, 8).
        let mut m = walled(|y| (8.0..9.0).contains(&y));
        let g = *m.geometry();
        let boxed: Vec<usize> = (0..g.len())
            .filter(|&i| {
                let c = g.center_of_index(i);
                let (dx, dy) = ((c[0] - 2.0).abs(), (c[1] - 8.0).abs());
                dx.max(dy) >= 0.6 && dx.max(dy) < 0.7
            })
            .collect();
        m.test_mark_obstacles(boxed);
        let mut planner = Planner::new();
        let from = [3.0, 2.0];
        let goals = [
            [6.0, 2.0], // 3 m in a straight line, ~14 m through the door
            [2.0, 8.0], // inside the box: no path
            [3.0, 5.0], // 3 m, straight
            [0.5, 2.0], // 2.5 m
            [8.0, 8.5], // beyond the door, ~11 m
        ];
        let all = planner.nearest_reachable(&m, from, &goals, 10);
        let everything = planner.last_expanded();
        let order: Vec<usize> = all.iter().map(|&(k, _)| k).collect();
        assert_eq!(order, vec![3, 2, 4, 0]);
        assert!(all.windows(2).all(|w| w[0].1 <= w[1].1), "{all:?}");
        // On explored-free cells the cost is the path length.
        let mut lengths = Vec::new();
        planner.path_lengths(&m, from, &goals, &mut lengths);
        assert_eq!(lengths[1], None);
        // Unknown cells cost 1.5: the cost is at least the length, at most 1.5 x.
        for &(k, cost) in &all {
            let len = lengths[k].unwrap();
            assert!(cost >= len - 0.1 && cost <= 1.5 * len + 0.1, "{k}: {cost} vs {len}");
        }
        // Asking for two stops after two.
        let two = planner.nearest_reachable(&m, from, &goals, 2);
        assert_eq!(two, all[..2].to_vec());
        // ... and searches less than half of what the full search did
        // (which had to exhaust every reachable cell for the boxed goal).
        assert!(everything > g.len() / 2, "{everything}");
        assert!(
            planner.last_expanded() < everything / 2,
            "{} vs {everything}",
            planner.last_expanded()
        );
        assert!(planner.nearest_reachable(&m, from, &goals, 0).is_empty());
        assert!(planner.nearest_reachable(&m, [-50.0, 0.0], &goals, 3).is_empty());
    }

    #[test]
    fn agent_planner_agrees_with_the_pathfinding_crate() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let mut m = FloorMap::new(0.0, [5.0, 5.0], &config());
            let g = *m.geometry();
            let obstacles: Vec<usize> = (0..300).map(|_| rng.random_range(0..g.len())).collect();
            m.test_mark_obstacles(obstacles);
            let explored: Vec<usize> = (0..20000).map(|_| rng.random_range(0..g.len())).collect();
            m.test_mark_explored(explored);
            let mut planner = Planner::new();
            for _ in 0..5 {
                let a = [rng.random_range(0.5..9.5), rng.random_range(0.5..9.5)];
                let b = [rng.random_range(0.5..9.5), rng.random_range(0.5..9.5)];
                let ours = grid_astar(&mut planner, &m, a, b).map(|r| r.0);
                let theirs = pathfinding_astar(&m, a, b).map(|r| r.0);
                assert_eq!(ours, theirs, "{a:?} -> {b:?}");
            }
        }
    }
}
