//! `pigeon bench <area>`: speed benchmarks that print their figures.
//! Targets and recorded figures live in docs/benchmarks.md.

use clap::Subcommand;

use super::bench_agent::AgentBenchArgs;
use super::bench_collect::CollectBenchArgs;
use super::bench_confirm::ConfirmBenchArgs;
use super::bench_deploy::DeployBenchArgs;
use super::bench_detector::DetectorBenchArgs;
use super::bench_eval::EvalBenchArgs;
use super::bench_procthor::ProcthorBenchArgs;
use super::bench_render::BenchRenderArgs;
use super::bench_scene::SceneBenchArgs;
use super::bench_scene_gen::SceneGenBenchArgs;
use crate::server::bench::RewardBenchArgs;

/// Which benchmark to run.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The renderer: frames per second on one core at 640x480 with RGB,
    /// depth and instance ids, at 320x240 as the agent perceives (depth,
    /// ids, stairs), each also without occlusion culling, and depth-only at
    /// 160x120.
    Render(BenchRenderArgs),
    /// Scenes and ground truth: one distance field over a 1000 x 1000-cell
    /// floor, and generating + validating a 10-room two-floor house with its
    /// BEV layers (single thread).
    Scene(SceneBenchArgs),
    /// ProcTHOR import: loading the asset database, and one house from JSON
    /// to a validated scene with its BEV layers and checks (single thread).
    Procthor(ProcthorBenchArgs),
    /// The reward server: batch throughput, p99 latency under 8 clients, and
    /// the speed-up over the pure-Python reference scorer (or, with --load,
    /// a sustained many-connection load run).
    Reward(RewardBenchArgs),
    /// Procedural houses: generating (and validating) a 10-room two-floor
    /// house, and a native JSON round trip of it (single thread).
    SceneGen(SceneGenBenchArgs),
    /// The agent's online maps and planner: map update per step at 160x120
    /// and 640x480 depth, frontier share, warm-buffer growth, and a 20 m
    /// path on the 1000 x 1000 grid (hand-written A* vs the pathfinding
    /// crate), single thread.
    Agent(AgentBenchArgs),
    /// Collection: rows per second, bytes per row and peak memory, at all
    /// cores and at one thread side by side (the corpora must be identical).
    Collect(CollectBenchArgs),
    /// Checkpoint validation: the agent's own time per decision (images,
    /// markers, prompt, request encoding) at 640x480 with 4 images against a
    /// server answering at once, and the requests in flight with a 200 ms
    /// server at each max_in_flight.
    Eval(EvalBenchArgs),
    /// The deploy step API: a step without a decision (body, image decoding,
    /// maps, PoIs, planning) over HTTP at 640x480, one session back to back
    /// and 8 sessions at once, each paced like a robot.
    Deploy(DeployBenchArgs),
    /// The simulated detector: goal confidences of real goals and of
    /// look-alikes over greedy walks through procedural houses, and its time
    /// per sensor-size view (one thread).
    Detector(DetectorBenchArgs),
    /// The confirmation loop: oracle episodes in procedural houses, the
    /// share of object_confirm rows that are present, and how often a real
    /// goal the detector scored below tau_target got confirmed.
    Confirm(ConfirmBenchArgs),
}

/// Run one benchmark.
pub fn run(command: BenchCommand) -> anyhow::Result<()> {
    match command {
        BenchCommand::Render(args) => super::bench_render::run(&args),
        BenchCommand::Scene(args) => super::bench_scene::run(&args),
        BenchCommand::Procthor(args) => super::bench_procthor::run(&args),
        BenchCommand::Reward(args) => crate::server::bench::run(&args).map(|_| ()),
        BenchCommand::SceneGen(args) => super::bench_scene_gen::run(&args),
        BenchCommand::Agent(args) => super::bench_agent::run(&args),
        BenchCommand::Collect(args) => super::bench_collect::run(&args),
        BenchCommand::Eval(args) => super::bench_eval::run(&args),
        BenchCommand::Deploy(args) => super::bench_deploy::run(&args),
        BenchCommand::Detector(args) => super::bench_detector::run(&args),
        BenchCommand::Confirm(args) => super::bench_confirm::run(&args),
    }
}
