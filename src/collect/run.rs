//! The collection driver: runs a plan's scene jobs on worker threads, takes
//! their rows back in the plan's order, and feeds the shard writer.
//!
//! The stream of decisions (job by job, episode by episode, decision by
//! decision) is fixed by the recipe, and every choice about a decision
//! (keep it, drop it, stop the job at its quota) is made by its job alone
//! (`job`); so the corpus is the same bytes at any thread count, a run
//! resumed from its checkpoint ends as an uninterrupted one would, and the
//! pieces of a partitioned run hold exactly the rows of a single run.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Condvar, Mutex, mpsc};

use super::checkpoint::{Checkpoint, Cursor};
use super::episode::RunSettings;
use super::job::{JobRows, run_job};
use super::label::DropReason;
use super::plan::Plan;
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

/// Where a run stands, for progress bars: sent after each scene job.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub split: Split,
    /// Rows of this split so far (written or queued).
    pub rows: u64,
    /// The most rows this piece writes of the split, if the recipe sets a target.
    pub target: Option<u64>,
    /// Scene jobs of this split finished in this piece, of `jobs`.
    pub jobs_done: usize,
    pub jobs: usize,
    /// Episodes run in this piece so far.
    pub episodes_done: u64,
}

/// Scene jobs started ahead of the one the driver waits for, per worker: a
/// job's episodes run one after another, so a long job would otherwise
/// leave the other workers idle. Only a worker's current job holds a scene
/// and its ground truth; a finished job waits with its encoded rows (about
/// 1 MB for 32 rows), so the window is cheap.
const JOBS_PER_THREAD: usize = 8;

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

    let lock = DirLock::take(out)?;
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
    let threads = match options.threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    };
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
    driver.run(threads)?;
    let manifest = driver.finish();
    drop(lock);
    manifest
}

/// File at the corpus root that the writing process holds locked.
const LOCK_FILE: &str = ".collect-lock";

/// One writer per output directory: a second `pigeon collect` on the same
/// `--out` (a retried cluster task whose first attempt still runs, say)
/// stops at once instead of writing the same shards twice. The lock is the
/// operating system's, so it goes with the process however that ends.
struct DirLock {
    path: std::path::PathBuf,
    _file: std::fs::File,
}

impl DirLock {
    fn take(dir: &Path) -> Result<DirLock> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = dir.join(LOCK_FILE);
        let file = std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
        match file.try_lock() {
            Ok(()) => Ok(DirLock { path, _file: file }),
            Err(std::fs::TryLockError::WouldBlock) => bail!(
                "{}: another `pigeon collect` is writing this directory (it holds {LOCK_FILE}); \
                 wait for it to end or choose another --out",
                dir.display()
            ),
            Err(std::fs::TryLockError::Error(e)) => Err(e).with_context(|| format!("locking {}", path.display())),
        }
    }
}

impl Drop for DirLock {
    /// The file goes too, so a finished corpus holds only what trainers read.
    fn drop(&mut self) {
        std::fs::remove_file(&self.path).ok();
    }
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

/// Which job a worker starts next: jobs start in order, at most `window`
/// ahead of the first one the driver has not taken yet.
struct Gate {
    next: usize,
    taken: usize,
    end: usize,
    cancelled: bool,
}

impl Driver<'_> {
    fn run(&mut self, threads: usize) -> Result<()> {
        for split in Split::ALL {
            let jobs = &self.plan.jobs;
            // a piece may hold no job of a split (with more pieces than
            // train jobs, the last pieces hold only val jobs): skip it
            // without moving the cursor past the next split's jobs
            let Some(lo) = jobs.iter().position(|j| j.split == split) else {
                continue;
            };
            let hi = lo + jobs[lo..].iter().take_while(|j| j.split == split).count();
            if self.state.cursor.job >= hi {
                continue;
            }
            self.run_jobs(lo.max(self.state.cursor.job)..hi, threads)?;
            self.close_split(split, hi)?;
        }
        Ok(())
    }

    /// Run jobs `range` on `threads` workers while this thread takes their
    /// rows in job order (it owns the writer). A failed job stops the rest.
    fn run_jobs(&mut self, range: std::ops::Range<usize>, threads: usize) -> Result<()> {
        let window = (threads * JOBS_PER_THREAD).max(2);
        let gate = Mutex::new(Gate {
            next: range.start,
            taken: range.start,
            end: range.end,
            cancelled: false,
        });
        let wake = Condvar::new();
        let cancel = AtomicBool::new(false);
        let (plan, recipe, settings) = (self.plan, self.recipe, self.settings);
        std::thread::scope(|scope| {
            let (tx, rx) = mpsc::channel::<(usize, Result<JobRows>)>();
            for _ in 0..threads.min(range.len()) {
                let tx = tx.clone();
                let (gate, wake, cancel) = (&gate, &wake, &cancel);
                scope.spawn(move || {
                    while let Some(at) = next_job(gate, wake, window) {
                        // A panic becomes the job's error: the driver waits
                        // for every job in order, so a lost result would hang it.
                        let rows = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            run_job(&plan.jobs[at], at, recipe, settings, cancel)
                        }))
                        .unwrap_or_else(|panic| Err(job_panicked(&plan.jobs[at].scene.key, panic.as_ref())));
                        if tx.send((at, rows)).is_err() {
                            return;
                        }
                    }
                });
            }
            drop(tx);
            let result = self.take_in_order(range.clone(), &rx, &gate, &wake);
            if result.is_err() {
                cancel.store(true, Ordering::Relaxed);
                gate.lock().unwrap_or_else(|e| e.into_inner()).cancelled = true;
                wake.notify_all();
            }
            result
        })
    }

    fn take_in_order(
        &mut self,
        range: std::ops::Range<usize>,
        rx: &mpsc::Receiver<(usize, Result<JobRows>)>,
        gate: &Mutex<Gate>,
        wake: &Condvar,
    ) -> Result<()> {
        let mut waiting: BTreeMap<usize, Result<JobRows>> = BTreeMap::new();
        let mut next = range.start;
        while next < range.end {
            if let Some(rows) = waiting.remove(&next) {
                self.consume(next, rows?)?;
                next += 1;
                gate.lock().unwrap_or_else(|e| e.into_inner()).taken = next;
                wake.notify_all();
                continue;
            }
            let (at, rows) = rx.recv().context("a collection worker stopped")?;
            waiting.insert(at, rows);
        }
        Ok(())
    }

    /// Take one job's decisions, in order, from the cursor on.
    fn consume(&mut self, job: usize, rows: JobRows) -> Result<()> {
        let split = self.plan.jobs[job].split;
        let cursor = self.state.cursor;
        for placed in rows.placed {
            if placed.at < cursor {
                continue;
            }
            let shards_before = self.writer.shards().len();
            match placed.row {
                Ok(sample) => {
                    *self.state.tasks.entry((split, placed.task.as_str())).or_insert(0) += 1;
                    self.state.rows[split as usize] += 1;
                    self.writer.push_encoded(sample).context("writing shards")?;
                }
                Err(reason) => self.drop(reason, placed.task),
            }
            if self.writer.shards().len() != shards_before {
                self.state.cursor = Cursor {
                    decision: placed.at.decision + 1,
                    ..placed.at
                };
                self.checkpoint()?;
            }
        }
        self.episodes_done += rows.episodes_run;
        (self.progress)(Progress {
            split,
            rows: self.state.rows[split as usize],
            target: self.plan.target(split),
            jobs_done: job + 1 - self.first_job(split),
            jobs: self.plan.jobs.iter().filter(|j| j.split == split).count(),
            episodes_done: self.episodes_done,
        });
        Ok(())
    }

    fn first_job(&self, split: Split) -> usize {
        self.plan.jobs.iter().position(|j| j.split == split).unwrap_or(0)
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
            candidate_counts: stats.candidate_counts.clone(),
            max_images: stats.max_images.clone(),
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

/// The error of a scene job that panicked, with the panic's message.
fn job_panicked(scene: &str, panic: &(dyn std::any::Any + Send)) -> anyhow::Error {
    let message = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into());
    anyhow::anyhow!("the scene job of {scene} panicked: {message}")
}

/// The next job for a worker, once it is within the window; `None` when
/// none is left or the run is cancelled.
fn next_job(gate: &Mutex<Gate>, wake: &Condvar, window: usize) -> Option<usize> {
    let mut g = gate.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        if g.cancelled || g.next >= g.end {
            return None;
        }
        if g.next < g.taken + window {
            g.next += 1;
            return Some(g.next - 1);
        }
        g = wake.wait(g).unwrap_or_else(|e| e.into_inner());
    }
}
