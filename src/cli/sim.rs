//! `pigeon sim ...`: look through the simulator's camera.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use super::scene_input::load_scene;
use crate::scene::Scene;
use crate::sim::render::{Camera, Layers, Pose, Renderer, SceneMesh, picture};

/// Simulator commands.
#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// Render one first-person frame (RGB, and optionally depth and instance
    /// pictures) of a scene from a pose.
    Render(RenderArgs),
    /// Walk a list of actions (forward, turn, look, stop) through a scene:
    /// one RGB PNG per step, a JSONL log of poses and collisions, and the
    /// episode's metrics (success, SPL, SoftSPL, distance to goal) with
    /// --goal.
    Walk(super::sim_walk::WalkArgs),
    /// Render a spread of viewpoints over a scene into one captioned contact
    /// sheet, to see at a glance how its rooms and objects read.
    Sheet(SheetArgs),
}

/// Arguments of `pigeon sim sheet`.
#[derive(Debug, Args)]
pub struct SheetArgs {
    /// Scene: a native JSON file or `procedural:SEED`.
    pub scene: String,
    /// Where to write the sheet PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Number of frames.
    #[arg(long, default_value_t = 12)]
    pub count: usize,
    /// Frames per row.
    #[arg(long, default_value_t = 4)]
    pub columns: usize,
    /// Seed of the viewpoints.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Show the depth picture instead of RGB.
    #[arg(long)]
    pub depth: bool,
    /// Look at objects instead of across rooms: one view per object category
    /// present (goal categories first), then further objects.
    #[arg(long, conflicts_with = "walk")]
    pub objects: bool,
    /// Show a short walk instead: from the first viewpoint, 0.5 m forward per
    /// frame along clear floor, turning where the way is blocked.
    #[arg(long)]
    pub walk: bool,
    /// Camera settings as TOML (see `sim render --camera`).
    #[arg(long)]
    pub camera: Option<PathBuf>,
}

/// Arguments of `pigeon sim render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Scene: a native JSON file or `procedural:SEED`.
    pub scene: String,
    /// Agent pose `X,Y,YAW`: plan metres and yaw in degrees, counter-clockwise
    /// from +x (e.g. `2.5,1.0,90`).
    #[arg(long, allow_hyphen_values = true)]
    pub pose: String,
    /// Floor index the agent stands on; the camera height is taken from the
    /// floor's elevation (or the stair height when standing on a stair).
    #[arg(long, default_value_t = 0)]
    pub floor: usize,
    /// Look up (positive) or down, degrees.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub pitch: f32,
    /// Camera settings as TOML (fields of `Camera`: width, height, hfov_deg,
    /// height_m, pitch_deg, near, far); unset fields keep the defaults (docs/rendering.md).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Where to write the RGB PNG.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write depth as a turbo-coloured PNG (0 m blue to 5 m red, no
    /// surface black).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Also write instance ids as a PNG, one hashed colour per object, black
    /// for structure.
    #[arg(long)]
    pub instances: Option<PathBuf>,
    /// Also write the three pictures side by side, captioned, as one PNG.
    #[arg(long)]
    pub panel: Option<PathBuf>,
}

/// Run a simulator command.
pub fn run(command: SimCommand) -> Result<()> {
    match command {
        SimCommand::Render(args) => render(&args),
        SimCommand::Walk(args) => super::sim_walk::walk(&args),
        SimCommand::Sheet(args) => sheet(&args),
    }
}

/// Read camera settings from TOML, defaults for what the file leaves out.
pub fn load_camera(path: Option<&Path>) -> Result<Camera> {
    let camera = match path {
        None => Camera::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading camera {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("parsing camera {}", p.display()))?
        }
    };
    // `validate` says what is wrong as a String: there is no cause to keep.
    camera.validate().map_err(|e| match path {
        Some(p) => anyhow::anyhow!("{}: {e}", p.display()),
        None => anyhow::anyhow!("default camera: {e}"),
    })?;
    Ok(camera)
}

fn parse_pose(text: &str) -> Result<(f32, f32, f32)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        bail!("--pose wants X,Y,YAW (metres, metres, degrees), got '{text}'");
    }
    let num = |i: usize, what: &str| -> Result<f32> {
        let v: f32 = parts[i]
            .parse()
            .with_context(|| format!("--pose {what} '{}' is not a number", parts[i]))?;
        if !v.is_finite() {
            bail!("--pose {what} must be finite");
        }
        Ok(v)
    };
    Ok((num(0, "X")?, num(1, "Y")?, num(2, "YAW")?))
}

fn render(args: &RenderArgs) -> Result<()> {
    let scene = load_scene(&args.scene)?;
    let camera = load_camera(args.camera.as_deref())?;
    let (x, y, yaw_deg) = parse_pose(&args.pose)?;
    let mut pose = Pose::standing(&scene, args.floor, x, y, yaw_deg.to_radians()).with_context(|| {
        format!(
            "--floor {} does not exist in {} ({} floors)",
            args.floor,
            args.scene,
            scene.floors.len()
        )
    })?;
    pose.pitch = args.pitch.to_radians();
    let mesh = SceneMesh::build(&scene);
    let mut renderer = Renderer::new(&camera);
    let frame = renderer.render(&mesh, &pose, Layers::ALL);
    picture::save_png(&picture::rgb_image(&frame)?, &args.out)?;
    if let Some(path) = &args.depth {
        picture::save_png(
            &picture::depth_image(frame.width, frame.height, frame.depth, 5.0)?,
            path,
        )?;
    }
    if let Some(path) = &args.instances {
        picture::save_png(
            &picture::instance_image(frame.width, frame.height, frame.instance)?,
            path,
        )?;
    }
    if let Some(path) = &args.panel {
        let objects = crate::sim::render::instance_pixel_counts(frame.instance).len();
        let tiles = [
            (picture::rgb_image(&frame)?, format!("RGB  {}", args.pose)),
            (
                picture::depth_image(frame.width, frame.height, frame.depth, 5.0)?,
                "depth 0-5 m (turbo)".to_string(),
            ),
            (
                picture::instance_image(frame.width, frame.height, frame.instance)?,
                format!("instance ids ({objects} objects)"),
            ),
        ];
        picture::save_png(&picture::contact_sheet(&tiles, 3, 400)?, path)?;
    }
    Ok(())
}

fn sheet(args: &SheetArgs) -> Result<()> {
    let scene = load_scene(&args.scene)?;
    let camera = load_camera(args.camera.as_deref())?;
    let poses = if args.objects {
        object_poses(&scene, args.count)
    } else if args.walk {
        let start = crate::sim::render::viewpoints(&scene, 1, args.seed);
        start
            .first()
            .map(|&p| crate::sim::render::wander(&scene, p, args.count, 0.5))
            .unwrap_or_default()
    } else {
        crate::sim::render::viewpoints(&scene, args.count, args.seed)
    };
    if poses.is_empty() {
        bail!("{} has no clear floor to stand on", args.scene);
    }
    let looked_at: std::collections::HashMap<_, _> = if args.objects {
        scene
            .objects()
            .enumerate()
            .filter_map(|(i, (_, o))| {
                crate::sim::render::looking_at(&scene, i).map(|p| (pose_key(&p), o.category.name()))
            })
            .collect()
    } else {
        Default::default()
    };
    let mesh = SceneMesh::build(&scene);
    let mut renderer = Renderer::new(&camera);
    let mut tiles = Vec::with_capacity(poses.len());
    for pose in &poses {
        let frame = renderer.render(&mesh, pose, Layers::RGB_DEPTH);
        let img = if args.depth {
            picture::depth_image(frame.width, frame.height, frame.depth, 5.0)?
        } else {
            picture::rgb_image(&frame)?
        };
        let room = scene.floors[pose.floor]
            .rooms
            .iter()
            .find(|r| crate::sim::render::room_contains(&r.polygon, [pose.x, pose.y]))
            .map(|r| r.room_type.name())
            .unwrap_or("outside");
        let caption = format!(
            "f{} {}{} ({:.1}, {:.1}) {:.0}\u{b0}",
            pose.floor,
            room,
            looked_at
                .get(&pose_key(pose))
                .map(|c| format!(": {c}"))
                .unwrap_or_default(),
            pose.x,
            pose.y,
            (pose.yaw.to_degrees() + 540.0).rem_euclid(360.0) - 180.0
        );
        tiles.push((img, caption));
    }
    let sheet = picture::contact_sheet(&tiles, args.columns, 320)?;
    picture::save_png(&sheet, &args.out)
}

fn pose_key(p: &Pose) -> [u32; 3] {
    [p.x.to_bits(), p.y.to_bits(), p.yaw.to_bits()]
}

/// Views of objects: one per category present (the HM3D goals first), then
/// the remaining objects in scene order, up to `count`.
fn object_poses(scene: &Scene, count: usize) -> Vec<Pose> {
    use crate::scene::HM3D_GOALS;
    let objects: Vec<_> = scene.objects().map(|(_, o)| o.category).collect();
    let mut order: Vec<usize> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    let goal_rank = |c| HM3D_GOALS.iter().position(|&g| g == c).unwrap_or(HM3D_GOALS.len());
    let mut firsts: Vec<usize> = (0..objects.len()).filter(|&i| seen.insert(objects[i])).collect();
    firsts.sort_by_key(|&i| goal_rank(objects[i]));
    order.extend(&firsts);
    order.extend((0..objects.len()).filter(|i| !firsts.contains(i)));
    order
        .into_iter()
        .filter_map(|i| crate::sim::render::looking_at(scene, i))
        .take(count)
        .collect()
}
