//! `pigeon scene ...`: making, importing and inspecting scenes.

use clap::Subcommand;

use super::scene_import::{self, ImportProcthorArgs};

/// Scene subcommands.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// Import ProcTHOR houses (one `.json`, or a ProcTHOR-10K `.jsonl.gz`) as
    /// native scene files, one per house, and check each.
    ImportProcthor(ImportProcthorArgs),
}

/// Run one scene subcommand.
pub fn run(command: SceneCommand) -> anyhow::Result<()> {
    match command {
        SceneCommand::ImportProcthor(args) => scene_import::run(&args),
    }
}
