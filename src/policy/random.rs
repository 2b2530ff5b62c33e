//! `random`: a blind baseline. Selections uniform over the candidates,
//! confirmations a coin between True and False, yes/no a coin, a stair's
//! type uniform over up, down and none. It shows how
//! much of the oracle's success is the agent and how much the choices.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::agent::{Choice, Confirm, Decision, Policy, Reply, Task};
use crate::reward::StairWay;

use super::seeded;

pub struct RandomPolicy {
    rng: ChaCha8Rng,
}

impl RandomPolicy {
    pub fn new(seed: u64) -> Self {
        RandomPolicy {
            rng: seeded(seed, b"random"),
        }
    }
}

impl Policy for RandomPolicy {
    fn decide(&mut self, decision: &Decision) -> Reply {
        let choice = match decision.task {
            Task::FrontierSelect | Task::StairSelect => match decision.candidates.len() {
                0 => Choice::Select(0),
                n => Choice::Select(decision.candidates[self.rng.random_range(0..n)].marker),
            },
            Task::ObjectConfirm => Choice::Confirm(if self.rng.random::<bool>() {
                Confirm::True
            } else {
                Confirm::False
            }),
            Task::FloorSwitch | Task::StagnationBan => Choice::YesNo(self.rng.random::<bool>()),
            Task::StairType => Choice::Stair(StairWay::ALL[self.rng.random_range(0..StairWay::ALL.len())]),
        };
        Reply::of(choice)
    }
}
