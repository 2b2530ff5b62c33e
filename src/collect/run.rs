//! The collection driver: runs a plan's jobs in parallel, puts their
//! decisions back in the plan's order, applies the recipe's caps and
//! targets in that order, and feeds the shard writer.
//!
//! The stream of decisions (job by job, episode by episode, decision by
//! decision) is fixed by the recipe, and every choice about a decision
//! (keep it, drop it, stop the split) is made on the driver thread in
//! stream order; so the corpus is the same bytes at any thread count, and a
//! run resumed from its checkpoint ends as an uninterrupted one would.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use rayon::prelude::*;

use super::checkpoint::{Checkpoint, Cursor};
use super::episode::{LoadedJob, Outcome, RunSettings};
use super::label::DropReason;
use super::plan::{Plan, SceneJob};
use crate::agent::Task;
use crate::dataset::shards::partition_prefix;
use crate::dataset::{CorpusWriter, MANIFEST_FILE, Manifest, Recipe, Split};

/// How a collection run is carried out (none of it changes the output).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads (0: all cores).
    pub threads: usize,
    pub shard_index: u32,
    pub shard_count: u32,
    /// Go on from `DIR`'s checkpoint instead of refusing a non-empty `DIR`.
    pub resume: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            threads: 0,
            shard_index: 0,
            shard_count: 1,
            resume: false,
        }
    }
}

/// Where a run stands, for progress bars.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub split: Split,
    /// Rows of this split so far (written or queued).
    pub rows: u64,
    /// The split's target, if the recipe sets one.
    pub target: Option<u64>,
    /// Episodes finished in this piece, of at most `episodes`.
    pub episodes_done: u64,
    pub episodes: u64,
}

/// Scene jobs run side by side; more keep both cores busy through long
/// episodes, fewer bound the memory (each holds a scene's ground truth).
const JOBS_PER_THREAD: usize = 2;

/// Collect the corpus `recipe` describes into `out`; returns its manifest.
pub fn collect(
    recipe: &Recipe,
    out: &Path,
    options: &RunOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Manifest> {
    let started = Instant::now();
    let (index, count) = (options.shard_index, options.shard_count);
    let plan = Plan::build(recipe, index, count)?;
    let settings = RunSettings::from_recipe(recipe);
    let mut writer_options = recipe.writer_options();
    writer_options.name_prefix = partition_prefix(index, count);

    let previous = if options.resume { Checkpoint::read(out)? } else { None };
    if options.resume && previous.is_none() && out.join(MANIFEST_FILE).exists() {
        bail!(
            "{}: the corpus is already complete (it has a manifest and no checkpoint)",
            out.display()
        );
    }
    let (writer, state) = match previous {
        Some(cp) => {
            cp.check(out, recipe, index, count)?;
            let writer = CorpusWriter::resume(out, writer_options, cp.output())?;
            (writer, State::from_checkpoint(&cp))
        }
        None => (CorpusWriter::create(out, writer_options)?, State::default()),
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(options.threads).build()?;
    let mut driver = Driver {
        recipe,
        out,
        plan: &plan,
        settings: &settings,
        writer,
        state,
        index,
        count,
        started,
        episodes_done: 0,
        progress,
    };
    driver.checkpoint()?;
    let window = (pool.current_num_threads() * JOBS_PER_THREAD).max(2);
    pool.install(|| driver.run(window))?;
    driver.finish()
}

/// What the driver has decided so far; restored from a checkpoint.
#[derive(Debug, Default)]
struct State {
    cursor: Cursor,
    rows: [u64; 2],
    tasks: BTreeMap<(Split, &'static str), u64>,
    dropped: BTreeMap<String, u64>,
    wall_time_s: f64,
}

impl State {
    fn from_checkpoint(cp: &Checkpoint) -> State {
        let mut state = State {
            cursor: cp.cursor,
            dropped: cp.dropped.clone(),
            wall_time_s: cp.wall_time_s,
            ..State::default()
        };
        for (&split, tasks) in &cp.counts {
            for (name, &n) in tasks {
                if let Some(task) = Task::from_name(name) {
                    state.tasks.insert((split, task.as_str()), n);
                    state.rows[split as usize] += n;
                }
            }
        }
        state
    }
}

struct Driver<'a> {
    recipe: &'a Recipe,
    out: &'a Path,
    plan: &'a Plan,
    settings: &'a RunSettings,
    writer: CorpusWriter,
    state: State,
    index: u32,
    count: u32,
    started: Instant,
    episodes_done: u64,
    progress: &'a (dyn Fn(Progress) + Sync),
}

/// Load and run jobs `range` in parallel (the driver owns the writer, which
/// stays on its thread); their episodes come back in stream order, those
/// before `cursor` left out.
fn run_window(
    plan: &Plan,
    range: std::ops::Range<usize>,
    cursor: Cursor,
    recipe: &Recipe,
    settings: &RunSettings,
) -> Result<Vec<EpisodeResult>> {
    let start = range.start;
    let jobs: &[SceneJob] = &plan.jobs[range];
    let per_job: Vec<Result<Vec<EpisodeResult>>> = jobs
        .par_iter()
        .enumerate()
        .map(|(w, job)| {
            let at = start + w;
            let loaded = LoadedJob::load(job, recipe, settings)?;
            let first = if at == cursor.job { cursor.episode } else { 0 };
            Ok((first..loaded.episodes.len())
                .into_par_iter()
                .map(|k| EpisodeResult {
                    job: at,
                    episode: k,
                    outcomes: loaded.run(k, settings),
                })
                .collect())
        })
        .collect();
    let mut out = Vec::new();
    for r in per_job {
        out.extend(r?);
    }
    Ok(out)
}

/// One episode's outcomes, with where it sits in the stream.
struct EpisodeResult {
    job: usize,
    episode: usize,
    outcomes: Result<Vec<Outcome>>,
}

impl Driver<'_> {
    fn run(&mut self, window: usize) -> Result<()> {
        for split in Split::ALL {
            let jobs = &self.plan.jobs;
            let lo = jobs.iter().position(|j| j.split == split).unwrap_or(jobs.len());
            let hi = lo + jobs[lo..].iter().take_while(|j| j.split == split).count();
            if self.state.cursor.job >= hi {
                continue;
            }
            let mut j = lo.max(self.state.cursor.job);
            while j < hi && !self.split_full(split) {
                let end = (j + window).min(hi);
                let results = run_window(self.plan, j..end, self.state.cursor, self.recipe, self.settings)?;
                for result in results {
                    self.consume(result)?;
                    if self.split_full(split) {
                        break;
                    }
                }
                j = end;
            }
            self.close_split(split, hi)?;
        }
        Ok(())
    }

    fn split_full(&self, split: Split) -> bool {
        self.plan
            .target(split)
            .is_some_and(|t| self.state.rows[split as usize] >= t)
    }

    /// Take one episode's decisions, in order, from the cursor on.
    fn consume(&mut self, result: EpisodeResult) -> Result<()> {
        let split = self.plan.jobs[result.job].split;
        let outcomes = result.outcomes?;
        let cursor = self.state.cursor;
        for (d, outcome) in outcomes.into_iter().enumerate() {
            let here = Cursor {
                job: result.job,
                episode: result.episode,
                decision: d,
            };
            if here < cursor {
                continue;
            }
            if self.split_full(split) {
                return Ok(());
            }
            let shards_before = self.writer.shards().len();
            self.take(split, outcome)?;
            if self.writer.shards().len() != shards_before {
                self.state.cursor = Cursor {
                    decision: d + 1,
                    ..here
                };
                self.checkpoint()?;
            }
        }
        self.episodes_done += 1;
        (self.progress)(Progress {
            split,
            rows: self.state.rows[split as usize],
            target: self.plan.target(split),
            episodes_done: self.episodes_done,
            episodes: self.plan.episodes(),
        });
        Ok(())
    }

    fn take(&mut self, split: Split, outcome: Outcome) -> Result<()> {
        let task = outcome.task;
        let sample = match outcome.sample {
            Ok(sample) => sample,
            Err(reason) => {
                self.drop(reason, task);
                return Ok(());
            }
        };
        let taken = self.state.tasks.entry((split, task.as_str())).or_insert(0);
        if self.recipe.task_cap(task).is_some_and(|cap| *taken >= cap) {
            self.drop(DropReason::TaskCap, task);
            return Ok(());
        }
        *taken += 1;
        self.state.rows[split as usize] += 1;
        self.writer.push_encoded(sample).context("writing shards")?;
        Ok(())
    }

    fn drop(&mut self, reason: DropReason, task: Task) {
        *self.state.dropped.entry(reason.key(task)).or_insert(0) += 1;
    }

    /// Finish the split's last shard and checkpoint at job `next`.
    fn close_split(&mut self, split: Split, next: usize) -> Result<()> {
        self.writer.close_split(split).context("writing shards")?;
        self.state.cursor = Cursor {
            job: next,
            episode: 0,
            decision: 0,
        };
        self.checkpoint()
    }

    fn checkpoint(&self) -> Result<()> {
        let stats = self.writer.stats();
        Checkpoint {
            recipe: self.recipe.clone(),
            partition_index: self.index,
            partition_count: self.count,
            shards: self.writer.shards().to_vec(),
            counts: stats.counts.clone(),
            reward_spread: stats.reward_spread.clone(),
            dropped: self.state.dropped.clone(),
            cursor: self.state.cursor,
            wall_time_s: self.wall_time(),
        }
        .write(self.out)
    }

    fn wall_time(&self) -> f64 {
        self.state.wall_time_s + self.started.elapsed().as_secs_f64()
    }

    fn finish(self) -> Result<Manifest> {
        let wall = self.wall_time();
        let output = self.writer.finish().context("writing shards")?;
        let manifest = Manifest::for_partition(
            self.recipe.clone(),
            output,
            self.state.dropped,
            wall,
            self.index,
            self.count,
        );
        manifest.write(self.out)?;
        let cp = Checkpoint::path(self.out);
        std::fs::remove_file(&cp).with_context(|| format!("removing {}", cp.display()))?;
        Ok(manifest)
    }
}
