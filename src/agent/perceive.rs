//! One observation into the agent's state: the floor it stands on, the
//! maps, the fused objects, the memory of views, and the PoIs these imply.

use super::decision::PoiKind;
use super::navigator::{Agent, Mode};
use super::objects::{ObjectState, lift, viewpoint};
use super::observation::Label;
use super::observation::{Command, Observation};
use super::poi::{Poi, dist};
use super::stairs::stair_entry;

/// Frontier PoIs closer than this to each other are one, metres.
const FRONTIER_MERGE_RADIUS: f32 = 1.0;

/// A frontier PoI still counts as frontier within this distance of one, metres.
const FRONTIER_TOLERANCE: f32 = 0.3;

/// Tread points lifted from one stair detection, and kept per stair, at most.
const TREAD_POINTS_PER_VIEW: usize = 150;
const MAX_TREAD_POINTS: usize = 3000;

/// Stair PoIs are placed anew this often (steps), as more of the stair is
/// seen; a stair without an entry is looked at again as often.
const STAIR_REFRESH_STEPS: u32 = 8;

/// A frontier the planner found no way to gets no PoI for this many steps
/// (the map around it may open up meanwhile).
const UNREACHABLE_RETRY_STEPS: u32 = 30;

/// Suspect viewpoints stand this far from the object, metres.
pub(super) const VIEWPOINT_DISTANCE: f32 = 1.0;

impl Agent {
    pub(super) fn perceive(&mut self, obs: &Observation) {
        self.passive_due.clear();
        let pose = obs.pose;
        let here = [pose.position[0], pose.position[1]];
        let feet = pose.position[2] - self.body.camera_height;
        if self.floors.is_empty() {
            self.arrive_on_level(feet);
        }
        let prev = self.trajectory.last().copied();
        self.trajectory.push((here, pose.yaw, feet, self.floor));
        if self.last_command == Some(Command::MoveForward)
            && let Some((p, yaw, _, _)) = prev
            && dist(p, here) < 0.02
        {
            self.stats.blocked_moves += 1;
            self.blocked_streak += 1;
            // The move stopped somewhere along its length: block the whole
            // stretch ahead, so the planner does not push into it again.
            let step = self.body.forward_step;
            for k in 2..=5 {
                let d = step * k as f32 / 5.0;
                self.floors[self.floor].map.mark_blocked_ahead(p, yaw, d);
            }
        } else if self.last_command == Some(Command::MoveForward) {
            self.blocked_streak = 0;
        }
        self.memory.record(obs, self.step, self.map().level_z());
        // Mapping assumes the feet are on the floor's level: on a stair they
        // are not, and the views there would smear the maps.
        let level = self.map().level_z();
        if (feet - level).abs() > Self::level_tolerance() || matches!(self.mode, Mode::Climb { .. }) {
            return;
        }
        let sized = self.objects.integrate_sized(obs, self.step, level);
        let image = (obs.intrinsics.width * obs.intrinsics.height) as f32;
        let min_area = self.config.passive_min_share * image;
        // objects large enough in this view to be judged from it
        let judgeable: Vec<u32> = sized.iter().filter(|t| t.1 as f32 >= min_area).map(|t| t.0).collect();
        let touched: Vec<u32> = sized.iter().map(|t| t.0).collect();
        self.collect_treads(obs, level);
        self.mark_stairs();
        // Turning in place, every other view goes into the floor map: views
        // 60 degrees apart still overlap (the field of view is 79), and the
        // map update is a fifth of a step's work. Objects and stairs take
        // every view.
        let turned = matches!(self.last_command, Some(Command::TurnLeft | Command::TurnRight));
        let skip = turned && !self.turn_view_skipped;
        self.turn_view_skipped = skip;
        if !skip {
            // what changed is read back through the map's frontiers and revision
            self.floors[self.floor]
                .map
                .integrate(obs.depth, &obs.intrinsics, &pose, &self.body, &self.config);
        }
        self.update_frontier_pois();
        self.update_object_pois(&touched, &judgeable);
        self.update_stair_pois();
    }

    /// Stair regions from the detector go into the map's stair layer, so the
    /// planner may walk onto them.
    fn mark_stairs(&mut self) {
        let g = *self.map().geometry();
        let cells: Vec<usize> = self
            .seen_stairs()
            .iter()
            .filter_map(|&id| self.objects.stair_cells(id))
            .flat_map(|c| c.iter().filter_map(|&p| g.index_of(p)))
            .collect();
        if !cells.is_empty() {
            self.floors[self.floor].map.mark_stair_cells(cells);
        }
    }

    /// Keep 3D points of every stair detection, by the stair object they
    /// fused into: their heights tell which way the stair runs.
    fn collect_treads(&mut self, obs: &Observation, level: f32) {
        for det in obs.detections.iter().filter(|d| d.label == Label::Stairs) {
            let Some(lifted) = lift(det, obs.depth, &obs.intrinsics, &obs.pose, TREAD_POINTS_PER_VIEW) else {
                continue;
            };
            let c = lifted.center;
            let Some(id) = self
                .objects
                .stairs()
                .filter(|o| (o.level_z() - level).abs() < Self::level_tolerance())
                .map(|o| (o.id(), dist([o.center()[0], o.center()[1]], [c[0], c[1]])))
                .filter(|(_, d)| *d < 3.0)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(id, _)| id)
            else {
                continue;
            };
            let points = self.treads.entry(id).or_default();
            points.extend_from_slice(&lifted.points);
            if points.len() > MAX_TREAD_POINTS {
                // keep an even thinning of what was seen, old and new
                let keep: Vec<[f32; 3]> = points.iter().step_by(2).copied().collect();
                *points = keep;
            }
        }
    }

    /// Stairs on this floor's level the detector is sure enough of (tau_stair).
    pub(super) fn seen_stairs(&self) -> Vec<u32> {
        let level = self.map().level_z();
        let tau = self.config.tau_stair;
        self.objects
            .stairs()
            .filter(|o| (o.level_z() - level).abs() < Self::level_tolerance() && o.confidence(Label::Stairs) > tau)
            .map(|o| o.id())
            .collect()
    }

    /// Frontier clusters become PoIs (a cluster that grew or appeared moves
    /// its point, and gets a PoI there unless one is near); PoIs whose spot is
    /// no longer frontier are dropped.
    fn update_frontier_pois(&mut self) {
        let floor = self.floor;
        // drop the stale ones first, so they do not shadow a cluster's new point
        let map = &self.floors[floor].map;
        self.pois.retain(|p| {
            p.kind != PoiKind::Frontier || p.floor != floor || map.is_frontier(p.point, FRONTIER_TOLERANCE)
        });
        let step = self.step;
        self.unreachable_frontiers
            .retain(|&(_, _, at)| step < at + UNREACHABLE_RETRY_STEPS);
        let unreachable = &self.unreachable_frontiers;
        let points: Vec<[f32; 2]> = map
            .frontiers()
            .iter()
            .filter(|f| f.cells as usize >= self.config.min_frontier_cells)
            .map(|f| f.point)
            .filter(|&p| !map.is_banned(p))
            .filter(|&p| {
                !unreachable
                    .iter()
                    .any(|&(f, q, _)| f == floor && dist(p, q) < FRONTIER_MERGE_RADIUS)
            })
            .collect();
        for point in points {
            if self
                .pois
                .near(PoiKind::Frontier, floor, point, FRONTIER_MERGE_RADIUS)
                .is_some()
            {
                continue;
            }
            self.pois.add(Poi {
                id: 0,
                kind: PoiKind::Frontier,
                point,
                floor,
                object: None,
                stair_direction: 0,
                heading: 0.0,
                axis_origin: point,
                facing: 0.0,
                created: self.step,
            });
            self.stats.frontier_pois_made += 1;
        }
    }

    /// Objects that may be the goal get a viewpoint PoI; one that is the
    /// goal beyond doubt becomes the target.
    /// A suspect in view, large enough in it to be judged (`judgeable`),
    /// that has not had its passive question is due one
    /// (`ask_passive_confirm`, right after this observation).
    fn update_object_pois(&mut self, touched: &[u32], judgeable: &[u32]) {
        let goal = self.goal;
        for &id in touched {
            if self.unreachable.contains(&id) {
                continue;
            }
            if self.objects.is_target(id, goal, self.config.tau_target) {
                if self.target.is_none() {
                    self.target = Some(id);
                }
                continue;
            }
            if self.config.passive_confirmation
                && judgeable.contains(&id)
                && self.objects.is_suspect(id, goal, self.config.tau_sus)
                && self
                    .objects
                    .get(id)
                    .is_some_and(|o| o.state() == ObjectState::Candidate)
                && !self.passively_checked.contains(&id)
                && !self.passive_due.contains(&id)
            {
                self.passive_due.push(id);
            }
            let can_confirm = self.confirmations < self.config.t_con;
            if !can_confirm
                || !self.objects.is_suspect(id, goal, self.config.tau_sus)
                || self.pois.for_object(PoiKind::SuspectObject, id).is_some()
                || self.reviewed.contains(&id)
            {
                continue;
            }
            let map = &self.floors[self.floor].map;
            let geometry = *map.geometry();
            let free = |i: usize| map.is_navigable(i);
            let Some(obj) = self.objects.get(id) else { continue };
            let Some((point, facing)) = viewpoint(obj, &geometry, &free, VIEWPOINT_DISTANCE) else {
                continue;
            };
            self.pois.add(Poi {
                id: 0,
                kind: PoiKind::SuspectObject,
                point,
                floor: self.floor,
                object: Some(id),
                stair_direction: 0,
                heading: 0.0,
                axis_origin: point,
                facing,
                created: self.step,
            });
            self.stats.suspect_pois_made += 1;
        }
    }

    /// The largest stair regions seen from this floor, each with a PoI where
    /// the explored floor meets it (at most n_stair).
    fn update_stair_pois(&mut self) {
        let floor = self.floor;
        let level = self.map().level_z();
        let mut stairs: Vec<(u32, usize)> = self
            .seen_stairs()
            .into_iter()
            .map(|id| (id, self.objects.stair_cells(id).map_or(0, <[[f32; 2]]>::len)))
            .collect();
        stairs.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        stairs.truncate(self.config.n_stair);
        for (id, _) in stairs {
            let existing = self.pois.for_object(PoiKind::Stair, id).map(|p| (p.id, p.created));
            if existing.is_some_and(|(_, created)| self.step < created + STAIR_REFRESH_STEPS) {
                continue;
            }
            // placed anew below, unless the agent is already climbing it
            let walking_to = existing.is_some_and(|(poi, _)| matches!(self.mode, Mode::GoTo { poi: p } if p == poi));
            if let Some((poi, _)) = existing {
                if matches!(self.mode, Mode::Climb { poi: p, .. } if p == poi) {
                    continue;
                }
                if !walking_to {
                    self.pois.remove(poi);
                }
            }
            if existing.is_none()
                && self
                    .stair_entry_tried
                    .get(&id)
                    .is_some_and(|&at| self.step < at + STAIR_REFRESH_STEPS)
            {
                continue;
            }
            let Some(obj) = self.objects.get(id) else { continue };
            let map = &self.floors[floor].map;
            let center_z = obj.center()[2];
            let treads = self.treads.get(&id).map(Vec::as_slice).unwrap_or(&[]);
            let entry = stair_entry(map, treads, level, self.here().0)
                .filter(|e| !self.entry_failed(floor, e.point, e.heading()));
            if let Some((poi, _)) = existing.filter(|_| walking_to) {
                // On the way there: the entry and the run follow what the
                // stair now shows (seen from nearer, the first guess at its
                // run may be far off); with no entry now, the old one stays.
                let step = self.step;
                if let (Some(e), Some(p)) = (entry, self.pois.get_mut(poi)) {
                    p.point = e.point;
                    p.heading = e.heading();
                    p.facing = e.heading();
                    p.axis_origin = e.axis_origin;
                }
                if let Some(p) = self.pois.get_mut(poi) {
                    p.created = step;
                }
                continue;
            }
            let Some(entry) = entry else {
                self.stair_entry_tried.insert(id, self.step);
                continue;
            };
            let direction = if center_z > level + 0.25 { 1 } else { -1 };
            self.pois.add(Poi {
                id: 0,
                kind: PoiKind::Stair,
                point: entry.point,
                floor,
                object: Some(id),
                stair_direction: direction,
                heading: entry.heading(),
                axis_origin: entry.axis_origin,
                facing: entry.heading(),
                created: self.step,
            });
            self.stats.stair_pois_made += 1;
        }
    }
}
