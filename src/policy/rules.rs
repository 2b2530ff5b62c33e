//! The ground-truth rules behind the oracle answers, one definition each, so
//! the oracle policy and the labeller that writes targets cannot disagree.

use crate::agent::{Candidate, Confirm, Decision, ImageSource};
use crate::reward::answer::{DEFAULT_ABSENT_THRESHOLD, DEFAULT_PRESENT_THRESHOLD};

use super::Verifier;

/// Geodesic distance of every candidate to the goal, in candidate order.
pub fn candidate_distances(verifier: &dyn Verifier, candidates: &[Candidate]) -> Vec<Option<f32>> {
    candidates
        .iter()
        .map(|c| verifier.distance(c.point, c.floor_z))
        .collect()
}

/// Positions (indices into `distances`) of the minimum finite distance; ties
/// within 1 cm count as equal. Empty when every candidate is unreachable.
pub fn nearest_indices(distances: &[Option<f32>]) -> Vec<usize> {
    let best = distances.iter().flatten().copied().fold(f32::INFINITY, f32::min);
    if !best.is_finite() {
        return Vec::new();
    }
    distances
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_some_and(|d| d <= best + 0.01))
        .map(|(i, _)| i)
        .collect()
}

/// The goal category's pixel count over a decision's views: the largest per
/// view (SPEC §7), and the pixels of one view.
pub fn goal_pixel_count(verifier: &dyn Verifier, decision: &Decision) -> (u32, u32) {
    let count = decision
        .sources
        .iter()
        .filter_map(|s| match s {
            ImageSource::View { pose, .. } => Some(verifier.goal_pixels(pose)),
            ImageSource::Map => None,
        })
        .max()
        .unwrap_or(0);
    (count, verifier.image_pixels())
}

/// The confirmation a perfect judge gives: the reward's own thresholds
/// (present at 1 % of the view, absent at 0.05 %), Unconfirmed in between.
pub fn confirmation(pixel_count: u32, image_pixels: u32) -> Confirm {
    let n = image_pixels.max(1) as f64;
    let share = pixel_count as f64 / n;
    if share >= DEFAULT_PRESENT_THRESHOLD {
        Confirm::True
    } else if share <= DEFAULT_ABSENT_THRESHOLD {
        Confirm::False
    } else {
        Confirm::Unconfirmed
    }
}

/// `floor_switch`'s target: switch when no goal is reachable on this floor.
pub fn should_switch(verifier: &dyn Verifier, decision: &Decision) -> bool {
    !verifier.goal_reachable_on_floor(decision.agent_point, decision.floor_z)
}

/// `stagnation_ban`'s target (SPEC §7): ban when the PoI under review
/// (candidate 0) is unreachable, or worse than the best other PoI by more
/// than 1 m.
pub fn should_ban(verifier: &dyn Verifier, decision: &Decision) -> bool {
    let Some((under_review, others)) = decision.candidates.split_first() else {
        return false;
    };
    let Some(d) = verifier.distance(under_review.point, under_review.floor_z) else {
        return true;
    };
    let best_other = candidate_distances(verifier, others)
        .into_iter()
        .flatten()
        .fold(f32::INFINITY, f32::min);
    d > best_other + 1.0
}
