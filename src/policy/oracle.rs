//! `oracle`: the best answer ground truth allows, every time. Its success
//! rate on real houses is the ceiling the corpus can teach toward.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::agent::{Choice, Decision, Policy, Reply, Task};

use super::{Verifier, rules, seeded};

/// Picks the minimum-distance candidate (ties uniform) and answers the other
/// decisions from ground truth.
pub struct OraclePolicy<V> {
    verifier: V,
    rng: ChaCha8Rng,
}

impl<V: Verifier> OraclePolicy<V> {
    pub fn new(verifier: V, seed: u64) -> Self {
        OraclePolicy {
            verifier,
            rng: seeded(seed, b"oracle"),
        }
    }
}

impl<V: Verifier> Policy for OraclePolicy<V> {
    fn decide(&mut self, decision: &Decision) -> Reply {
        Reply::of(oracle_choice(&self.verifier, decision, &mut self.rng))
    }
}

/// The oracle's answer to any decision; `epsilon` uses it for everything but
/// selections.
pub fn oracle_choice(verifier: &dyn Verifier, decision: &Decision, rng: &mut ChaCha8Rng) -> Choice {
    match decision.task {
        Task::FrontierSelect | Task::StairSelect => {
            let distances = rules::candidate_distances(verifier, &decision.candidates);
            let best = rules::nearest_indices(&distances);
            if best.is_empty() {
                return Choice::Select(0);
            }
            let pick = best[rng.random_range(0..best.len())];
            Choice::Select(decision.candidates[pick].marker)
        }
        Task::ObjectConfirm => {
            let (count, pixels) = rules::goal_pixel_count(verifier, decision);
            Choice::Confirm(rules::confirmation(count, pixels))
        }
        Task::FloorSwitch => Choice::YesNo(rules::should_switch(verifier, decision)),
        Task::StagnationBan => Choice::YesNo(rules::should_ban(verifier, decision)),
        Task::StairType => Choice::Stair(rules::stair_type(verifier, decision)),
    }
}
