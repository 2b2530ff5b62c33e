//! `DIR/report.md`: the report for a person, tables in Markdown.

use std::fmt::Write;

use super::report::{Group, Report};
use super::stats::Interval;

/// `0.620 [0.482, 0.741]`.
pub fn interval(i: &Interval) -> String {
    format!("{:.3} [{:.3}, {:.3}]", i.value, i.low, i.high)
}

/// An optional number, `–` when absent.
pub fn maybe(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".to_string(), |v| format!("{v:.digits$}"))
}

/// The whole report as Markdown.
pub fn render(report: &Report) -> String {
    let mut md = String::new();
    let run = &report.run;
    let title = run.model.as_deref().unwrap_or(run.policy.as_str());
    let _ = writeln!(md, "# Evaluation: {title}\n");
    let _ = writeln!(
        md,
        "{} episodes{}, policy `{}`{}, seed {}; episode set `{}`.\n",
        report.overall.episodes,
        run.episodes_file
            .as_deref()
            .map_or(String::new(), |f| format!(" from `{f}`")),
        run.policy,
        run.endpoint
            .as_deref()
            .map_or(String::new(), |e| format!(" behind {e}")),
        run.seed,
        report.episode_set
    );
    let m = &report.intervals;
    let _ = writeln!(
        md,
        "Intervals are {:.0} %: Wilson's score interval for the success rate, a percentile bootstrap of the mean ({} resamples, seed {}) for SPL, SoftSPL and distance to goal (DTG, metres, over episodes that can still reach the goal).\n",
        m.confidence * 100.0,
        m.bootstrap_resamples,
        m.bootstrap_seed
    );
    let _ = writeln!(md, "![SR and SPL per goal category](report.png)\n");

    let _ = writeln!(md, "## Navigation\n");
    let _ = writeln!(md, "| group | episodes | SR | SPL | SoftSPL | DTG (m) |");
    let _ = writeln!(md, "| --- | ---: | --- | --- | --- | --- |");
    let mut rows: Vec<(String, &Group)> = vec![("**overall**".to_string(), &report.overall)];
    rows.extend(report.per_category.iter().map(|(k, g)| (k.clone(), g)));
    rows.extend(report.per_floor_kind.iter().map(|(k, g)| (format!("*{k}*"), g)));
    for (name, g) in &rows {
        let _ = writeln!(
            md,
            "| {name} | {} | {} | {} | {} | {} |",
            g.episodes,
            interval(&g.success_rate),
            interval(&g.spl),
            interval(&g.soft_spl),
            g.distance_to_goal.as_ref().map_or("–".to_string(), interval),
        );
    }

    let mut tasks: Vec<&String> = report.overall.calls_per_episode_by_task.keys().collect();
    tasks.sort();
    let _ = writeln!(md, "\n## Policy calls per episode\n");
    let _ = write!(md, "| group | all |");
    for t in &tasks {
        let _ = write!(md, " {t} |");
    }
    let _ = write!(md, "\n| --- | ---: |");
    for _ in &tasks {
        let _ = write!(md, " ---: |");
    }
    md.push('\n');
    for (name, g) in &rows {
        let _ = write!(md, "| {name} | {:.2} |", g.calls_per_episode);
        for t in &tasks {
            let _ = write!(
                md,
                " {:.2} |",
                g.calls_per_episode_by_task.get(*t).copied().unwrap_or(0.0)
            );
        }
        md.push('\n');
    }

    if let Some(c) = &report.calls {
        let _ = writeln!(md, "\n## The model's replies\n");
        let _ = writeln!(md, "| figure | value |");
        let _ = writeln!(md, "| --- | ---: |");
        let entropy_label = match report.run.top_logprobs {
            Some(k) => format!("mean token entropy (nats; top {k} + the rest)"),
            None => "mean token entropy (nats)".to_string(),
        };
        let rows = [
            ("calls", c.calls.to_string()),
            ("answered", c.answered.to_string()),
            ("failed (no answer after retries)", c.failed.to_string()),
            ("retries", c.retries.to_string()),
            ("unreadable replies (failed included)", c.unreadable.to_string()),
            (
                "#Out=0 (selections answered 0)",
                format!("{} of {}", c.answered_zero, c.selections),
            ),
            (
                "#Unconf. (confirmations answered Unconfirmed)",
                format!("{} of {}", c.answered_unconfirmed, c.confirmations),
            ),
            ("mean response tokens (`usage`)", maybe(c.mean_completion_tokens, 1)),
            (
                entropy_label.as_str(),
                format!(
                    "{} ({} answers)",
                    maybe(c.mean_token_entropy, 4),
                    c.answers_with_logprobs
                ),
            ),
            (
                "token entropy, all tokens pooled (nats)",
                maybe(c.pooled_token_entropy, 4),
            ),
            ("mean response characters", maybe(c.mean_answer_chars, 1)),
            ("mean latency per call (ms)", maybe(c.mean_latency_ms, 1)),
        ];
        for (k, v) in rows {
            let _ = writeln!(md, "| {k} | {v} |");
        }
        if !c.unreadable_by_task.is_empty() {
            let by: Vec<String> = c.unreadable_by_task.iter().map(|(k, v)| format!("{k} {v}")).collect();
            let _ = writeln!(md, "\nUnreadable by task: {}.", by.join(", "));
        }
    }
    if let Some(t) = &report.timing {
        let _ = writeln!(md, "\n## Time\n");
        let _ = writeln!(
            md,
            "Wall time {:.1} s ({} episodes finished by earlier invocations); {:.1} s inside episodes in all. \
             {} episodes at once, at most {} requests in flight: {:.2} in flight on average, {} at most.",
            t.wall_seconds,
            t.resumed_episodes,
            t.episode_seconds,
            t.episodes_in_flight,
            t.max_in_flight,
            t.mean_calls_in_flight,
            t.peak_calls_in_flight
        );
    }
    md
}
