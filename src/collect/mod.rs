//! Collection (docs/rewards.md, docs/dataset.md, docs/scale.md): the PIGEON agent driven through a
//! recipe's scenes by the distance-aware epsilon-greedy policy, every
//! decision it asks labelled from ground truth and written as a row of the
//! corpus.
//!
//! - [`Plan`] (`plan`): the recipe's scenes, their splits, and the ordered
//!   scene jobs of one piece of the run (`--shard-index/--shard-count`).
//! - [`LoadedJob`] (`episode`): one scene's episodes run with the collection
//!   policy; each decision becomes an encoded sample or a [`DropReason`].
//! - [`label`] (`label`): a decision's verifiable target and `meta`, from
//!   the same rules the oracle answers with.
//! - [`run_job`] (`job`): one job's rows, kept or dropped by the job's own
//!   quota and task caps (its shares of the recipe's targets and caps).
//! - [`collect`] (`run`): the driver; jobs on worker threads, their rows in
//!   stream order, shards, the [`Checkpoint`] (`checkpoint`) that `--resume`
//!   goes on from, and the manifest.
//!
//! This module may read ground truth (it labels); the agent it drives may
//! not. The rules are written down in `docs/dataset.md`.

pub mod checkpoint;
pub mod episode;
pub mod job;
pub mod label;
pub mod plan;
pub mod run;

pub use checkpoint::{CHECKPOINT_FILE, Checkpoint, Cursor};
pub use episode::{LoadedJob, Outcome, RunSettings};
pub use job::{JobRows, Placed, run_job};
pub use label::{DropReason, Label, LabelRules, label};
pub use plan::{Plan, SceneEntry, SceneJob, SceneOrigin};
pub use run::{Progress, RunOptions, collect};
