//! 95 % confidence intervals of the report, deterministic for the same
//! episodes: Wilson's score interval for the success rate (a proportion;
//! unlike the normal approximation it stays inside [0, 1] and is not empty
//! at 0 or n successes), and a percentile bootstrap of the mean for SPL,
//! SoftSPL and distance to goal (their per-episode values are bounded,
//! skewed and often 0, where a t interval would be symmetric and could
//! leave [0, 1]), resampled with a seeded generator.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The normal quantile of a two-sided 95 % interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// A value with its 95 % interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Interval {
    pub value: f64,
    pub low: f64,
    pub high: f64,
}

/// Success rate `k / n` with Wilson's score interval; `n = 0` gives zeros.
pub fn wilson(k: usize, n: usize) -> Interval {
    if n == 0 {
        return Interval {
            value: 0.0,
            low: 0.0,
            high: 0.0,
        };
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / denom;
    Interval {
        value: p,
        low: (centre - half).max(0.0),
        high: (centre + half).min(1.0),
    }
}

/// The mean of `values` with a percentile-bootstrap interval from
/// `resamples` resamples drawn with `seed`; `None` for no values.
pub fn bootstrap_mean(values: &[f64], resamples: u32, seed: u64) -> Option<Interval> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if values.iter().all(|&v| v == values[0]) {
        return Some(Interval {
            value: mean,
            low: mean,
            high: mean,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut means: Vec<f64> = (0..resamples.max(1))
        .map(|_| (0..n).map(|_| values[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    Some(Interval {
        value: mean,
        low: quantile(&means, 0.025).min(mean),
        high: quantile(&means, 0.975).max(mean),
    })
}

/// Linear-interpolated quantile of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let at = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (at - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_the_textbook_values() {
        // 8 of 10: Wilson 95 % = [0.4902, 0.9433], worked by hand from the formula
        let i = wilson(8, 10);
        assert!((i.value - 0.8).abs() < 1e-12);
        assert!((i.low - 0.4902).abs() < 1e-4, "{i:?}");
        assert!((i.high - 0.9433).abs() < 1e-4, "{i:?}");
        // none and all stay inside [0, 1] and are not empty
        let none = wilson(0, 20);
        assert_eq!(none.low, 0.0);
        assert!((none.high - 0.1611).abs() < 1e-4, "{none:?}");
        let all = wilson(20, 20);
        assert_eq!(all.high, 1.0);
        assert!((all.low - 0.8389).abs() < 1e-4, "{all:?}");
    }

    #[test]
    fn the_bootstrap_is_deterministic_and_brackets_the_mean() {
        let values: Vec<f64> = (0..50)
            .map(|i| if i % 3 == 0 { 0.0 } else { i as f64 / 50.0 })
            .collect();
        let a = bootstrap_mean(&values, 2000, 7).unwrap();
        let b = bootstrap_mean(&values, 2000, 7).unwrap();
        assert_eq!(a, b);
        assert!(a.low < a.value && a.value < a.high);
        // about mean +- 1.96 standard errors for a sample this size
        let n = values.len() as f64;
        let sd = (values.iter().map(|v| (v - a.value).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let half = Z95 * sd / n.sqrt();
        assert!(((a.high - a.low) / 2.0 - half).abs() < 0.25 * half, "{a:?} vs +-{half}");
        assert_eq!(bootstrap_mean(&[], 100, 0), None);
        let same = bootstrap_mean(&[0.5, 0.5], 100, 0).unwrap();
        assert_eq!((same.low, same.high), (0.5, 0.5));
    }
}
