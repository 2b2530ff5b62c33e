//! `pigeon scene bev`: draw a scene's ground truth as a top-down PNG.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::scene::Category;
use crate::truth::bev::{BevOptions, render};
use crate::truth::{GroundTruth, TruthConfig};

#[derive(Debug, Args)]
#[command(
    after_help = "One PNG with every floor side by side: rooms filled by type (dimmed where the floor is too \
close to a wall or object to stand on), walls dark, door openings amber, stair treads with an UP arrow, stairwells \
cross-hatched, objects as footprints labelled by category, a legend and a 1 m / 2 m scale bar. With --category the \
walkable floor becomes a heat map of metres to the nearest instance (colour bar in the legend), floor that cannot \
reach any instance is striped red, and the goal regions are outlined in white."
)]
pub struct BevArgs {
    /// A native scene JSON file or `procedural:SEED`.
    pub scene: String,
    /// Where to write the PNG (all floors side by side, with a legend).
    #[arg(long)]
    pub out: PathBuf,
    /// Also draw this category's goal regions (outlined) and its geodesic
    /// distance field as a heat map in metres (unreachable floor striped).
    #[arg(long)]
    pub category: Option<Category>,
    /// Pixels per metre (default: about 900 pixels for the widest floor).
    #[arg(long)]
    pub pixels_per_metre: Option<f32>,
}

pub fn run(args: BevArgs) -> anyhow::Result<()> {
    if let Some(p) = args.pixels_per_metre {
        anyhow::ensure!(
            p.is_finite() && (2.0..=400.0).contains(&p),
            "--pixels-per-metre {p}: must be between 2 and 400"
        );
    }
    let scene = super::scene_input::load_scene(&args.scene)?;
    let gt = GroundTruth::build(&scene, &TruthConfig::default()).with_context(|| args.scene.clone())?;
    let img = render(
        &scene,
        &gt,
        &BevOptions {
            category: args.category,
            pixels_per_metre: args.pixels_per_metre,
        },
    );
    let tmp = args.out.with_extension("png.tmp");
    img.save_with_format(&tmp, image::ImageFormat::Png)
        .with_context(|| format!("{}: cannot write PNG", tmp.display()))?;
    std::fs::rename(&tmp, &args.out).with_context(|| format!("{}: cannot move into place", args.out.display()))?;
    eprintln!(
        "wrote {} ({} x {} px, {} floors)",
        args.out.display(),
        img.width(),
        img.height(),
        gt.floor_count()
    );
    Ok(())
}
