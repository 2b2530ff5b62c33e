//! One line of `DIR/episodes.jsonl` (`schemas/eval-episode.schema.json`):
//! the episode's record as `pigeon agent run` writes it, plus its VLM
//! figures and time. Lines are appended as episodes finish (so a run that
//! stops leaves the finished ones) and rewritten in the episodes file's
//! order when the run completes.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::calls::EpisodeCalls;
use crate::rollout::EpisodeRecord;

/// An evaluated episode.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalEpisode {
    #[serde(flatten)]
    pub record: EpisodeRecord,
    /// The episode's requests; absent in `pigeon agent run` records read by
    /// `pigeon eval compare`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vlm: Option<EpisodeCalls>,
    /// Wall-clock seconds the episode took (absent in `agent run` records).
    #[serde(default)]
    pub seconds: f64,
}

/// Read a JSONL file of episode records. A last line without its newline
/// (a run killed while writing it) is dropped when `tolerate_torn_tail`;
/// any other bad line is an error naming the file and line.
pub fn read_records(path: &Path, tolerate_torn_tail: bool) -> Result<Vec<EvalEpisode>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let complete = match text.rfind('\n') {
        _ if !tolerate_torn_tail => text.as_str(),
        Some(end) => &text[..=end],
        None => "",
    };
    let mut records = Vec::new();
    for (i, line) in complete.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: EvalEpisode = serde_json::from_str(line)
            .with_context(|| format!("{} line {}: not an episode record", path.display(), i + 1))?;
        records.push(record);
    }
    Ok(records)
}

/// Appends finished episodes to `DIR/episodes.jsonl`, one whole line per
/// write, flushed, so a killed run loses at most the line being written.
pub struct RecordLog {
    file: std::fs::File,
}

impl RecordLog {
    /// Open `path` for appending, first cutting a torn last line off.
    pub fn open(path: &Path) -> Result<RecordLog> {
        if path.exists() {
            let text = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
            let keep = text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            if keep < text.len() {
                let f = std::fs::OpenOptions::new()
                    .write(true)
                    .open(path)
                    .with_context(|| format!("opening {}", path.display()))?;
                f.set_len(keep as u64)
                    .with_context(|| format!("cutting a torn line off {}", path.display()))?;
            }
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        Ok(RecordLog { file })
    }

    /// Append one record.
    pub fn append(&mut self, record: &EvalEpisode) -> Result<()> {
        let mut line = serde_json::to_vec(record)?;
        line.push(b'\n');
        self.file.write_all(&line).context("appending an episode record")?;
        self.file.flush().context("appending an episode record")?;
        Ok(())
    }
}

/// Put `records` in the order of `ids` (the episodes file's order); every
/// record must be one of them, at most once.
pub fn in_order(mut records: Vec<EvalEpisode>, ids: &[String], path: &Path) -> Result<Vec<EvalEpisode>> {
    let position: std::collections::HashMap<&str, usize> =
        ids.iter().enumerate().map(|(i, id)| (id.as_str(), i)).collect();
    let mut seen = std::collections::HashSet::new();
    for r in &records {
        if !position.contains_key(r.record.episode_id.as_str()) {
            bail!(
                "{}: episode {} is not in the episodes file: this directory holds another run",
                path.display(),
                r.record.episode_id
            );
        }
        if !seen.insert(r.record.episode_id.clone()) {
            bail!("{}: episode {} is recorded twice", path.display(), r.record.episode_id);
        }
    }
    records.sort_by_key(|r| position[r.record.episode_id.as_str()]);
    Ok(records)
}
