//! The simulated object detector: what a real open-vocabulary detector
//! would report in a rendered view, made from the view's instance and stair
//! ids, with the failure modes an agent has to live with.
//!
//! Real detectors are distorted: a real goal seen from the doorway often
//! scores between the agent's `tau_sus` and `tau_target`, and something that
//! only resembles the goal sometimes scores above `tau_target`. That is why
//! the agent confirms with the policy, and this model makes both happen at
//! calibrated rates (docs/detector.md, `pigeon bench detector`).
//!
//! Per visible object instance with at least `min_pixels` pixels it reports
//! one [`Detection`] (the instance's pixels as the mask) with one label, the
//! higher scoring of two:
//!
//! ```text
//! own      = peak(category) * hardness_i * view * occlusion + noise
//! confused = peak(G) * strength_i * similarity(rank) * view * occlusion + noise   (look-alike instances only)
//! peak(c)  = min(1, threshold(c) + peak_offset)          threshold: the look-alike table
//! view     = area_term * distance_term                    ([`DetectorConfig::view_term`])
//! occlusion = (1 - occlusion_weight * occluded) * (truncation_factor if the box touches the image border)
//! ```
//!
//! `hardness_i` is drawn per instance and episode in `hardness`: some chairs
//! are easy, some are not, and looking again does not change that (fusion
//! keeps the maximum). An instance whose category is a look-alike of a
//! category G in the table (docs/lookalikes.md) is, with `lookalike_rate`
//! per episode, one the detector confuses with G: it draws one G (weighted
//! by `similarity(rank) = 1 - rank_falloff * rank`, the rank of its category
//! in G's list) and a `strength_i` in `lookalike_strength`. Each view it is
//! reported as whichever of its own category and G scores higher, so a
//! strongly confused sofa is a "bed" most of the time. `occluded` is the
//! share of the instance's box covered by something nearer (pixels of
//! another id at least `OCCLUDER_GAP` in front of the instance's median
//! depth). Stairs score `stair_confidence * view * occlusion + noise`.
//! With `false_positive_rate` per view it also reports something that is not
//! there: a random category of `false_positive_categories` on a random box of
//! structure pixels, confidence uniform in `false_positive_confidence`.
//! Everything is clamped to `[0, 1]`; less than `min_confidence` is dropped.
//!
//! Every random draw comes from a ChaCha8 stream seeded by
//! [`Detector::reset`] (the episode's seed): first four draws per instance
//! (hardness, confusion, which look-alike, strength), then per view in a
//! fixed order (objects by id, then stairs by id, then the false positive),
//! so an episode replays exactly.

use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::agent::{Detection, Label, Mask};
use crate::scene::lookalikes::{LookalikeError, Lookalikes};
use crate::scene::{Category, HM3D_GOALS, Scene};
use crate::sim::render::FrameRef;

/// Call `f(x, y, id)` for every non-zero pixel of a row-major id image of
/// width `w`, in row order. Most of a view is structure (id 0): blocks of 16
/// zeros are skipped with one vectorised test.
fn for_set_pixels<T: Copy + Into<u32>>(ids: &[T], w: usize, mut f: impl FnMut(u32, u32, u32)) {
    const B: usize = 16;
    for (y, row) in ids.chunks_exact(w).enumerate() {
        for (b, block) in row.chunks(B).enumerate() {
            if block.iter().fold(0u32, |acc, &id| acc | id.into()) == 0 {
                continue;
            }
            for (k, &id) in block.iter().enumerate() {
                let id: u32 = id.into();
                if id != 0 {
                    f((b * B + k) as u32, y as u32, id);
                }
            }
        }
    }
}

/// Mixed into the episode seed so the detector's stream differs from every
/// other stream seeded from the same episode.
const STREAM: u64 = 0x6465_7465_6374_6f72; // "detector"

/// A pixel of the instance's box counts as occluding it when its depth is
/// at least this many metres in front of the instance's median depth.
pub const OCCLUDER_GAP: f32 = 0.1;

/// Every number of the detector model (see the module docs), loadable from TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectorConfig {
    /// Fewest visible pixels an instance needs to be detected at all.
    pub min_pixels: u32,
    /// A category's confidence when large, near, easy and unoccluded is its
    /// table threshold plus this (at most 1): small-object categories,
    /// whose thresholds are low, are never detected with certainty.
    pub peak_offset: f32,
    /// The per-instance, per-episode factor `[lo, hi]` on the own label.
    pub hardness: [f32; 2],
    /// Visible area (pixels) from which the area term is 1.
    pub full_area_pixels: u32,
    /// The area term at `min_pixels`.
    pub small_area_factor: f32,
    /// Median depth (metres) up to which distance does not lower confidence.
    pub near_distance: f32,
    /// Median depth (metres) at which the distance term reaches `far_factor`.
    pub far_distance: f32,
    /// The distance term at and beyond `far_distance`.
    pub far_factor: f32,
    /// How much a fully occluded box lowers confidence (0: not at all).
    pub occlusion_weight: f32,
    /// Confidence factor of an instance cut by the image border.
    pub truncation_factor: f32,
    /// Half-width of the uniform noise added to every confidence.
    pub noise: f32,
    /// Chance per episode that an instance whose category is some
    /// category's look-alike is confused with it.
    pub lookalike_rate: f32,
    /// Range `[lo, hi]` of a confused instance's strength.
    pub lookalike_strength: [f32; 2],
    /// Similarity lost per rank down a category's look-alike list.
    pub rank_falloff: f32,
    /// Confidence of large, near, unoccluded stairs.
    pub stair_confidence: f32,
    /// Chance per view of one detection of something that is not there.
    pub false_positive_rate: f32,
    /// Confidence range `[lo, hi]` of a false positive.
    pub false_positive_confidence: [f32; 2],
    /// Side range `[lo, hi]` (pixels) of a false positive's box.
    pub false_positive_size: [u32; 2],
    /// Categories a false positive is drawn from.
    pub false_positive_categories: Vec<Category>,
    /// Detections below this confidence are not reported.
    pub min_confidence: f32,
    /// The look-alike table (schemas/lookalikes.schema.json); unset: the
    /// built-in `datasets/lookalikes/lookalikes.json`.
    pub lookalikes_file: Option<PathBuf>,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            min_pixels: 50,
            peak_offset: 0.3,
            hardness: [0.55, 1.1],
            full_area_pixels: 5000,
            small_area_factor: 0.5,
            near_distance: 3.0,
            far_distance: 8.0,
            far_factor: 0.5,
            occlusion_weight: 0.5,
            truncation_factor: 0.85,
            noise: 0.05,
            lookalike_rate: 0.3,
            lookalike_strength: [0.6, 1.15],
            rank_falloff: 0.1,
            stair_confidence: 0.9,
            false_positive_rate: 0.03,
            false_positive_confidence: [0.25, 0.5],
            false_positive_size: [16, 64],
            false_positive_categories: HM3D_GOALS.to_vec(),
            min_confidence: 0.05,
            lookalikes_file: None,
        }
    }
}

/// A bad detector setting.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("detector config field `{field}`: {reason}")]
pub struct DetectorConfigError {
    pub field: &'static str,
    pub reason: String,
}

impl DetectorConfig {
    /// The same model for an image `n` times smaller on each side: the
    /// pixel figures (counted in full-size pixels in the config) shrink with
    /// the area, box sides with the side, so an object is detected, and as
    /// surely, from the same distances as at full size.
    pub fn at_downscale(&self, n: u32) -> DetectorConfig {
        let n = n.max(1);
        let area = |px: u32| (px / (n * n)).max(1);
        DetectorConfig {
            min_pixels: area(self.min_pixels),
            full_area_pixels: area(self.full_area_pixels).max(area(self.min_pixels) + 1),
            false_positive_size: self.false_positive_size.map(|s| (s / n).max(1)),
            ..self.clone()
        }
    }

    /// Check the values make sense, naming the bad field.
    pub fn validate(&self) -> Result<(), DetectorConfigError> {
        let bad = |field: &'static str, reason: &str| {
            Err(DetectorConfigError {
                field,
                reason: reason.to_string(),
            })
        };
        let unit = |v: f32| v.is_finite() && (0.0..=1.0).contains(&v);
        let range =
            |[lo, hi]: [f32; 2], max: f32| lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi && hi <= max;
        if self.min_pixels == 0 {
            return bad("min_pixels", "must be at least 1");
        }
        if !unit(self.peak_offset) {
            return bad("peak_offset", "must be in [0, 1]");
        }
        if !range(self.hardness, 2.0) {
            return bad("hardness", "must be [lo, hi] with 0 < lo <= hi <= 2");
        }
        if self.full_area_pixels <= self.min_pixels {
            return bad("full_area_pixels", "must be larger than min_pixels");
        }
        if !unit(self.small_area_factor) {
            return bad("small_area_factor", "must be in [0, 1]");
        }
        if !(self.near_distance.is_finite() && self.near_distance >= 0.0) {
            return bad("near_distance", "must be a non-negative number");
        }
        if !(self.far_distance.is_finite() && self.far_distance > self.near_distance) {
            return bad("far_distance", "must be larger than near_distance");
        }
        if !unit(self.far_factor) {
            return bad("far_factor", "must be in [0, 1]");
        }
        if !unit(self.occlusion_weight) {
            return bad("occlusion_weight", "must be in [0, 1]");
        }
        if !(unit(self.truncation_factor) && self.truncation_factor > 0.0) {
            return bad("truncation_factor", "must be in (0, 1]");
        }
        if !(self.noise.is_finite() && (0.0..=0.5).contains(&self.noise)) {
            return bad("noise", "must be in [0, 0.5]");
        }
        if !unit(self.lookalike_rate) {
            return bad("lookalike_rate", "must be in [0, 1]");
        }
        if !range(self.lookalike_strength, 2.0) {
            return bad("lookalike_strength", "must be [lo, hi] with 0 < lo <= hi <= 2");
        }
        if !(self.rank_falloff.is_finite() && (0.0..0.2).contains(&self.rank_falloff)) {
            return bad(
                "rank_falloff",
                "must be in [0, 0.2) (five ranks keep a positive similarity)",
            );
        }
        if !(unit(self.stair_confidence) && self.stair_confidence > 0.0) {
            return bad("stair_confidence", "must be in (0, 1]");
        }
        if !unit(self.false_positive_rate) {
            return bad("false_positive_rate", "must be in [0, 1]");
        }
        let [lo, hi] = self.false_positive_confidence;
        if !(unit(lo) && unit(hi) && lo <= hi) {
            return bad("false_positive_confidence", "must be [lo, hi] with 0 <= lo <= hi <= 1");
        }
        let [lo, hi] = self.false_positive_size;
        if !(lo >= 1 && lo <= hi) {
            return bad("false_positive_size", "must be [lo, hi] with 1 <= lo <= hi");
        }
        if self.false_positive_rate > 0.0 && self.false_positive_categories.is_empty() {
            return bad("false_positive_categories", "is empty but false_positive_rate is not 0");
        }
        if !unit(self.min_confidence) {
            return bad("min_confidence", "must be in [0, 1]");
        }
        Ok(())
    }

    /// The look-alike table this config names (the built-in one if none).
    pub fn lookalikes(&self) -> Result<Lookalikes, LookalikeError> {
        match &self.lookalikes_file {
            Some(path) => Lookalikes::from_file(path),
            None => Ok(Lookalikes::builtin().clone()),
        }
    }

    /// How much the view lowers a detection: the area term times the
    /// distance term for `area` visible pixels at median depth `distance`
    /// metres (the model of the module docs), in `(0, 1]`.
    pub fn view_term(&self, area: u32, distance: f32) -> f32 {
        let lo = self.min_pixels.max(1) as f32;
        let span = (self.full_area_pixels as f32 / lo).ln();
        let s = if span > 0.0 {
            ((area as f32 / lo).ln() / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let area_term = self.small_area_factor + (1.0 - self.small_area_factor) * s;
        let distance_term = if distance.is_nan() || distance <= self.near_distance {
            1.0
        } else if distance >= self.far_distance {
            self.far_factor
        } else {
            let t = (distance - self.near_distance) / (self.far_distance - self.near_distance);
            1.0 + (self.far_factor - 1.0) * t
        };
        area_term * distance_term
    }

    /// A category's confidence when large, near, easy and unoccluded.
    pub fn peak(&self, table: &Lookalikes, category: Category) -> f32 {
        (table.threshold(category) + self.peak_offset).min(1.0)
    }
}

/// What the detector holds about one instance for an episode.
#[derive(Debug, Clone, Copy, PartialEq)]
struct InstanceDraw {
    /// The own label's factor.
    hardness: f32,
    /// The category it is confused with and its factor (strength times
    /// similarity), if it is confused this episode.
    confused: Option<(Category, f32)>,
}

/// Pixel count and bounding box of one id in a view.
#[derive(Debug, Clone, Copy)]
struct Region {
    pixels: u32,
    x0: u32,
    y0: u32,
    x1: u32,
    y1: u32,
}

impl Region {
    const EMPTY: Region = Region {
        pixels: 0,
        x0: u32::MAX,
        y0: u32::MAX,
        x1: 0,
        y1: 0,
    };

    #[inline]
    fn add(&mut self, x: u32, y: u32) {
        self.pixels += 1;
        self.x0 = self.x0.min(x);
        self.x1 = self.x1.max(x);
        self.y0 = self.y0.min(y);
        self.y1 = self.y1.max(y);
    }
}

/// The detector of one scene. Keep it across steps: its scratch buffers are
/// reused, so a view costs no allocation beyond the detections' masks.
#[derive(Debug, Clone)]
pub struct Detector {
    config: DetectorConfig,
    /// Category of each object, by instance id - 1.
    categories: Vec<Category>,
    /// Each instance's own peak confidence, by instance id - 1.
    peaks: Vec<f32>,
    /// Per instance: the categories it may be confused with, each with its
    /// peak and similarity (table order).
    confusers: Vec<Vec<(Category, f32, f32)>>,
    /// This episode's draws, by instance id - 1.
    draws: Vec<InstanceDraw>,
    rng: ChaCha8Rng,
    objects: Vec<Region>,
    stairs: Vec<Region>,
    depths: Vec<f32>,
}

impl Detector {
    /// A detector for objects whose categories, in instance id order
    /// (`categories[id - 1]`), are given, with the look-alike table the
    /// config names; seeded with 0 until [`Detector::reset`].
    pub fn new(config: &DetectorConfig, categories: Vec<Category>) -> Result<Detector, DetectorConfigError> {
        config.validate()?;
        let table = config.lookalikes().map_err(|e| DetectorConfigError {
            field: "lookalikes_file",
            reason: e.to_string(),
        })?;
        Ok(Detector::with_table(config, &table, categories))
    }

    /// [`Detector::new`] with a table at hand (the config is valid).
    fn with_table(config: &DetectorConfig, table: &Lookalikes, categories: Vec<Category>) -> Detector {
        let peaks = categories.iter().map(|&c| config.peak(table, c)).collect();
        let confusers = categories
            .iter()
            .map(|&seen| {
                table
                    .categories()
                    .filter_map(|g| {
                        let rank = table.of(g).iter().position(|&l| l == seen)?;
                        Some((g, config.peak(table, g), 1.0 - config.rank_falloff * rank as f32))
                    })
                    .collect()
            })
            .collect();
        let mut detector = Detector {
            config: config.clone(),
            categories,
            peaks,
            confusers,
            draws: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(STREAM),
            objects: Vec::new(),
            stairs: Vec::new(),
            depths: Vec::new(),
        };
        detector.reset(0);
        detector
    }

    /// A detector for `scene`'s objects (instance ids are 1-based positions
    /// in `Scene::objects()`).
    pub fn for_scene(config: &DetectorConfig, scene: &Scene) -> Result<Detector, DetectorConfigError> {
        Detector::new(config, scene.objects().map(|(_, o)| o.category).collect())
    }

    /// The model's numbers.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Restart the random stream for an episode with this seed, and draw
    /// every instance's hardness and confusion for it.
    pub fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ STREAM);
        let c = &self.config;
        self.draws.clear();
        for confusers in &self.confusers {
            let hardness = self.rng.random_range(c.hardness[0]..=c.hardness[1]);
            let u = self.rng.random::<f32>();
            let pick = self.rng.random::<f32>();
            let strength = self.rng.random_range(c.lookalike_strength[0]..=c.lookalike_strength[1]);
            let confused = (u < c.lookalike_rate && !confusers.is_empty()).then(|| {
                let total: f32 = confusers.iter().map(|k| k.2).sum();
                let mut left = pick * total;
                let &(g, _, similarity) = confusers
                    .iter()
                    .find(|k| {
                        left -= k.2;
                        left < 0.0
                    })
                    .unwrap_or(&confusers[confusers.len() - 1]);
                (g, strength * similarity)
            });
            self.draws.push(InstanceDraw { hardness, confused });
        }
    }

    /// What an instance (id - 1) is this episode: its own category, its
    /// hardness and the look-alike confusion drawn, if any. For the
    /// calibration bench and tests.
    pub fn instance(&self, index: usize) -> Option<(Category, f32, Option<Category>)> {
        let d = self.draws.get(index)?;
        Some((self.categories[index], d.hardness, d.confused.map(|c| c.0)))
    }

    /// Detect in a view rendered with instance ids, stair ids and depth
    /// (missing layers: no objects, no stairs, no distance penalty), replacing
    /// the contents of `out`.
    pub fn detect(&mut self, frame: &FrameRef<'_>, out: &mut Vec<Detection>) {
        out.clear();
        let (w, h) = (frame.width, frame.height);
        let n = (w * h) as usize;
        let instance = (frame.instance.len() == n).then_some(frame.instance);
        let stairs = (frame.stairs.len() == n).then_some(frame.stairs);
        let depth = (frame.depth.len() == n).then_some(frame.depth);
        self.objects.clear();
        self.objects.resize(self.categories.len() + 1, Region::EMPTY);
        self.stairs.clear();
        if let Some(ids) = instance {
            let objects = &mut self.objects;
            for_set_pixels(ids, w as usize, |x, y, id| {
                if let Some(r) = objects.get_mut(id as usize) {
                    r.add(x, y);
                }
            });
        }
        if let Some(ids) = stairs {
            let regions = &mut self.stairs;
            for_set_pixels(ids, w as usize, |x, y, id| {
                let id = id as usize;
                if id >= regions.len() {
                    regions.resize(id + 1, Region::EMPTY);
                }
                regions[id].add(x, y);
            });
        }
        if let Some(ids) = instance {
            for id in 1..self.objects.len() {
                let region = self.objects[id];
                if region.pixels < self.config.min_pixels {
                    continue;
                }
                let (mask, distance, occlusion) = self.mask_of(region, w, h, depth, |k| ids[k] == id as u32);
                let view = self.config.view_term(region.pixels, distance) * occlusion;
                let draw = self.draws[id - 1];
                let mut label = self.categories[id - 1];
                let mut confidence = self.peaks[id - 1] * draw.hardness * view + self.noise();
                if let Some((g, factor)) = draw.confused {
                    let peak = self.confusers[id - 1].iter().find(|k| k.0 == g).map_or(0.0, |k| k.1);
                    let confused = peak * factor * view + self.noise();
                    if confused > confidence {
                        (label, confidence) = (g, confused);
                    }
                }
                self.push(out, Label::Object(label), confidence, mask);
            }
        }
        if let Some(ids) = stairs {
            for id in 1..self.stairs.len() {
                let region = self.stairs[id];
                if region.pixels < self.config.min_pixels {
                    continue;
                }
                let (mask, distance, occlusion) = self.mask_of(region, w, h, depth, |k| ids[k] == id as u16);
                let confidence =
                    self.config.stair_confidence * self.config.view_term(region.pixels, distance) * occlusion
                        + self.noise();
                self.push(out, Label::Stairs, confidence, mask);
            }
        }
        if self.config.false_positive_rate > 0.0 && self.rng.random::<f32>() < self.config.false_positive_rate {
            self.false_positive(w, h, instance, stairs, depth, out);
        }
    }

    fn noise(&mut self) -> f32 {
        let a = self.config.noise;
        if a > 0.0 { self.rng.random_range(-a..=a) } else { 0.0 }
    }

    fn push(&self, out: &mut Vec<Detection>, label: Label, confidence: f32, mask: Mask) {
        let confidence = confidence.clamp(0.0, 1.0);
        if confidence >= self.config.min_confidence {
            out.push(Detection {
                label,
                confidence,
                mask,
            });
        }
    }

    /// The mask of the pixels of `region`'s box where `hit(k)` holds, their
    /// median depth (0 without a depth layer), and the occlusion term: the
    /// share of the box's other pixels that lie [`OCCLUDER_GAP`] or more in
    /// front of that median, weighed by `occlusion_weight`, times
    /// `truncation_factor` when the box touches the image border.
    fn mask_of(
        &mut self,
        region: Region,
        w: u32,
        h: u32,
        depth: Option<&[f32]>,
        hit: impl Fn(usize) -> bool,
    ) -> (Mask, f32, f32) {
        let (bw, bh) = (region.x1 - region.x0 + 1, region.y1 - region.y0 + 1);
        let mut bits = vec![false; (bw * bh) as usize];
        self.depths.clear();
        let mut own = 0u32;
        for j in 0..bh {
            let row = ((region.y0 + j) * w + region.x0) as usize;
            for i in 0..bw {
                let k = row + i as usize;
                if hit(k) {
                    bits[(j * bw + i) as usize] = true;
                    own += 1;
                    if let Some(d) = depth
                        && d[k].is_finite()
                    {
                        self.depths.push(d[k]);
                    }
                }
            }
        }
        let distance = median(&mut self.depths);
        let mut occluders = 0u32;
        if let Some(d) = depth
            && distance > 0.0
        {
            let near = distance - OCCLUDER_GAP;
            for j in 0..bh {
                let row = ((region.y0 + j) * w + region.x0) as usize;
                for i in 0..bw {
                    let k = row + i as usize;
                    occluders += u32::from(!bits[(j * bw + i) as usize] && d[k] < near);
                }
            }
        }
        let occluded = occluders as f32 / (occluders + own).max(1) as f32;
        let mut occlusion = 1.0 - self.config.occlusion_weight * occluded;
        if region.x0 == 0 || region.y0 == 0 || region.x1 + 1 >= w || region.y1 + 1 >= h {
            occlusion *= self.config.truncation_factor;
        }
        let mask = Mask {
            x0: region.x0,
            y0: region.y0,
            width: bw,
            height: bh,
            bits,
        };
        (mask, distance, occlusion)
    }

    /// One detection of a random category on a random box of structure
    /// pixels (no object, no stair, a surface in view).
    fn false_positive(
        &mut self,
        w: u32,
        h: u32,
        instance: Option<&[u32]>,
        stairs: Option<&[u16]>,
        depth: Option<&[f32]>,
        out: &mut Vec<Detection>,
    ) {
        let structure = |k: usize| {
            instance.is_none_or(|ids| ids[k] == 0)
                && stairs.is_none_or(|ids| ids[k] == 0)
                && depth.is_none_or(|d| d[k].is_finite())
        };
        let c = &self.config;
        let category = c.false_positive_categories[self.rng.random_range(0..c.false_positive_categories.len())];
        let [lo, hi] = c.false_positive_size;
        let side = self.rng.random_range(lo..=hi).min(w).min(h);
        let [clo, chi] = c.false_positive_confidence;
        let confidence = self.rng.random_range(clo..=chi);
        // a few tries at a centre on structure
        for _ in 0..16 {
            let (cx, cy) = (self.rng.random_range(0..w), self.rng.random_range(0..h));
            if !structure((cy * w + cx) as usize) {
                continue;
            }
            let x0 = cx.saturating_sub(side / 2).min(w - side);
            let y0 = cy.saturating_sub(side / 2).min(h - side);
            let region = Region {
                pixels: 0,
                x0,
                y0,
                x1: x0 + side - 1,
                y1: y0 + side - 1,
            };
            let (mask, _, _) = self.mask_of(region, w, h, None, structure);
            if mask.area() * 2 >= side * side {
                out.push(Detection {
                    label: Label::Object(category),
                    confidence,
                    mask,
                });
            }
            return;
        }
    }
}

/// Median of the values (reordering them); 0 for none.
fn median(values: &mut [f32]) -> f32 {
    if values.is_empty() {
        return 0.0;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, f32::total_cmp);
    *m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 64 x 48 view: object 1 (a sofa) fills a 30 x 20 box at 2 m, object
    /// 2 (a plant) a 10 x 8 box at `far` metres, stair 1 a 20 x 10 box at 3 m.
    fn view(far: f32) -> (Vec<u32>, Vec<u16>, Vec<f32>) {
        let (w, h) = (64usize, 48usize);
        let mut ids = vec![0u32; w * h];
        let mut stairs = vec![0u16; w * h];
        let mut depth = vec![4.0f32; w * h];
        for y in 2..22 {
            for x in 2..32 {
                ids[y * w + x] = 1;
                depth[y * w + x] = 2.0;
            }
        }
        for y in 30..38 {
            for x in 40..50 {
                ids[y * w + x] = 2;
                depth[y * w + x] = far;
            }
        }
        for y in 36..46 {
            for x in 2..22 {
                stairs[y * w + x] = 1;
                depth[y * w + x] = 3.0;
            }
        }
        (ids, stairs, depth)
    }

    fn frame<'a>(ids: &'a [u32], stairs: &'a [u16], depth: &'a [f32]) -> FrameRef<'a> {
        FrameRef {
            width: 64,
            height: 48,
            rgb: &[],
            depth,
            instance: ids,
            stairs,
        }
    }

    fn small_config() -> DetectorConfig {
        DetectorConfig {
            min_pixels: 20,
            full_area_pixels: 500,
            ..DetectorConfig::default()
        }
    }

    /// No randomness but what a test asks for.
    fn plain() -> DetectorConfig {
        DetectorConfig {
            noise: 0.0,
            false_positive_rate: 0.0,
            lookalike_rate: 0.0,
            hardness: [1.0, 1.0],
            ..small_config()
        }
    }

    #[test]
    fn detector_replays_exactly_for_a_seed() {
        let (ids, stairs, depth) = view(6.0);
        let config = DetectorConfig {
            false_positive_rate: 0.5,
            lookalike_rate: 0.5,
            ..small_config()
        };
        let run = |seed: u64| {
            let mut d = Detector::new(&config, vec![Category::Sofa, Category::Plant]).unwrap();
            d.reset(seed);
            let mut all = Vec::new();
            let mut out = Vec::new();
            for _ in 0..20 {
                d.detect(&frame(&ids, &stairs, &depth), &mut out);
                all.extend(out.iter().cloned());
            }
            all
        };
        assert_eq!(run(11), run(11));
        assert_ne!(run(11), run(12));
    }

    #[test]
    fn detector_reports_instances_with_their_masks_and_stairs() {
        let (ids, stairs, depth) = view(6.0);
        let config = plain();
        let mut d = Detector::new(&config, vec![Category::Sofa, Category::Plant]).unwrap();
        let mut out = Vec::new();
        d.detect(&frame(&ids, &stairs, &depth), &mut out);
        assert_eq!(out.len(), 3);
        assert_eq!(out[0].label, Label::Object(Category::Sofa));
        assert_eq!(
            (out[0].mask.x0, out[0].mask.y0, out[0].mask.width, out[0].mask.height),
            (2, 2, 30, 20)
        );
        assert_eq!(out[0].mask.area(), 600);
        assert_eq!(out[1].label, Label::Object(Category::Plant));
        assert_eq!(out[1].mask.area(), 80);
        assert_eq!(out[2].label, Label::Stairs);
        assert_eq!(out[2].mask.area(), 200);
        // a near, large sofa is confident (its table threshold 0.60 + 0.3);
        // the small far plant much less, and a plant never reaches 0.7
        let table = Lookalikes::builtin();
        assert!((out[0].confidence - config.peak(table, Category::Sofa)).abs() < 1e-6);
        assert!(out[0].confidence > 0.8, "{}", out[0].confidence);
        assert!(out[1].confidence < 0.4, "{}", out[1].confidence);
        assert!(config.peak(table, Category::Plant) < 0.7);
        // below min_pixels nothing is reported
        let strict = DetectorConfig {
            min_pixels: 700,
            full_area_pixels: 800,
            ..config
        };
        let mut d = Detector::new(&strict, vec![Category::Sofa, Category::Plant]).unwrap();
        d.detect(&frame(&ids, &stairs, &depth), &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn detector_confidence_falls_with_distance_small_area_and_occlusion() {
        let c = DetectorConfig::default();
        let mut last = f32::INFINITY;
        for d in [1.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0] {
            let v = c.view_term(3000, d);
            assert!(v <= last, "{d} m: {v} > {last}");
            last = v;
        }
        assert!(c.view_term(3000, 7.0) < c.view_term(3000, 3.0));
        assert!(c.view_term(60, 2.0) < c.view_term(3000, 2.0));
        // the documented ranges: thousands of pixels near barely lower it,
        // a hundred pixels at 6-8 m cut it to a third
        for (area, dist) in [(3000, 1.0), (3000, 3.0), (8000, 2.0)] {
            let v = c.view_term(area, dist);
            assert!((0.8..=1.0).contains(&v), "{area} px {dist} m: {v}");
        }
        for (area, dist) in [(100, 6.0), (100, 8.0), (150, 7.0)] {
            let v = c.view_term(area, dist);
            assert!((0.25..=0.45).contains(&v), "{area} px {dist} m: {v}");
        }
        // and the detector reports it so: the same object farther is less sure
        let mut d = Detector::new(&plain(), vec![Category::Sofa, Category::Plant]).unwrap();
        let mut confidence_at = |far: f32| {
            let (ids, stairs, depth) = view(far);
            let mut out = Vec::new();
            d.detect(&frame(&ids, &stairs, &depth), &mut out);
            out[1].confidence
        };
        assert!(confidence_at(2.0) > confidence_at(5.0));
        assert!(confidence_at(5.0) > confidence_at(9.0));
        // a wall 1 m away hiding a third of the sofa's box lowers it by
        // occlusion_weight / 3; the border cuts by truncation_factor
        let (mut ids, stairs, mut depth) = view(6.0);
        for y in 2..22 {
            for x in 12..22 {
                ids[y * 64 + x] = 0;
                depth[y * 64 + x] = 1.0;
            }
        }
        let sofa = |config: &DetectorConfig, ids: &[u32], depth: &[f32]| {
            let mut d = Detector::new(config, vec![Category::Sofa, Category::Plant]).unwrap();
            let mut out = Vec::new();
            d.detect(&frame(ids, &stairs, depth), &mut out);
            out[0].confidence
        };
        let open = DetectorConfig {
            occlusion_weight: 0.0,
            ..plain()
        };
        let ratio = sofa(&plain(), &ids, &depth) / sofa(&open, &ids, &depth);
        assert!((ratio - (1.0 - 0.5 / 3.0)).abs() < 1e-4, "{ratio}");
        let (mut ids, _, depth) = view(6.0);
        for y in 2..22 {
            for x in 0..2 {
                ids[y * 64 + x] = 1;
            }
        }
        let cut = sofa(&plain(), &ids, &depth) / config_peak(Category::Sofa);
        assert!((cut - plain().truncation_factor).abs() < 1e-4, "{cut}");
    }

    fn config_peak(c: Category) -> f32 {
        plain().peak(Lookalikes::builtin(), c)
    }

    #[test]
    fn detector_confuses_lookalikes_from_the_table() {
        let (ids, stairs, depth) = view(2.0);
        let table = Lookalikes::builtin();
        // a sofa may be confused with the categories whose list holds it
        let may: Vec<Category> = table
            .categories()
            .filter(|&g| table.of(g).contains(&Category::Sofa))
            .collect();
        assert!(may.contains(&Category::Bed), "{may:?}");
        let config = DetectorConfig {
            lookalike_rate: 1.0,
            ..plain()
        };
        let mut d = Detector::new(&config, vec![Category::Sofa, Category::Plant]).unwrap();
        let mut out = Vec::new();
        let (mut as_other, mut above_target) = (0, 0);
        for seed in 0..200 {
            d.reset(seed);
            let (own, hardness, confused) = d.instance(0).unwrap();
            assert_eq!((own, hardness), (Category::Sofa, 1.0));
            let g = confused.expect("lookalike_rate 1 confuses every look-alike instance");
            assert!(may.contains(&g), "{g:?}");
            d.detect(&frame(&ids, &stairs, &depth), &mut out);
            match out[0].label {
                Label::Object(Category::Sofa) => {}
                Label::Object(c) => {
                    assert_eq!(c, g, "seed {seed}");
                    as_other += 1;
                    above_target += usize::from(out[0].confidence >= 0.7);
                }
                Label::Stairs => panic!("an object reported as stairs"),
            }
        }
        // strength above the own score's ratio in part of the episodes
        assert!((20..180).contains(&as_other), "{as_other} of 200");
        assert!(above_target > 0, "a look-alike sometimes passes tau_target");
        // with the rate at 0 nothing is confused
        let mut d = Detector::new(&plain(), vec![Category::Sofa, Category::Plant]).unwrap();
        for seed in 0..50 {
            d.reset(seed);
            assert_eq!(d.instance(0).unwrap().2, None);
            d.detect(&frame(&ids, &stairs, &depth), &mut out);
            assert_eq!(out[0].label, Label::Object(Category::Sofa));
        }
    }

    #[test]
    fn detector_defaults_put_many_real_goals_between_tau_sus_and_tau_target() {
        // The best a goal instance ever scores (large, near, unoccluded,
        // noise aside) is peak * hardness: over many episodes, what share of
        // the six goal categories' instances stay below tau_target?
        let config = DetectorConfig::default();
        let mut d = Detector::new(&config, HM3D_GOALS.to_vec()).unwrap();
        let (mut below, mut all) = (0, 0);
        for seed in 0..500 {
            d.reset(seed);
            for (k, &c) in HM3D_GOALS.iter().enumerate() {
                let (_, hardness, _) = d.instance(k).unwrap();
                let best = config.peak(Lookalikes::builtin(), c) * hardness;
                below += usize::from(best < 0.70);
                all += 1;
                assert!(best > 0.25, "{c:?} {best}");
            }
        }
        let share = below as f64 / all as f64;
        assert!((0.3..0.7).contains(&share), "{share}");
    }

    #[test]
    fn detector_sees_the_stairs_of_a_two_floor_house() {
        use crate::scene::procedural::{ProceduralConfig, generate};
        use crate::sim::Pose;
        use crate::sim::render::{Camera, Layers, Renderer, SceneMesh};
        use crate::truth::{GroundTruth, TruthConfig};

        let scene = generate(
            3,
            &ProceduralConfig {
                floors: Some(2),
                ..ProceduralConfig::default()
            },
        );
        let truth = GroundTruth::build(&scene, &TruthConfig::default()).unwrap();
        let mesh = SceneMesh::build(&scene);
        let mut renderer = Renderer::new(&Camera::default());
        let config = DetectorConfig {
            false_positive_rate: 0.0,
            ..DetectorConfig::default()
        };
        let mut detector = Detector::for_scene(&config, &scene).unwrap();
        detector.reset(9);
        let stair = &scene.stairs[0];
        let d = stair.direction();
        // stand on the lower floor 1-3 m before the bottom step, facing up the run
        let pose = (10..=30)
            .map(|k| k as f32 * 0.1)
            .map(|back| [stair.bottom[0] - d[0] * back, stair.bottom[1] - d[1] * back])
            .find(|&p| truth.is_navigable(stair.lower_floor, p))
            .and_then(|p| Pose::standing(&scene, stair.lower_floor, p[0], p[1], stair.yaw))
            .expect("a navigable point in front of the stair");
        let frame = renderer.render(&mesh, &pose, Layers::SENSORS);
        let stair_pixels = frame.stairs.iter().filter(|&&s| s == 1).count() as u32;
        assert!(stair_pixels > 5000, "{stair_pixels} stair pixels");
        let mut out = Vec::new();
        detector.detect(&frame, &mut out);
        let stairs: Vec<&Detection> = out.iter().filter(|d| d.label == Label::Stairs).collect();
        assert_eq!(stairs.len(), 1, "{out:?}");
        assert!(stairs[0].confidence > 0.6, "{}", stairs[0].confidence);
        assert_eq!(stairs[0].mask.area(), stair_pixels);
        for (x, y) in stairs[0].mask.pixels().step_by(97) {
            assert_eq!(frame.stairs[(y * frame.width + x) as usize], 1);
        }
        // objects are still objects, with their true instance pixels
        for det in out.iter().filter(|d| d.label != Label::Stairs) {
            assert!(
                det.mask
                    .pixels()
                    .all(|(x, y)| frame.instance[(y * frame.width + x) as usize] != 0)
            );
        }
    }

    #[test]
    fn detector_false_positives_sit_on_structure_with_low_confidence() {
        let (ids, stairs, depth) = view(6.0);
        let config = DetectorConfig {
            false_positive_rate: 1.0,
            lookalike_rate: 0.0,
            ..small_config()
        };
        let mut d = Detector::new(&config, vec![Category::Sofa, Category::Plant]).unwrap();
        d.reset(3);
        let mut out = Vec::new();
        let mut seen = 0;
        for _ in 0..50 {
            d.detect(&frame(&ids, &stairs, &depth), &mut out);
            for fp in out.iter().skip(3) {
                seen += 1;
                assert!((0.25..=0.5).contains(&fp.confidence));
                assert!(matches!(fp.label, Label::Object(c) if HM3D_GOALS.contains(&c)));
                for (x, y) in fp.mask.pixels() {
                    let k = (y * 64 + x) as usize;
                    assert!(ids[k] == 0 && stairs[k] == 0, "false positive on an object at {x},{y}");
                }
            }
        }
        assert!(seen > 25, "{seen} false positives in 50 views");
        assert!(DetectorConfig::default().validate().is_ok());
        let bad = DetectorConfig {
            far_distance: 1.0,
            ..DetectorConfig::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "far_distance");
    }
}
