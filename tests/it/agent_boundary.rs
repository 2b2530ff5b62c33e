//! The agent sees only what a robot sees (docs/agent.md): no file under
//! `src/agent/` may name ground truth, the scene's geometry, the simulator
//! or the policies (which hold ground truth). Comments are not code and are
//! skipped; everything else, strings included, is checked.

use std::path::{Path, PathBuf};

/// Words that reach ground truth or the world behind the observations.
const FORBIDDEN: &[&str] = &[
    "truth",
    "GroundTruth",
    "Scene",
    "scene::model",
    "scene::geometry",
    "scene::procedural",
    "scene::procthor",
    "sim::",
    "crate::sim",
    "crate::policy",
    "crate::dataset",
    "Renderer",
    "SceneMesh",
    "instance",
    "Judge",
    "Verifier",
];

/// The things of `scene` the agent may name: the category table and the
/// look-alike table (data a robot holds as well, not the world).
const ALLOWED_SCENE_USE: &[&str] = &["crate::scene::Category", "crate::scene::lookalikes::"];

fn code_of(source: &str) -> String {
    source
        .lines()
        .map(|line| match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn violations(source: &str) -> Vec<String> {
    let code = code_of(source);
    let mut found: Vec<String> = FORBIDDEN
        .iter()
        .filter(|w| code.contains(**w))
        .map(|w| w.to_string())
        .collect();
    for (i, _) in code.match_indices("scene::") {
        let from = &code[i.saturating_sub(7)..];
        if !ALLOWED_SCENE_USE.iter().any(|a| from.starts_with(a)) {
            found.push(format!("scene:: at byte {i}"));
        }
    }
    found
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn agent_files_name_no_ground_truth_nor_scene_geometry() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/agent");
    let mut files = Vec::new();
    rust_files(&dir, &mut files);
    assert!(files.len() >= 3, "expected the agent's files under {}", dir.display());
    let mut bad = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for v in violations(&text) {
            bad.push(format!("{}: names `{v}`", file.display()));
        }
    }
    assert!(
        bad.is_empty(),
        "the agent must see only observations:\n{}",
        bad.join("\n")
    );
}

#[test]
fn agent_boundary_check_catches_what_it_is_meant_to() {
    assert!(violations("use crate::truth::GroundTruth;").len() >= 2);
    assert!(!violations("use crate::sim::render::Renderer;").is_empty());
    assert!(!violations("fn f(s: &crate::scene::Scene) {}").is_empty());
    assert!(!violations("let ids = frame.instance;").is_empty());
    assert!(violations("use crate::scene::Category; // ground truth never").is_empty());
    assert!(violations("/// Uses no ground truth\nfn f() {}").is_empty());
}
