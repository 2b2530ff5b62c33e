//! What a corpus holds, for its manifest: rows per split and task, the
//! reward spread of the selection samples, how many candidates the
//! selection rows offer, and the most images a row of each task carries.
//!
//! The image maximum is what a trainer's `limit_images` (vLLM's
//! `limit_mm_per_prompt`) must be at least: vLLM refuses a prompt with more
//! images than that, so a limit set lower fails those rows mid-training.
//!
//! The spread matters for GRPO: a group's advantage is its rewards minus
//! their mean, so a selection sample whose candidates all earn the same
//! reward gives every rollout advantage 0 and teaches nothing. For each
//! `frontier_select` / `stair_select` sample we take the soft reward r_j of
//! every candidate (docs/rewards.md: (d_max - d_j) / (d_max - d_min) over the finite
//! distances, 0 for unreachable, 1 for every reachable candidate when all
//! finite distances are equal), and histogram the population variance of
//! those r_j in fixed bins from 0 to 0.25 (the largest variance of values in
//! [0, 1]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::sample::Split;
use crate::reward::answer::{Answer, Target, Task};

/// Number of variance bins.
pub const SPREAD_BINS: usize = 10;

/// Upper end of the variance histogram.
pub const SPREAD_MAX: f64 = 0.25;

/// The variance histogram of one split's selection samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardSpread {
    /// `SPREAD_BINS + 1` edges, 0 to 0.25; bin k holds variances in
    /// `[edge k, edge k+1)`, the last bin also its upper edge.
    pub bin_edges: Vec<f64>,
    /// Samples per bin.
    pub counts: Vec<u64>,
    /// Selection samples seen (the sum of `counts`).
    pub selection_samples: u64,
    /// Samples whose candidates all score alike (one candidate included).
    pub all_alike: u64,
    /// Share of selection samples whose candidates do not all score alike
    /// (0 when there are none).
    pub informative_share: f64,
}

impl Default for RewardSpread {
    fn default() -> Self {
        RewardSpread {
            bin_edges: (0..=SPREAD_BINS)
                .map(|k| SPREAD_MAX * k as f64 / SPREAD_BINS as f64)
                .collect(),
            counts: vec![0; SPREAD_BINS],
            selection_samples: 0,
            all_alike: 0,
            informative_share: 0.0,
        }
    }
}

impl RewardSpread {
    /// Count one selection sample with these candidate distances.
    pub fn record(&mut self, distances: &[Option<f64>]) {
        let r = soft_rewards(distances);
        let bin = ((variance(&r) / SPREAD_MAX * SPREAD_BINS as f64) as usize).min(SPREAD_BINS - 1);
        self.counts[bin] += 1;
        self.selection_samples += 1;
        if all_alike(&r) {
            self.all_alike += 1;
        }
        self.update_share();
    }

    /// Add another histogram's counts to this one.
    pub fn merge(&mut self, other: &RewardSpread) {
        for (a, b) in self.counts.iter_mut().zip(&other.counts) {
            *a += b;
        }
        self.selection_samples += other.selection_samples;
        self.all_alike += other.all_alike;
        self.update_share();
    }

    fn update_share(&mut self) {
        self.informative_share = if self.selection_samples == 0 {
            0.0
        } else {
            (self.selection_samples - self.all_alike) as f64 / self.selection_samples as f64
        };
    }
}

/// The soft reward of each candidate (docs/rewards.md), in candidate order.
pub fn soft_rewards(distances: &[Option<f64>]) -> Vec<f64> {
    let finite = || distances.iter().flatten().copied().filter(|d| d.is_finite());
    let (Some(min), Some(max)) = (finite().reduce(f64::min), finite().reduce(f64::max)) else {
        return vec![0.0; distances.len()];
    };
    distances
        .iter()
        .map(|d| match d.filter(|d| d.is_finite()) {
            None => 0.0,
            Some(_) if max == min => 1.0,
            Some(d) => (max - d) / (max - min),
        })
        .collect()
}

/// Population variance (0 for fewer than two values).
pub fn variance(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n
}

/// Every task's name, each with 0.
fn all_tasks() -> BTreeMap<String, u64> {
    Task::ALL.iter().map(|t| (t.as_str().to_string(), 0)).collect()
}

fn all_alike(values: &[f64]) -> bool {
    values.windows(2).all(|w| w[0] == w[1])
}

/// Task name -> number of candidates a selection row offers -> rows.
pub type CandidateCounts = BTreeMap<String, BTreeMap<usize, u64>>;

/// The selection tasks, whose rows offer numbered candidates.
pub const SELECTION_TASKS: [Task; 2] = [Task::FrontierSelect, Task::StairSelect];

/// Rows per split and task, the reward spread per split, and (over both
/// splits) the candidate counts of the selection rows and the most images a
/// row of each task carries.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorpusStats {
    /// Split -> task name -> rows; every task is listed for a split that has rows.
    pub counts: BTreeMap<Split, BTreeMap<String, u64>>,
    /// Split -> variance histogram of its selection samples.
    pub reward_spread: BTreeMap<Split, RewardSpread>,
    /// Selection task -> candidates a row offers -> rows, both splits
    /// together; both selection tasks are listed once any row is counted.
    #[serde(default)]
    pub candidate_counts: CandidateCounts,
    /// Task -> the most images one row of it carries, both splits together
    /// (0 for a task without rows); every task is listed once any row is
    /// counted.
    #[serde(default)]
    pub max_images: BTreeMap<String, u64>,
}

impl CorpusStats {
    /// Count one written row, which carries `images` images.
    pub fn record(&mut self, split: Split, answer: &Answer, images: usize) {
        let task = answer.task().as_str();
        let counts = self.counts.entry(split).or_insert_with(all_tasks);
        *counts.entry(task.to_string()).or_insert(0) += 1;
        if self.max_images.is_empty() {
            self.max_images = all_tasks();
        }
        let most = self.max_images.entry(task.to_string()).or_insert(0);
        *most = (*most).max(images as u64);
        if self.candidate_counts.is_empty() {
            self.candidate_counts = SELECTION_TASKS
                .iter()
                .map(|t| (t.as_str().to_string(), BTreeMap::new()))
                .collect();
        }
        let spread = self.reward_spread.entry(split).or_default();
        if let Target::FrontierSelect(s) | Target::StairSelect(s) = &answer.target {
            spread.record(&s.distances);
            let histogram = self.candidate_counts.entry(task.to_string()).or_default();
            *histogram.entry(s.candidates.len()).or_insert(0) += 1;
        }
    }

    /// The most images any row carries (0 without rows).
    pub fn corpus_max_images(&self) -> u64 {
        self.max_images.values().copied().max().unwrap_or(0)
    }

    /// Add another corpus piece's statistics.
    pub fn merge(&mut self, other: &CorpusStats) {
        for (split, counts) in &other.counts {
            let mine = self.counts.entry(*split).or_default();
            for (task, n) in counts {
                *mine.entry(task.clone()).or_insert(0) += n;
            }
        }
        for (split, spread) in &other.reward_spread {
            self.reward_spread.entry(*split).or_default().merge(spread);
        }
        for (task, histogram) in &other.candidate_counts {
            let mine = self.candidate_counts.entry(task.clone()).or_default();
            for (candidates, n) in histogram {
                *mine.entry(*candidates).or_insert(0) += n;
            }
        }
        for (task, n) in &other.max_images {
            let mine = self.max_images.entry(task.clone()).or_insert(0);
            *mine = (*mine).max(*n);
        }
    }

    /// Rows of a split.
    pub fn rows(&self, split: Split) -> u64 {
        self.counts.get(&split).map_or(0, |c| c.values().sum())
    }

    /// Rows of one task in both splits.
    pub fn task_rows_all(&self, task: Task) -> u64 {
        Split::ALL.iter().map(|&split| self.task_rows(split, task)).sum()
    }

    /// Rows of one task in a split.
    pub fn task_rows(&self, split: Split, task: Task) -> u64 {
        self.counts
            .get(&split)
            .and_then(|c| c.get(task.as_str()))
            .copied()
            .unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reward::answer::Selection;

    #[test]
    fn dataset_stats_soft_rewards_follow_spec_8() {
        assert_eq!(soft_rewards(&[Some(1.0), Some(3.0), None]), vec![1.0, 0.0, 0.0]);
        assert_eq!(soft_rewards(&[Some(2.0), Some(4.0), Some(3.0)]), vec![1.0, 0.0, 0.5]);
        assert_eq!(soft_rewards(&[Some(2.0), Some(2.0)]), vec![1.0, 1.0]);
        assert_eq!(soft_rewards(&[Some(2.0), None]), vec![1.0, 0.0]);
        assert_eq!(soft_rewards(&[None, None]), vec![0.0, 0.0]);
    }

    #[test]
    fn dataset_stats_spread_bins_and_share() {
        let mut s = RewardSpread::default();
        s.record(&[Some(1.0), Some(1.0)]); // alike, variance 0
        s.record(&[Some(1.0), None]); // r = [1, 0], variance 0.25: last bin
        s.record(&[Some(1.0), Some(2.0), Some(3.0), Some(4.0)]); // r = 1, 2/3, 1/3, 0: variance 5/36
        s.record(&[Some(5.0)]); // one candidate: alike
        assert_eq!(s.counts, vec![2, 0, 0, 0, 0, 1, 0, 0, 0, 1]);
        assert_eq!((s.selection_samples, s.all_alike), (4, 2));
        assert_eq!(s.informative_share, 0.5);
        assert_eq!(s.bin_edges.len(), SPREAD_BINS + 1);
        assert_eq!(*s.bin_edges.last().unwrap(), 0.25);
    }

    #[test]
    fn dataset_stats_record_and_merge_counts() {
        let sel = Answer::new(Target::StairSelect(Selection {
            candidates: vec![1, 2],
            distances: vec![Some(1.0), Some(2.0)],
        }));
        let ban = Answer::new(Target::StagnationBan { should_ban: true });
        let three = Answer::new(Target::FrontierSelect(Selection {
            candidates: vec![1, 2, 3],
            distances: vec![Some(1.0), Some(2.0), None],
        }));
        let mut a = CorpusStats::default();
        a.record(Split::Train, &sel, 2);
        a.record(Split::Train, &ban, 4);
        let mut b = CorpusStats::default();
        let stair = Answer::new(Target::StairType {
            stair: crate::reward::StairWay::Down,
        });
        b.record(Split::Val, &stair, 1);
        b.record(Split::Val, &ban, 1);
        b.record(Split::Train, &sel, 3);
        b.record(Split::Val, &three, 1);
        a.merge(&b);
        assert_eq!(a.rows(Split::Train), 3);
        assert_eq!(a.rows(Split::Val), 3);
        assert_eq!(a.task_rows(Split::Val, Task::StairType), 1);
        assert_eq!(a.task_rows(Split::Train, Task::StairType), 0);
        assert!(!a.candidate_counts.contains_key("stair_type"), "not a selection");
        assert_eq!(a.task_rows(Split::Train, Task::StairSelect), 2);
        assert_eq!(a.counts[&Split::Val].len(), Task::ALL.len());
        assert_eq!(a.reward_spread[&Split::Train].selection_samples, 2);
        assert_eq!(a.reward_spread[&Split::Val].selection_samples, 1);
        assert_eq!(a.candidate_counts["stair_select"], BTreeMap::from([(2, 2)]));
        assert_eq!(a.candidate_counts["frontier_select"], BTreeMap::from([(3, 1)]));
        assert_eq!(a.max_images["stair_select"], 3);
        assert_eq!(a.max_images["stagnation_ban"], 4);
        assert_eq!(a.max_images["frontier_select"], 1);
        assert_eq!(a.max_images["object_confirm"], 0);
        assert_eq!(a.max_images["stair_type"], 1);
        assert_eq!(a.corpus_max_images(), 4);
        assert_eq!(a.task_rows_all(Task::StagnationBan), 2);
    }
}
