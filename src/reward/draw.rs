//! The reproducible pseudo-random reward of [`SelectionMode::Random`]
//! (the paper's "random reward" ablation).
//!
//! The draw is a pure function of the response text and the target, so a
//! rerun of the same rollouts reproduces every reward, and the Python
//! reference scorer computes the same number: FNV-1a (64-bit) over the bytes
//! `response (UTF-8) 0xFF task-name 0xFF`, then each candidate id as 4
//! little-endian bytes, then each distance as the 8 little-endian bytes of
//! its IEEE-754 bits (null: eight 0xFF bytes); then the SplitMix64 finaliser;
//! the top 53 bits divided by 2^53.
//!
//! [`SelectionMode::Random`]: super::config::SelectionMode::Random

use super::answer::{Selection, Task};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

struct Fnv1a(u64);

impl Fnv1a {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ u64::from(b)).wrapping_mul(FNV_PRIME);
        }
    }
}

fn splitmix_finish(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A number in [0, 1) determined by `response` and the selection target.
pub(crate) fn random_draw(response: &str, task: Task, selection: &Selection) -> f64 {
    let mut h = Fnv1a(FNV_OFFSET);
    h.write(response.as_bytes());
    h.write(&[0xff]);
    h.write(task.as_str().as_bytes());
    h.write(&[0xff]);
    for id in &selection.candidates {
        h.write(&id.to_le_bytes());
    }
    for d in &selection.distances {
        h.write(&d.map_or(u64::MAX, f64::to_bits).to_le_bytes());
    }
    (splitmix_finish(h.0) >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_are_reproducible_and_spread() {
        let s = Selection {
            candidates: vec![1, 2],
            distances: vec![Some(1.0), None],
        };
        let a = random_draw("<answer>1</answer>", Task::FrontierSelect, &s);
        assert_eq!(a, random_draw("<answer>1</answer>", Task::FrontierSelect, &s));
        assert_ne!(a, random_draw("<answer>2</answer>", Task::FrontierSelect, &s));
        let mean: f64 = (0..1000)
            .map(|i| random_draw(&i.to_string(), Task::StairSelect, &s))
            .sum::<f64>()
            / 1000.0;
        assert!((0.45..0.55).contains(&mean), "{mean}");
    }
}
