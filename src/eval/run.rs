//! `pigeon eval`: held-out episodes played by the agent with a served VLM
//! answering its decisions, many episodes at once so the endpoint sets the
//! pace; finished episodes are appended to `DIR/episodes.jsonl` as they end,
//! so a run that stops (the endpoint died, the job was killed) is completed
//! by `--resume`; at the end `report.json`, `report.md` and `report.png`.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use super::config::EvalConfig;
use super::policy::EvalPolicy;
use super::record::{EvalEpisode, RecordLog, in_order, read_records};
use super::recording::{Recorder, RecordingObserver};
use super::report::{Report, RunInfo, Timing};
use crate::agent::AgentConfig;
use crate::agent::prompts::Prompts;
use crate::policy::vlm::{VlmClient, VlmPolicy};
use crate::rollout::{LoadedScene, NoObserver, episode_scene, load_scenes, run_episode, seeded};
use crate::scene::Scene;
use crate::sim::episode::{Episode, read_episodes, write_jsonl_atomically};
use crate::sim::{Env, EnvConfig};

/// Version of `DIR/run.json`.
pub const RUN_FORMAT_VERSION: u32 = 1;

/// How often the requests in flight are sampled.
const SAMPLE_EVERY: Duration = Duration::from_millis(50);

/// What a run is (`DIR/run.json`, `schemas/eval-run.schema.json`): written
/// before the first episode, checked by `--resume` so finished episodes are
/// only ever completed by the same run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunIdentity {
    pub format_version: u32,
    pub episodes_file: String,
    /// SHA-256 of the episodes file's bytes.
    pub episodes_sha256: String,
    pub episodes: usize,
    pub model: String,
    pub endpoint: String,
    pub seed: u64,
}

/// Everything a run needs.
pub struct EvalRequest<'a> {
    pub episodes_path: PathBuf,
    pub out: PathBuf,
    /// The config with the command line's flags applied.
    pub config: EvalConfig,
    pub agent: AgentConfig,
    pub prompts: Prompts,
    pub env: EnvConfig,
    pub seed: u64,
    /// Write one MCAP recording per episode into `DIR/recordings/`.
    pub record: bool,
    pub resume: bool,
    /// Turns a `scene_path` into a scene.
    pub load_scene: &'a (dyn Fn(&str) -> Result<Scene> + Sync),
}

/// What a finished run gives back.
pub struct EvalOutcome {
    pub report: Report,
    /// Requests in flight, sampled every 50 ms while episodes ran, each
    /// with whether every episode had started by then (the run's tail, when
    /// fewer episodes than workers are left).
    pub in_flight_samples: Vec<(usize, bool)>,
    /// Episodes played by this invocation.
    pub played: usize,
}

/// Where a run writes.
pub struct RunDir {
    pub dir: PathBuf,
}

impl RunDir {
    pub fn identity(&self) -> PathBuf {
        self.dir.join("run.json")
    }
    pub fn episodes(&self) -> PathBuf {
        self.dir.join("episodes.jsonl")
    }
    pub fn report_json(&self) -> PathBuf {
        self.dir.join("report.json")
    }
    pub fn recordings(&self) -> PathBuf {
        self.dir.join("recordings")
    }
}

/// Run the evaluation.
pub fn run(req: EvalRequest) -> Result<EvalOutcome> {
    let started = Instant::now();
    let episodes = read_episodes(&req.episodes_path)?;
    if episodes.is_empty() {
        bail!("{}: holds no episodes", req.episodes_path.display());
    }
    let mut ids = HashSet::new();
    for e in &episodes {
        if !ids.insert(e.episode_id.as_str()) {
            bail!(
                "{}: episode id {} appears twice (resuming needs unique ids)",
                req.episodes_path.display(),
                e.episode_id
            );
        }
    }
    let dir = RunDir { dir: req.out.clone() };
    let identity = RunIdentity {
        format_version: RUN_FORMAT_VERSION,
        episodes_file: req.episodes_path.display().to_string(),
        episodes_sha256: sha256_file(&req.episodes_path)?,
        episodes: episodes.len(),
        model: req.config.vlm.model.clone(),
        endpoint: req.config.vlm.endpoint.clone(),
        seed: req.seed,
    };
    check_dir(&dir, &identity, req.resume)?;

    // the endpoint first: a server that is down costs a clear error and
    // nothing written
    let client = Arc::new(VlmClient::new(req.config.vlm.clone())?);
    check_endpoint(&client)?;

    std::fs::create_dir_all(&dir.dir).with_context(|| format!("creating {}", dir.dir.display()))?;
    write_atomically(
        &dir.identity(),
        &(serde_json::to_string_pretty(&identity)? + "\n").into_bytes(),
    )?;
    if req.record {
        std::fs::create_dir_all(dir.recordings())
            .with_context(|| format!("creating {}", dir.recordings().display()))?;
    }
    let finished = if dir.episodes().exists() {
        let ids: Vec<String> = episodes.iter().map(|e| e.episode_id.clone()).collect();
        in_order(read_records(&dir.episodes(), true)?, &ids, &dir.episodes())?
    } else {
        Vec::new()
    };
    let done_ids: HashSet<&str> = finished.iter().map(|r| r.record.episode_id.as_str()).collect();
    let remaining: Vec<&Episode> = episodes
        .iter()
        .filter(|e| !done_ids.contains(e.episode_id.as_str()))
        .collect();
    if !finished.is_empty() {
        eprintln!(
            "resuming: {} of {} episodes already finished in {}",
            finished.len(),
            episodes.len(),
            dir.episodes().display()
        );
    }

    let owned: Vec<Episode> = remaining.iter().map(|e| (*e).clone()).collect();
    let scenes = load_scenes(&owned, &req.episodes_path, req.load_scene)?;
    let workers = req.config.episodes_in_flight().min(remaining.len()).max(1);
    let log = Mutex::new(RecordLog::open(&dir.episodes())?);
    let stop = AtomicBool::new(false);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let next = AtomicUsize::new(0);
    let (played, successes, abandoned) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let prior_successes = finished.iter().filter(|r| r.record.metrics.success).count();
    let bar = progress(episodes.len() as u64, finished.len() as u64);
    let running = AtomicBool::new(true);
    let mut samples = Vec::new();

    std::thread::scope(|s| {
        let sampler = s.spawn(|| {
            let mut samples = Vec::new();
            while running.load(Ordering::Relaxed) {
                let now = client.in_flight();
                samples.push((now, next.load(Ordering::Relaxed) >= remaining.len()));
                let n = played.load(Ordering::Relaxed) + finished.len();
                let ok = successes.load(Ordering::Relaxed) + prior_successes;
                let sr = if n > 0 { ok as f64 / n as f64 } else { 0.0 };
                bar.set_message(format!(
                    "SR {sr:.2}, calls in flight {now}/{}",
                    client.config().max_in_flight
                ));
                std::thread::sleep(SAMPLE_EVERY);
            }
            samples
        });
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| {
                    while !stop.load(Ordering::Relaxed) {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(episode) = remaining.get(i) else { break };
                        let episode = seeded(episode, req.seed);
                        let result = scene_of(&scenes, &episode)
                            .and_then(|loaded| play(&req, &dir, &client, &stop, loaded, &episode));
                        match result.and_then(|r| match r {
                            Some(r) => log.lock().expect("log lock").append(&r).map(|()| Some(r)),
                            None => Ok(None),
                        }) {
                            Ok(Some(r)) => {
                                successes.fetch_add(usize::from(r.record.metrics.success), Ordering::Relaxed);
                                played.fetch_add(1, Ordering::Relaxed);
                                bar.inc(1);
                            }
                            Ok(None) => {
                                abandoned.fetch_add(1, Ordering::Relaxed);
                            }
                            Err(e) => {
                                stop.store(true, Ordering::Relaxed);
                                failure.lock().expect("failure lock").get_or_insert(e);
                            }
                        }
                    }
                })
            })
            .collect();
        for w in handles {
            let _ = w.join();
        }
        running.store(false, Ordering::Relaxed);
        samples = sampler.join().unwrap_or_default();
    });
    bar.finish_and_clear();
    let played = played.into_inner();
    let total_done = finished.len() + played;
    if let Some(e) = failure.into_inner().expect("failure lock") {
        return Err(e.context(format!(
            "the run stopped: {total_done} of {} episodes are finished in {}; fix the cause and rerun with --resume",
            episodes.len(),
            dir.episodes().display()
        )));
    }
    if stop.load(Ordering::Relaxed) {
        bail!(
            "{} stopped answering (nothing listens there any more): {total_done} of {} episodes are finished in {} \
             ({} in flight were dropped); start the server again and rerun with --resume",
            client.config().url(),
            episodes.len(),
            dir.episodes().display(),
            abandoned.into_inner()
        );
    }

    let ids: Vec<String> = episodes.iter().map(|e| e.episode_id.clone()).collect();
    let records = in_order(read_records(&dir.episodes(), false)?, &ids, &dir.episodes())?;
    if records.len() != episodes.len() {
        bail!(
            "{}: {} records for {} episodes",
            dir.episodes().display(),
            records.len(),
            episodes.len()
        );
    }
    write_jsonl_atomically(&dir.episodes(), records.iter())?;
    let timing = Timing {
        wall_seconds: started.elapsed().as_secs_f64(),
        episode_seconds: records.iter().map(|r| r.seconds).sum(),
        resumed_episodes: finished.len(),
        max_in_flight: client.config().max_in_flight,
        episodes_in_flight: workers,
        mean_calls_in_flight: if samples.is_empty() {
            0.0
        } else {
            samples.iter().map(|s| s.0).sum::<usize>() as f64 / samples.len() as f64
        },
        peak_calls_in_flight: samples.iter().map(|s| s.0).max().unwrap_or(0),
    };
    let info = RunInfo {
        policy: "vlm".into(),
        model: Some(req.config.vlm.model.clone()),
        endpoint: Some(req.config.vlm.endpoint.clone()),
        episodes_file: Some(req.episodes_path.display().to_string()),
        seed: req.seed,
        top_logprobs: req.config.vlm.logprobs.then_some(req.config.vlm.top_logprobs),
    };
    let e = &req.config.eval;
    let report = Report::build(info, &records, e.bootstrap_resamples, e.bootstrap_seed, Some(timing));
    write_reports(&dir.dir, &report)?;
    Ok(EvalOutcome {
        report,
        in_flight_samples: samples,
        played,
    })
}

/// Write `report.json`, `report.md` and `report.png` into `dir`, each
/// through a temporary file.
pub fn write_reports(dir: &Path, report: &Report) -> Result<()> {
    let png = super::plot::draw(report)?;
    let mut bytes = Vec::new();
    png.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .context("encoding report.png")?;
    write_atomically(&dir.join("report.png"), &bytes)?;
    write_atomically(&dir.join("report.md"), super::markdown::render(report).as_bytes())?;
    write_atomically(
        &dir.join("report.json"),
        (serde_json::to_string_pretty(report)? + "\n").as_bytes(),
    )
}

fn scene_of<'s>(
    scenes: &'s std::collections::HashMap<String, LoadedScene>,
    episode: &Episode,
) -> Result<&'s LoadedScene> {
    let path = episode_scene(episode)?;
    scenes
        .get(path)
        .with_context(|| format!("episode {}: scene '{path}' was not loaded", episode.episode_id))
}

/// Play one episode; `None` when the endpoint went away during it (its
/// record would hold answers the model never gave).
fn play(
    req: &EvalRequest,
    dir: &RunDir,
    client: &Arc<VlmClient>,
    stop: &AtomicBool,
    loaded: &LoadedScene,
    episode: &Episode,
) -> Result<Option<EvalEpisode>> {
    let started = Instant::now();
    let what = || format!("episode {}", episode.episode_id);
    let mut env = Env::new(
        loaded.scene.clone(),
        loaded.truth.clone(),
        loaded.mesh.clone(),
        &req.env,
    )
    .with_context(what)?;
    let recorder = match req.record {
        true => Some(std::cell::RefCell::new(
            Recorder::create(
                &dir.recordings(),
                episode,
                &req.config.record,
                req.config.vlm.image_options(),
            )
            .with_context(what)?,
        )),
        false => None,
    };
    if let Some(r) = &recorder {
        r.borrow_mut().set_body(env.body());
    }
    let mut policy = EvalPolicy::new(VlmPolicy::new(client.clone()), stop, recorder.as_ref());
    let record = match &recorder {
        Some(r) => run_episode(
            &mut env,
            episode,
            &req.agent,
            &req.prompts,
            &mut policy,
            &mut RecordingObserver::new(r),
        ),
        None => run_episode(
            &mut env,
            episode,
            &req.agent,
            &req.prompts,
            &mut policy,
            &mut NoObserver,
        ),
    }?;
    if policy.abandoned {
        return Ok(None);
    }
    let result = EvalEpisode {
        record,
        vlm: Some(policy.calls),
        seconds: started.elapsed().as_secs_f64(),
    };
    if let Some(r) = recorder {
        r.into_inner().finish(&result).with_context(what)?;
    }
    Ok(Some(result))
}

/// Refuse to mix runs in one directory.
fn check_dir(dir: &RunDir, identity: &RunIdentity, resume: bool) -> Result<()> {
    let path = dir.identity();
    if !path.exists() {
        if !resume && (dir.episodes().exists() || dir.report_json().exists()) {
            bail!(
                "{} already holds results (episodes.jsonl or report.json) but no run.json; choose another --out",
                dir.dir.display()
            );
        }
        return Ok(());
    }
    if !resume {
        bail!(
            "{} already holds a run ({}): pass --resume to finish it, or choose another --out",
            dir.dir.display(),
            path.display()
        );
    }
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let before: RunIdentity =
        serde_json::from_str(&text).with_context(|| format!("{}: not a run.json", path.display()))?;
    let differs = |field: &str, was: &str, now: &str| -> Result<()> {
        if was != now {
            bail!(
                "{}: `{field}` was '{was}', this run's is '{now}': --resume finishes the same run only",
                path.display()
            );
        }
        Ok(())
    };
    differs("episodes_sha256", &before.episodes_sha256, &identity.episodes_sha256)?;
    differs("model", &before.model, &identity.model)?;
    differs("seed", &before.seed.to_string(), &identity.seed.to_string())?;
    if before.endpoint != identity.endpoint {
        eprintln!(
            "resuming with endpoint {} (the run started with {})",
            identity.endpoint, before.endpoint
        );
    }
    Ok(())
}

/// A clear error before any episode when the endpoint cannot answer.
pub fn check_endpoint(client: &VlmClient) -> Result<()> {
    let model = &client.config().model;
    match client.served_models() {
        Err(e) => bail!("the VLM endpoint does not answer, so no episode was run: {e}"),
        Ok(Some(models)) if !models.iter().any(|m| m == model) => bail!(
            "the VLM endpoint {} serves {}, not '{model}' (--model names the served model)",
            client.config().endpoint,
            if models.is_empty() {
                "no model".to_string()
            } else {
                models.join(", ")
            }
        ),
        Ok(Some(_)) => Ok(()),
        Ok(None) => {
            tracing::warn!(
                "{} has no GET /v1/models; the model name is checked by the first decision",
                client.config().endpoint
            );
            Ok(())
        }
    }
}

fn sha256_file(path: &Path) -> Result<String> {
    use sha2::{Digest, Sha256};
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    Ok(Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect())
}

/// Write `bytes` to `path` via `<path>.tmp` and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

fn progress(len: u64, done: u64) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("episodes [{bar:30}] {pos}/{len} {msg} ({elapsed}, eta {eta})") {
        bar.set_style(style);
    }
    bar.set_position(done);
    bar
}
