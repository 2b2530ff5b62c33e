//! Timing loop shared by the wall-clock benchmarks (`bench procthor`,
//! `bench scene-gen`), so every figure is measured the same way.

use std::time::Instant;

/// One warm-up run, then `reps` timed runs; milliseconds, sorted ascending
/// (so `[0]` is the best run and `[len / 2]` the median).
pub fn time_sorted_ms(reps: usize, mut work: impl FnMut()) -> Vec<f64> {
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
