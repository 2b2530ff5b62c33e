//! `pigeon bench <area>`: speed benchmarks that print their figures.
//! Targets and recorded figures live in docs/benchmarks.md.

use clap::Subcommand;

use super::bench_render::BenchRenderArgs;

/// Which benchmark to run.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The renderer: frames per second on one core at 640x480 with RGB,
    /// depth and instance ids, and depth-only at 160x120.
    Render(BenchRenderArgs),
}

/// Run one benchmark.
pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Render(args) => super::bench_render::run(&args),
    }
}
