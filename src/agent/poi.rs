//! The agent's Points of Interest: where it may walk next, and why.
//!
//! PoIs are kept per floor. Frontier PoIs appear where an observation grows
//! the explored area and vanish when their spot is no longer a frontier or
//! once chosen; Suspect Object PoIs are viewpoints facing an object that may
//! be the goal; Stair PoIs sit where explored floor meets a stair region
//! (a detected stair the policy did not call "none", or the edge of a
//! sinking region). The set also keeps what the policy said each detected
//! stair is (`stair_type`), which decides whether it gives a PoI at all.

use std::collections::BTreeMap;

use super::decision::{PoiKind, StairWay};

/// One Point of Interest.
#[derive(Debug, Clone, PartialEq)]
pub struct Poi {
    /// Unique within an episode, never reused.
    pub id: u32,
    pub kind: PoiKind,
    /// Plan point to walk to, world metres.
    pub point: [f32; 2],
    /// Index of the agent's floor (its own numbering, in order of arrival).
    pub floor: usize,
    /// Suspect and stair PoIs: the fused object they belong to.
    pub object: Option<u32>,
    /// Stair PoIs: +1 up, -1 down.
    pub stair_direction: i8,
    /// Stair PoIs: the plan heading that walks onto the stair, and a point
    /// on the run's centre line (the climb steers back to it).
    pub heading: f32,
    pub axis_origin: [f32; 2],
    /// Suspect PoIs: the heading that faces the object from `point`.
    pub facing: f32,
    /// Step at which it was made.
    pub created: u32,
}

/// What the agent holds a detected stair object to be, once it has asked
/// the policy about it (`stair_type`, once per stair object).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StairVerdict {
    /// The policy's answer: a way up or down (the object gives Stair PoIs
    /// with that direction), or none (it gives none, and its cells are not
    /// marked as stairs).
    Answered(StairWay),
    /// No usable answer (unreadable, or no view showed the stair): the stair
    /// is kept, its way guessed from its height.
    Guess,
}

impl StairVerdict {
    /// Whether the object counts as a stair at all.
    pub fn is_stair(self) -> bool {
        self != StairVerdict::Answered(StairWay::NotStair)
    }
}

/// All PoIs of an episode.
#[derive(Debug, Clone, Default)]
pub struct PoiSet {
    pois: Vec<Poi>,
    next_id: u32,
    /// Stair object id -> what the policy said it is.
    stair_verdicts: BTreeMap<u32, StairVerdict>,
}

impl PoiSet {
    /// Add a PoI and return its id.
    pub fn add(&mut self, mut poi: Poi) -> u32 {
        self.next_id += 1;
        poi.id = self.next_id;
        self.pois.push(poi);
        self.next_id
    }

    pub fn get(&self, id: u32) -> Option<&Poi> {
        self.pois.iter().find(|p| p.id == id)
    }

    pub fn get_mut(&mut self, id: u32) -> Option<&mut Poi> {
        self.pois.iter_mut().find(|p| p.id == id)
    }

    pub fn remove(&mut self, id: u32) -> Option<Poi> {
        let i = self.pois.iter().position(|p| p.id == id)?;
        Some(self.pois.swap_remove(i))
    }

    /// Drop every PoI for which `keep` says no.
    pub fn retain(&mut self, keep: impl FnMut(&Poi) -> bool) {
        self.pois.retain(keep);
    }

    pub fn iter(&self) -> impl Iterator<Item = &Poi> {
        self.pois.iter()
    }

    /// PoIs of one kind on one floor.
    pub fn of(&self, kind: PoiKind, floor: usize) -> impl Iterator<Item = &Poi> {
        self.pois.iter().filter(move |p| p.kind == kind && p.floor == floor)
    }

    /// The PoI of `kind` on `floor` nearest to `point` within `radius`.
    pub fn near(&self, kind: PoiKind, floor: usize, point: [f32; 2], radius: f32) -> Option<&Poi> {
        self.of(kind, floor)
            .map(|p| (p, dist(p.point, point)))
            .filter(|(_, d)| *d <= radius)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(p, _)| p)
    }

    /// The PoI belonging to a fused object, if any.
    pub fn for_object(&self, kind: PoiKind, object: u32) -> Option<&Poi> {
        self.pois.iter().find(|p| p.kind == kind && p.object == Some(object))
    }

    /// What the policy said stair object `object` is; `None` before it was asked.
    pub fn stair_verdict(&self, object: u32) -> Option<StairVerdict> {
        self.stair_verdicts.get(&object).copied()
    }

    /// Keep the verdict on stair object `object` (the first one stays: each
    /// stair is asked about once).
    pub fn set_stair_verdict(&mut self, object: u32, verdict: StairVerdict) {
        self.stair_verdicts.entry(object).or_insert(verdict);
    }

    /// Up to `n` PoIs of `kind` on `floor`, nearest to `point` first.
    pub fn nearest(&self, kind: PoiKind, floor: usize, point: [f32; 2], n: usize) -> Vec<Poi> {
        let mut v: Vec<Poi> = self.of(kind, floor).cloned().collect();
        v.sort_by(|a, b| {
            dist(a.point, point)
                .total_cmp(&dist(b.point, point))
                .then(a.id.cmp(&b.id))
        });
        v.truncate(n);
        v
    }
}

/// Plan distance between two points.
pub fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frontier(x: f32, floor: usize) -> Poi {
        Poi {
            id: 0,
            kind: PoiKind::Frontier,
            point: [x, 0.0],
            floor,
            object: None,
            stair_direction: 0,
            heading: 0.0,
            axis_origin: [x, 0.0],
            facing: 0.0,
            created: 0,
        }
    }

    #[test]
    fn agent_poi_ids_are_unique_and_nearest_is_per_floor_and_kind() {
        let mut set = PoiSet::default();
        let a = set.add(frontier(5.0, 0));
        let b = set.add(frontier(1.0, 0));
        let _c = set.add(frontier(0.5, 1));
        assert_ne!(a, b);
        let near: Vec<u32> = set
            .nearest(PoiKind::Frontier, 0, [0.0, 0.0], 4)
            .iter()
            .map(|p| p.id)
            .collect();
        assert_eq!(near, vec![b, a]);
        assert!(
            set.near(PoiKind::Frontier, 0, [4.6, 0.0], 0.5)
                .is_some_and(|p| p.id == a)
        );
        assert!(set.near(PoiKind::Stair, 0, [4.6, 0.0], 0.5).is_none());
        set.remove(a);
        assert!(set.get(a).is_none());
        let d = set.add(frontier(2.0, 0));
        assert!(d > a, "ids are never reused");
    }
}
