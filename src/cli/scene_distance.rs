//! `pigeon scene distance`: geodesic distance from a point to the nearest
//! instance of a category (schema: `schemas/distance-query.schema.json`).

use anyhow::{Context, bail};
use clap::Args;
use serde::Serialize;

use crate::scene::Category;
use crate::truth::{GroundTruth, TruthConfig};

#[derive(Debug, Args)]
#[command(
    after_help = "The distance is the shortest walkable path (5 cm grid, agent radius 0.18 m, across floors \
through stairs, slope length on stairs) to the nearest goal region of the category: the navigable cells within 1 m \
of an instance's footprint that see it. A start just off the walkable floor snaps to it within 0.1 m. \
Output fields: scene, category, from {x, y, floor}, navigable, distance (metres or null), floor (of the nearest \
instance, or null), object (its id, or null), goal_on_floor, goal_floors. Schema: schemas/distance-query.schema.json."
)]
pub struct DistanceArgs {
    /// A native scene JSON file or `procedural:SEED`.
    pub scene: String,
    /// Goal category (snake_case name, e.g. `bed`, `tv_monitor`).
    #[arg(long)]
    pub category: Category,
    /// Start point `X,Y` in plan metres, optionally `,FLOOR` (floor index,
    /// default 0).
    #[arg(long, value_name = "X,Y[,FLOOR]", allow_hyphen_values = true)]
    pub from: String,
}

/// The answer printed as JSON.
#[derive(Debug, Serialize)]
pub struct DistanceAnswer {
    pub scene: String,
    pub category: Category,
    pub from: QueryPoint,
    /// Is the start point on (or within the snap radius of) navigable floor?
    pub navigable: bool,
    /// Geodesic metres to the nearest instance's goal region; null when no
    /// instance can be reached.
    pub distance: Option<f32>,
    /// Floor of the nearest instance; null when none can be reached.
    pub floor: Option<usize>,
    /// Id of the nearest instance; null when none can be reached.
    pub object: Option<String>,
    /// Does the start's floor hold any instance of the category?
    pub goal_on_floor: bool,
    /// Every floor holding a reachable-or-not instance with a goal region.
    pub goal_floors: Vec<usize>,
}

#[derive(Debug, Serialize)]
pub struct QueryPoint {
    pub x: f32,
    pub y: f32,
    pub floor: usize,
}

fn parse_from(text: &str) -> anyhow::Result<QueryPoint> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if !(2..=3).contains(&parts.len()) {
        bail!("--from '{text}': expected X,Y or X,Y,FLOOR");
    }
    let num = |s: &str, what: &str| -> anyhow::Result<f32> {
        let v: f32 = s
            .parse()
            .with_context(|| format!("--from '{text}': {what} '{s}' is not a number"))?;
        if !v.is_finite() {
            bail!("--from '{text}': {what} must be finite");
        }
        Ok(v)
    };
    let floor = match parts.get(2) {
        Some(s) => s
            .parse()
            .with_context(|| format!("--from '{text}': FLOOR '{s}' is not a floor index"))?,
        None => 0,
    };
    Ok(QueryPoint {
        x: num(parts[0], "X")?,
        y: num(parts[1], "Y")?,
        floor,
    })
}

pub fn run(args: DistanceArgs) -> anyhow::Result<()> {
    let from = parse_from(&args.from)?;
    let scene = super::scene_input::load_scene(&args.scene)?;
    if from.floor >= scene.floors.len() {
        bail!(
            "--from: floor {} does not exist ({} has {} floors)",
            from.floor,
            args.scene,
            scene.floors.len()
        );
    }
    let gt = GroundTruth::build(&scene, &TruthConfig::default()).with_context(|| args.scene.clone())?;
    let answer = query(&scene, &gt, args.category, from);
    println!("{}", serde_json::to_string_pretty(&answer)?);
    Ok(())
}

/// Answer one query against built ground truth.
pub fn query(scene: &crate::scene::Scene, gt: &GroundTruth, category: Category, from: QueryPoint) -> DistanceAnswer {
    let p = [from.x, from.y];
    let field = gt.distance_field(category);
    let distance = gt.distance_to(category, from.floor, p);
    let object = gt.nearest_object(category, from.floor, p);
    let objects: Vec<_> = scene.objects().collect();
    DistanceAnswer {
        scene: scene.id.clone(),
        category,
        navigable: gt.nearest_navigable(from.floor, p).is_some(),
        distance,
        floor: gt.nearest_goal_floor(category, from.floor, p),
        object: object.and_then(|k| objects.get(k)).map(|(_, o)| o.id.clone()),
        goal_on_floor: field.goal_on_floor(from.floor),
        goal_floors: (0..gt.floor_count()).filter(|&f| field.goal_on_floor(f)).collect(),
        from,
    }
}
