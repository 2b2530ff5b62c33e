//! `--log` takes env-filter directives; a typo is an error naming it, not a
//! silent filter that hides every log line.

use std::process::Command;

fn pigeon(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_pigeon")).args(args).output().unwrap()
}

#[test]
fn cli_log_typo_is_an_error_naming_the_directive() {
    let out = pigeon(&["--log", "bogus", "scene", "stats", "/nonexistent.json"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("'bogus'") && err.contains("level"), "{err}");
    assert!(!err.contains("cannot read scene"), "the command must not run: {err}");
}

#[test]
fn cli_log_levels_and_targets_pass() {
    for filter in ["debug", "pigeon=debug,info", "WARN", "tower_http=trace"] {
        let out = pigeon(&["--log", filter, "scene", "stats", "/nonexistent.json"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("cannot read scene"), "{filter}: {err}");
        // the cause is said once
        assert_eq!(err.matches("No such file").count(), 1, "{err}");
    }
}
