//! Policies that answer the agent's decisions (docs/rewards.md): `oracle` and
//! `epsilon` judge candidates with ground truth through a [`Verifier`],
//! `random` picks blindly. The trait lives with the agent, which calls it; it
//! is re-exported here.

pub mod epsilon;
pub mod oracle;
pub mod random;
pub mod rules;
mod verifier;
pub mod vlm;

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

pub use crate::agent::Policy;
pub use epsilon::EpsilonPolicy;
pub use oracle::OraclePolicy;
pub use random::RandomPolicy;
pub use verifier::Verifier;

/// Which built-in policy drives the agent (`--policy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    /// The minimum-distance candidate; the other decisions from ground truth.
    Oracle,
    /// The collection policy: greedy with p = min(0.6, 3 / d_goal), else uniform among the others.
    Epsilon,
    /// Uniform picks, coin flips, and one of up / down / none for a stair.
    Random,
    /// A served VLM (OpenAI-compatible endpoint; needs `--endpoint` and `--model`).
    Vlm,
}

impl PolicyKind {
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Oracle => "oracle",
            PolicyKind::Epsilon => "epsilon",
            PolicyKind::Random => "random",
            PolicyKind::Vlm => "vlm",
        }
    }

    /// The policy for one episode, seeded by the episode's seed. The `vlm`
    /// policy needs the run's shared client (`vlm`); the others ignore it.
    pub fn build<'v>(
        self,
        verifier: Box<dyn Verifier + 'v>,
        seed: u64,
        vlm: Option<&Arc<vlm::VlmClient>>,
    ) -> anyhow::Result<Box<dyn Policy + 'v>> {
        Ok(match self {
            PolicyKind::Oracle => Box::new(OraclePolicy::new(verifier, seed)),
            PolicyKind::Epsilon => Box::new(EpsilonPolicy::new(verifier, seed)),
            PolicyKind::Random => Box::new(RandomPolicy::new(seed)),
            PolicyKind::Vlm => match vlm {
                Some(client) => Box::new(vlm::VlmPolicy::new(client.clone())),
                None => anyhow::bail!("the vlm policy needs a served model: give --endpoint and --model"),
            },
        })
    }
}

/// A policy's own random stream: the episode seed mixed with the policy's
/// name, so two policies on one episode do not draw the same numbers.
fn seeded(seed: u64, salt: &[u8]) -> ChaCha8Rng {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in salt {
        h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
    }
    ChaCha8Rng::seed_from_u64(seed ^ h)
}

impl<V: Verifier + ?Sized> Verifier for Box<V> {
    fn distance(&self, point: [f32; 2], floor_z: f32) -> Option<f32> {
        (**self).distance(point, floor_z)
    }
    fn goal_reachable_on_floor(&self, point: [f32; 2], floor_z: f32) -> bool {
        (**self).goal_reachable_on_floor(point, floor_z)
    }
    fn goal_pixels(&self, pose: &crate::agent::CameraPose) -> u32 {
        (**self).goal_pixels(pose)
    }
    fn image_pixels(&self) -> u32 {
        (**self).image_pixels()
    }
    fn floor_of(&self, floor_z: f32) -> Option<usize> {
        (**self).floor_of(floor_z)
    }
    fn stair_way(&self, center: [f32; 3], floor_z: f32) -> crate::reward::StairWay {
        (**self).stair_way(center, floor_z)
    }
}

#[cfg(test)]
mod tests;
