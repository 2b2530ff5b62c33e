//! `pigeon sim render` and `pigeon sim sheet` end to end on the hand-built
//! house: the pictures have the camera's size and bad input fails with a
//! message naming what is wrong.

use crate::render_common;

use std::path::Path;
use std::process::Command;

fn pigeon(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_pigeon"))
        .args(args)
        .output()
        .expect("run pigeon");
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn write_house(dir: &Path) -> String {
    let path = dir.join("hand.json");
    std::fs::write(&path, serde_json::to_string(&render_common::hand_house()).unwrap()).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn render_cli_writes_rgb_depth_instances_and_panel() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_house(dir.path());
    let p = |name: &str| dir.path().join(name).to_string_lossy().into_owned();
    let (ok, err) = pigeon(&[
        "sim",
        "render",
        &scene,
        "--pose",
        "4.5,1.5,160",
        "--pitch",
        "-10",
        "--out",
        &p("rgb.png"),
        "--depth",
        &p("depth.png"),
        "--instances",
        &p("ids.png"),
        "--panel",
        &p("panel.png"),
    ]);
    assert!(ok, "{err}");
    for name in ["rgb.png", "depth.png", "ids.png"] {
        let img = image::open(dir.path().join(name)).unwrap();
        assert_eq!((img.width(), img.height()), (640, 480), "{name}");
    }
    let rgb = image::open(dir.path().join("rgb.png")).unwrap().to_rgb8();
    let distinct: std::collections::HashSet<_> = rgb.pixels().map(|p| p.0).collect();
    assert!(
        distinct.len() > 20,
        "a room view has many shades, got {}",
        distinct.len()
    );
    assert!(image::open(dir.path().join("panel.png")).unwrap().width() > 1200);
    // no temporary files left behind
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn render_cli_camera_toml_sets_the_size() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_house(dir.path());
    let cam = dir.path().join("cam.toml");
    std::fs::write(&cam, "width = 160\nheight = 120\nhfov_deg = 90.0\n").unwrap();
    let out = dir.path().join("small.png");
    let (ok, err) = pigeon(&[
        "sim",
        "render",
        &scene,
        "--pose",
        "8,2.5,-120",
        "--camera",
        cam.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (160, 120));
    std::fs::write(&cam, "width = 0\n").unwrap();
    let (ok, err) = pigeon(&[
        "sim",
        "render",
        &scene,
        "--pose",
        "8,2.5,0",
        "--camera",
        cam.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("width"), "{err}");
    std::fs::write(&cam, "widht = 10\n").unwrap();
    let (ok, err) = pigeon(&[
        "sim",
        "render",
        &scene,
        "--pose",
        "8,2.5,0",
        "--camera",
        cam.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("cam.toml") && err.contains("widht"), "{err}");
}

#[test]
fn render_cli_refuses_bad_input_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_house(dir.path());
    let out = dir.path().join("x.png");
    let out = out.to_str().unwrap();
    let (ok, err) = pigeon(&["sim", "render", &scene, "--pose", "1,2", "--out", out]);
    assert!(!ok && err.contains("--pose") && err.contains("X,Y,YAW"), "{err}");
    let (ok, err) = pigeon(&["sim", "render", &scene, "--pose", "1,b,3", "--out", out]);
    assert!(!ok && err.contains("Y") && err.contains("'b'"), "{err}");
    let (ok, err) = pigeon(&["sim", "render", &scene, "--pose", "1,2,3", "--floor", "4", "--out", out]);
    assert!(!ok && err.contains("--floor 4") && err.contains("2 floors"), "{err}");
    let missing = dir.path().join("missing.json");
    let (ok, err) = pigeon(&[
        "sim",
        "render",
        missing.to_str().unwrap(),
        "--pose",
        "1,2,3",
        "--out",
        out,
    ]);
    assert!(!ok && err.contains("missing.json"), "{err}");
    assert!(!Path::new(out).exists());
}

#[test]
fn render_cli_sheet_tiles_object_views() {
    let dir = tempfile::tempdir().unwrap();
    let scene = write_house(dir.path());
    let out = dir.path().join("sheet.png");
    let (ok, err) = pigeon(&[
        "sim",
        "sheet",
        &scene,
        "--objects",
        "--count",
        "8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let img = image::open(&out).unwrap();
    // 4 columns of 320-pixel tiles, 2 rows
    assert_eq!(img.width(), 4 * 326 + 6);
    assert!(img.height() > 2 * 240);
}
