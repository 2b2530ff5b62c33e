//! Every command that takes a scene reads it with the one parser of
//! `cli/scene_input.rs`: `procedural:SEED` works wherever a scene file does
//! and gives the same output as that house saved to a file, and a scene that
//! cannot be read is said once, with the forms a scene argument takes.

use std::process::Command;

use pigeon::scene::native;
use pigeon::scene::procedural::{ProceduralConfig, generate};

fn pigeon(args: &[&str]) -> (bool, String, Vec<u8>) {
    let out = Command::new(env!("CARGO_BIN_EXE_pigeon"))
        .args(args)
        .output()
        .expect("run pigeon");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        out.stdout,
    )
}

const SEED: u64 = 3;

#[test]
fn cli_scene_args_procedural_seed_is_the_same_house_as_its_file_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let scene = generate(SEED, &ProceduralConfig::default());
    native::save(&scene, std::path::Path::new(&p("house.json"))).unwrap();
    let pose = pigeon::sim::render::viewpoints(&scene, 1, 1)[0];
    let pose_arg = format!("{},{},{}", pose.x, pose.y, pose.yaw.to_degrees());
    let floor = pose.floor.to_string();
    let procedural = format!("procedural:{SEED}");
    for (i, arg) in [p("house.json"), procedural].iter().enumerate() {
        let out: Vec<String> = ["render", "sheet", "bev"]
            .iter()
            .map(|what| p(&format!("{what}-{i}.png")))
            .collect();
        let commands: [Vec<&str>; 4] = [
            vec![
                "sim", "render", arg, "--pose", &pose_arg, "--floor", &floor, "--out", &out[0],
            ],
            vec!["sim", "sheet", arg, "--count", "2", "--out", &out[1]],
            vec!["scene", "bev", arg, "--out", &out[2]],
            vec!["scene", "stats", arg],
        ];
        for args in commands {
            let (ok, err, _) = pigeon(&args);
            assert!(ok, "{args:?}: {err}");
        }
    }
    for what in ["render", "sheet", "bev"] {
        let a = std::fs::read(p(&format!("{what}-0.png"))).unwrap();
        let b = std::fs::read(p(&format!("{what}-1.png"))).unwrap();
        assert!(a == b, "{what}: procedural:{SEED} and its file differ");
    }
    let (_, _, from_file) = pigeon(&["scene", "stats", &p("house.json")]);
    let (_, _, from_seed) = pigeon(&["scene", "stats", &format!("procedural:{SEED}")]);
    assert_eq!(from_file, from_seed);
}

#[test]
fn cli_scene_args_a_missing_scene_is_said_once_with_the_forms_it_may_take() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.png").to_string_lossy().into_owned();
    for args in [
        vec!["sim", "render", "/nonexistent.json", "--pose", "1,1,0", "--out", &out],
        vec!["sim", "sheet", "procedurl:3", "--out", &out],
        vec!["sim", "walk", "/nonexistent.json", "--actions", "F", "--out", &out],
        vec![
            "scene",
            "distance",
            "/nonexistent.json",
            "--category",
            "bed",
            "--from",
            "1,1",
        ],
    ] {
        let (ok, err, _) = pigeon(&args);
        assert!(!ok, "{args:?}");
        assert!(err.contains("cannot read scene"), "{args:?}: {err}");
        assert!(err.contains("procedural:SEED"), "{args:?}: {err}");
        assert_eq!(err.matches("No such file").count(), 1, "{args:?}: {err}");
    }
    let (ok, err, _) = pigeon(&["sim", "render", "procedural:x", "--pose", "1,1,0", "--out", &out]);
    assert!(!ok && err.contains("'x' is not a seed"), "{err}");
}

#[test]
fn cli_scene_args_a_bad_camera_file_names_the_file_and_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    let camera = dir.path().join("camera.toml");
    std::fs::write(&camera, "width = \"wide\"\n").unwrap();
    let camera = camera.to_string_lossy().into_owned();
    let out = dir.path().join("walk").to_string_lossy().into_owned();
    let (ok, err, _) = pigeon(&[
        "sim",
        "walk",
        "procedural:1",
        "--actions",
        "F",
        "--camera",
        &camera,
        "--out",
        &out,
    ]);
    assert!(!ok);
    assert!(err.contains(&format!("parsing camera {camera}")), "{err}");
    assert!(err.contains("invalid type"), "the TOML error is kept: {err}");
    std::fs::write(dir.path().join("camera.toml"), "width = 0\n").unwrap();
    let (ok, err, _) = pigeon(&[
        "sim",
        "walk",
        "procedural:1",
        "--actions",
        "F",
        "--camera",
        &camera,
        "--out",
        &out,
    ]);
    assert!(
        !ok && err.contains(&format!("{camera}: camera width/height must be")),
        "{err}"
    );
}
