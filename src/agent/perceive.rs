//! One observation into the agent's state: the floor it stands on, the
//! maps, the fused objects, the memory of views, and the PoIs these imply.

use super::decision::PoiKind;
use super::navigator::{Agent, Mode};
use super::objects::{ObjectState, lift, viewpoint};
use super::observation::Label;
use super::observation::{Command, Observation};
use super::poi::{Poi, StairVerdict, dist};
use super::stairs::{sinking_entry, stair_entry};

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
const VIEWPOINT_DISTANCE: f32 = 1.0;

/// A sinking region within this distance of a detected stair's PoI (its
/// entry or the end of its run) is that stair's well, metres.
const SINKING_COVER_RADIUS: f32 = 1.0;

/// Climbs given up at this many entries on a sinking region's edge (within
/// `SINKING_FAILED_RADIUS`) make it a drop-off, not a way down: it is
/// offered no more on this floor.
const SINKING_MAX_FAILURES: usize = 2;
const SINKING_FAILED_RADIUS: f32 = 1.5;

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
        if self.step.is_multiple_of(STAIR_REFRESH_STEPS) {
            self.update_sinking_stair_pois();
        }
    }

    /// Stair regions from the detector go into the map's stair layer, so the
    /// planner may walk onto them (only those the policy took for stairs).
    pub(super) fn mark_stairs(&mut self) {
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

    /// Stairs on this floor's level the detector is sure enough of
    /// (tau_stair) and the policy took for stairs (`stair_type`: not "none").
    pub(super) fn seen_stairs(&self) -> Vec<u32> {
        self.detected_stairs()
            .into_iter()
            .filter(|&id| self.pois.stair_verdict(id).is_some_and(StairVerdict::is_stair))
            .collect()
    }

    /// Stairs past tau_stair on this floor's level that the policy has not
    /// been asked about yet (`ask_stair_types`, right after this observation).
    pub(super) fn untyped_stairs(&self) -> Vec<u32> {
        self.detected_stairs()
            .into_iter()
            .filter(|&id| self.pois.stair_verdict(id).is_none())
            .collect()
    }

    /// Stairs on this floor's level the detector is sure enough of (tau_stair).
    fn detected_stairs(&self) -> Vec<u32> {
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
            self.add_suspect_poi(id);
        }
    }

    /// A Suspect Object PoI for object `id`: a viewpoint `VIEWPOINT_DISTANCE`
    /// from it on navigable floor, facing it. `None` when no such cell is
    /// in reach (or the object is unknown).
    pub(super) fn add_suspect_poi(&mut self, id: u32) -> Option<u32> {
        let map = &self.floors[self.floor].map;
        let geometry = *map.geometry();
        let free = |i: usize| map.is_navigable(i);
        let obj = self.objects.get(id)?;
        let (point, facing) = viewpoint(obj, &geometry, &free, VIEWPOINT_DISTANCE)?;
        let poi = self.pois.add(Poi {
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
        Some(poi)
    }

    /// The largest stair regions seen from this floor, each with a PoI where
    /// the explored floor meets it (at most n_stair).
    pub(super) fn update_stair_pois(&mut self) {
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
            // the policy's word, or the guess from the height when it gave none
            let direction = match self.pois.stair_verdict(id) {
                Some(StairVerdict::Answered(way)) if way.direction() != 0 => way.direction(),
                _ => guessed_direction(center_z, level),
            };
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

impl Agent {
    /// Stair PoIs from the edges of sinking regions (`FloorMap::sinking_regions`,
    /// at least `min_sinking_cells` cells, touching explored navigable
    /// floor), placed anew every few steps: one per region no detected
    /// stair's PoI covers (within 1 m), going down, at the explored
    /// navigable cell before the region's edge nearest the robot, facing
    /// into it (`stairs::sinking_entry`); the largest regions first, while
    /// this floor has fewer than `n_stair` Stair PoIs. A region is a drop-off,
    /// not a way down, once climbs at two of its entries were given up: it
    /// gets no PoI any more. The PoI the agent walks to or climbs is kept as
    /// it is.
    fn update_sinking_stair_pois(&mut self) {
        let floor = self.floor;
        let here = self.here().0;
        let busy = match self.mode {
            Mode::GoTo { poi } | Mode::Climb { poi, .. } => Some(poi),
            _ => None,
        };
        let map = &self.floors[floor].map;
        let g = *map.geometry();
        let regions = map.sinking_regions(self.config.min_sinking_cells);
        let detected: Vec<([f32; 2], [f32; 2])> = self
            .pois
            .of(PoiKind::Stair, floor)
            .filter(|p| p.object.is_some())
            .map(|p| (p.point, p.axis_origin))
            .collect();
        let failed: Vec<[f32; 2]> = self
            .failed_entries
            .iter()
            .filter(|f| f.0 == floor)
            .map(|f| f.1)
            .collect();
        let mut wanted = Vec::new();
        for region in &regions {
            let near = |q: [f32; 2], r: f32| region.cells.iter().any(|&i| dist(g.center_of_index(i), q) <= r);
            if detected
                .iter()
                .any(|&(p, o)| near(p, SINKING_COVER_RADIUS) || near(o, SINKING_COVER_RADIUS))
            {
                continue;
            }
            let failures = failed
                .iter()
                .filter(|&&f| {
                    region
                        .edge
                        .iter()
                        .any(|&i| dist(g.center_of_index(i), f) <= SINKING_FAILED_RADIUS)
                })
                .count();
            if failures >= SINKING_MAX_FAILURES {
                continue;
            }
            let Some(entry) = sinking_entry(map, region, here) else {
                continue;
            };
            if self.entry_failed(floor, entry.point, entry.heading()) || map.is_banned(entry.point) {
                continue;
            }
            wanted.push(entry);
        }
        // the PoIs already there stay where an entry is still wanted (or the
        // agent is on its way); the others go
        let old: Vec<Poi> = self
            .pois
            .of(PoiKind::Stair, floor)
            .filter(|p| p.object.is_none())
            .cloned()
            .collect();
        for p in old {
            let matched = wanted.iter().position(|e| dist(e.point, p.point) < 0.3);
            if let Some(k) = matched {
                wanted.remove(k);
            } else if busy != Some(p.id) {
                self.pois.remove(p.id);
            }
        }
        for entry in wanted {
            if self.pois.of(PoiKind::Stair, floor).count() >= self.config.n_stair {
                break;
            }
            let poi = self.pois.add(Poi {
                id: 0,
                kind: PoiKind::Stair,
                point: entry.point,
                floor,
                object: None,
                stair_direction: -1,
                heading: entry.heading(),
                axis_origin: entry.axis_origin,
                facing: entry.heading(),
                created: self.step,
            });
            tracing::debug!(
                step = self.step,
                poi,
                level = self.floors[floor].map.level_z(),
                point = ?entry.point,
                heading = entry.heading(),
                "sinking stair PoI"
            );
            self.stats.stair_pois_made += 1;
        }
    }
}

/// The way a stair object leads guessed from its height: up when its centre
/// lies more than 0.25 m above the floor, else down. Used when the policy
/// gave no usable `stair_type` answer.
pub(super) fn guessed_direction(center_z: f32, level: f32) -> i8 {
    if center_z > level + 0.25 { 1 } else { -1 }
}

#[cfg(test)]
mod tests {
    use std::f32::consts::FRAC_PI_2;

    use super::*;
    use crate::agent::config::AgentConfig;
    use crate::agent::decision::{Choice, Decision, ImageSource, Policy, Reply, StairWay, Task};
    use crate::agent::map::synthetic::BoxWorld;
    use crate::agent::markers;
    use crate::agent::observation::{Body, CameraPose, Colour, Detection, Intrinsics, Label, Mask};
    use crate::agent::prompts::Prompts;
    use crate::scene::Category;

    /// Answers `stair_type` with `answer` (unreadable when `None`), the rest
    /// with the first marker or no; keeps every decision.
    struct StairTeller {
        answer: Option<StairWay>,
        asked: Vec<Decision>,
    }

    impl Policy for StairTeller {
        fn decide(&mut self, d: &Decision) -> Reply {
            self.asked.push(d.clone());
            match d.task {
                Task::StairType => match self.answer {
                    Some(way) => Reply::of(Choice::Stair(way)),
                    None => Reply {
                        unreadable: true,
                        ..Reply::of(Choice::Select(0))
                    },
                },
                Task::FrontierSelect | Task::StairSelect => Reply::of(Choice::Select(d.candidates[0].marker)),
                _ => Reply::of(Choice::YesNo(false)),
            }
        }
    }

    const K: (u32, u32) = (640, 480);

    fn intrinsics() -> Intrinsics {
        Intrinsics::from_hfov(K.0, K.1, 79.0, 0.5, 5.0)
    }

    /// The agent in the two-room world's far room, `steps` observations
    /// alternating between 3 m and 2 m short of its 1.5 m deep well (the
    /// rim at y = 5.5), facing it. From the farther spot a stair detection
    /// covers the level strip of floor before the rim (what a stair going
    /// down shows from above), when `stair` is set.
    fn near_the_well(config: AgentConfig, stair: bool, answer: Option<StairWay>, steps: usize) -> (Agent, StairTeller) {
        let world = BoxWorld::two_rooms();
        let body = Body::default();
        let k = intrinsics();
        let rgb: Vec<u8> = (0..K.0 * K.1 * 3).map(|i| (i % 251) as u8 / 2 + 60).collect();
        let strip = Detection {
            label: Label::Stairs,
            confidence: 0.6,
            mask: Mask {
                x0: 220,
                y0: 380,
                width: 200,
                height: 28,
                bits: vec![true; 200 * 28],
            },
        };
        let mut agent = Agent::new(config, body, Category::Bed, Prompts::builtin());
        let mut policy = StairTeller {
            answer,
            asked: Vec::new(),
        };
        let mut depth = Vec::new();
        for step in 0..steps {
            let y = if step % 2 == 0 { 3.0 } else { 4.0 };
            let pose = CameraPose {
                position: [8.75, y, body.camera_height],
                yaw: FRAC_PI_2,
                pitch: 0.0,
            };
            world.render_depth(&k, &pose, &mut depth);
            let detections = if stair && step % 2 == 0 {
                std::slice::from_ref(&strip)
            } else {
                &[]
            };
            let obs = Observation {
                rgb: Colour::Pixels {
                    rgb: &rgb,
                    intrinsics: k,
                },
                depth: &depth,
                pose,
                intrinsics: k,
                detections,
            };
            agent.act(&obs, &mut policy);
        }
        (agent, policy)
    }

    fn stair_pois(agent: &Agent) -> Vec<Poi> {
        agent.pois.of(PoiKind::Stair, agent.floor).cloned().collect()
    }

    fn stair_cells_marked(agent: &Agent) -> usize {
        let map = agent.map();
        (0..map.geometry().len()).filter(|&i| map.is_stair(i)).count()
    }

    #[test]
    fn agent_asks_a_stairs_type_once_in_the_current_view_with_its_outline() {
        let (agent, policy) = near_the_well(AgentConfig::default(), true, Some(StairWay::Down), 12);
        let asked: Vec<&Decision> = policy.asked.iter().filter(|d| d.task == Task::StairType).collect();
        assert_eq!(asked.len(), 1, "one question for the one stair over six sightings");
        let d = asked[0];
        assert_eq!(d.step, 0, "asked when its confidence first passed tau_stair");
        assert_eq!((d.images.len(), d.sources.len()), (1, 1));
        assert!(
            matches!(d.sources[0], ImageSource::View { step: 0, .. }),
            "the current view: {:?}",
            d.sources[0]
        );
        assert_eq!(d.candidates.len(), 1);
        assert_eq!((d.candidates[0].marker, d.candidates[0].kind), (1, PoiKind::Stair));
        let center = d.object_center.expect("the stair's centre");
        assert!((center[1] - 5.25).abs() < 0.4 && center[2].abs() < 0.1, "{center:?}");
        assert!(d.prompt.contains("red box") && d.prompt.matches("<image>").count() == 1);
        // the outline is drawn in the markers' red around the strip's pixels
        let img = &d.images[0];
        let red = |x: u32, y: u32| *img.get_pixel(x, y) == markers::MARKER_FILL;
        assert!(red(300, 379) || red(300, 378), "top edge of the box");
        assert!((0..K.0).filter(|&x| red(x, 378)).count() > 150);
        assert!(!red(320, 394), "inside the box the view is left as it was");
        assert_eq!(agent.stats().decisions.get("stair_type"), Some(&1));
    }

    #[test]
    fn agent_trusts_the_stairs_type_answer() {
        // down: a Stair PoI going down, facing the well, and the strip is a stair
        let (agent, _) = near_the_well(AgentConfig::default(), true, Some(StairWay::Down), 12);
        let pois = stair_pois(&agent);
        let from_stair: Vec<&Poi> = pois.iter().filter(|p| p.object.is_some()).collect();
        assert_eq!(from_stair.len(), 1, "{pois:?}");
        assert_eq!(from_stair[0].stair_direction, -1);
        assert!(
            from_stair[0].point[1] < 5.3 && (from_stair[0].heading - FRAC_PI_2).abs() < 0.3,
            "{:?}",
            from_stair[0]
        );
        assert!(stair_cells_marked(&agent) > 0);
        // up: the policy's word beats the guess from the height (the strip is level: down)
        let (agent, _) = near_the_well(AgentConfig::default(), true, Some(StairWay::Up), 12);
        let pois = stair_pois(&agent);
        let from_stair: Vec<&Poi> = pois.iter().filter(|p| p.object.is_some()).collect();
        assert_eq!(from_stair.len(), 1, "{pois:?}");
        assert_eq!(from_stair[0].stair_direction, 1);
        // no usable answer: kept, the way guessed from its height
        let (agent, policy) = near_the_well(AgentConfig::default(), true, None, 12);
        assert_eq!(policy.asked.iter().filter(|d| d.task == Task::StairType).count(), 1);
        assert_eq!(agent.stats().unreadable, 1);
        let pois = stair_pois(&agent);
        assert!(
            pois.iter().any(|p| p.object.is_some() && p.stair_direction == -1),
            "{pois:?}"
        );
        // none: dropped; no PoI from it, no stair cells, never asked again
        let (agent, policy) = near_the_well(AgentConfig::default(), true, Some(StairWay::NotStair), 12);
        assert_eq!(policy.asked.iter().filter(|d| d.task == Task::StairType).count(), 1);
        assert!(stair_pois(&agent).iter().all(|p| p.object.is_none()));
        assert_eq!(stair_cells_marked(&agent), 0);
        assert!(agent.seen_stairs().is_empty() && agent.untyped_stairs().is_empty());
    }

    #[test]
    fn agent_offers_the_edge_of_a_sinking_region_as_a_stair_down() {
        // no detection at all: the well itself gives the Stair PoI, going
        // down, before its rim, facing into it
        let (agent, policy) = near_the_well(AgentConfig::default(), false, None, 9);
        assert!(policy.asked.iter().all(|d| d.task != Task::StairType));
        let pois = stair_pois(&agent);
        assert_eq!(pois.len(), 1, "{pois:?}");
        let p = &pois[0];
        assert_eq!((p.object, p.stair_direction), (None, -1));
        assert!(
            (5.5 - 1.2..5.5).contains(&p.point[1]) && (8.0..9.5).contains(&p.point[0]),
            "{p:?}"
        );
        assert!((p.heading - FRAC_PI_2).abs() < 0.3, "faces into the well: {p:?}");
        let map = agent.map();
        let cell = map.cell_of(p.point).unwrap();
        assert!(map.is_explored(cell) && map.is_navigable(cell));
        // a minimum above the well's size: no PoI
        let big = AgentConfig {
            min_sinking_cells: 100_000,
            ..AgentConfig::default()
        };
        let (agent, _) = near_the_well(big, false, None, 9);
        assert!(stair_pois(&agent).is_empty());
        // a detected stair covering the well takes its place: one PoI, the stair's
        let (agent, _) = near_the_well(AgentConfig::default(), true, Some(StairWay::Down), 17);
        let pois = stair_pois(&agent);
        assert_eq!(pois.len(), 1, "{pois:?}");
        assert!(pois[0].object.is_some());
    }

    #[test]
    fn agent_gives_up_a_sinking_region_whose_climbs_failed() {
        let (mut agent, _) = near_the_well(AgentConfig::default(), false, None, 9);
        let p = stair_pois(&agent)[0].clone();
        // two climbs there got nowhere (navigator.rs records them so)
        agent.failed_entries.push((agent.floor, p.point, p.heading));
        agent.pois.remove(p.id);
        agent.step = 16;
        agent.update_sinking_stair_pois();
        let again = stair_pois(&agent);
        assert!(
            again
                .iter()
                .all(|q| dist(q.point, p.point) >= 1.0 || (q.heading - p.heading).abs() > 0.35),
            "the failed entry is not offered again: {again:?}"
        );
        agent
            .failed_entries
            .push((agent.floor, [p.point[0] + 0.6, p.point[1]], p.heading));
        for q in again {
            agent.pois.remove(q.id);
        }
        agent.update_sinking_stair_pois();
        assert!(stair_pois(&agent).is_empty(), "a drop-off: no PoI any more");
    }
}
