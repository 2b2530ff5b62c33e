//! One scene job's share of the corpus: its episodes in order, each
//! decision kept or dropped by the job's own quota and task caps, until the
//! job has its quota of rows.
//!
//! Nothing here looks at another job, so a job gives the same rows on any
//! thread, in any piece of a partitioned run, and on a retry.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Result;

use super::checkpoint::Cursor;
use super::episode::{LoadedJob, RunSettings};
use super::label::DropReason;
use super::plan::SceneJob;
use crate::agent::Task;
use crate::dataset::{EncodedSample, Recipe};

/// One decision of a job's stream and what becomes of it.
#[derive(Debug)]
pub struct Placed {
    /// Where the decision sits in the run's stream.
    pub at: Cursor,
    pub task: Task,
    /// The row to write, or why the decision is left out.
    pub row: Result<EncodedSample, DropReason>,
}

/// What a job gives: its decisions in order, and how many episodes it ran.
#[derive(Debug, Default)]
pub struct JobRows {
    pub placed: Vec<Placed>,
    pub episodes_run: u64,
}

/// Run job `at` (its position in the plan) until its quota is met or its
/// episodes are spent. `cancel` stops it between episodes (the result is
/// then incomplete and must not be written).
pub fn run_job(
    job: &SceneJob,
    at: usize,
    recipe: &Recipe,
    settings: &RunSettings,
    cancel: &AtomicBool,
) -> Result<JobRows> {
    let loaded = LoadedJob::load(job, recipe, settings)?;
    let mut out = JobRows::default();
    let mut kept = 0u64;
    let mut per_task: HashMap<Task, u64> = HashMap::new();
    let full = |kept: u64| job.quota.is_some_and(|q| kept >= q);
    for episode in 0..loaded.episodes.len() {
        if full(kept) || cancel.load(Ordering::Relaxed) {
            break;
        }
        let outcomes = loaded.run(episode, settings)?;
        out.episodes_run += 1;
        for (decision, outcome) in outcomes.into_iter().enumerate() {
            if full(kept) {
                break;
            }
            let task = outcome.task;
            let row = match outcome.sample {
                Ok(sample) => {
                    let taken = per_task.entry(task).or_insert(0);
                    if job.task_cap(task).is_some_and(|cap| *taken >= cap) {
                        Err(DropReason::TaskCap)
                    } else {
                        *taken += 1;
                        kept += 1;
                        Ok(sample)
                    }
                }
                Err(reason) => Err(reason),
            };
            out.placed.push(Placed {
                at: Cursor {
                    job: at,
                    episode,
                    decision,
                },
                task,
                row,
            });
        }
    }
    Ok(out)
}
