//! The `pigeon` command line: one subcommand per capability, each in its own file.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

pub mod agent;
pub mod bench;
pub mod bench_agent;
pub mod bench_collect;
pub mod bench_confirm;
pub mod bench_deploy;
pub mod bench_detector;
pub mod bench_eval;
pub mod bench_procthor;
pub mod bench_render;
pub mod bench_scene;
pub mod bench_scene_gen;
mod bench_timing;
pub mod collect;
pub mod dataset;
pub mod deploy;
pub mod deploy_check;
pub mod episodes;
pub mod eval;
pub mod replay;
pub mod scene;
pub mod scene_bev;
pub mod scene_distance;
pub mod scene_import;
pub mod scene_input;
mod score;
pub mod serve;
pub mod sim;
pub mod sim_walk;
pub mod validate;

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
    /// Collect a GRPO training corpus from a recipe (the main job): the
    /// agent driven by the epsilon-greedy oracle, each decision a Parquet row.
    Collect(collect::CollectArgs),
    /// Serve rewards over HTTP for GRPO trainers (default 127.0.0.1:8000).
    Serve(serve::ServeArgs),
    /// Speed benchmarks; each prints its figures (see docs/benchmarks.md).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Score a JSONL file of model responses against their targets, offline.
    ///
    /// Same engine and rules as the reward server (docs/rewards.md), for
    /// checking a checkpoint's outputs without one. Each input line is
    /// {"response": "...", "ground_truth": "<answer JSON>"} (ground_truth may
    /// also be a JSON object; other keys are ignored); each output line, in
    /// input order, is {"overall", "accuracy", "format"}. Blank lines are
    /// skipped. A line that cannot be scored gets {"error": {"line", "field",
    /// "message"}} in its place and a message on stderr naming the file, line
    /// and field; the other lines are still scored and the exit code is 1
    /// (with --fail-fast: stop at the first bad line).
    Score(score::ScoreArgs),
    /// Make, import and inspect houses (procedural, ProcTHOR, native JSON).
    #[command(subcommand)]
    Scene(scene::SceneCommand),
    /// Make ObjectNav episode files (start pose, goal category, seed).
    #[command(subcommand)]
    Episodes(episodes::EpisodesCommand),
    /// The PIGEON agent: run episodes with a built-in policy, report SR and SPL.
    #[command(subcommand)]
    Agent(agent::AgentCommand),
    /// Simulator: render first-person frames of a scene.
    #[command(subcommand)]
    Sim(sim::SimCommand),
    /// Validate a checkpoint: a served VLM (vLLM, SGLang) answers the agent's
    /// decisions on held-out episodes; SR, SPL, SoftSPL with 95 % intervals
    /// and the model's reply figures in report.json/.md/.png (`eval compare`:
    /// runs side by side).
    Eval(eval::EvalArgs),
    /// Print an episode recording (`pigeon eval --record`): summary, channels
    /// and decisions; `--frames DIR` writes its images out.
    Replay(replay::ReplayArgs),
    /// Check a corpus (manifest, checksums, split folders, every row's
    /// answer, images and prompt); exit 1 naming the failing rows.
    Validate(validate::ValidateArgs),
    /// Developer tools for corpora: `dataset example` writes a tiny
    /// synthetic corpus for checking trainer loaders.
    #[command(subcommand, hide = true)]
    Dataset(dataset::DatasetCommand),
    /// Drive a real robot: one agent session per robot through a step API
    /// (observations in, commands out), the served VLM as its policy
    /// (docs/deploy.md).
    Deploy(deploy::DeployArgs),
}

/// Parse the command line, run the subcommand, and turn errors into a message
/// and a non-zero exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(err) = init_logging(&cli.log) {
        eprintln!("error: {err:#}");
        return ExitCode::FAILURE;
    }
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
        Command::Collect(args) => collect::run(args),
        Command::Serve(args) => serve::run(args),
        Command::Bench(command) => bench::run(command),
        Command::Score(args) => score::run(args),
        Command::Scene(c) => scene::run(c),
        Command::Episodes(c) => episodes::run(c),
        Command::Sim(command) => sim::run(command),
        Command::Agent(command) => agent::run(command),
        Command::Eval(args) => eval::run(args),
        Command::Replay(args) => replay::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Dataset(command) => dataset::run(command),
        Command::Deploy(args) => deploy::run(args),
    }
}

/// Install the log subscriber; a filter that does not parse is an error
/// naming the bad directive, not a silent fall back to `info`.
fn init_logging(filter: &str) -> anyhow::Result<()> {
    // env-filter reads a bare word as a target name, so a typo such as
    // `--log bogus` would silence every log; only levels and targets that
    // name a module path (`pigeon`, `pigeon::agent`, `tower_http=debug`) pass.
    const LEVELS: [&str; 6] = ["off", "error", "warn", "info", "debug", "trace"];
    for directive in filter.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let bare = !directive.contains(['=', ':', '[']);
        if bare && !LEVELS.contains(&directive.to_ascii_lowercase().as_str()) && !directive.starts_with("pigeon") {
            anyhow::bail!(
                "--log (or PIGEON_LOG) directive '{directive}' is neither a level ({}) nor a target=level pair",
                LEVELS.join(", ")
            );
        }
    }
    let filter = tracing_subscriber::EnvFilter::builder()
        .parse(filter)
        .map_err(|e| anyhow::anyhow!("--log (or PIGEON_LOG) '{filter}' is not a log filter: {e}"))?;
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .init();
    Ok(())
}
