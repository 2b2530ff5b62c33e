//! `pigeon scene distance`: geodesic distance from a point to the nearest
//! instance of a category (schema: `schemas/distance-query.schema.json`).

use anyhow::{Context, bail};
use clap::Args;
use serde::Serialize;

use crate::scene::Category;
use crate::sim::Judge;
use crate::truth::{GroundTruth, TruthConfig};

#[derive(Debug, Args)]
#[command(
    after_help = "The distance is the shortest walkable path (5 cm grid, agent radius 0.18 m, across floors \
through stairs, slope length on stairs) to the nearest goal region of the category: the navigable cells within 1 m \
of an instance's footprint that see it. A start off the walkable floor snaps to the nearest walkable cell \
within 0.5 m and the snap is added: the labeller's rule, so the answer equals the corpus's stored distances. \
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
    /// Is the start point on (or within the snap radius, 0.5 m, of)
    /// navigable floor?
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

/// Answer one query against built ground truth, snapping the start as the
/// labeller's judge does ([`Judge::snap`], [`Judge::truth_distance`]), so a
/// label and this answer cannot differ.
pub fn query(scene: &crate::scene::Scene, gt: &GroundTruth, category: Category, from: QueryPoint) -> DistanceAnswer {
    let p = [from.x, from.y];
    let field = gt.distance_field(category);
    let snapped = Judge::snap(gt, from.floor, p);
    let distance = Judge::truth_distance(gt, category, from.floor, p);
    let object = snapped.and_then(|(index, _)| field.nearest_object(from.floor, index));
    let objects: Vec<_> = scene.objects().collect();
    DistanceAnswer {
        scene: scene.id.clone(),
        category,
        navigable: snapped.is_some(),
        distance,
        floor: snapped.and_then(|(index, _)| field.nearest_goal_floor(from.floor, index)),
        object: object.and_then(|k| objects.get(k)).map(|(_, o)| o.id.clone()),
        goal_on_floor: field.goal_on_floor(from.floor),
        goal_floors: (0..gt.floor_count()).filter(|&f| field.goal_on_floor(f)).collect(),
        from,
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use super::*;
    use crate::scene::procedural::{ProceduralConfig, generate};
    use crate::scene::procthor::{self, AssetDb};
    use crate::sim::render::{Camera, SceneMesh};

    /// Every point of a 0.17 m lattice over each floor (walls, furniture
    /// and the margins beside them included) for each goal category the
    /// scene holds: the labeller's judged distance and this command's
    /// answer are the same number, or both unreachable; and a point off
    /// the eroded floor but within the snap radius still gets an answer.
    fn labeller_and_command_agree(scene: &crate::scene::Scene) {
        let truth = Arc::new(GroundTruth::build(scene, &TruthConfig::default()).unwrap());
        let judge = Judge::new(
            scene,
            truth.clone(),
            Arc::new(SceneMesh::build(scene)),
            &Camera::default(),
        );
        let categories: std::collections::BTreeSet<Category> = scene
            .objects()
            .map(|(_, o)| o.category)
            .filter(|c| crate::scene::HM3D_GOALS.contains(c))
            .collect();
        assert!(!categories.is_empty(), "{}", scene.id);
        let (mut compared, mut snapped) = (0, 0);
        for (floor, f) in scene.floors.iter().enumerate() {
            let corners = f.rooms.iter().flat_map(|r| r.polygon.iter());
            let (lo, hi) = corners.fold(([f32::MAX; 2], [f32::MIN; 2]), |(lo, hi), q| {
                ([lo[0].min(q[0]), lo[1].min(q[1])], [hi[0].max(q[0]), hi[1].max(q[1])])
            });
            let (nx, ny) = (((hi[0] - lo[0]) / 0.17) as usize, ((hi[1] - lo[1]) / 0.17) as usize);
            for i in 0..=nx {
                for j in 0..=ny {
                    let p = [lo[0] + i as f32 * 0.17, lo[1] + j as f32 * 0.17];
                    for &cat in &categories {
                        let label = judge.distance_to(cat, p, f.elevation);
                        let answer = query(
                            scene,
                            &truth,
                            cat,
                            QueryPoint {
                                x: p[0],
                                y: p[1],
                                floor,
                            },
                        );
                        assert_eq!(
                            label.map(f32::to_bits),
                            answer.distance.map(f32::to_bits),
                            "{} {cat:?} at {p:?} floor {floor}: label {label:?}, command {:?}",
                            scene.id,
                            answer.distance
                        );
                        assert_eq!(answer.navigable, Judge::snap(&truth, floor, p).is_some());
                        compared += 1;
                        snapped += usize::from(answer.navigable && !truth.is_navigable(floor, p));
                    }
                }
            }
        }
        assert!(compared > 500, "{compared} points");
        assert!(snapped > 20, "{}: {snapped} points answered through the snap", scene.id);
    }

    #[test]
    fn scene_distance_agrees_with_the_labeller_on_procedural_houses() {
        for seed in [3u64, 11] {
            labeller_and_command_agree(&generate(seed, &ProceduralConfig::default()));
        }
    }

    #[test]
    fn scene_distance_agrees_with_the_labeller_on_procthor_houses() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/procthor-fixtures");
        let assets = AssetDb::load(&dir.join("test-asset-database.json")).unwrap();
        for name in ["four_rooms.json", "l_room.json"] {
            let scene = procthor::import_file(&dir.join(name), &assets).unwrap().remove(0);
            labeller_and_command_agree(&scene);
        }
    }
}
