//! Objects the detector reports, lifted to 3D and fused across views
//! (docs/agent.md, Suspect Object PoI and Stair PoI).
//!
//! Each detection's mask is sampled, its pixels are back-projected with the
//! depth image, outlying depths are dropped, and the resulting point set joins
//! the fused object it overlaps on the same floor, or starts a new one. A fused
//! object keeps a confidence per label the detector gave it, so "a sofa seen
//! as a bed" is one object with two scores, and the policy's confirmation
//! scales the goal label's score. Stairs are fused the same way, into stair
//! objects whose plan footprint marks the map's stair layer.

use std::collections::HashSet;

use super::config::AgentConfig;
use super::decision::Confirm;
use super::memory::LEVEL_TOLERANCE;
use super::observation::{CameraPose, Detection, Intrinsics, Label, Observation};
use crate::grid::GridGeometry;
use crate::scene::Category;

/// Mask pixels lifted per object detection, at most: enough for a stable
/// centre and box, few enough that a full-screen sofa costs nothing.
pub const MAX_OBJECT_POINTS: usize = 200;
/// Mask pixels lifted per stair detection, at most: stairs are large and their
/// footprint (not only their centre) is what the map needs.
pub const MAX_STAIR_POINTS: usize = 600;
/// Plan points kept in a fused object's footprint, at most.
pub const FOOTPRINT_CAP: usize = 4096;
/// Edge of the lattice the footprint is deduplicated on (the map's 5 cm cell).
pub const FOOTPRINT_CELL: f32 = 0.05;
/// Two point sets whose plan centres are this close (metres) are one object.
pub const MERGE_DISTANCE: f32 = 0.5;
/// Two same-label boxes sharing at least this fraction of the smaller one's
/// volume are one object (a long sofa seen in halves from two poses).
pub const MERGE_OVERLAP: f32 = 0.2;
/// Fewer valid points than this and a detection is ignored (a sliver of mask
/// over missing depth says nothing reliable about where the object is).
pub const MIN_POINTS: usize = 5;

/// Where a fused object stands in the confirmation process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObjectState {
    /// Seen by the detector, not yet judged by the policy (or judged unsure).
    Candidate,
    /// The policy said it is the goal.
    Confirmed,
    /// The policy said it is not the goal; it keeps absorbing detections so
    /// that the same object never comes back as a fresh candidate.
    Rejected,
}

/// One detection, lifted: its points in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Lifted {
    pub label: Label,
    pub confidence: f32,
    /// Back-projected mask pixels that survived the depth checks.
    pub points: Vec<[f32; 3]>,
    /// Axis-aligned box of `points`.
    pub min: [f32; 3],
    pub max: [f32; 3],
    /// Mean of `points`.
    pub center: [f32; 3],
}

/// Lift one detection to 3D. At most `max_points` mask pixels are used (an
/// even stride through the mask, coprime with its width); pixels without a depth reading (zero, not
/// finite, or outside the intrinsics' range) are skipped, and so are pixels
/// whose depth is far from the median (the robust band of
/// [`robust_band`]), which removes background seen through or beside the
/// object. `None` when fewer than [`MIN_POINTS`] points remain.
pub fn lift(
    detection: &Detection,
    depth: &[f32],
    intrinsics: &Intrinsics,
    pose: &CameraPose,
    max_points: usize,
) -> Option<Lifted> {
    let (w, h) = (intrinsics.width, intrinsics.height);
    let area = detection.mask.area() as usize;
    if area == 0 || max_points == 0 {
        return None;
    }
    // A stride sharing a factor with the mask width would sample a few
    // columns only (stride = width / 2 keeps two); a coprime one spreads the
    // samples over the whole box.
    let mut stride = area.div_ceil(max_points).max(1);
    while stride > 1 && gcd(stride, detection.mask.width.max(1) as usize) != 1 {
        stride += 1;
    }
    let mut samples: Vec<(u32, u32, f32)> = Vec::with_capacity(max_points.min(area));
    for (col, row) in detection.mask.pixels().step_by(stride) {
        if col >= w || row >= h {
            continue;
        }
        let d = depth.get((row * w + col) as usize).copied().unwrap_or(0.0);
        if d.is_finite() && d > 0.0 && d >= intrinsics.depth_min && d <= intrinsics.depth_max {
            samples.push((col, row, d));
        }
    }
    if samples.len() < MIN_POINTS {
        return None;
    }
    let mut depths: Vec<f32> = samples.iter().map(|s| s.2).collect();
    let (median, band) = robust_band(&mut depths);
    let points: Vec<[f32; 3]> = samples
        .iter()
        .filter(|s| (s.2 - median).abs() <= band)
        .map(|&(c, r, d)| intrinsics.back_project(pose, c, r, d))
        .collect();
    if points.len() < MIN_POINTS {
        return None;
    }
    let (min, max) = bounds(&points);
    let n = points.len() as f32;
    let center = std::array::from_fn(|k| points.iter().map(|p| p[k]).sum::<f32>() / n);
    Some(Lifted {
        label: detection.label,
        confidence: detection.confidence.clamp(0.0, 1.0),
        points,
        min,
        max,
        center,
    })
}

fn gcd(mut a: usize, mut b: usize) -> usize {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// Median of `depths` (reordered in place) and the half-width of the band
/// kept around it: three robust standard deviations (1.4826 x the median
/// absolute deviation), but never under 0.25 m, so a flat object seen face-on
/// (all depths nearly equal) keeps its pixels despite sensor noise.
pub fn robust_band(depths: &mut [f32]) -> (f32, f32) {
    let median = median_in_place(depths);
    for d in depths.iter_mut() {
        *d = (*d - median).abs();
    }
    let mad = median_in_place(depths);
    (median, (3.0 * 1.4826 * mad).max(0.25))
}

fn median_in_place(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

fn bounds(points: &[[f32; 3]]) -> ([f32; 3], [f32; 3]) {
    let mut min = [f32::INFINITY; 3];
    let mut max = [f32::NEG_INFINITY; 3];
    for p in points {
        for k in 0..3 {
            min[k] = min[k].min(p[k]);
            max[k] = max[k].max(p[k]);
        }
    }
    (min, max)
}

/// The fused score of one label on one object.
///
/// The detector part is the **maximum** confidence over the views, not a
/// noisy-OR: views of one object from nearby poses are strongly correlated,
/// and a detector's steady confusion (a sofa called a bed at 0.3 in every
/// frame) would climb past tau_target by repetition alone under a noisy-OR.
/// What raises an object to the target is the policy's confirmation, kept
/// apart as a factor and a floor so that later detections cannot undo it:
/// `confidence = min(1, max(detector * factor, floor))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelScore {
    pub label: Label,
    /// Highest detector confidence seen for this label.
    pub detector: f32,
    /// Detections of this label fused into the object.
    pub views: u32,
    /// Product of the confirmation factors applied (1 before any).
    pub factor: f32,
    /// Lower bound set by a `True` confirmation (tau_target), 0 otherwise.
    pub floor: f32,
}

impl LabelScore {
    fn new(label: Label) -> LabelScore {
        LabelScore {
            label,
            detector: 0.0,
            views: 0,
            factor: 1.0,
            floor: 0.0,
        }
    }

    /// The fused confidence in `[0, 1]`.
    pub fn confidence(&self) -> f32 {
        (self.detector * self.factor).max(self.floor).clamp(0.0, 1.0)
    }
}

/// One detection fused into an object: when, from where, what it said.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sighting {
    pub step: u32,
    /// Camera optical centre when the detection was made.
    pub camera: [f32; 3],
    pub label: Label,
    pub confidence: f32,
    /// Points the detection contributed.
    pub points: u32,
}

/// An object (or a flight of stairs) fused from one or more detections.
#[derive(Debug, Clone, PartialEq)]
pub struct FusedObject {
    id: u32,
    stairs: bool,
    level_z: f32,
    min: [f32; 3],
    max: [f32; 3],
    sum: [f64; 3],
    count: u64,
    footprint: Vec<[f32; 2]>,
    footprint_keys: HashSet<(i32, i32)>,
    labels: Vec<LabelScore>,
    sightings: Vec<Sighting>,
    confirm_count: u32,
    state: ObjectState,
}

impl FusedObject {
    fn new(id: u32, level_z: f32, lifted: &Lifted) -> FusedObject {
        FusedObject {
            id,
            stairs: lifted.label == Label::Stairs,
            level_z,
            min: lifted.min,
            max: lifted.max,
            sum: [0.0; 3],
            count: 0,
            footprint: Vec::new(),
            footprint_keys: HashSet::new(),
            labels: Vec::new(),
            sightings: Vec::new(),
            confirm_count: 0,
            state: ObjectState::Candidate,
        }
    }

    fn absorb(&mut self, lifted: &Lifted, step: u32, camera: [f32; 3]) {
        for k in 0..3 {
            self.min[k] = self.min[k].min(lifted.min[k]);
            self.max[k] = self.max[k].max(lifted.max[k]);
        }
        for p in &lifted.points {
            for (sum, &v) in self.sum.iter_mut().zip(p) {
                *sum += v as f64;
            }
            self.count += 1;
            if self.footprint.len() < FOOTPRINT_CAP {
                let key = (
                    (p[0] / FOOTPRINT_CELL).floor() as i32,
                    (p[1] / FOOTPRINT_CELL).floor() as i32,
                );
                if self.footprint_keys.insert(key) {
                    self.footprint.push([
                        (key.0 as f32 + 0.5) * FOOTPRINT_CELL,
                        (key.1 as f32 + 0.5) * FOOTPRINT_CELL,
                    ]);
                }
            }
        }
        let score = match self.labels.iter_mut().find(|s| s.label == lifted.label) {
            Some(s) => s,
            None => {
                self.labels.push(LabelScore::new(lifted.label));
                self.labels.last_mut().expect("just pushed")
            }
        };
        score.detector = score.detector.max(lifted.confidence);
        score.views += 1;
        self.sightings.push(Sighting {
            step,
            camera,
            label: lifted.label,
            confidence: lifted.confidence,
            points: lifted.points.len() as u32,
        });
    }

    pub fn id(&self) -> u32 {
        self.id
    }

    /// True for a stair object (fused from `Label::Stairs` detections only).
    pub fn is_stairs(&self) -> bool {
        self.stairs
    }

    /// Floor level (world z of the floor the agent stood on) when first seen.
    pub fn level_z(&self) -> f32 {
        self.level_z
    }

    /// Axis-aligned box of every fused point, world metres.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        (self.min, self.max)
    }

    /// Mean of every fused point: steadier than the box centre, which a
    /// single stray point can move.
    pub fn center(&self) -> [f32; 3] {
        let n = self.count.max(1) as f64;
        std::array::from_fn(|k| (self.sum[k] / n) as f32)
    }

    /// Plan points on a 5 cm lattice where fused points fell, at most
    /// [`FOOTPRINT_CAP`], in the order they were first seen.
    pub fn footprint(&self) -> &[[f32; 2]] {
        &self.footprint
    }

    /// Per-label scores, in the order the labels were first seen.
    pub fn labels(&self) -> &[LabelScore] {
        &self.labels
    }

    /// Every detection fused into this object, oldest first.
    pub fn sightings(&self) -> &[Sighting] {
        &self.sightings
    }

    /// Steps in which the object was seen, ascending, without repeats.
    pub fn steps(&self) -> Vec<u32> {
        let mut s: Vec<u32> = self.sightings.iter().map(|s| s.step).collect();
        s.sort_unstable();
        s.dedup();
        s
    }

    /// Confirmation answers applied to this object, whatever they were.
    pub fn confirm_count(&self) -> u32 {
        self.confirm_count
    }

    pub fn state(&self) -> ObjectState {
        self.state
    }

    /// Fused confidence of `label`, 0 if the detector never gave it.
    pub fn confidence(&self, label: Label) -> f32 {
        self.labels
            .iter()
            .find(|s| s.label == label)
            .map_or(0.0, LabelScore::confidence)
    }

    /// The label with the highest fused confidence (the first seen on a tie).
    pub fn best_label(&self) -> Option<(Label, f32)> {
        let mut best: Option<(Label, f32)> = None;
        for s in &self.labels {
            let c = s.confidence();
            if best.is_none_or(|(_, b)| c > b) {
                best = Some((s.label, c));
            }
        }
        best
    }

    /// Does `goal` score highest among this object's labels (ties count)?
    fn goal_leads(&self, goal: Label) -> bool {
        let g = self.confidence(goal);
        self.labels.iter().all(|s| s.label == goal || s.confidence() <= g)
    }

    /// Plan position of the camera of the latest sighting: the side the agent
    /// last saw the object from.
    pub fn last_capture(&self) -> Option<[f32; 2]> {
        self.sightings.last().map(|s| [s.camera[0], s.camera[1]])
    }
}

/// Every fused object and stair of an episode.
#[derive(Debug, Clone, Default)]
pub struct ObjectMap {
    objects: Vec<FusedObject>,
    next_id: u32,
}

impl ObjectMap {
    pub fn new() -> ObjectMap {
        ObjectMap::default()
    }

    /// Lift and fuse every detection of `obs`. `level_z` is the agent's
    /// estimate of the floor it stands on; objects only fuse with objects of
    /// the same floor. Returns the ids of the objects touched (new or grown),
    /// each once, in the order of the detections.
    pub fn integrate(&mut self, obs: &Observation, step: u32, level_z: f32) -> Vec<u32> {
        self.integrate_sized(obs, step, level_z)
            .into_iter()
            .map(|(id, _)| id)
            .collect()
    }

    /// [`ObjectMap::integrate`], with each touched object's largest mask
    /// area (pixels) in this observation.
    pub fn integrate_sized(&mut self, obs: &Observation, step: u32, level_z: f32) -> Vec<(u32, u32)> {
        let mut touched: Vec<(u32, u32)> = Vec::new();
        for det in obs.detections {
            let cap = if det.label == Label::Stairs {
                MAX_STAIR_POINTS
            } else {
                MAX_OBJECT_POINTS
            };
            let Some(lifted) = lift(det, obs.depth, &obs.intrinsics, &obs.pose, cap) else {
                continue;
            };
            let id = self.fuse(&lifted, step, obs.pose.position, level_z);
            let area = det.mask.area();
            match touched.iter_mut().find(|t| t.0 == id) {
                Some(t) => t.1 = t.1.max(area),
                None => touched.push((id, area)),
            }
        }
        touched
    }

    /// Fuse one lifted detection and return the id of the object it joined
    /// (or started). It joins the nearest object (by plan centre) of the
    /// same kind (stairs or not) on the same floor whose plan centre is
    /// within [`MERGE_DISTANCE`], or which already carries the same label and
    /// whose box overlaps it by [`MERGE_OVERLAP`]. Different labels need the
    /// centre test, so a chair tucked under a table stays its own object.
    pub fn fuse(&mut self, lifted: &Lifted, step: u32, camera: [f32; 3], level_z: f32) -> u32 {
        let stairs = lifted.label == Label::Stairs;
        let mut best: Option<(usize, f32)> = None;
        for (i, o) in self.objects.iter().enumerate() {
            if o.stairs != stairs || (o.level_z - level_z).abs() > LEVEL_TOLERANCE {
                continue;
            }
            let c = o.center();
            let d = ((c[0] - lifted.center[0]).powi(2) + (c[1] - lifted.center[1]).powi(2)).sqrt();
            let same_label = o.labels.iter().any(|s| s.label == lifted.label);
            let joins =
                d <= MERGE_DISTANCE || (same_label && overlap(o.min, o.max, lifted.min, lifted.max) >= MERGE_OVERLAP);
            if joins && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        let index = match best {
            Some((i, _)) => i,
            None => {
                let id = self.next_id;
                self.next_id += 1;
                self.objects.push(FusedObject::new(id, level_z, lifted));
                self.objects.len() - 1
            }
        };
        self.objects[index].absorb(lifted, step, camera);
        self.objects[index].id
    }

    /// Every fused object that is not stairs, in order of creation.
    pub fn objects(&self) -> impl Iterator<Item = &FusedObject> {
        self.objects.iter().filter(|o| !o.stairs)
    }

    /// Every stair object, in order of creation.
    pub fn stairs(&self) -> impl Iterator<Item = &FusedObject> {
        self.objects.iter().filter(|o| o.stairs)
    }

    /// Any fused object or stair by id.
    pub fn get(&self, id: u32) -> Option<&FusedObject> {
        // Ids are handed out in order and objects are never removed.
        self.objects.get(id as usize).filter(|o| o.id == id)
    }

    fn get_mut(&mut self, id: u32) -> Option<&mut FusedObject> {
        self.objects.get_mut(id as usize).filter(|o| o.id == id)
    }

    /// The label an object most likely is, with its fused confidence.
    pub fn best_label(&self, id: u32) -> Option<(Label, f32)> {
        self.get(id).and_then(FusedObject::best_label)
    }

    /// Fused confidence of `label` on object `id` (0 for an unknown id or label).
    pub fn confidence(&self, id: u32, label: Label) -> f32 {
        self.get(id).map_or(0.0, |o| o.confidence(label))
    }

    /// Plan footprint of stair object `id`; `None` if `id` is not a stair object.
    pub fn stair_cells(&self, id: u32) -> Option<&[[f32; 2]]> {
        self.get(id).filter(|o| o.stairs).map(FusedObject::footprint)
    }

    /// Should object `id` get a Suspect Object PoI for `goal`? Not rejected,
    /// not stairs, goal confidence above `tau_sus`, whatever else the object
    /// scores: a tv fused with the stand it sits on scores higher as a
    /// cabinet, and only a look from near (the confirmation) tells.
    pub fn is_suspect(&self, id: u32, goal: Category, tau_sus: f32) -> bool {
        let goal = Label::Object(goal);
        self.get(id)
            .is_some_and(|o| !o.stairs && o.state != ObjectState::Rejected && o.confidence(goal) > tau_sus)
    }

    /// Is object `id` the target? Not rejected, goal confidence at least
    /// `tau_target` ("at least", so a `True` confirmation, which sets the
    /// floor to tau_target, always suffices), and either confirmed by the
    /// policy or the goal is its highest-scoring label.
    pub fn is_target(&self, id: u32, goal: Category, tau_target: f32) -> bool {
        let goal = Label::Object(goal);
        self.get(id).is_some_and(|o| {
            !o.stairs
                && o.state != ObjectState::Rejected
                && o.confidence(goal) >= tau_target
                && (o.state == ObjectState::Confirmed || o.goal_leads(goal))
        })
    }

    /// Apply the policy's answer about whether object `id` is a `goal`: the
    /// goal label's factor is multiplied by the answer's coefficient
    /// ([`AgentConfig::confirm_gain`] and the three after it). `True` also
    /// raises its confidence to at least `tau_target` and confirms the
    /// object. `False` and `Outdoor` remove any earlier floor and reject it.
    /// `Unconfirmed` leaves its state. Every answer counts in
    /// `confirm_count`. Returns false (and does nothing) for an unknown id.
    pub fn apply_confirmation(&mut self, id: u32, goal: Category, answer: Confirm, config: &AgentConfig) -> bool {
        let Some(o) = self.get_mut(id) else {
            return false;
        };
        o.confirm_count += 1;
        let goal = Label::Object(goal);
        let index = match o.labels.iter().position(|s| s.label == goal) {
            Some(i) => i,
            None => {
                o.labels.push(LabelScore::new(goal));
                o.labels.len() - 1
            }
        };
        let score = &mut o.labels[index];
        match answer {
            Confirm::True => {
                score.factor *= config.confirm_gain;
                score.floor = score.floor.max(config.tau_target);
                o.state = ObjectState::Confirmed;
            }
            Confirm::False | Confirm::Outdoor => {
                score.factor *= if answer == Confirm::False {
                    config.reject_factor
                } else {
                    config.outdoor_factor
                };
                score.floor = 0.0;
                o.state = ObjectState::Rejected;
            }
            Confirm::Unconfirmed => score.factor *= config.unsure_factor,
        }
        true
    }
}

/// Intersection volume of two boxes over the smaller one's volume, each box
/// grown by 5 cm a side first so flat things (a picture, a tv) have volume.
fn overlap(a_min: [f32; 3], a_max: [f32; 3], b_min: [f32; 3], b_max: [f32; 3]) -> f32 {
    const PAD: f32 = 0.05;
    let mut inter = 1.0f32;
    let mut va = 1.0f32;
    let mut vb = 1.0f32;
    for k in 0..3 {
        let (a0, a1) = (a_min[k] - PAD, a_max[k] + PAD);
        let (b0, b1) = (b_min[k] - PAD, b_max[k] + PAD);
        inter *= (a1.min(b1) - a0.max(b0)).max(0.0);
        va *= a1 - a0;
        vb *= b1 - b0;
    }
    let smaller = va.min(vb);
    if smaller > 0.0 { inter / smaller } else { 0.0 }
}

/// A place to look at `object` from: the centre of a free cell about
/// `distance` metres from the object's plan box, on the side it was last seen
/// from (the candidate nearest the latest capture position), with the yaw
/// that faces the object's centre. Cells within 0.2 m of the wanted distance
/// are tried first, then anything from 0.4 m to `distance + 0.8` m. `None`
/// when no free cell is in reach (or the object lies off the grid).
pub fn viewpoint(
    object: &FusedObject,
    geometry: &GridGeometry,
    is_free: &dyn Fn(usize) -> bool,
    distance: f32,
) -> Option<([f32; 2], f32)> {
    let (min, max) = object.bounds();
    let center = object.center();
    let capture = object.last_capture().unwrap_or([center[0], center[1]]);
    let box_distance = |p: [f32; 2]| {
        let dx = (min[0] - p[0]).max(p[0] - max[0]).max(0.0);
        let dy = (min[1] - p[1]).max(p[1] - max[1]).max(0.0);
        (dx * dx + dy * dy).sqrt()
    };
    let bands = [
        ((distance - 0.2).max(0.0), distance + 0.2),
        (0.4f32.min(distance), distance + 0.8),
    ];
    for (lo, hi) in bands {
        let reach = hi + geometry.cell;
        let (c0, r0, c1, r1) = geometry.cell_box([min[0] - reach, min[1] - reach], [max[0] + reach, max[1] + reach])?;
        let mut best: Option<([f32; 2], f32)> = None;
        for r in r0..=r1 {
            for c in c0..=c1 {
                let p = geometry.center(c, r);
                let d = box_distance(p);
                if d < lo || d > hi || !is_free(geometry.index(c, r)) {
                    continue;
                }
                let score = (p[0] - capture[0]).powi(2) + (p[1] - capture[1]).powi(2);
                if best.is_none_or(|(_, s)| score < s) {
                    best = Some((p, score));
                }
            }
        }
        if let Some((p, _)) = best {
            return Some((p, (center[1] - p[1]).atan2(center[0] - p[0])));
        }
    }
    None
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::agent::observation::{Colour, Mask};

    /// Depth image and mask of an axis-aligned box seen from `pose`, by ray
    /// casting every pixel (slab test). The ray `forward + u*right + v*down`
    /// has unit forward component, so its hit parameter is the planar depth.
    pub(crate) fn render_box(k: &Intrinsics, pose: &CameraPose, min: [f32; 3], max: [f32; 3]) -> (Vec<f32>, Mask) {
        let a = pose.axes();
        let (w, h) = (k.width, k.height);
        let mut depth = vec![0.0f32; (w * h) as usize];
        let mut hit = vec![false; (w * h) as usize];
        for row in 0..h {
            for col in 0..w {
                let u = (col as f32 + 0.5 - k.cx) / k.fx;
                let v = (row as f32 + 0.5 - k.cy) / k.fy;
                let d: [f32; 3] = std::array::from_fn(|i| a.forward[i] + a.right[i] * u + a.down[i] * v);
                let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
                for i in 0..3 {
                    if d[i].abs() < 1e-9 {
                        if pose.position[i] < min[i] || pose.position[i] > max[i] {
                            t1 = -1.0;
                        }
                        continue;
                    }
                    let ta = (min[i] - pose.position[i]) / d[i];
                    let tb = (max[i] - pose.position[i]) / d[i];
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
                if t1 >= t0 && t0 > 0.0 {
                    let i = (row * w + col) as usize;
                    depth[i] = t0;
                    hit[i] = true;
                }
            }
        }
        let mask = Mask {
            x0: 0,
            y0: 0,
            width: w,
            height: h,
            bits: hit,
        };
        (depth, mask)
    }

    fn intrinsics() -> Intrinsics {
        Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0)
    }

    fn pose(x: f32, y: f32, yaw: f32) -> CameraPose {
        CameraPose {
            position: [x, y, 0.88],
            yaw,
            pitch: 0.0,
        }
    }

    /// Observe one box labelled `label` from `pose` and fuse it.
    fn see(
        map: &mut ObjectMap,
        p: CameraPose,
        min: [f32; 3],
        max: [f32; 3],
        label: Label,
        conf: f32,
        step: u32,
    ) -> Vec<u32> {
        let k = intrinsics();
        let (depth, mask) = render_box(&k, &p, min, max);
        let rgb = vec![0u8; (k.width * k.height * 3) as usize];
        let dets = [Detection {
            label,
            confidence: conf,
            mask,
        }];
        let obs = Observation {
            rgb: Colour::Pixels {
                rgb: &rgb,
                intrinsics: k,
            },
            depth: &depth,
            pose: p,
            intrinsics: k,
            detections: &dets,
        };
        map.integrate(&obs, step, 0.0)
    }

    const CHAIR: Label = Label::Object(Category::Chair);
    const BED: Label = Label::Object(Category::Bed);
    const SOFA: Label = Label::Object(Category::Sofa);

    #[test]
    fn agent_objects_lift_recovers_the_box_and_drops_missing_depth() {
        let k = intrinsics();
        let p = pose(0.0, 0.0, 0.0);
        let (mut depth, mask) = render_box(&k, &p, [2.0, -0.3, 0.0], [2.5, 0.3, 0.9]);
        // Knock out a third of the readings and put one wild outlier in.
        let set: Vec<usize> = (0..depth.len()).filter(|&i| mask.bits[i]).collect();
        for &i in set.iter().step_by(3) {
            depth[i] = 0.0;
        }
        depth[set[1]] = 4.9;
        let det = Detection {
            label: CHAIR,
            confidence: 0.6,
            mask,
        };
        let l = lift(&det, &depth, &k, &p, 200).unwrap();
        assert!(l.points.len() <= 200 && l.points.len() >= 50, "{}", l.points.len());
        assert!(
            l.points.iter().all(|q| (q[0] - 2.0).abs() < 0.05),
            "only the front face is seen"
        );
        assert!(l.max[0] < 2.1, "the outlier at 4.9 m was dropped: {:?}", l.max);
        assert!(l.min[1] > -0.35 && l.max[1] < 0.35 && l.min[2] > -0.05 && l.max[2] < 0.95);
    }

    #[test]
    fn agent_objects_lift_samples_spread_over_the_whole_mask() {
        let k = Intrinsics::from_hfov(160, 120, 79.0, 0.5, 5.0);
        let p = pose(0.0, 0.0, 0.0);
        let depth = vec![2.0f32; 160 * 120];
        // 40 x 100 = 4000 pixels at 200 points: a naive stride of 20 would keep two columns.
        let det = Detection {
            label: CHAIR,
            confidence: 0.5,
            mask: Mask::full_box(60, 10, 40, 100),
        };
        let l = lift(&det, &depth, &k, &p, 200).unwrap();
        assert!(l.points.len() <= 200 && l.points.len() > 150, "{}", l.points.len());
        let mut cols: Vec<i32> = l.points.iter().map(|q| (q[1] * 1000.0).round() as i32).collect();
        cols.sort_unstable();
        cols.dedup();
        assert!(cols.len() >= 20, "{} distinct columns", cols.len());
        assert!(l.max[2] - l.min[2] > 0.9 * 100.0 * 2.0 / k.fy, "rows span the box");
    }

    #[test]
    fn agent_objects_two_views_of_one_object_fuse_to_one() {
        let mut map = ObjectMap::new();
        let (min, max) = ([2.0, -0.25, 0.0], [2.5, 0.25, 0.9]);
        let a = see(&mut map, pose(0.0, 0.0, 0.0), min, max, CHAIR, 0.5, 3);
        // From the side: camera at (2.25, -2.5) looking +y.
        let b = see(
            &mut map,
            pose(2.25, -2.5, std::f32::consts::FRAC_PI_2),
            min,
            max,
            CHAIR,
            0.4,
            9,
        );
        assert_eq!(a, b);
        assert_eq!(map.objects().count(), 1);
        let o = map.get(a[0]).unwrap();
        assert_eq!(o.steps(), vec![3, 9]);
        assert_eq!(o.sightings().len(), 2);
        let c = o.center();
        assert!((c[0] - 2.25).abs() < 0.3 && c[1].abs() < 0.3, "{c:?}");
        assert!((map.confidence(a[0], CHAIR) - 0.5).abs() < 1e-6, "max fusion");
        assert!(!o.footprint().is_empty() && o.footprint().len() <= FOOTPRINT_CAP);
    }

    #[test]
    fn agent_objects_three_metres_apart_stay_two() {
        let mut map = ObjectMap::new();
        let p = pose(0.0, 0.0, 0.0);
        let a = see(&mut map, p, [3.0, 1.25, 0.0], [3.5, 1.75, 0.9], CHAIR, 0.5, 0);
        let b = see(&mut map, p, [3.0, -1.75, 0.0], [3.5, -1.25, 0.9], CHAIR, 0.5, 0);
        assert_ne!(a, b);
        assert_eq!(map.objects().count(), 2);
        // A confusion on the same object (a sofa seen as a bed) fuses into it.
        let sofa = ([2.0, -1.0, 0.0], [2.9, 1.0, 0.85]);
        let mut map = ObjectMap::new();
        let s = see(&mut map, p, sofa.0, sofa.1, SOFA, 0.6, 0);
        let t = see(&mut map, pose(0.2, 0.1, 0.05), sofa.0, sofa.1, BED, 0.3, 1);
        assert_eq!(s, t);
        assert_eq!(map.best_label(s[0]), Some((SOFA, 0.6)));
    }

    #[test]
    fn agent_objects_stairs_fuse_apart_from_objects() {
        let mut map = ObjectMap::new();
        let p = pose(0.0, 0.0, 0.0);
        let box_ = ([2.0, -0.5, 0.0], [3.0, 0.5, 0.5]);
        let a = see(&mut map, p, box_.0, box_.1, Label::Stairs, 0.5, 0);
        let b = see(&mut map, p, box_.0, box_.1, CHAIR, 0.5, 0);
        let c = see(&mut map, pose(0.1, 0.0, 0.0), box_.0, box_.1, Label::Stairs, 0.7, 1);
        assert_ne!(a, b);
        assert_eq!(a, c);
        assert_eq!((map.stairs().count(), map.objects().count()), (1, 1));
        let cells = map.stair_cells(a[0]).unwrap();
        assert!(cells.iter().all(|q| q[0] > 1.9 && q[0] < 3.1 && q[1].abs() < 0.6));
        assert!(map.stair_cells(b[0]).is_none());
        assert!(!map.is_suspect(a[0], Category::Chair, 0.1));
    }

    #[test]
    fn agent_objects_confirmation_raises_and_drops_confidence() {
        let cfg = AgentConfig::default();
        let mut map = ObjectMap::new();
        let p = pose(0.0, 0.0, 0.0);
        let id = see(&mut map, p, [2.0, -0.25, 0.0], [2.5, 0.25, 0.9], CHAIR, 0.3, 0)[0];
        let far = see(&mut map, p, [3.0, 1.5, 0.0], [3.5, 2.0, 0.9], CHAIR, 0.3, 0)[0];
        assert!(map.is_suspect(id, Category::Chair, cfg.tau_sus));
        assert!(!map.is_target(id, Category::Chair, cfg.tau_target));

        assert!(map.apply_confirmation(id, Category::Chair, Confirm::Unconfirmed, &cfg));
        assert_eq!(map.confidence(id, CHAIR), 0.3);
        assert!(map.apply_confirmation(id, Category::Chair, Confirm::True, &cfg));
        let c = map.confidence(id, CHAIR);
        assert!(c >= cfg.tau_target && c <= 1.0, "{c}");
        assert!(map.is_target(id, Category::Chair, cfg.tau_target));
        assert_eq!(map.get(id).unwrap().state(), ObjectState::Confirmed);
        assert_eq!(map.get(id).unwrap().confirm_count(), 2);

        assert!(map.apply_confirmation(far, Category::Chair, Confirm::False, &cfg));
        assert!((map.confidence(far, CHAIR) - 0.3 * cfg.reject_factor).abs() < 1e-6);
        assert!(!map.is_suspect(far, Category::Chair, 0.01));
        // A later, more confident view keeps the verdict: still rejected and scaled.
        see(&mut map, p, [3.0, 1.5, 0.0], [3.5, 2.0, 0.9], CHAIR, 0.9, 5);
        assert!((map.confidence(far, CHAIR) - 0.9 * cfg.reject_factor).abs() < 1e-6);
        assert_eq!(map.get(far).unwrap().state(), ObjectState::Rejected);
        assert!(!map.apply_confirmation(99, Category::Chair, Confirm::True, &cfg));
    }

    #[test]
    fn agent_objects_every_answer_applies_its_configured_coefficient() {
        let cfg = AgentConfig {
            unsure_factor: 0.5,
            outdoor_factor: 0.1,
            ..AgentConfig::default()
        };
        let mut map = ObjectMap::new();
        let p = pose(0.0, 0.0, 0.0);
        let a = see(&mut map, p, [2.0, -0.25, 0.0], [2.5, 0.25, 0.9], CHAIR, 0.4, 0)[0];
        let b = see(&mut map, p, [3.0, 1.5, 0.0], [3.5, 2.0, 0.9], CHAIR, 0.4, 0)[0];
        map.apply_confirmation(a, Category::Chair, Confirm::Unconfirmed, &cfg);
        assert!((map.confidence(a, CHAIR) - 0.2).abs() < 1e-6);
        assert_eq!(map.get(a).unwrap().state(), ObjectState::Candidate);
        map.apply_confirmation(b, Category::Chair, Confirm::Outdoor, &cfg);
        assert!((map.confidence(b, CHAIR) - 0.04).abs() < 1e-6);
        assert_eq!(map.get(b).unwrap().state(), ObjectState::Rejected);
    }

    #[test]
    fn agent_objects_is_suspect_above_tau_sus_whatever_else_leads() {
        let mut map = ObjectMap::new();
        let p = pose(0.0, 0.0, 0.0);
        let sofa = ([2.0, -1.0, 0.0], [2.9, 1.0, 0.85]);
        let id = see(&mut map, p, sofa.0, sofa.1, BED, 0.4, 0)[0];
        assert!(map.is_suspect(id, Category::Bed, 0.25));
        assert!(!map.is_suspect(id, Category::Bed, 0.4), "strictly above tau_sus");
        see(&mut map, p, sofa.0, sofa.1, SOFA, 0.6, 1);
        assert!(
            map.is_suspect(id, Category::Bed, 0.25),
            "a sofa score does not hide the bed score"
        );
        assert!(map.is_suspect(id, Category::Sofa, 0.25));
        assert!(
            !map.is_target(id, Category::Bed, 0.35),
            "but the target needs the goal to lead"
        );
        assert!(!map.is_suspect(id, Category::Chair, 0.0), "never seen as a chair");
    }

    #[test]
    fn agent_objects_viewpoint_is_free_near_and_faces_the_object() {
        let mut map = ObjectMap::new();
        // Seen from the west; the cells east of x = 2.6 are blocked.
        let id = see(
            &mut map,
            pose(0.0, 0.0, 0.0),
            [2.0, -0.25, 0.0],
            [2.5, 0.25, 0.9],
            CHAIR,
            0.5,
            0,
        )[0];
        let g = GridGeometry::covering([-1.0, -3.0], [5.0, 3.0], 0.05, 0.0);
        let is_free = |i: usize| g.center_of_index(i)[0] < 2.6 && !(1.9..2.6).contains(&g.center_of_index(i)[0]);
        let o = map.get(id).unwrap();
        let (p, yaw) = viewpoint(o, &g, &is_free, 1.0).unwrap();
        assert!(is_free(g.index_of(p).unwrap()));
        let (min, max) = o.bounds();
        let dx = (min[0] - p[0]).max(p[0] - max[0]).max(0.0);
        let dy = (min[1] - p[1]).max(p[1] - max[1]).max(0.0);
        let d = (dx * dx + dy * dy).sqrt();
        assert!((0.8..=1.2).contains(&d), "{d}");
        assert!(p[0] < 2.0, "on the side it was seen from: {p:?}");
        let c = o.center();
        let to = (c[1] - p[1]).atan2(c[0] - p[0]);
        assert!((yaw - to).abs() < 1e-5);
        assert!(p[1].abs() < 0.3 && yaw.abs() < 0.35, "straight west of it: {p:?} {yaw}");
        assert!(viewpoint(o, &g, &|_| false, 1.0).is_none());
    }
}
