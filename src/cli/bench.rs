//! `pigeon bench <area>`: speed benchmarks that print their figures.
//! Targets and recorded figures live in docs/benchmarks.md.

use clap::Subcommand;

use crate::server::bench::RewardBenchArgs;

/// Which benchmark to run.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The reward server: batch throughput, p99 latency under 8 clients, and
    /// the speed-up over the pure-Python reference scorer (or, with --load,
    /// a sustained many-connection load run).
    Reward(RewardBenchArgs),
}

/// Run one benchmark.
pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Reward(args) => crate::server::bench::run(&args).map(|_| ()),
    }
}
