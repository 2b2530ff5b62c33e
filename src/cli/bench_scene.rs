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

use crate::scene::procedural::{CountRange, ProceduralConfig, generate};
use crate::scene::{Category, Floor, Object, Opening, OpeningKind, Room, RoomType, Scene, SceneSource, Wall};
use crate::truth::{GroundTruth, TruthConfig, check_scene};

#[derive(Debug, Args)]
pub struct SceneBenchArgs {
    /// Timed repetitions of each measurement (after one warm-up run).
    #[arg(long, default_value_t = 30)]
    pub reps: usize,
    /// First seed of the procedural houses (one house per repetition).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run only the figures whose name contains this text (e.g. `distance`).
    #[arg(long)]
    pub only: Option<String>,
}

pub fn run(args: &SceneBenchArgs) -> anyhow::Result<()> {
    let reps = args.reps.max(1);
    let mut figures = Vec::new();

    let wanted = |name: &str| args.only.as_deref().is_none_or(|o| name.contains(o));

    if wanted("distance_field_1000x1000") {
        let scene = big_floor();
        let gt = GroundTruth::build(&scene, &TruthConfig::default())?;
        let g = *gt.geometry();
        let nav = gt.floor(0).navigable().iter().filter(|&&b| b).count();
        let mut last = None;
        let times = time(reps, || {
            last = Some(gt.compute_distance_field(Category::Plant));
        });
        let reached = last.map_or(0, |f| (0..g.len()).filter(|&i| f.cell(0, i).is_some()).count());
        figures.push(figure(
            "distance_field_1000x1000",
            &times,
            15.0,
            format!("{} x {} cells, {nav} navigable, {reached} reached", g.width, g.height),
        ));
    }

    if wanted("generate_validate_bev_10_rooms_2_floors") {
        let cfg = ProceduralConfig {
            floors: Some(2),
            rooms: CountRange { min: 10, max: 10 },
            ..ProceduralConfig::default()
        };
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
    }

    for f in &figures {
        let verdict = if f.cpu_ms_per_run <= f.target_ms {
            "ok"
        } else {
            "OVER TARGET"
        };
        eprintln!(
            "{:<40} {:>7.2} ms/run on one core (wall median {:.2}, best {:.2})  target {:.0} ms  {verdict}  [{}; {}]",
            f.name, f.cpu_ms_per_run, f.median_wall_ms, f.best_wall_ms, f.target_ms, f.clock, f.detail
        );
    }
    println!("{}", serde_json::to_string_pretty(&figures)?);
    Ok(())
}

#[derive(Debug, Serialize)]
struct Figure {
    name: &'static str,
    /// On-CPU time of this thread per run, averaged over all timed runs
    /// (the kernel's per-thread run time, so other processes sharing the
    /// machine do not count); wall time where the kernel does not report it.
    cpu_ms_per_run: f64,
    /// Median and best wall-clock time per run.
    median_wall_ms: f64,
    best_wall_ms: f64,
    target_ms: f64,
    reps: usize,
    clock: &'static str,
    detail: String,
}

/// Nanoseconds this thread has run on a CPU (Linux schedstat; it advances
/// in scheduler ticks, so only sums over many runs are meaningful).
fn thread_cpu_ns() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    text.split_whitespace().next()?.parse().ok()
}

struct Timings {
    cpu_ms_per_run: f64,
    wall: Vec<f64>,
    clock: &'static str,
}

/// One warm-up run, then `reps` timed runs.
fn time(reps: usize, mut work: impl FnMut()) -> Timings {
    work();
    let mut wall = Vec::with_capacity(reps);
    let c0 = thread_cpu_ns();
    for _ in 0..reps {
        let t = Instant::now();
        work();
        wall.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let c1 = thread_cpu_ns();
    let total_wall: f64 = wall.iter().sum();
    wall.sort_by(f64::total_cmp);
    match (c0, c1) {
        (Some(a), Some(b)) => Timings {
            cpu_ms_per_run: b.saturating_sub(a) as f64 / 1e6 / reps as f64,
            wall,
            clock: "thread_cpu",
        },
        _ => Timings {
            cpu_ms_per_run: total_wall / reps as f64,
            wall,
            clock: "wall",
        },
    }
}

fn figure(name: &'static str, t: &Timings, target_ms: f64, detail: String) -> Figure {
    Figure {
        name,
        cpu_ms_per_run: t.cpu_ms_per_run,
        median_wall_ms: t.wall[t.wall.len() / 2],
        best_wall_ms: t.wall[0],
        target_ms,
        reps: t.wall.len(),
        clock: t.clock,
        detail,
    }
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
    let door = |at: f32| Opening {
        kind: OpeningKind::Door,
        start: at,
        end: at + 0.9,
        bottom: 0.0,
        top: 2.0,
    };
    for k in 0..=n {
        let c = k as f32 * step;
        let inner = k > 0 && k < n;
        for seg in 0..n {
            let s0 = seg as f32 * step;
            let openings = if inner { vec![door(step * 0.5 - 0.45)] } else { vec![] };
            walls.push(Wall {
                id: format!("v{k}_{seg}"),
                a: [c, s0],
                b: [c, s0 + step],
                thickness: 0.12,
                height: 2.6,
                openings: openings.clone(),
            });
            walls.push(Wall {
                id: format!("h{k}_{seg}"),
                a: [s0, c],
                b: [s0 + step, c],
                thickness: 0.12,
                height: 2.6,
                openings,
            });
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
    let floor = Floor {
        elevation: 0.0,
        ceiling_height: 2.6,
        rooms,
        walls,
        objects,
    };
    Scene {
        format_version: 1,
        id: "bench-1000x1000".into(),
        source: SceneSource::Native,
        floors: vec![floor],
        stairs: vec![],
    }
}
