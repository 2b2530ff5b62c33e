//! `pigeon scene import-procthor`: ProcTHOR houses to native scene files.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use crate::scene::model::{OpeningKind, Scene};
use crate::scene::procthor::{self, AssetDb, HouseReader, HouseRef, HouseText, ImportError};
use crate::scene::{native, validate};
use crate::truth::{GroundTruth, TruthConfig, check_scene};

/// Houses converted in parallel before their files are written in order.
const BATCH: usize = 64;

#[derive(Debug, Args)]
#[command(after_help = "\
Object sizes come from ProcTHOR's asset database. Without --asset-db it is taken from \
$PIGEON_PROCTHOR_ASSET_DB, else from the PyPI package `procthor` as python3 imports it \
(pip install --no-deps procthor==0.0.1.dev2), else from ./.venv.

Each house becomes OUT/<id>.json (written to a temporary name, then renamed), where <id> is \
the house's own `id`, else the file stem (single .json), else <stem>-<line> (.jsonl.gz). \
A JSON summary goes to stdout; the exit code is non-zero if any house failed.")]
pub struct ImportProcthorArgs {
    /// ProcTHOR houses: one house `.json`, or `.jsonl` / `.jsonl.gz` with one
    /// house per line (ProcTHOR-10K's train/val/test files).
    #[arg(value_name = "HOUSES")]
    pub houses: PathBuf,
    /// ProcTHOR's `asset-database.json` (default: located as described below).
    #[arg(long, value_name = "FILE")]
    pub asset_db: Option<PathBuf>,
    /// Directory for the scene files (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Import the other houses of the file when one is bad, and list the bad
    /// ones in the summary (default: stop at the first bad house).
    #[arg(long)]
    pub keep_going: bool,
    /// Import only the first N houses of the file.
    #[arg(long, value_name = "N")]
    pub limit: Option<usize>,
}

/// What one run did; printed as JSON (schemas/procthor-import-summary.schema.json).
#[derive(Debug, Serialize)]
struct Summary {
    input: String,
    asset_db: String,
    out_dir: String,
    houses_read: usize,
    imported: usize,
    failed: usize,
    scenes: Vec<SceneLine>,
    errors: Vec<ErrorLine>,
}

#[derive(Debug, Serialize)]
struct SceneLine {
    house_index: usize,
    id: String,
    file: String,
    rooms: usize,
    walls: usize,
    doors: usize,
    windows: usize,
    objects: usize,
    /// What `truth::check_scene` found (unreachable rooms or objects, ...);
    /// the scene is written anyway, these are for the user to judge.
    problems: Vec<String>,
}

#[derive(Debug, Serialize)]
struct ErrorLine {
    house_index: Option<usize>,
    house_id: Option<String>,
    field: Option<String>,
    message: String,
}

impl ErrorLine {
    fn from_error(err: &ImportError) -> ErrorLine {
        match err {
            ImportError::House { house, field, .. } => ErrorLine {
                house_index: Some(house.index),
                house_id: house.id.clone(),
                field: Some(field.clone()),
                message: err.to_string(),
            },
            ImportError::File { .. } => ErrorLine {
                house_index: None,
                house_id: None,
                field: None,
                message: err.to_string(),
            },
        }
    }
}

/// Run the import and print the summary.
pub fn run(args: &ImportProcthorArgs) -> anyhow::Result<()> {
    let started = Instant::now();
    let db_path = procthor::locate_asset_db(args.asset_db.as_deref())?;
    let assets = AssetDb::load(&db_path)?;
    tracing::info!(path = %db_path.display(), assets = assets.len(), "asset database loaded");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create the output directory", args.out.display()))?;

    let reader = HouseReader::open(&args.houses)?;
    let file = reader.file().to_string();
    let single = reader.is_single_house();
    let mut summary = Summary {
        input: file.clone(),
        asset_db: db_path.display().to_string(),
        out_dir: args.out.display().to_string(),
        houses_read: 0,
        imported: 0,
        failed: 0,
        scenes: Vec::new(),
        errors: Vec::new(),
    };
    let progress = ProgressBar::new_spinner()
        .with_style(ProgressStyle::with_template("{spinner} {pos} houses ({per_sec}) {msg}").expect("static template"));
    let truth = TruthConfig::default();
    let mut written: HashMap<String, usize> = HashMap::new();
    let mut houses = reader.take(args.limit.unwrap_or(usize::MAX)).peekable();
    let mut stop: Option<anyhow::Error> = None;
    while houses.peek().is_some() && stop.is_none() {
        let batch: Vec<_> = houses.by_ref().take(BATCH).collect();
        let results: Vec<_> = batch
            .into_par_iter()
            .map(|text| import_and_check(&file, single, text?, &assets, &truth))
            .collect();
        for result in results {
            progress.inc(1);
            let outcome = result.and_then(|checked| write_one(&args.out, &file, checked, &mut written));
            match outcome {
                Ok(line) => {
                    summary.houses_read += 1;
                    for problem in &line.problems {
                        tracing::warn!("{}: {problem}", line.id);
                    }
                    summary.imported += 1;
                    summary.scenes.push(line);
                }
                Err(err) => {
                    // a file error (unreadable, bad gzip) is not a house
                    summary.houses_read += usize::from(err.is_house_error());
                    summary.failed += 1;
                    summary.errors.push(ErrorLine::from_error(&err));
                    if !(args.keep_going && err.is_house_error()) {
                        stop = Some(err.into());
                        break;
                    }
                    tracing::warn!("{err}");
                }
            }
        }
    }
    progress.finish_and_clear();
    println!("{}", serde_json::to_string_pretty(&summary)?);
    tracing::info!(
        imported = summary.imported,
        failed = summary.failed,
        seconds = format!("{:.3}", started.elapsed().as_secs_f64()),
        "import finished"
    );
    if let Some(err) = stop {
        return Err(err.context(format!(
            "import stopped after writing {} house(s) (use --keep-going to import the others)",
            summary.imported
        )));
    }
    if summary.failed > 0 {
        anyhow::bail!(
            "{} of {} houses failed to import (listed in the summary)",
            summary.failed,
            summary.houses_read
        );
    }
    Ok(())
}

/// A converted house that passed `scene::validate`, with what
/// `truth::check_scene` found.
struct Checked {
    index: usize,
    scene: Scene,
    problems: Vec<String>,
}

/// Convert one house, validate it (an invalid scene is a bad house and is not
/// written) and check it against its ground truth.
fn import_and_check(
    file: &str,
    single: bool,
    text: HouseText,
    assets: &AssetDb,
    truth: &TruthConfig,
) -> Result<Checked, ImportError> {
    let index = text.index;
    let scene = procthor::import_house_text(file, single, &text, assets)?;
    let bad = |field: String, message: String| ImportError::House {
        file: file.to_string(),
        house: HouseRef {
            index,
            id: Some(scene.id.clone()),
        },
        field,
        message,
    };
    if let Err(invalid) = validate(&scene) {
        let first = &invalid.issues[0];
        return Err(bad(
            format!("(converted scene) {}.{}", first.item, first.field),
            format!("the imported scene is not valid: {invalid}"),
        ));
    }
    let gt = GroundTruth::build(&scene, truth).map_err(|e| bad("(ground truth)".into(), e.to_string()))?;
    let problems = check_scene(&scene, &gt)
        .problems
        .iter()
        .map(|p| p.to_string())
        .collect();
    Ok(Checked { index, scene, problems })
}

/// Write the scene as `<out>/<id>.json` (temporary name, then rename) and
/// describe it.
fn write_one(
    out: &Path,
    file: &str,
    checked: Checked,
    written: &mut HashMap<String, usize>,
) -> Result<SceneLine, ImportError> {
    let Checked { index, scene, problems } = checked;
    let house = || HouseRef {
        index,
        id: Some(scene.id.clone()),
    };
    if let Some(first) = written.get(&scene.id) {
        return Err(ImportError::House {
            file: file.to_string(),
            house: house(),
            field: "id".into(),
            message: format!("scene id '{}' was already written for house #{first}", scene.id),
        });
    }
    let path = out.join(format!("{}.json", scene.id));
    native::save(&scene, &path).map_err(|e| ImportError::House {
        file: file.to_string(),
        house: house(),
        field: "(output)".into(),
        message: e.to_string(),
    })?;
    written.insert(scene.id.clone(), index);
    let floor = &scene.floors[0];
    let openings = |kind| {
        floor
            .walls
            .iter()
            .flat_map(|w| &w.openings)
            .filter(|o| o.kind == kind)
            .count()
    };
    Ok(SceneLine {
        house_index: index,
        id: scene.id.clone(),
        file: path.display().to_string(),
        rooms: floor.rooms.len(),
        walls: floor.walls.len(),
        doors: openings(OpeningKind::Door),
        windows: openings(OpeningKind::Window),
        objects: floor.objects.len(),
        problems,
    })
}
