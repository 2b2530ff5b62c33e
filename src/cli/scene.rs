//! `pigeon scene ...`: make, import and inspect houses.
//!
//! Each subcommand is one variant of [`SceneCommand`] with its own args
//! struct and handler, so other scene tools can be added as further variants.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::scene::native;
use crate::scene::procedural::{ProceduralConfig, try_generate};
use crate::scene::stats::stats;
use crate::scene::validate;
use crate::truth::{GroundTruth, TruthConfig, check_scene};

use super::scene_import::{self, ImportProcthorArgs};

/// Scene subcommands.
#[derive(Debug, Subcommand)]
pub enum SceneCommand {
    /// Generate a procedural house and write it as native scene JSON.
    ///
    /// The house is deterministic for the seed (and config). It is checked
    /// before it is written: structure (ids, polygons, openings, stairs,
    /// objects inside rooms) and reachability; an invalid house is never
    /// written.
    Generate(GenerateArgs),
    /// Print a scene's figures as JSON: floors, rooms by type, objects by
    /// category, floor and navigable area per floor.
    Stats(StatsArgs),
    /// Import ProcTHOR houses (one `.json`, or a ProcTHOR-10K `.jsonl.gz`) as
    /// native scene files, one per house, and check each.
    ImportProcthor(ImportProcthorArgs),
    /// Draw a top-down picture of a scene's ground truth: one panel per
    /// floor, rooms coloured by type, walls, doors, stairs, labelled
    /// objects, legend and scale bar; with `--category`, that category's
    /// goal regions and geodesic distance field as a heat map.
    Bev(super::scene_bev::BevArgs),
    /// Print, as JSON, the geodesic distance from a point to the nearest
    /// instance of a category and the floor that instance is on (null when
    /// none can be reached).
    Distance(super::scene_distance::DistanceArgs),
}

#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Seed of the house; the same seed and config give the same house.
    #[arg(long)]
    pub seed: u64,
    /// Number of floors (1..=3); drawn from the seed when omitted.
    #[arg(long)]
    pub floors: Option<u32>,
    /// TOML file with generator settings (rooms, floor_area, wall_thickness,
    /// ceiling_height, clutter; see docs/scenes.md). `--floors` overrides
    /// its `floors`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where to write the scene JSON.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
pub struct StatsArgs {
    /// A native scene JSON file or `procedural:SEED`.
    pub scene: String,
}

/// Run one scene subcommand.
pub fn run(command: SceneCommand) -> anyhow::Result<()> {
    match command {
        SceneCommand::Generate(args) => generate(args),
        SceneCommand::Stats(args) => print_stats(args),
        SceneCommand::ImportProcthor(args) => scene_import::run(&args),
        SceneCommand::Bev(args) => super::scene_bev::run(args),
        SceneCommand::Distance(args) => super::scene_distance::run(args),
    }
}

fn generate(args: GenerateArgs) -> anyhow::Result<()> {
    let mut cfg = match &args.config {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("{}: cannot read config", path.display()))?;
            ProceduralConfig::from_toml(&text).with_context(|| path.display().to_string())?
        }
        None => ProceduralConfig::default(),
    };
    if args.floors.is_some() {
        cfg.floors = args.floors;
    }
    let scene = try_generate(args.seed, &cfg)?;
    validate(&scene).map_err(|e| anyhow::anyhow!("generated house {} is invalid: {e}", scene.id))?;
    let gt = GroundTruth::build(&scene, &TruthConfig::default())
        .with_context(|| format!("generated house {}: ground truth", scene.id))?;
    let report = check_scene(&scene, &gt);
    anyhow::ensure!(
        report.is_ok(),
        "generated house {} fails the ground-truth checks: {report}",
        scene.id
    );
    native::save(&scene, &args.out)?;
    let s = stats(&scene);
    eprintln!(
        "wrote {} ({} floors, {} rooms, {} objects) to {}",
        scene.id,
        s.floors,
        s.rooms,
        s.objects,
        args.out.display()
    );
    Ok(())
}

fn print_stats(args: StatsArgs) -> anyhow::Result<()> {
    let scene = super::scene_input::load_scene(&args.scene)?;
    let mut s = stats(&scene);
    let gt =
        GroundTruth::build(&scene, &TruthConfig::default()).with_context(|| format!("{}: ground truth", args.scene))?;
    for (floor, layers) in s.per_floor.iter_mut().zip(gt.floors()) {
        floor.navigable_area_m2 = Some((f64::from(layers.navigable_area()) * 100.0).round() / 100.0);
    }
    print_json(&s)
}

/// Print a value as pretty JSON on stdout; a closed pipe (`| head`) is not an error.
fn print_json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    use std::io::Write;
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}
