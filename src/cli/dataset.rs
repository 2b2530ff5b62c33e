//! `pigeon dataset ...`: developer tools for corpora (hidden from the main help).

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Subcommand};

use crate::dataset::Layout;
use crate::dataset::example::write_example;

/// Developer tools for corpora.
#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Write a tiny SYNTHETIC corpus (40 hand-made rows with drawn images and
    /// invented targets, not agent data) for checking trainer loaders and
    /// `pigeon validate`.
    ///
    /// The rows follow every rule of a real corpus (layout, Hugging Face
    /// image features, answers that validate, split by scene, manifest), so
    /// `datasets.load_dataset("parquet", data_dir=DIR/train)` and the
    /// trainers' loaders can be tried on them. The recipe in its manifest is
    /// named `synthetic-example` and says so.
    Example(ExampleArgs),
}

/// Arguments of `pigeon dataset example`.
#[derive(Debug, Args)]
pub struct ExampleArgs {
    /// Output directory (must not hold a corpus yet).
    #[arg(long)]
    pub out: PathBuf,
    /// Shard layout: easyr1, verl or trl.
    #[arg(long, default_value = "easyr1", value_parser = parse_layout)]
    pub layout: Layout,
}

fn parse_layout(s: &str) -> Result<Layout, String> {
    Layout::from_name(s).ok_or_else(|| format!("unknown layout `{s}` (expected easyr1, verl or trl)"))
}

/// Run a dataset command.
pub fn run(command: DatasetCommand) -> Result<()> {
    match command {
        DatasetCommand::Example(args) => {
            let manifest = write_example(&args.out, args.layout)?;
            let rows: u64 = manifest.shards.iter().map(|s| s.rows).sum();
            println!(
                "{}: synthetic example corpus, {} layout, {} shards, {rows} rows",
                args.out.display(),
                manifest.layout,
                manifest.shards.len()
            );
            Ok(())
        }
    }
}
