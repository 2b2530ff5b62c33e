//! `pigeon eval offline`: the fast check between training steps. A
//! corpus's validation rows (their stored images and prompt, sent as they
//! are) go to the served model, and each reply is scored by the reward
//! engine against the row's target, exactly as in training: mean overall,
//! accuracy and format per task (`schemas/eval-offline.schema.json`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::dataset::{Manifest, ShardReader, Split};
use crate::policy::vlm::{VlmClient, VlmConfig, chat_body_encoded};
use crate::reward::{RewardConfig, parse_answer, score};

/// Version of the offline report.
pub const OFFLINE_FORMAT_VERSION: u32 = 1;

/// What to check.
pub struct OfflineRequest {
    pub corpus: PathBuf,
    pub split: Split,
    /// The served model (endpoint, model, sampling, retries, `max_in_flight`).
    pub vlm: VlmConfig,
    /// Rows to send, spread evenly over the split; all when `None`.
    pub samples: Option<usize>,
}

/// Mean scores of a group of rows.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scores {
    pub rows: u64,
    /// Rows whose request got no answer after the retries (scored as an
    /// empty reply: 0).
    pub failed: u64,
    pub overall: f64,
    pub accuracy: f64,
    pub format: f64,
}

/// The requests' figures.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OfflineCalls {
    pub calls: u64,
    pub answered: u64,
    pub retries: u64,
    pub mean_completion_tokens: Option<f64>,
    pub mean_answer_chars: Option<f64>,
    pub mean_latency_ms: Option<f64>,
}

/// `pigeon eval offline --out FILE`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OfflineReport {
    pub format_version: u32,
    pub corpus: String,
    pub split: String,
    pub model: String,
    pub endpoint: String,
    pub rows_in_split: u64,
    pub overall: Scores,
    pub per_task: BTreeMap<String, Scores>,
    pub calls: OfflineCalls,
    pub wall_seconds: f64,
}

/// One row to send.
struct Row {
    task: String,
    prompt: String,
    images: Vec<Vec<u8>>,
    answer: crate::reward::Answer,
}

/// One row's outcome.
struct Scored {
    task: String,
    score: crate::reward::Score,
    answered: bool,
    attempts: u32,
    tokens: Option<u64>,
    chars: usize,
    latency_ms: f64,
}

/// Run the check.
pub fn run(req: &OfflineRequest) -> Result<OfflineReport> {
    let started = Instant::now();
    let manifest = Manifest::read(&req.corpus)?;
    let shards: Vec<_> = manifest.shards.iter().filter(|s| s.split == req.split).collect();
    let total: u64 = shards.iter().map(|s| s.rows).sum();
    if total == 0 {
        bail!("{}: the corpus has no {} rows", req.corpus.display(), req.split);
    }
    let wanted = chosen(total, req.samples);
    let client = Arc::new(VlmClient::new(req.vlm.clone())?);
    super::run::check_endpoint(&client)?;
    let rows = read_rows(&req.corpus, &shards, manifest.layout, &wanted)?;

    let bar = ProgressBar::new(rows.len() as u64);
    if let Ok(style) = ProgressStyle::with_template("rows [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})") {
        bar.set_style(style);
    }
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Scored>>> = Mutex::new((0..rows.len()).map(|_| None).collect());
    let sum = Mutex::new((0.0f64, 0usize));
    let workers = (2 * client.config().max_in_flight).min(rows.len()).max(1);
    let reading = RewardConfig::default();
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some((at, row)) = rows.get(i) else { break };
                    let images: Vec<&[u8]> = row.images.iter().map(Vec::as_slice).collect();
                    let body = match chat_body_encoded(client.config(), &row.prompt, &images) {
                        Ok(b) => b,
                        Err(e) => {
                            failure.lock().expect("lock").get_or_insert(e.context(at.clone()));
                            break;
                        }
                    };
                    let scored = match client.complete(&body) {
                        Ok(c) => Scored {
                            task: row.task.clone(),
                            score: score(&c.text, &row.answer, &reading),
                            answered: true,
                            attempts: c.attempts,
                            tokens: c.completion_tokens,
                            chars: c.text.chars().count(),
                            latency_ms: c.latency.as_secs_f64() * 1e3,
                        },
                        Err(e) => {
                            tracing::warn!("{at}: no answer: {e}");
                            Scored {
                                task: row.task.clone(),
                                score: score("", &row.answer, &reading),
                                answered: false,
                                attempts: e.attempts(),
                                tokens: None,
                                chars: 0,
                                latency_ms: 0.0,
                            }
                        }
                    };
                    {
                        let mut s = sum.lock().expect("lock");
                        s.0 += scored.score.overall;
                        s.1 += 1;
                        bar.set_message(format!("mean overall {:.3}", s.0 / s.1 as f64));
                    }
                    results.lock().expect("lock")[i] = Some(scored);
                    bar.inc(1);
                }
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = failure.into_inner().expect("lock") {
        return Err(e);
    }
    let results: Vec<Scored> = results.into_inner().expect("lock").into_iter().flatten().collect();
    Ok(OfflineReport {
        format_version: OFFLINE_FORMAT_VERSION,
        corpus: req.corpus.display().to_string(),
        split: req.split.to_string(),
        model: req.vlm.model.clone(),
        endpoint: req.vlm.endpoint.clone(),
        rows_in_split: total,
        overall: scores(results.iter()),
        per_task: {
            let mut tasks: BTreeMap<String, Vec<&Scored>> = BTreeMap::new();
            for r in &results {
                tasks.entry(r.task.clone()).or_default().push(r);
            }
            tasks.into_iter().map(|(k, v)| (k, scores(v.into_iter()))).collect()
        },
        calls: calls(&results),
        wall_seconds: started.elapsed().as_secs_f64(),
    })
}

/// Row indices (over the split, in shard order) to send: `n` spread evenly
/// (the first of each stride), or all.
fn chosen(total: u64, samples: Option<usize>) -> Vec<u64> {
    match samples {
        Some(n) if (n as u64) < total => (0..n as u64).map(|k| k * total / n as u64).collect(),
        _ => (0..total).collect(),
    }
}

fn read_rows(
    corpus: &Path,
    shards: &[&crate::dataset::ShardInfo],
    layout: crate::dataset::Layout,
    wanted: &[u64],
) -> Result<Vec<(String, Row)>> {
    let wanted: std::collections::HashSet<u64> = wanted.iter().copied().collect();
    let mut rows = Vec::new();
    let mut offset = 0u64;
    for shard in shards {
        let path = corpus.join(&shard.file);
        let mut problem: Option<anyhow::Error> = None;
        ShardReader::open(&path, layout)?.for_each_row(|i, row| {
            if problem.is_some() || !wanted.contains(&(offset + i)) {
                return;
            }
            let at = format!("{} row {i}", path.display());
            let read = || -> Result<Row> {
                let task = row.task.clone().context("`task` is null")?;
                let prompt = row.prompt.clone().context("`prompt` is null")?;
                let answer_text = row.answer.as_deref().context("`answer` is null")?;
                let answer = parse_answer(answer_text).map_err(|e| anyhow::anyhow!("`answer`: {e}"))?;
                let images = row
                    .images
                    .clone()
                    .context("`images` is null")?
                    .into_iter()
                    .enumerate()
                    .map(|(k, b)| b.with_context(|| format!("`images[{k}].bytes` is null")))
                    .collect::<Result<Vec<_>>>()?;
                Ok(Row {
                    task,
                    prompt,
                    images,
                    answer,
                })
            };
            match read() {
                Ok(r) => rows.push((at, r)),
                Err(e) => problem = Some(e.context(format!("{at} (run `pigeon validate`)"))),
            }
        })?;
        if let Some(e) = problem {
            return Err(e);
        }
        offset += shard.rows;
    }
    Ok(rows)
}

fn scores<'a>(rows: impl Iterator<Item = &'a Scored>) -> Scores {
    let mut s = Scores::default();
    for r in rows {
        s.rows += 1;
        s.failed += u64::from(!r.answered);
        s.overall += r.score.overall;
        s.accuracy += r.score.accuracy;
        s.format += r.score.format;
    }
    if s.rows > 0 {
        let n = s.rows as f64;
        s.overall /= n;
        s.accuracy /= n;
        s.format /= n;
    }
    s
}

fn calls(results: &[Scored]) -> OfflineCalls {
    let answered: Vec<&Scored> = results.iter().filter(|r| r.answered).collect();
    let mean = |sum: f64, n: usize| (n > 0).then(|| sum / n as f64);
    let with_usage: Vec<u64> = answered.iter().filter_map(|r| r.tokens).collect();
    OfflineCalls {
        calls: results.len() as u64,
        answered: answered.len() as u64,
        retries: results.iter().map(|r| u64::from(r.attempts.saturating_sub(1))).sum(),
        mean_completion_tokens: mean(with_usage.iter().sum::<u64>() as f64, with_usage.len()),
        mean_answer_chars: mean(answered.iter().map(|r| r.chars as f64).sum(), answered.len()),
        mean_latency_ms: mean(answered.iter().map(|r| r.latency_ms).sum(), answered.len()),
    }
}

/// The report as a Markdown table.
pub fn markdown(r: &OfflineReport) -> String {
    use std::fmt::Write;
    let mut md = format!(
        "{} of {} {} rows of `{}`, model `{}`:\n\n| task | rows | overall | accuracy | format | no answer |\n| --- | ---: | ---: | ---: | ---: | ---: |\n",
        r.overall.rows, r.rows_in_split, r.split, r.corpus, r.model
    );
    let mut line = |name: &str, s: &Scores| {
        let _ = writeln!(
            md,
            "| {name} | {} | {:.3} | {:.3} | {:.3} | {} |",
            s.rows, s.overall, s.accuracy, s.format, s.failed
        );
    };
    for (task, s) in &r.per_task {
        line(task, s);
    }
    line("**all**", &r.overall);
    md
}

#[cfg(test)]
mod tests {
    use super::chosen;

    #[test]
    fn samples_are_spread_over_the_split() {
        assert_eq!(chosen(10, Some(3)), vec![0, 3, 6]);
        assert_eq!(chosen(4, Some(10)), vec![0, 1, 2, 3]);
        assert_eq!(chosen(5, None), vec![0, 1, 2, 3, 4]);
    }
}
