//! The ground-truth rules behind the oracle answers, one definition each, so
//! the oracle policy and the labeller that writes targets cannot disagree.

use crate::agent::{Candidate, Confirm, Decision, ImageSource};
use crate::reward::StairWay;
use crate::reward::answer::{DEFAULT_ABSENT_THRESHOLD, DEFAULT_PRESENT_THRESHOLD};
use crate::scene::Stair;

use super::Verifier;

/// Geodesic distance of every candidate to the goal, in candidate order.
pub fn candidate_distances(verifier: &dyn Verifier, candidates: &[Candidate]) -> Vec<Option<f32>> {
    candidates
        .iter()
        .map(|c| verifier.distance(c.point, c.floor_z))
        .collect()
}

/// Positions (indices into `distances`) of the minimum finite distance,
/// compared exactly: a candidate is among them only if its distance equals
/// the minimum, so "greedy" means the chosen candidate's label distance is
/// the row's minimum label distance, and a checker reading the written
/// labels gets the same answer as the policy that chose. Generic over the
/// float width because the policy holds the verifier's `f32` distances and
/// a checker the answer's `f64` copies of them; widening `f32` to `f64` is
/// exact, so both compare the same numbers. Empty when every candidate is
/// unreachable.
pub fn nearest_indices<D: Copy + Into<f64>>(distances: &[Option<D>]) -> Vec<usize> {
    let finite = |d: &Option<D>| d.map(Into::into).filter(|d: &f64| d.is_finite());
    let Some(best) = distances.iter().filter_map(finite).reduce(f64::min) else {
        return Vec::new();
    };
    distances
        .iter()
        .enumerate()
        .filter(|(_, d)| finite(d) == Some(best))
        .map(|(i, _)| i)
        .collect()
}

/// Is `pick` (an index into `distances`) a greedy choice: reachable and at
/// exactly the minimum distance ([`nearest_indices`])? The one definition
/// the `epsilon` policy writes into `meta.greedy` and `pigeon validate`
/// checks it against.
pub fn is_greedy<D: Copy + Into<f64>>(distances: &[Option<D>], pick: usize) -> bool {
    nearest_indices(distances).contains(&pick)
}

/// The goal category's pixel count over a decision's views: the largest per
/// view (docs/rewards.md), and the pixels of one view.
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

/// `stagnation_ban`'s target: ban when the PoI under review (candidate 0,
/// marker 1) is unreachable, or farther from the goal than the best other
/// candidate by more than 1 m. The other candidates are the alternatives the
/// review draws and names (marker 2, when there is one); with none, only an
/// unreachable PoI is banned.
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

/// `stair_type`'s target: what the stair object of the decision (its
/// centre, `object_center`) really is, seen from the agent's floor. A
/// decision without an object centre is about no stair at all.
pub fn stair_type(verifier: &dyn Verifier, decision: &Decision) -> StairWay {
    match decision.object_center {
        Some(center) => verifier.stair_way(center, decision.floor_z),
        None => StairWay::NotStair,
    }
}

/// A stair object is a scene staircase when its centre lies within this many
/// plan metres of the staircase's footprint: the fused points of a real
/// stair spread past its edges by the wall behind the mask's rim and the
/// flight above seen through a well, rarely by more.
pub const STAIR_MATCH_PLAN: f32 = 0.75;

/// ... and within this many metres of height of the staircase's body: from
/// its lower floor up to its walking surface over the nearest footprint
/// point (a stair seen from its side or from under its top shows its side
/// or back face, which lie below the treads).
pub const STAIR_MATCH_HEIGHT: f32 = 0.5;

/// What a stair object centred at `center` is, seen from floor index
/// `floor`: among the scene's `stairs` that join `floor` to another floor
/// (`elevations` by floor index), the one nearest the centre within
/// [`STAIR_MATCH_PLAN`] of its footprint and [`STAIR_MATCH_HEIGHT`] of its
/// body (nearest by those two gaps, then by the height above or below the
/// walking surface); `Up` when it starts on `floor`, `Down` when it ends
/// there. `NotStair` when no such staircase is near: a false detection, a
/// look-alike, or a stair of other floors seen through a well or a window.
pub fn stair_way_at(stairs: &[Stair], elevations: &[f32], floor: usize, center: [f32; 3]) -> StairWay {
    let mut best: Option<(f32, StairWay)> = None;
    for s in stairs {
        let way = if s.lower_floor == floor {
            StairWay::Up
        } else if s.upper_floor == floor {
            StairWay::Down
        } else {
            continue;
        };
        let (Some(&lower_z), Some(&upper_z)) = (elevations.get(s.lower_floor), elevations.get(s.upper_floor)) else {
            continue;
        };
        let (t, u) = s.local([center[0], center[1]]);
        let (tc, uc) = (t.clamp(0.0, s.run.max(0.0)), u.clamp(-s.half_width(), s.half_width()));
        let plan = ((t - tc).powi(2) + (u - uc).powi(2)).sqrt();
        let surface = s.height_at(s.world(tc, uc), lower_z, upper_z);
        let outside = (lower_z - center[2]).max(center[2] - surface).max(0.0);
        if plan > STAIR_MATCH_PLAN || outside > STAIR_MATCH_HEIGHT {
            continue;
        }
        let cost = plan + outside + 0.1 * (center[2] - surface).abs();
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, way));
        }
    }
    best.map_or(StairWay::NotStair, |(_, way)| way)
}
