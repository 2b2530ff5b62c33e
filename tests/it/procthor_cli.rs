//! `pigeon scene import-procthor` end to end on the hand-written fixtures.

use std::path::{Path, PathBuf};
use std::process::Command;

use pigeon::scene::Scene;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("datasets/procthor-fixtures")
}

fn import(houses: &str, out: &Path, extra: &[&str]) -> (bool, serde_json::Value, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_pigeon"))
        .args(["scene", "import-procthor"])
        .arg(fixtures().join(houses))
        .arg("--asset-db")
        .arg(fixtures().join("test-asset-database.json"))
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .expect("run pigeon");
    let stdout = String::from_utf8(output.stdout).unwrap();
    let summary = serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("summary is not JSON ({e}): {stdout}"));
    (
        output.status.success(),
        summary,
        String::from_utf8(output.stderr).unwrap(),
    )
}

fn files(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn procthor_import_writes_one_scene_per_house() {
    let out = tempfile::tempdir().unwrap();
    let (ok, summary, stderr) = import("houses.jsonl.gz", out.path(), &[]);
    assert!(ok, "{stderr}");
    assert_eq!(files(out.path()), ["houses-0.json", "houses-1.json", "houses-2.json"]);
    assert_eq!(summary["imported"], 3);
    assert_eq!(summary["failed"], 0);
    let four = &summary["scenes"][2];
    assert_eq!(four["rooms"], 4);
    assert_eq!(four["doors"], 4);
    assert_eq!(four["windows"], 2);
    assert_eq!(four["objects"], 29);
    let text = std::fs::read_to_string(out.path().join("houses-2.json")).unwrap();
    let scene: Scene = serde_json::from_str(&text).unwrap();
    assert_eq!(scene.id, "houses-2");
    assert_eq!(scene.floors[0].rooms.len(), 4);
}

#[test]
fn procthor_import_stops_at_the_first_bad_house_without_keep_going() {
    let out = tempfile::tempdir().unwrap();
    let (ok, summary, stderr) = import("broken/mixed.jsonl.gz", out.path(), &[]);
    assert!(!ok);
    assert!(
        stderr.contains("mixed.jsonl.gz") && stderr.contains("house #1") && stderr.contains("objects[2].assetId"),
        "{stderr}"
    );
    assert!(stderr.contains("--keep-going"), "{stderr}");
    // the house before it was written; nothing for the bad one, no temporary files
    assert_eq!(files(out.path()), ["mixed-0.json"]);
    assert_eq!(summary["errors"][0]["house_index"], 1);
}

#[test]
fn procthor_import_keep_going_loads_the_good_houses_and_lists_the_bad() {
    let out = tempfile::tempdir().unwrap();
    let (ok, summary, stderr) = import("broken/mixed.jsonl.gz", out.path(), &["--keep-going"]);
    assert!(!ok, "a bad house still makes the exit code non-zero");
    assert!(stderr.contains("3 of 6 houses failed"), "{stderr}");
    assert_eq!(files(out.path()), ["mixed-0.json", "mixed-2.json", "mixed-4.json"]);
    let errors = summary["errors"].as_array().unwrap();
    let where_: Vec<_> = errors
        .iter()
        .map(|e| {
            (
                e["house_index"].as_u64().unwrap(),
                e["field"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(where_[0], (1, "objects[2].assetId".to_string()));
    assert_eq!(where_[1], (3, "doors[0].wall0".to_string()));
    assert_eq!(where_[2].0, 5);
    assert!(
        errors[2]["message"].as_str().unwrap().contains("EOF"),
        "{}",
        errors[2]["message"]
    );
}

#[test]
fn procthor_import_without_an_asset_database_says_how_to_get_one() {
    let out = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_pigeon"))
        .args(["scene", "import-procthor"])
        .arg(fixtures().join("rect_room.json"))
        .arg("--out")
        .arg(out.path())
        .env_remove("PIGEON_PROCTHOR_ASSET_DB")
        .env_remove("VIRTUAL_ENV")
        .env("PATH", "/nonexistent")
        .current_dir(out.path())
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8(output.stderr).unwrap();
    assert!(
        stderr.contains("pip install --no-deps procthor==0.0.1.dev2") && stderr.contains("--asset-db"),
        "{stderr}"
    );
}
