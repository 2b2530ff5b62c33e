//! Reward of a marker selection (frontier_select, stair_select), docs/rewards.md.

use super::answer::Selection;
use super::config::SelectionMode;
use super::reading::Value;

/// Accuracy of picking `choice` among `selection`'s candidates.
///
/// `choice` is the number the response named (`None`: unreadable, 0). A
/// number that is not one of the candidates (0, the model's "unsure", or
/// any other) earns the mean reward over all candidates, the expected reward
/// of a uniform random valid guess. `random_draw` is the reproducible value
/// in [0, 1) used by [`SelectionMode::Random`].
pub(crate) fn selection_accuracy(
    selection: &Selection,
    choice: Option<Value>,
    mode: SelectionMode,
    random_draw: impl FnOnce() -> f64,
) -> f64 {
    let Some(Value::Number { negative, magnitude }) = choice else {
        return 0.0;
    };
    if mode == SelectionMode::Random {
        return random_draw();
    }
    let Some(range) = DistanceRange::of(&selection.distances) else {
        // Nothing is reachable: no pick is better than another, none is good.
        return 0.0;
    };
    let reward = |d: &Option<f64>| candidate_reward(*d, range, mode);
    let picked = (!negative)
        .then(|| selection.candidates.iter().position(|&id| u64::from(id) == magnitude))
        .flatten();
    match picked {
        Some(j) => selection.distances.get(j).map_or(0.0, reward),
        None => {
            let n = selection.candidates.len().min(selection.distances.len());
            if n == 0 {
                return 0.0;
            }
            // A plain left-to-right sum, which the Python reference repeats exactly.
            let mut total = 0.0;
            for d in &selection.distances[..n] {
                total += reward(d);
            }
            total / n as f64
        }
    }
}

/// Smallest and largest finite distance.
#[derive(Debug, Clone, Copy)]
struct DistanceRange {
    min: f64,
    max: f64,
}

impl DistanceRange {
    fn of(distances: &[Option<f64>]) -> Option<Self> {
        distances
            .iter()
            .flatten()
            .filter(|d| d.is_finite())
            .fold(None, |range: Option<DistanceRange>, &d| {
                Some(match range {
                    None => DistanceRange { min: d, max: d },
                    Some(r) => DistanceRange {
                        min: r.min.min(d),
                        max: r.max.max(d),
                    },
                })
            })
    }
}

/// r_j for one candidate: unreachable (null) 0; soft (d_max - d_j) / (d_max - d_min),
/// 1 for everyone when all finite distances are equal; binary 1 at the minimum.
fn candidate_reward(distance: Option<f64>, range: DistanceRange, mode: SelectionMode) -> f64 {
    let Some(d) = distance.filter(|d| d.is_finite()) else {
        return 0.0;
    };
    match mode {
        SelectionMode::Binary => f64::from(u8::from(d == range.min)),
        SelectionMode::Soft | SelectionMode::Random => {
            if range.max == range.min {
                1.0
            } else {
                (range.max - d) / (range.max - range.min)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pick(n: u64) -> Option<Value> {
        Some(Value::Number {
            negative: false,
            magnitude: n,
        })
    }

    fn sel(d: &[Option<f64>]) -> Selection {
        Selection {
            candidates: (1..=d.len() as u32).collect(),
            distances: d.to_vec(),
        }
    }

    #[test]
    fn soft_is_linear_between_extremes() {
        let s = sel(&[Some(2.0), Some(4.0), Some(10.0), None]);
        let acc = |n| selection_accuracy(&s, pick(n), SelectionMode::Soft, || 0.5);
        assert_eq!(acc(1), 1.0);
        assert_eq!(acc(2), 0.75);
        assert_eq!(acc(3), 0.0);
        assert_eq!(acc(4), 0.0);
        assert_eq!(acc(0), 1.75 / 4.0);
        assert_eq!(acc(9), 1.75 / 4.0);
    }

    #[test]
    fn binary_rewards_every_minimum() {
        let s = sel(&[Some(2.0), Some(2.0), Some(5.0)]);
        let acc = |n| selection_accuracy(&s, pick(n), SelectionMode::Binary, || 0.5);
        assert_eq!((acc(1), acc(2), acc(3)), (1.0, 1.0, 0.0));
        assert_eq!(acc(0), 2.0 / 3.0);
    }

    #[test]
    fn unreadable_scores_zero_in_every_mode() {
        let s = sel(&[Some(1.0)]);
        for mode in [SelectionMode::Soft, SelectionMode::Binary, SelectionMode::Random] {
            assert_eq!(selection_accuracy(&s, None, mode, || 0.5), 0.0);
        }
    }
}
