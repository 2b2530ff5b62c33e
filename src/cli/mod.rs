//! The `pigeon` command line: one subcommand per capability, each in its own file.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod bench;
pub mod bench_procthor;
pub mod bench_scene;
pub mod bench_scene_gen;
pub mod scene;
pub mod scene_import;
pub mod scene_bev;
pub mod scene_distance;

/// Training data, verifiable rewards and checkpoint validation for VLM object
/// navigation by Points of Interest (PIGEON).
#[derive(Debug, Parser)]
#[command(name = "pigeon", version, about, long_about = None)]
pub struct Cli {
    /// Log filter (tracing's env-filter syntax), e.g. `info` or `pigeon=debug`.
    #[arg(long, global = true, env = "PIGEON_LOG", default_value = "info")]
    pub log: String,

    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Make, import and inspect houses (procedural, ProcTHOR, native JSON).
    #[command(subcommand)]
    Scene(scene::SceneCommand),
    /// Speed benchmarks; each prints its figures (see docs/benchmarks.md).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

/// Parse the command line, run the subcommand, and turn errors into a message
/// and a non-zero exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    init_logging(&cli.log);
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Scene(c) => scene::run(c),
        Command::Bench(c) => bench::run(c),
    }
}

fn init_logging(filter: &str) {
    let filter = tracing_subscriber::EnvFilter::try_new(filter)
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .init();
}
