//! The dataset output of collection (docs/rewards.md, docs/dataset.md): decision samples in,
//! a corpus on disk out, and the checks that a trainer can load it.
//!
//! A corpus is `DIR/manifest.json` plus `DIR/train/*.parquet` and
//! `DIR/val/*.parquet`, in the EasyR1 (default), verl or TRL layout.
//!
//! - [`Sample`] (`sample`): one decision with its views, prompt and target;
//!   [`Sample::encode`] checks it and compresses its images.
//! - [`CorpusWriter`] (`shards`): encoded samples in, whole Parquet shards
//!   out, renamed into place only when complete.
//! - [`Layout`] (`layout`): the Arrow schema and rows of each layout.
//! - [`Manifest`] (`manifest`), with [`CorpusStats`] (`stats`): what the
//!   corpus holds and how it was made; [`Manifest::merge`] joins pieces.
//! - [`Recipe`] (`recipe`): the TOML that says how to make a corpus.
//! - [`validate_corpus`] (`validate`), over [`ShardReader`] (`read`): the
//!   checks of `pigeon validate`.
//! - `example`: a tiny synthetic corpus for checking trainer loaders.
//!
//! The rules are written down in `docs/dataset.md`.

mod error;
pub mod example;
pub mod images;
pub mod layout;
pub mod manifest;
pub mod read;
pub mod recipe;
pub mod sample;
pub mod shards;
pub mod stats;
pub mod validate;

pub use error::DatasetError;
pub use images::{EncodedImage, ImageEncoding, ImageOptions, RecentImages};
pub use layout::Layout;
pub use manifest::{MANIFEST_FILE, Manifest};
pub use read::{ShardReader, ShardRow, shard_stats};
pub use recipe::{Recipe, RecipeError, SceneSource, assign_splits};
pub use sample::{EncodedSample, IMAGE_TAG, Sample, Split, sample_id};
pub use shards::{CorpusOutput, CorpusWriter, ShardInfo, WriterOptions};
pub use stats::{CorpusStats, RewardSpread};
pub use validate::{Problem, ValidationReport, validate_corpus};
