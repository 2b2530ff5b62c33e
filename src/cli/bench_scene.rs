//! `pigeon bench scene`: how fast ground truth is, on one thread.
//!
//! Figures (median and best of `--reps` runs, milliseconds):
//! - `distance_field_1000x1000`: one multi-source distance field over a
//!   single floor whose grid is 1000 x 1000 cells (a 49 m square house of
//!   5 x 5 rooms with doors, at 5 cm), target <= 15 ms;
//! - `generate_validate_bev_10_rooms_2_floors`: generating a procedural
//!   10-room two-floor house, validating its structure, building its BEV
//!   layers and goal regions and running the ground-truth checks, target
//!   <= 50 ms.

use std::time::Instant;

use clap::Args;
use serde::Serialize;

use crate::scene::procedural::{generate, CountRange, ProceduralConfig};
use crate::scene::{Category, Floor, Object, Opening, OpeningKind, Room, RoomType, Scene, SceneSource, Wall};
use crate::truth::{check_scene, GroundTruth, TruthConfig};

#[derive(Debug, Args)]
pub struct SceneBenchArgs {
    /// Timed repetitions of each measurement (after one warm-up run).
    #[arg(long, default_value_t = 20)]
    pub reps: usize,
    /// First seed of the procedural houses (one house per repetition).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(Debug, Serialize)]
struct Figure {
    name: &'static str,
    median_ms: f64,
    best_ms: f64,
    target_ms: f64,
    reps: usize,
    detail: String,
}

pub fn run(args: &SceneBenchArgs) -> anyhow::Result<()> {
    let reps = args.reps.max(1);
    let mut figures = Vec::new();

    let scene = big_floor();
    let gt = GroundTruth::build(&scene, &TruthConfig::default())?;
    let g = *gt.geometry();
    let nav = gt.floor(0).navigable().iter().filter(|&&b| b).count();
    let mut reached = 0;
    let times = time(reps, || {
        let f = gt.compute_distance_field(Category::Plant);
        reached = (0..g.len()).filter(|&i| f.cell(0, i).is_some()).count();
    });
    figures.push(figure(
        "distance_field_1000x1000",
        &times,
        15.0,
        format!("{} x {} cells, {nav} navigable, {reached} reached", g.width, g.height),
    ));

    let cfg = ProceduralConfig { floors: Some(2), rooms: CountRange { min: 10, max: 10 }, ..ProceduralConfig::default() };
    let truth = TruthConfig::default();
    let mut seed = args.seed;
    let mut problems = 0usize;
    let mut rooms = 0usize;
    let times = time(reps, || {
        let scene = generate(seed, &cfg);
        seed += 1;
        let structure_ok = crate::scene::validate(&scene).is_ok();
        let gt = GroundTruth::build(&scene, &truth);
        let report_ok = gt.as_ref().is_ok_and(|gt| check_scene(&scene, gt).is_ok());
        problems += usize::from(!structure_ok || !report_ok);
        rooms += scene.floors.iter().map(|f| f.rooms.len()).sum::<usize>();
    });
    figures.push(figure(
        "generate_validate_bev_10_rooms_2_floors",
        &times,
        50.0,
        format!("{} houses, {} rooms, {problems} failed a check", reps + 1, rooms),
    ));

    for f in &figures {
        let verdict = if f.median_ms <= f.target_ms { "ok" } else { "OVER TARGET" };
        eprintln!(
            "{:<42} median {:>7.2} ms  best {:>7.2} ms  target {:>5.1} ms  {verdict}  ({})",
            f.name, f.median_ms, f.best_ms, f.target_ms, f.detail
        );
    }
    println!("{}", serde_json::to_string_pretty(&figures)?);
    Ok(())
}

/// One warm-up run, then `reps` timed runs; milliseconds, sorted.
fn time(reps: usize, mut work: impl FnMut()) -> Vec<f64> {
    work();
    let mut ms: Vec<f64> = (0..reps)
        .map(|_| {
            let t = Instant::now();
            work();
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    ms.sort_by(f64::total_cmp);
    ms
}

fn figure(name: &'static str, sorted_ms: &[f64], target_ms: f64, detail: String) -> Figure {
    Figure { name, median_ms: sorted_ms[sorted_ms.len() / 2], best_ms: sorted_ms[0], target_ms, reps: sorted_ms.len(), detail }
}

/// A 49 m square single floor of 5 x 5 rooms (walls with a door in every
/// shared wall), plants in the far corner room: with the default 0.5 m
/// margin its grid is 1000 x 1000 cells.
fn big_floor() -> Scene {
    let side = 49.0f32;
    let n = 5;
    let step = side / n as f32;
    let mut rooms = Vec::new();
    let mut walls = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x0, y0) = (i as f32 * step, j as f32 * step);
            rooms.push(Room {
                id: format!("r{i}_{j}"),
                room_type: RoomType::ALL[(i + j) % RoomType::ALL.len()],
                polygon: vec![[x0, y0], [x0 + step, y0], [x0 + step, y0 + step], [x0, y0 + step]],
            });
        }
    }
    let door = |at: f32| Opening { kind: OpeningKind::Door, start: at, end: at + 0.9, bottom: 0.0, top: 2.0 };
    for k in 0..=n {
        let c = k as f32 * step;
        let inner = k > 0 && k < n;
        for seg in 0..n {
            let s0 = seg as f32 * step;
            let openings = if inner { vec![door(step * 0.5 - 0.45)] } else { vec![] };
            walls.push(Wall { id: format!("v{k}_{seg}"), a: [c, s0], b: [c, s0 + step], thickness: 0.12, height: 2.6, openings: openings.clone() });
            walls.push(Wall { id: format!("h{k}_{seg}"), a: [s0, c], b: [s0 + step, c], thickness: 0.12, height: 2.6, openings });
        }
    }
    let plant = |k: usize, x: f32, y: f32| Object {
        id: format!("plant{k}"),
        category: Category::Plant,
        center: [x, y, 0.5],
        size: [0.45, 0.45, 1.0],
        yaw: 0.0,
        shape: None,
        source_type: None,
    };
    let objects = vec![plant(0, 2.0, 2.0), plant(1, 7.0, 3.0)];
    let floor = Floor { elevation: 0.0, ceiling_height: 2.6, rooms, walls, objects };
    Scene { format_version: 1, id: "bench-1000x1000".into(), source: SceneSource::Native, floors: vec![floor], stairs: vec![] }
}
