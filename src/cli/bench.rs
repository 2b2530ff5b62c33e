//! `pigeon bench <area>`: speed benchmarks that print their figures.
//! Targets and recorded figures live in docs/benchmarks.md.

use clap::Subcommand;

use super::bench_procthor::ProcthorBenchArgs;
use super::bench_scene::SceneBenchArgs;
use super::bench_scene_gen::SceneGenBenchArgs;

/// Which benchmark to run.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Scenes and ground truth: one distance field over a 1000 x 1000-cell
    /// floor, and generating + validating a 10-room two-floor house with its
    /// BEV layers (single thread).
    Scene(SceneBenchArgs),
    /// Procedural houses: generating (and validating) a 10-room two-floor
    /// house, and a native JSON round trip of it (single thread).
    SceneGen(SceneGenBenchArgs),
    /// ProcTHOR import: loading the asset database, and one house from JSON
    /// to a validated scene with its BEV layers and checks (single thread).
    Procthor(ProcthorBenchArgs),
}

/// Run one benchmark.
pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Scene(args) => super::bench_scene::run(&args),
        BenchCommand::SceneGen(args) => super::bench_scene_gen::run(&args),
        BenchCommand::Procthor(args) => super::bench_procthor::run(&args),
    }
}
