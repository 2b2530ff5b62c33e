//! The deploy server runs on robots, where there is no ground truth: like
//! the agent (tests/it/agent_boundary.rs), no file under `src/deploy/` may
//! name ground truth, the scene's geometry, the simulator or the policies
//! that judge with ground truth. Comments are skipped.

const FORBIDDEN: &[&str] = &[
    "truth",
    "GroundTruth",
    "crate::sim",
    "sim::",
    "Judge",
    "Verifier",
    "OraclePolicy",
    "EpsilonPolicy",
    "SceneMesh",
    "scene::model",
    "scene::procedural",
    "scene::procthor",
];

#[test]
fn deploy_names_no_ground_truth_nor_the_simulator() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/src/deploy");
    let mut checked = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let code: String = source
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        let found: Vec<&&str> = FORBIDDEN.iter().filter(|w| code.contains(**w)).collect();
        assert!(found.is_empty(), "{}: names {found:?}", path.display());
        checked += 1;
    }
    assert!(checked >= 6, "only {checked} files under src/deploy");
}
