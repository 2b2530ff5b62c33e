//! `pigeon bench scene-gen`: how fast procedural houses are made and how
//! fast native scene JSON is written and read, on one thread.
//!
//! Figures (median and best of `--reps` runs, milliseconds):
//! - `generate_10_rooms_2_floors`: one procedural 10-room two-floor house
//!   (a new seed each run), target <= 10 ms;
//! - `generate_validate_10_rooms_2_floors`: the same plus structural
//!   validation;
//! - `native_round_trip`: serialising such a house to native JSON and
//!   parsing (and validating) it back.

use clap::Args;
use serde::Serialize;

use crate::scene::native;
use crate::scene::procedural::{CountRange, ProceduralConfig, generate};
use crate::scene::validate;

use super::bench_timing::time_sorted_ms;

#[derive(Debug, Args)]
pub struct SceneGenBenchArgs {
    /// Timed repetitions of each measurement (after one warm-up run).
    #[arg(long, default_value_t = 50)]
    pub reps: usize,
    /// First seed of the houses (one house per repetition).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(Debug, Serialize)]
struct Figure {
    name: &'static str,
    median_ms: f64,
    best_ms: f64,
    target_ms: Option<f64>,
    reps: usize,
}

pub fn run(args: &SceneGenBenchArgs) -> anyhow::Result<()> {
    let reps = args.reps.max(1);
    let cfg = ProceduralConfig {
        floors: Some(2),
        rooms: CountRange { min: 10, max: 10 },
        ..ProceduralConfig::default()
    };
    let mut figures = Vec::new();

    let mut seed = args.seed;
    let times = time_sorted_ms(reps, || {
        std::hint::black_box(generate(seed, &cfg));
        seed += 1;
    });
    figures.push(figure("generate_10_rooms_2_floors", &times, Some(10.0)));

    let mut seed = args.seed;
    let mut invalid = 0;
    let times = time_sorted_ms(reps, || {
        let scene = generate(seed, &cfg);
        invalid += usize::from(validate(&scene).is_err());
        seed += 1;
    });
    anyhow::ensure!(invalid == 0, "{invalid} generated houses failed validation");
    figures.push(figure("generate_validate_10_rooms_2_floors", &times, None));

    let scene = generate(args.seed, &cfg);
    let mut failed = false;
    let times = time_sorted_ms(reps, || {
        let text = native::to_string(&scene).map(|t| native::from_str(&t));
        failed |= !matches!(text, Ok(Ok(ref back)) if *back == scene);
    });
    anyhow::ensure!(!failed, "native round trip changed the scene");
    figures.push(figure("native_round_trip", &times, None));

    for f in &figures {
        let verdict = match f.target_ms {
            Some(t) if f.median_ms > t => format!("target {t:.1} ms  OVER TARGET"),
            Some(t) => format!("target {t:.1} ms  ok"),
            None => String::new(),
        };
        eprintln!(
            "{:<40} median {:>7.3} ms  best {:>7.3} ms  {verdict}",
            f.name, f.median_ms, f.best_ms
        );
    }
    println!("{}", serde_json::to_string_pretty(&figures)?);
    Ok(())
}

fn figure(name: &'static str, sorted_ms: &[f64], target_ms: Option<f64>) -> Figure {
    Figure {
        name,
        median_ms: sorted_ms[sorted_ms.len() / 2],
        best_ms: sorted_ms[0],
        target_ms,
        reps: sorted_ms.len(),
    }
}
