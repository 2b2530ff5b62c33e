//! `pigeon eval compare DIR...`: runs side by side in one Markdown table,
//! a column per run. Reads `pigeon eval` directories (`report.json`) and
//! `pigeon agent run` directories (`summary.json` beside `episodes.jsonl`,
//! whose records give the same report, intervals included), so a checkpoint
//! sits beside its base model and the `oracle` and `random` policies.

use std::collections::BTreeSet;
use std::fmt::Write;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::Value;

use super::markdown::{interval, maybe};
use super::record::read_records;
use super::report::{REPORT_FORMAT_VERSION, Report, RunInfo};

/// The report of a run directory of either kind.
pub fn load(dir: &Path, resamples: u32, seed: u64) -> Result<Report> {
    let report = dir.join("report.json");
    if report.exists() {
        let text = std::fs::read_to_string(&report).with_context(|| format!("reading {}", report.display()))?;
        let v: Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", report.display()))?;
        if let Some(version) = v.get("format_version").and_then(Value::as_u64)
            && version > u64::from(REPORT_FORMAT_VERSION)
        {
            bail!(
                "{}: format_version {version} is newer than this pigeon reads ({REPORT_FORMAT_VERSION})",
                report.display()
            );
        }
        return serde_json::from_value(v).with_context(|| format!("{}: not a pigeon eval report", report.display()));
    }
    let summary = dir.join("summary.json");
    if !summary.exists() {
        bail!(
            "{}: holds neither report.json (pigeon eval) nor summary.json (pigeon agent run)",
            dir.display()
        );
    }
    let text = std::fs::read_to_string(&summary).with_context(|| format!("reading {}", summary.display()))?;
    let v: Value = serde_json::from_str(&text).with_context(|| format!("{}: not JSON", summary.display()))?;
    let policy = v
        .get("policy")
        .and_then(Value::as_str)
        .with_context(|| format!("{}: no `policy`: not a pigeon agent run summary", summary.display()))?;
    let run_seed = v.get("seed").and_then(Value::as_u64).unwrap_or(0);
    let episodes = dir.join("episodes.jsonl");
    if !episodes.exists() {
        bail!(
            "{}: summary.json has no episodes.jsonl beside it (the intervals are computed per episode)",
            dir.display()
        );
    }
    let records = read_records(&episodes, false)?;
    let info = RunInfo {
        policy: policy.to_string(),
        model: None,
        endpoint: None,
        episodes_file: None,
        seed: run_seed,
        top_logprobs: None,
    };
    Ok(Report::build(info, &records, resamples, seed, None))
}

/// The side-by-side table of `runs` (name, report).
pub fn table(runs: &[(String, Report)]) -> String {
    let mut md = String::new();
    let _ = write!(md, "| |");
    for (name, _) in runs {
        let _ = write!(md, " {name} |");
    }
    let _ = write!(md, "\n| --- |");
    for _ in runs {
        let _ = write!(md, " --- |");
    }
    md.push('\n');
    let mut row = |label: &str, cell: &dyn Fn(&Report) -> String| {
        let _ = write!(md, "| {label} |");
        for (_, r) in runs {
            let _ = write!(md, " {} |", cell(r));
        }
        md.push('\n');
    };
    row("policy", &|r| match &r.run.model {
        Some(m) => format!("{} `{m}`", r.run.policy),
        None => r.run.policy.clone(),
    });
    row("episodes", &|r| r.overall.episodes.to_string());
    row("episode set", &|r| format!("`{}`", r.episode_set));
    row("SR", &|r| interval(&r.overall.success_rate));
    row("SPL", &|r| interval(&r.overall.spl));
    row("SoftSPL", &|r| interval(&r.overall.soft_spl));
    row("DTG (m)", &|r| {
        r.overall.distance_to_goal.as_ref().map_or("–".into(), interval)
    });
    row("policy calls / episode", &|r| {
        format!("{:.2}", r.overall.calls_per_episode)
    });
    row("#Out=0", &|r| {
        r.calls
            .as_ref()
            .map_or("–".into(), |c| format!("{} / {}", c.answered_zero, c.selections))
    });
    row("#Unconf.", &|r| {
        r.calls.as_ref().map_or("–".into(), |c| {
            format!("{} / {}", c.answered_unconfirmed, c.confirmations)
        })
    });
    row("unreadable replies", &|r| {
        r.calls
            .as_ref()
            .map_or("–".into(), |c| format!("{} / {}", c.unreadable, c.calls))
    });
    row("mean response tokens", &|r| {
        maybe(r.calls.as_ref().and_then(|c| c.mean_completion_tokens), 1)
    });
    row("mean token entropy (nats)", &|r| {
        maybe(r.calls.as_ref().and_then(|c| c.mean_token_entropy), 4)
    });
    row("mean response chars", &|r| {
        maybe(r.calls.as_ref().and_then(|c| c.mean_answer_chars), 1)
    });
    row("mean latency (ms)", &|r| {
        maybe(r.calls.as_ref().and_then(|c| c.mean_latency_ms), 1)
    });
    row("wall time (s)", &|r| {
        maybe(r.timing.as_ref().map(|t| t.wall_seconds), 1)
    });
    let categories: BTreeSet<&String> = runs.iter().flat_map(|(_, r)| r.per_category.keys()).collect();
    for c in categories {
        row(&format!("SR {c}"), &|r| {
            r.per_category.get(c).map_or("–".into(), |g| {
                format!("{} (n={})", interval(&g.success_rate), g.episodes)
            })
        });
        row(&format!("SPL {c}"), &|r| {
            r.per_category.get(c).map_or("–".into(), |g| interval(&g.spl))
        });
    }
    let sets: BTreeSet<&str> = runs.iter().map(|(_, r)| r.episode_set.as_str()).collect();
    if sets.len() > 1 {
        md.push_str("\nNote: the runs were not all on the same episodes (their episode sets differ).\n");
    }
    md
}
