//! `epsilon`: the distance-aware epsilon-greedy collection policy (docs/rewards.md,
//! the paper's appendix on RL). Near the goal it mostly takes the best
//! candidate; far from it, it wanders more, so the corpus holds recoveries
//! from poor choices as well as good ones.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::agent::{Choice, Decision, Policy, Reply, Task};

use super::oracle::oracle_choice;
use super::{Verifier, rules, seeded};

/// The largest greedy probability (at or within 5 m of the goal).
pub const MAX_GREEDY: f32 = 0.6;

/// Greedy probability at `d_goal` metres from the nearest goal:
/// `min(0.6, 3 / d_goal)`; 0 when the goal is unreachable.
pub fn greedy_probability(d_goal: Option<f32>) -> f32 {
    match d_goal {
        Some(d) if d > 0.0 => (3.0 / d).min(MAX_GREEDY),
        Some(_) => MAX_GREEDY,
        None => 0.0,
    }
}

/// Selections: with probability `p` a minimum-distance candidate (exact
/// ties uniform), otherwise a uniform pick among the other `n - 1`; one
/// candidate is taken as it is. `greedy` in the reply is
/// [`rules::is_greedy`] of the pick: its distance is exactly the minimum.
/// Other decisions (confirmations, yes/no, a stair's type) as `oracle`.
pub struct EpsilonPolicy<V> {
    verifier: V,
    rng: ChaCha8Rng,
}

impl<V: Verifier> EpsilonPolicy<V> {
    pub fn new(verifier: V, seed: u64) -> Self {
        EpsilonPolicy {
            verifier,
            rng: seeded(seed, b"epsilon"),
        }
    }
}

impl<V: Verifier> Policy for EpsilonPolicy<V> {
    fn decide(&mut self, decision: &Decision) -> Reply {
        if !matches!(decision.task, Task::FrontierSelect | Task::StairSelect) {
            return Reply::of(oracle_choice(&self.verifier, decision, &mut self.rng));
        }
        let n = decision.candidates.len();
        let p = greedy_probability(self.verifier.distance(decision.agent_point, decision.floor_z));
        let distances = rules::candidate_distances(&self.verifier, &decision.candidates);
        let best = rules::nearest_indices(&distances);
        let (pick, greedy) = if n == 0 {
            return Reply {
                greedy_probability: Some(p),
                ..Reply::of(Choice::Select(0))
            };
        } else if n == 1 {
            (0, rules::is_greedy(&distances, 0))
        } else if !best.is_empty() && self.rng.random::<f32>() < p {
            let i = best[self.rng.random_range(0..best.len())];
            (i, rules::is_greedy(&distances, i))
        } else {
            // uniform among the n - 1 others than one greedy pick (all n when
            // nothing is reachable, since there is no greedy pick to avoid);
            // another candidate exactly tied with the minimum is greedy too
            let avoid = (!best.is_empty()).then(|| best[self.rng.random_range(0..best.len())]);
            let others: Vec<usize> = (0..n).filter(|&i| Some(i) != avoid).collect();
            let i = others[self.rng.random_range(0..others.len())];
            (i, rules::is_greedy(&distances, i))
        };
        Reply {
            choice: Choice::Select(decision.candidates[pick].marker),
            text: None,
            greedy_probability: Some(p),
            greedy: Some(greedy),
            unreadable: false,
        }
    }
}
