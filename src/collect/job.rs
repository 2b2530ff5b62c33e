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

/// What a job keeps: rows up to its quota, and of each task up to its cap.
/// The episode runner holds a copy too, to stop an episode the moment the
/// job is full (what would come after is thrown away).
#[derive(Debug, Clone)]
pub struct Keeper {
    quota: Option<u64>,
    caps: HashMap<Task, u64>,
    kept: u64,
    per_task: HashMap<Task, u64>,
}

impl Keeper {
    pub fn new(job: &SceneJob) -> Keeper {
        Keeper {
            quota: job.quota,
            caps: Task::ALL
                .into_iter()
                .filter_map(|t| job.task_cap(t).map(|c| (t, c)))
                .collect(),
            kept: 0,
            per_task: HashMap::new(),
        }
    }

    /// Has the job all the rows it writes?
    pub fn full(&self) -> bool {
        self.quota.is_some_and(|q| self.kept >= q)
    }

    /// Keep a row of `task`, or say why not.
    pub fn take(&mut self, task: Task) -> Result<(), DropReason> {
        let taken = self.per_task.entry(task).or_insert(0);
        if self.caps.get(&task).is_some_and(|&cap| *taken >= cap) {
            return Err(DropReason::TaskCap);
        }
        *taken += 1;
        self.kept += 1;
        Ok(())
    }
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
    let mut keeper = Keeper::new(job);
    for episode in 0..loaded.episodes.len() {
        if keeper.full() || cancel.load(Ordering::Relaxed) {
            break;
        }
        let outcomes = loaded.run(episode, settings, &keeper)?;
        out.episodes_run += 1;
        for (decision, outcome) in outcomes.into_iter().enumerate() {
            if keeper.full() {
                break;
            }
            let task = outcome.task;
            let row = outcome.sample.and_then(|sample| keeper.take(task).map(|()| sample));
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
