//! The six decisions (docs/rewards.md): which views to show, which markers to draw,
//! the prompt, and what the agent does with the reply.

use image::{Rgb, RgbImage};

use super::decision::{Candidate, Choice, Confirm, Decision, ImageSource, PoiKind, Policy, Reply, Task};
use super::markers;
use super::memory::View;
use super::navigator::{Agent, Mode};
use super::perceive::guessed_direction;
use super::poi::{Poi, StairVerdict};
use super::stagnation::{Picture, Review};

/// Explored cells are sampled every this many cells (each way) when a floor
/// summary asks which views cover the floor.
const SUMMARY_CELL_STRIDE: usize = 4;

/// A stair's outline must cover at least this many pixels each way in a
/// view for the view to show it (`stair_type`).
const MIN_BOX_SIDE: f32 = 6.0;

impl Agent {
    /// `frontier_select`: where to explore next. `None` when no frontier is left.
    pub(super) fn ask_frontier_select(&mut self, policy: &mut dyn Policy) -> Option<u32> {
        self.select(Task::FrontierSelect, PoiKind::Frontier, policy)
    }

    /// `stair_select`: which stair to take. `None` when no stair is known.
    pub(super) fn ask_stair_select(&mut self, policy: &mut dyn Policy) -> Option<u32> {
        self.select(Task::StairSelect, PoiKind::Stair, policy)
    }

    /// Offer PoIs of `kind` as numbered markers in the views that show them
    /// (see [`markers::choose_views_for_markers`]): every unbanned PoI of
    /// this floor is a candidate; those no view shows away from the image
    /// edge and those the agent's planner finds no path to on its own map
    /// are dropped first, then the n_prox nearest by the planner's path cost
    /// are offered. A lone candidate is taken without asking.
    fn select(&mut self, task: Task, kind: PoiKind, policy: &mut dyn Policy) -> Option<u32> {
        let (here, _) = self.here();
        let map = &self.floors[self.floor].map;
        let level = map.level_z();
        let mut pois: Vec<Poi> = self.pois.nearest(kind, self.floor, here, usize::MAX);
        pois.retain(|p| !map.is_banned(p.point));
        match pois.len() {
            0 => return None,
            1 => return Some(pois[0].id),
            _ => {}
        }
        let points: Vec<[f32; 3]> = pois.iter().map(|p| markers::marker_point(p.point, level)).collect();
        let g = *map.geometry();
        let is_obstacle = |i: usize| map.is_obstacle(i);
        let planner = &mut self.planner;
        let mut nearest = |goals: &[[f32; 2]], n: usize| -> Vec<usize> {
            planner
                .nearest_reachable(map, here, goals, n)
                .into_iter()
                .map(|(k, _)| k)
                .collect()
        };
        let layout = markers::choose_views_for_markers(
            &self.memory,
            &g,
            &is_obstacle,
            &points,
            level,
            &self.config,
            &mut nearest,
        );
        let numbered = layout.numbered();
        if numbered.len() < 2 {
            return Some(numbered.first().map_or(pois[0].id, |&(i, _)| pois[i].id));
        }
        let images = layout.draw(&self.memory);
        let sources = layout.views.iter().map(|v| self.view_source(v.view)).collect();
        let candidates: Vec<Candidate> = numbered.iter().map(|&(i, n)| candidate(&pois[i], n, level)).collect();
        let markers: Vec<u32> = candidates.iter().map(|c| c.marker).collect();
        let reply = self.ask(task, images, sources, candidates, None, policy);
        let pick = self.selected(reply.choice, &markers).unwrap_or(0);
        let chosen = &pois[numbered[pick].0];
        if kind == PoiKind::Frontier {
            // a chosen frontier PoI is walked to, then dropped (docs/agent.md)
            self.waypoint = Some(chosen.point);
        }
        Some(chosen.id)
    }

    /// `floor_switch`: has this floor shown enough? True sends the agent to a stair.
    pub(super) fn ask_floor_switch(&mut self, policy: &mut dyn Policy) -> bool {
        let step = self.step;
        self.floors[self.floor].last_switch_question = Some(step);
        let map = self.map();
        let g = *map.geometry();
        let mut cells = Vec::new();
        for row in (0..g.height).step_by(SUMMARY_CELL_STRIDE) {
            for col in (0..g.width).step_by(SUMMARY_CELL_STRIDE) {
                let i = g.index(col, row);
                if map.is_explored(i) {
                    cells.push(i);
                }
            }
        }
        let views = self.cover(&cells, self.config.n_floor);
        if views.is_empty() {
            return false;
        }
        let images = views.iter().map(|&v| self.view_image(v)).collect();
        let sources = views.iter().map(|&v| self.view_source(v)).collect();
        let reply = self.ask(Task::FloorSwitch, images, sources, Vec::new(), None, policy);
        matches!(reply.choice, Choice::YesNo(true))
    }

    /// `object_confirm`: is this object the goal? The reply scales its
    /// confidence; `active` when the agent walked up to look.
    pub(super) fn ask_object_confirm(&mut self, object: u32, active: bool, policy: &mut dyn Policy) {
        if self.confirmations >= self.config.t_con || (active && self.active_confirmations >= self.config.t_acon) {
            self.reviewed.insert(object);
            return;
        }
        let Some(obj) = self.objects.get(object) else { return };
        let center = obj.center();
        let g = *self.map().geometry();
        let mut cells: Vec<usize> = obj.footprint().iter().filter_map(|&p| g.index_of(p)).collect();
        cells.sort_unstable();
        cells.dedup();
        let mut views = Vec::new();
        if active && let Some(last) = self.memory.len().checked_sub(1) {
            views.push(last);
        }
        for v in self.cover(&cells, self.config.max_views) {
            if views.len() < self.config.max_views && !views.contains(&v) {
                views.push(v);
            }
        }
        if views.is_empty() {
            self.reviewed.insert(object);
            return;
        }
        self.confirmations += 1;
        if active {
            self.active_confirmations += 1;
            self.stats.active_confirmations += 1;
        }
        let images = views.iter().map(|&v| self.view_image(v)).collect();
        let sources = views.iter().map(|&v| self.view_source(v)).collect();
        let (here, _) = self.here();
        let level = self.map().level_z();
        let spot = Candidate {
            marker: 1,
            kind: PoiKind::SuspectObject,
            point: here,
            floor_z: level,
            stair_direction: 0,
        };
        let reply = self.ask(Task::ObjectConfirm, images, sources, vec![spot], Some(center), policy);
        let answer = match reply.choice {
            Choice::Confirm(c) => c,
            _ => Confirm::Unconfirmed,
        };
        self.objects.apply_confirmation(object, self.goal, answer, &self.config);
        self.reviewed.insert(object);
        self.after_confirmation(object);
    }

    /// Passive confirmation: the objects of the current view whose goal
    /// confidence lies in [tau_sus, tau_target) (`passive_due`, gathered by
    /// `perceive`) are put to the policy in one question about this view,
    /// and each one's confidence is scaled by the answer's coefficient. At
    /// most one passive question per object; all questions count in t_con.
    pub(super) fn ask_passive_confirm(&mut self, policy: &mut dyn Policy) {
        let due = std::mem::take(&mut self.passive_due);
        if self.confirmations >= self.config.t_con {
            return;
        }
        let Some(view) = self.memory.len().checked_sub(1) else {
            return;
        };
        let objects: Vec<u32> = due.into_iter().filter(|&o| self.passively_checked.insert(o)).collect();
        let Some(&first) = objects.first() else { return };
        let center = self.objects.get(first).map(|o| o.center());
        self.confirmations += 1;
        self.stats.passive_confirmations += 1;
        let (here, _) = self.here();
        let spot = Candidate {
            marker: 1,
            kind: PoiKind::SuspectObject,
            point: here,
            floor_z: self.map().level_z(),
            stair_direction: 0,
        };
        let images = vec![self.view_image(view)];
        let sources = vec![self.view_source(view)];
        let reply = self.ask(Task::ObjectConfirm, images, sources, vec![spot], center, policy);
        let answer = match reply.choice {
            Choice::Confirm(c) => c,
            _ => Confirm::Unconfirmed,
        };
        for object in objects {
            self.objects.apply_confirmation(object, self.goal, answer, &self.config);
            self.after_confirmation(object);
        }
    }

    /// After an answer about `object`: it may now be the target, or no
    /// longer be it (and a rejected one needs no visit).
    fn after_confirmation(&mut self, object: u32) {
        if self.objects.is_target(object, self.goal, self.config.tau_target) {
            if self
                .target
                .is_none_or(|t| !self.objects.is_target(t, self.goal, self.config.tau_target))
            {
                self.target = Some(object);
            }
            return;
        }
        if self.target == Some(object) {
            self.target = None;
        }
        let rejected = self
            .objects
            .get(object)
            .is_some_and(|o| o.state() == super::objects::ObjectState::Rejected);
        if rejected && let Some(poi) = self.pois.for_object(PoiKind::SuspectObject, object).map(|p| p.id) {
            self.pois.remove(poi);
        }
    }

    /// `stagnation_ban`: the walk to `poi` has gone on past `t_stuck`; ban
    /// it and its surroundings? Fewer than two views ever reached its cell:
    /// banned without asking (`auto_bans`). Otherwise the policy gets the
    /// map and the reference views (`stagnation.rs`). Returns whether it
    /// was banned.
    pub(super) fn ask_stagnation_ban(&mut self, poi: &Poi, policy: &mut dyn Policy) -> bool {
        let (pois, pictures) = match self.stagnation_review(poi) {
            Review::Stuck { references } => {
                tracing::debug!(
                    step = self.step,
                    poi = poi.id,
                    references,
                    "stuck: PoI banned without asking"
                );
                self.ban(poi);
                self.stats.auto_bans += 1;
                return true;
            }
            Review::Ask { pois, pictures } => (pois, pictures),
        };
        let level = self.map().level_z();
        let candidates = pois.iter().map(|(n, p)| candidate(p, *n, level)).collect();
        let sources = pictures.iter().map(|p| p.source).collect();
        let images = pictures.into_iter().map(Picture::drawn).collect();
        let reply = self.ask(Task::StagnationBan, images, sources, candidates, None, policy);
        if !matches!(reply.choice, Choice::YesNo(true)) {
            return false;
        }
        self.ban(poi);
        true
    }

    /// `stair_type`: each stair object that has just passed tau_stair on
    /// this floor (`untyped_stairs`) is put to the policy once, in the
    /// current view with the stair outlined (or, when it does not show there,
    /// the newest view of this floor that shows it). "none" drops the
    /// object: it gives no Stair PoI and marks no stair cells; "up" / "down"
    /// is the way its PoIs lead; without a usable answer the stair is kept
    /// and its way guessed from its height. Not asked while the agent walks
    /// to a target (it asks nothing then) or off its floor's level.
    pub(super) fn ask_stair_types(&mut self, policy: &mut dyn Policy) {
        if self.target.is_some() || matches!(self.mode, Mode::Climb { .. } | Mode::Done) || self.floors.is_empty() {
            return;
        }
        let level = self.map().level_z();
        if (self.feet_z() - level).abs() > Self::level_tolerance() {
            return;
        }
        let due = self.untyped_stairs();
        if due.is_empty() {
            return;
        }
        let mut kept = false;
        for id in due {
            let verdict = self.ask_stair_type(id, level, policy);
            kept |= verdict.is_stair();
            self.pois.set_stair_verdict(id, verdict);
        }
        if kept {
            self.mark_stairs();
            self.update_stair_pois();
        }
    }

    /// One `stair_type` question about stair object `id`, and the verdict.
    fn ask_stair_type(&mut self, id: u32, level: f32, policy: &mut dyn Policy) -> StairVerdict {
        let Some(obj) = self.objects.get(id) else {
            return StairVerdict::Guess;
        };
        let center = obj.center();
        let (min, max) = obj.bounds();
        let points: Vec<[f32; 3]> = match self.treads.get(&id) {
            Some(t) if !t.is_empty() => t.clone(),
            _ => (0..8)
                .map(|k| {
                    [
                        if k & 1 == 0 { min[0] } else { max[0] },
                        if k & 2 == 0 { min[1] } else { max[1] },
                        if k & 4 == 0 { min[2] } else { max[2] },
                    ]
                })
                .collect(),
        };
        // the current view first, then older views of this floor, newest first
        let shown = (0..self.memory.len()).rev().find_map(|v| {
            let view = &self.memory.views()[v];
            if (view.level_z - level).abs() > Self::level_tolerance() {
                return None;
            }
            outline_of(view, &points).map(|b| (v, b))
        });
        let Some((v, outline)) = shown else {
            tracing::debug!(
                step = self.step,
                stair = id,
                "no view shows the stair: its way is guessed"
            );
            return StairVerdict::Guess;
        };
        let mut image = self.view_image(v);
        draw_outline(&mut image, outline);
        let guess = guessed_direction(center[2], level);
        let spot = Candidate {
            marker: 1,
            kind: PoiKind::Stair,
            point: [center[0], center[1]],
            floor_z: level,
            stair_direction: guess,
        };
        let source = self.view_source(v);
        let reply = self.ask(
            Task::StairType,
            vec![image],
            vec![source],
            vec![spot],
            Some(center),
            policy,
        );
        match reply.choice {
            Choice::Stair(way) if !reply.unreadable => StairVerdict::Answered(way),
            _ => StairVerdict::Guess,
        }
    }

    /// Build the decision, ask the policy, count it.
    fn ask(
        &mut self,
        task: Task,
        images: Vec<RgbImage>,
        sources: Vec<ImageSource>,
        candidates: Vec<Candidate>,
        object_center: Option<[f32; 3]>,
        policy: &mut dyn Policy,
    ) -> Reply {
        let markers: Vec<u32> = candidates.iter().map(|c| c.marker).collect();
        let labels = image_labels(&sources);
        let label_refs: Vec<&str> = labels.iter().map(String::as_str).collect();
        let prompt = self.prompts.render(task, self.goal, &markers, &label_refs);
        let (here, _) = self.here();
        let decision = Decision {
            task,
            goal: self.goal,
            step: self.step,
            images,
            sources,
            prompt,
            candidates,
            object_center,
            floor_z: self.map().level_z(),
            agent_point: here,
        };
        let reply = policy.decide(&decision);
        self.count(task);
        if reply.unreadable {
            self.stats.unreadable += 1;
        }
        reply
    }
}

impl Agent {
    /// Up to `k` views of this floor whose frustums (clipped by the obstacles
    /// as mapped now) cover most of `cells`: the memory complement.
    fn cover(&self, cells: &[usize], k: usize) -> Vec<usize> {
        let map = self.map();
        let g = *map.geometry();
        self.memory.cover(&g, &|i| map.is_obstacle(i), cells, k, map.level_z())
    }

    fn view_image(&self, v: usize) -> RgbImage {
        self.memory.views()[v].image()
    }

    fn view_source(&self, v: usize) -> ImageSource {
        let view = &self.memory.views()[v];
        ImageSource::View {
            step: view.step,
            pose: view.pose,
        }
    }
}

/// "Map" for the agent's map, "View k" for camera views.
fn image_labels(sources: &[ImageSource]) -> Vec<String> {
    let mut k = 0;
    sources
        .iter()
        .map(|s| match s {
            ImageSource::Map => "Map".to_string(),
            ImageSource::View { .. } => {
                k += 1;
                format!("View {k}")
            }
        })
        .collect()
}

fn candidate(p: &Poi, marker: u32, level: f32) -> Candidate {
    Candidate {
        marker,
        kind: p.kind,
        point: p.point,
        floor_z: level,
        stair_direction: p.stair_direction,
    }
}

/// The pixel box `(x0, y0, x1, y1)` (continuous coordinates, inside the
/// image) that `points` (world metres) cover in `view`'s colour image, or
/// `None` when fewer than three of them land in the image or the box is
/// smaller than [`MIN_BOX_SIDE`] either way.
fn outline_of(view: &View, points: &[[f32; 3]]) -> Option<(f32, f32, f32, f32)> {
    let (w, h) = (view.width as f32, view.height as f32);
    let mut b = (f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY);
    let mut inside = 0usize;
    for &p in points {
        let Some((x, y, depth)) = view.intrinsics.project(&view.pose, p) else {
            continue;
        };
        if depth > view.intrinsics.depth_max || !(0.0..w).contains(&x) || !(0.0..h).contains(&y) {
            continue;
        }
        inside += 1;
        b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
    }
    (inside >= 3 && b.2 - b.0 >= MIN_BOX_SIDE && b.3 - b.1 >= MIN_BOX_SIDE).then_some(b)
}

/// Outline a box in the markers' red, with a thin white and then black rim
/// outside it so it reads on light and dark walls alike; the red line is
/// 3 px wide at 640 px (scaled with the image width) and lies just outside
/// the box, so the stair itself stays in view.
fn draw_outline(img: &mut RgbImage, (x0, y0, x1, y1): (f32, f32, f32, f32)) {
    let line = ((3.0 * img.width() as f32 / 640.0).round() as i64).max(2);
    let (x0, y0) = (x0.floor() as i64, y0.floor() as i64);
    let (x1, y1) = (x1.ceil() as i64, y1.ceil() as i64);
    // ring d: the rectangle d pixels outside the box
    for d in 0..line + 2 {
        let colour = match d - line {
            0 => Rgb([255, 255, 255]),
            1 => Rgb([0, 0, 0]),
            _ => markers::MARKER_FILL,
        };
        let (a0, b0, a1, b1) = (x0 - d, y0 - d, x1 + d, y1 + d);
        for x in a0..=a1 {
            put(img, x, b0, colour);
            put(img, x, b1, colour);
        }
        for y in b0..=b1 {
            put(img, a0, y, colour);
            put(img, a1, y, colour);
        }
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, colour: Rgb<u8>) {
    let (w, h) = img.dimensions();
    if (0..w as i64).contains(&x) && (0..h as i64).contains(&y) {
        img.put_pixel(x as u32, y as u32, colour);
    }
}
