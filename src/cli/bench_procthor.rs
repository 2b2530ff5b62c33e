//! `pigeon bench procthor`: how fast ProcTHOR houses import, on one thread.
//!
//! Figures (median and best of `--reps` runs, milliseconds):
//! - `asset_db_load`: reading and indexing `asset-database.json` (1.5 MB,
//!   1,653 assets), paid once per run;
//! - `import_bev_<house>`: one house from its JSON text to a checked scene:
//!   parse, convert, `scene::validate`, ground truth (BEV layers at 5 cm and
//!   goal regions) and `truth::check_scene`; target <= 50 ms. Besides the
//!   houses of `--houses`, a 12-room 18 x 12 m house in ProcTHOR's schema is
//!   built here (`import_bev_bench-12-rooms`), about the size of ProcTHOR-10K's
//!   largest houses, with 17 doors and 144 objects.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde::Serialize;

use serde_json::json;

use crate::scene::procthor::{self, AssetDb, HouseReader, HouseText};
use crate::scene::validate;
use crate::truth::{GroundTruth, TruthConfig, check_scene};

use super::bench_timing::time_sorted_ms;

/// The hand-written fixtures, found from the source tree the binary was built in.
const DEFAULT_HOUSES: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/datasets/procthor-fixtures/houses.jsonl.gz"
);

#[derive(Debug, Args)]
pub struct ProcthorBenchArgs {
    /// Houses to import (`.json` or `.jsonl.gz`); default: the project's
    /// fixture houses.
    #[arg(long, value_name = "FILE")]
    pub houses: Option<PathBuf>,
    /// ProcTHOR's `asset-database.json` (default: located as for
    /// `pigeon scene import-procthor`).
    #[arg(long, value_name = "FILE")]
    pub asset_db: Option<PathBuf>,
    /// Timed repetitions of each measurement (after one warm-up run).
    #[arg(long, default_value_t = 20)]
    pub reps: usize,
    /// Time only the first N houses of the file.
    #[arg(long, default_value_t = 10)]
    pub limit: usize,
}

#[derive(Debug, Serialize)]
struct Figure {
    name: String,
    median_ms: f64,
    best_ms: f64,
    target_ms: Option<f64>,
    reps: usize,
    detail: String,
}

pub fn run(args: &ProcthorBenchArgs) -> anyhow::Result<()> {
    let reps = args.reps.max(1);
    let db_path = procthor::locate_asset_db(args.asset_db.as_deref())?;
    let mut figures = Vec::new();

    let bytes = std::fs::read(&db_path)?;
    let mut assets = AssetDb::from_slice(&bytes, &db_path)?;
    let times = time_sorted_ms(reps, || {
        assets = AssetDb::from_slice(&bytes, &db_path).expect("loaded once already")
    });
    figures.push(figure(
        "asset_db_load".into(),
        &times,
        None,
        format!("{} assets, {} bytes", assets.len(), bytes.len()),
    ));

    let houses_path = args.houses.clone().unwrap_or_else(|| PathBuf::from(DEFAULT_HOUSES));
    let reader = HouseReader::open(&houses_path)?;
    let file = reader.file().to_string();
    let single = reader.is_single_house();
    let mut texts = reader.take(args.limit).collect::<Result<Vec<_>, _>>()?;
    let truth = TruthConfig::default();
    let mut files = vec![(file, single); texts.len()];
    texts.push(HouseText {
        index: 0,
        text: big_house(),
    });
    files.push(("bench-12-rooms.json".to_string(), true));
    for (text, (file, single)) in texts.iter().zip(files) {
        let mut detail = String::new();
        let mut id = String::new();
        let mut stages: Vec<[f64; 4]> = Vec::new();
        let times = time_sorted_ms(reps, || {
            let t0 = Instant::now();
            let scene = procthor::import_house_text(&file, single, text, &assets).expect("house imports");
            let t1 = Instant::now();
            let valid = validate(&scene).is_ok();
            let t2 = Instant::now();
            let gt = GroundTruth::build(&scene, &truth).expect("ground truth builds");
            let t3 = Instant::now();
            let report = check_scene(&scene, &gt);
            let t4 = Instant::now();
            let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
            stages.push([ms(t0, t1), ms(t1, t2), ms(t2, t3), ms(t3, t4)]);
            let g = gt.geometry();
            detail = format!(
                "{} rooms, {} objects, {} x {} cells, valid {valid}, {} check problems",
                scene.floors[0].rooms.len(),
                scene.floors[0].objects.len(),
                g.width,
                g.height,
                report.problems.len()
            );
            id = scene.id;
        });
        let median_stage = |k: usize| {
            let mut v: Vec<f64> = stages.iter().map(|s| s[k]).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        detail.push_str(&format!(
            "; median stages: import {:.2} ms, validate {:.2} ms, ground truth {:.2} ms, check {:.2} ms",
            median_stage(0),
            median_stage(1),
            median_stage(2),
            median_stage(3)
        ));
        figures.push(figure(format!("import_bev_{id}"), &times, Some(50.0), detail));
    }

    for f in &figures {
        let verdict = match f.target_ms {
            Some(t) if f.median_ms > t => "OVER TARGET",
            Some(_) => "ok",
            None => "",
        };
        let target = f.target_ms.map_or_else(|| "    -".to_string(), |t| format!("{t:>5.1}"));
        eprintln!(
            "{:<28} median {:>7.2} ms  best {:>7.2} ms  target {target} ms  {verdict}  ({})",
            f.name, f.median_ms, f.best_ms, f.detail
        );
    }
    println!("{}", serde_json::to_string_pretty(&figures)?);
    Ok(())
}

fn figure(name: String, sorted_ms: &[f64], target_ms: Option<f64>, detail: String) -> Figure {
    Figure {
        name,
        median_ms: sorted_ms[sorted_ms.len() / 2],
        best_ms: sorted_ms[0],
        target_ms,
        reps: sorted_ms.len(),
        detail,
    }
}

/// A 4 x 3 grid of 4.5 x 4 m rooms in ProcTHOR's schema: a face per room
/// side (clockwise from above), a door in every shared wall, 9 objects per
/// room plus a vase on each side table. Uses only assetIds of the fixtures.
fn big_house() -> String {
    let (nx, nz, w, d, h) = (4usize, 3usize, 4.5f64, 4.0f64, 2.7f64);
    let types = ["LivingRoom", "Kitchen", "Bedroom", "Bathroom"];
    let face_id = |room: usize, a: (f64, f64), b: (f64, f64)| {
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        format!("wall|{room}|{:.2}|{:.2}|{:.2}|{:.2}", lo.0, lo.1, hi.0, hi.1)
    };
    let p = |x: f64, y: f64, z: f64| json!({"x": x, "y": y, "z": z});
    let (mut rooms, mut walls, mut doors, mut objects) = (vec![], vec![], vec![], vec![]);
    for i in 0..nx {
        for j in 0..nz {
            let room = 1 + i * nz + j;
            let (x0, z0, x1, z1) = (i as f64 * w, j as f64 * d, (i + 1) as f64 * w, (j + 1) as f64 * d);
            rooms.push(json!({"id": format!("room|{room}"), "roomType": types[room % 4],
                "floorPolygon": [p(x0, 0.0, z0), p(x1, 0.0, z0), p(x1, 0.0, z1), p(x0, 0.0, z1)]}));
            let cw = [(x0, z1), (x1, z1), (x1, z0), (x0, z0)];
            for k in 0..4 {
                let (a, b) = (cw[k], cw[(k + 1) % 4]);
                walls.push(json!({"id": face_id(room, a, b), "roomId": format!("room|{room}"),
                    "polygon": [p(a.0, 0.0, a.1), p(b.0, 0.0, b.1), p(a.0, h, a.1), p(b.0, h, b.1)]}));
            }
            // doors to the east and north neighbours, on this room's face
            if i + 1 < nx {
                let east = face_id(room, (x1, z1), (x1, z0));
                let other = face_id(room + nz, (x1, z0), (x1, z1));
                doors.push(
                    json!({"id": format!("door|{room}|e"), "assetId": "Doorway_2", "wall0": east, "wall1": other,
                    "holePolygon": [p(1.5, 0.0, 0.0), p(2.5, 2.07, 0.0)]}),
                );
            }
            if j + 1 < nz {
                let north = face_id(room, (x0, z1), (x1, z1));
                let other = face_id(room + 1, (x1, z1), (x0, z1));
                doors.push(
                    json!({"id": format!("door|{room}|n"), "assetId": "Doorway_2", "wall0": north, "wall1": other,
                    "holePolygon": [p(1.75, 0.0, 0.0), p(2.75, 2.07, 0.0)]}),
                );
            }
            for (k, (asset, y)) in [
                ("Chair_002_1", 0.48),
                ("RoboTHOR_side_table_hol", 0.25),
                ("Houseplant_1", 0.3),
            ]
            .iter()
            .cycle()
            .take(9)
            .enumerate()
            {
                let (cx, cz) = (x0 + 1.0 + (k % 3) as f64 * 1.25, z0 + 0.9 + (k / 3) as f64 * 1.1);
                let mut o = json!({"id": format!("{room}|{k}|0"), "assetId": asset,
                    "position": p(cx, *y, cz), "rotation": p(0.0, (k * 30) as f64, 0.0)});
                if asset.starts_with("RoboTHOR_side_table") {
                    o["children"] = json!([{"id": format!("{room}|{k}|1"), "assetId": "Vase_Decorative_1",
                        "position": p(cx, 0.64, cz), "rotation": p(0.0, 0.0, 0.0)}]);
                }
                objects.push(o);
            }
        }
    }
    json!({"rooms": rooms, "walls": walls, "doors": doors, "windows": [], "objects": objects,
        "metadata": {"schema": "1.0.0"}})
    .to_string()
}
