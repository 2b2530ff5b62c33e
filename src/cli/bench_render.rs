//! `pigeon bench render`: renderer speed on one core.

use std::time::Instant;

use anyhow::{Result, bail};
use clap::Args;

use super::scene_input::load_scene;
use crate::scene::procedural::{CountRange, ProceduralConfig, generate};
use crate::sim::render::{Camera, Layers, Renderer, SceneMesh, instance_pixel_counts_into, viewpoints};

/// Arguments of `pigeon bench render`.
#[derive(Debug, Args)]
pub struct BenchRenderArgs {
    /// Scene to render, a native JSON file or `procedural:SEED` (default: the procedural
    /// two-floor 10-room house of `--house-seed`).
    #[arg(long)]
    pub scene: Option<String>,
    /// Seed of the procedural house used when no `--scene` is given.
    #[arg(long, default_value_t = 1)]
    pub house_seed: u64,
    /// Frames to time at 640x480 with RGB, depth and instance ids.
    #[arg(long, default_value_t = 2000, value_parser = clap::value_parser!(u64).range(1..))]
    pub frames: u64,
    /// Frames to time at 160x120, depth only.
    #[arg(long, default_value_t = 20000, value_parser = clap::value_parser!(u64).range(1..))]
    pub depth_frames: u64,
    /// Seed of the viewpoints the benchmark cycles through.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
}

/// One timed configuration.
struct Figure {
    label: &'static str,
    frames: usize,
    seconds: f64,
    /// CPU time of the rendering thread, when the OS reports it.
    cpu: Option<f64>,
    target_fps: f64,
}

/// CPU time consumed by the calling thread (Linux `schedstat`, nanoseconds),
/// so a benchmark on a busy machine still reports what one core does.
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Run the benchmark on the calling thread only (no rayon) and print the
/// figures; fails if the scene yields no viewpoints.
pub fn run(args: &BenchRenderArgs) -> Result<()> {
    let scene = match &args.scene {
        Some(path) => load_scene(path)?,
        None => {
            let cfg = ProceduralConfig {
                floors: Some(2),
                rooms: CountRange { min: 10, max: 10 },
                ..ProceduralConfig::default()
            };
            generate(args.house_seed, &cfg)
        }
    };
    let rooms: usize = scene.floors.iter().map(|f| f.rooms.len()).sum();
    let poses = viewpoints(&scene, 64, args.seed);
    if poses.is_empty() {
        bail!("scene {} has no clear floor to stand on", scene.id);
    }
    let t = Instant::now();
    let mesh = SceneMesh::build(&scene);
    let build_ms = t.elapsed().as_secs_f64() * 1e3;
    println!(
        "scene {} ({} floors, {} rooms, {} objects): {} triangles, {} vertices, mesh built in {:.1} ms",
        scene.id,
        scene.floors.len(),
        rooms,
        scene.objects().count(),
        mesh.triangle_count(),
        mesh.vertex_count(),
        build_ms
    );

    let full = Camera::default();
    let small = Camera {
        width: 160,
        height: 120,
        ..Camera::default()
    };
    let mut figures = Vec::new();
    let mut counts = Vec::new();
    let mut count_ms = 0.0;
    let perception = Camera {
        width: 320,
        height: 240,
        ..Camera::default()
    };
    let sensing = Layers {
        rgb: false,
        depth: true,
        instance: true,
        stairs: true,
    };
    // The perception frame is what the agent gets every step (depth, ids,
    // stairs at half size); each frame is also timed without occlusion
    // culling, side by side.
    for (label, camera, layers, frames, target, occlusion) in [
        (
            "640x480 rgb+depth+instance",
            &full,
            Layers::ALL,
            args.frames as usize,
            250.0,
            true,
        ),
        (
            "  without occlusion culling",
            &full,
            Layers::ALL,
            args.frames as usize,
            250.0,
            false,
        ),
        (
            "320x240 depth+ids+stairs",
            &perception,
            sensing,
            args.depth_frames as usize / 2,
            1000.0,
            true,
        ),
        (
            "  without occlusion culling",
            &perception,
            sensing,
            args.depth_frames as usize / 2,
            1000.0,
            false,
        ),
        (
            "160x120 depth only",
            &small,
            Layers::DEPTH,
            args.depth_frames as usize,
            2000.0,
            true,
        ),
    ] {
        let mut renderer = Renderer::new(camera);
        renderer.set_occlusion_culling(occlusion);
        for pose in &poses {
            renderer.render(&mesh, pose, layers);
        }
        let mut checksum = 0u64;
        let cpu0 = thread_cpu_seconds();
        let t = Instant::now();
        for i in 0..frames {
            let frame = renderer.render(&mesh, &poses[i % poses.len()], layers);
            checksum += frame.depth[frame.depth.len() / 2].to_bits() as u64 & 1;
        }
        let seconds = t.elapsed().as_secs_f64();
        let cpu = thread_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
        std::hint::black_box(checksum);
        figures.push(Figure {
            label,
            frames,
            seconds,
            cpu,
            target_fps: target,
        });
        if layers.rgb && occlusion {
            let frame = renderer.render(&mesh, &poses[0], layers);
            let ids = frame.instance.to_vec();
            let t = Instant::now();
            let n = 200;
            for _ in 0..n {
                instance_pixel_counts_into(&ids, &mut counts);
                std::hint::black_box(&counts);
            }
            count_ms = t.elapsed().as_secs_f64() * 1e3 / n as f64;
        }
    }
    for f in &figures {
        let wall_fps = f.frames as f64 / f.seconds;
        let fps = f.cpu.map_or(wall_fps, |c| f.frames as f64 / c);
        println!(
            "{:<28} {:>8.0} frames/s on one core ({:.3} ms/frame CPU; wall clock {:.0} frames/s; {} frames; target >= {:.0}: {})",
            f.label,
            fps,
            1e3 / fps,
            wall_fps,
            f.frames,
            f.target_fps,
            if fps >= f.target_fps { "met" } else { "MISSED" }
        );
    }
    println!("exact instance pixel counts of a 640x480 frame: {count_ms:.3} ms");
    println!("one thread; allocations per warmed frame are counted by tests/it/render_alloc.rs");
    Ok(())
}
