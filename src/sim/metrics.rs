//! Episode metrics with Habitat's definitions (docs/simulator.md): success, SPL,
//! SoftSPL and distance to goal. One metric, one function, one definition;
//! evaluation reports and `sim walk` both call these.
//!
//! Distances come in as numbers (the caller asks ground truth), so every
//! function here is pure and testable on hand-built trajectories. A distance
//! of `None` means the goal is unreachable from that point.

use serde::{Deserialize, Serialize};

/// Thresholds of the metrics, loadable from TOML.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsConfig {
    /// STOP counts as success when the geodesic distance to the goal region
    /// is at most this (Habitat's ObjectNav `success_distance`, 0.1 m).
    pub success_distance: f32,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig { success_distance: 0.1 }
    }
}

/// What one episode scored; the per-episode row of evaluation reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpisodeMetrics {
    /// STOP was called within `success_distance` of the goal region.
    pub success: bool,
    /// Success weighted by (normalised inverse) path length.
    pub spl: f32,
    /// SPL with success replaced by progress towards the goal.
    pub soft_spl: f32,
    /// Geodesic distance from the final position to the goal region, metres;
    /// `null` when unreachable.
    pub distance_to_goal: Option<f32>,
    /// Geodesic distance from the start to the goal region (`d0`), metres;
    /// `null` when unreachable.
    pub start_goal_distance: Option<f32>,
    /// Length of the path walked (`L`), metres, summed over steps in 3D.
    pub path_length: f32,
    /// Actions taken, STOP included.
    pub steps: u32,
    /// Moves that were blocked.
    pub collisions: u32,
    /// The agent called STOP (rather than running out of steps).
    pub stopped: bool,
}

/// Everything the metrics need about a finished (or cut-off) trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectorySummary {
    pub stopped: bool,
    pub path_length: f32,
    pub steps: u32,
    pub collisions: u32,
    /// `d0`: geodesic start-goal distance (the episode's recorded value).
    pub start_goal_distance: Option<f32>,
    /// `d_T`: geodesic distance from the final position to the goal region.
    pub final_distance: Option<f32>,
}

impl EpisodeMetrics {
    /// Score a trajectory with the four metrics.
    pub fn compute(t: &TrajectorySummary, config: &MetricsConfig) -> EpisodeMetrics {
        let success = success(t.stopped, t.final_distance, config.success_distance);
        EpisodeMetrics {
            success,
            spl: spl(success, t.start_goal_distance, t.path_length),
            soft_spl: soft_spl(t.start_goal_distance, t.final_distance, t.path_length),
            distance_to_goal: t.final_distance,
            start_goal_distance: t.start_goal_distance,
            path_length: t.path_length,
            steps: t.steps,
            collisions: t.collisions,
            stopped: t.stopped,
        }
    }
}

/// Success: STOP was called and the geodesic distance to the goal region is
/// at most `success_distance` (Habitat uses `<`; the boundary has measure
/// zero, and inside the region the distance is exactly 0). An unreachable
/// goal is never a success.
pub fn success(stopped: bool, final_distance: Option<f32>, success_distance: f32) -> bool {
    stopped && final_distance.is_some_and(|d| d <= success_distance)
}

/// SPL = S * d0 / max(d0, L). With an unreachable start (`d0 = None`) it is 0.
/// When `d0 = L = 0` (start inside the goal region, no movement) the ratio
/// is taken as 1, so SPL = S.
pub fn spl(success: bool, start_goal_distance: Option<f32>, path_length: f32) -> f32 {
    if !success {
        return 0.0;
    }
    start_goal_distance.map_or(0.0, |d0| efficiency(d0, path_length))
}

/// SoftSPL = max(0, 1 - d_T / d0) * d0 / max(d0, L); no STOP needed.
/// Unreachable start or end gives 0. With `d0 = 0` the progress term is 1
/// if the agent is still in the goal region (`d_T = 0`) and 0 otherwise.
pub fn soft_spl(start_goal_distance: Option<f32>, final_distance: Option<f32>, path_length: f32) -> f32 {
    let (Some(d0), Some(dt)) = (start_goal_distance, final_distance) else {
        return 0.0;
    };
    let progress = if d0 > 0.0 {
        (1.0 - dt / d0).max(0.0)
    } else if dt <= 0.0 {
        1.0
    } else {
        0.0
    };
    progress * efficiency(d0, path_length)
}

/// `d0 / max(d0, L)`, with 0/0 taken as 1.
fn efficiency(d0: f32, path_length: f32) -> f32 {
    let denom = d0.max(path_length);
    if denom > 0.0 { d0 / denom } else { 1.0 }
}

/// Length of a polyline of 3D positions: the sum of Euclidean displacements
/// between consecutive positions (Habitat's `L`).
pub fn path_length(positions: &[[f32; 3]]) -> f32 {
    positions
        .windows(2)
        .map(|w| {
            let d = [w[1][0] - w[0][0], w[1][1] - w[0][1], w[1][2] - w[0][2]];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
        })
        .sum()
}

/// Averages over many episodes, the "overall" row of a report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSummary {
    pub episodes: usize,
    /// Success rate (mean of success).
    pub success_rate: f32,
    pub spl: f32,
    pub soft_spl: f32,
    /// Mean distance to goal over episodes whose final position could reach
    /// the goal; `null` when there are none.
    pub distance_to_goal: Option<f32>,
    /// Episodes whose final position could not reach the goal (left out of
    /// the DTG mean rather than counted as a sentinel).
    pub unreachable_final: usize,
}

impl MetricsSummary {
    /// Mean of each metric over `episodes` (an empty slice gives zeros and
    /// `null` DTG).
    pub fn of(episodes: &[EpisodeMetrics]) -> MetricsSummary {
        let n = episodes.len();
        let mean = |f: &dyn Fn(&EpisodeMetrics) -> f32| {
            if n == 0 {
                0.0
            } else {
                episodes.iter().map(f).sum::<f32>() / n as f32
            }
        };
        let reachable: Vec<f32> = episodes.iter().filter_map(|e| e.distance_to_goal).collect();
        MetricsSummary {
            episodes: n,
            success_rate: mean(&|e| if e.success { 1.0 } else { 0.0 }),
            spl: mean(&|e| e.spl),
            soft_spl: mean(&|e| e.soft_spl),
            distance_to_goal: (!reachable.is_empty()).then(|| reachable.iter().sum::<f32>() / reachable.len() as f32),
            unreachable_final: n - reachable.len(),
        }
    }
}
