//! One HTTP client for all episodes: a bounded number of requests in flight,
//! a timeout per request, retries with backoff on what a busy or restarting
//! server answers (5xx, 429, timeouts, refused connections), and counters for
//! the report. Episodes run on plain threads and block on `complete`; the
//! client's own small tokio runtime does the I/O. `https` endpoints are
//! spoken to over rustls, trusting the public roots and `ca_file`'s.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;
use serde_json::Value;

use super::config::VlmConfig;
use super::entropy::{ResponseEntropy, response_entropy};

/// Longest wait between two attempts.
const MAX_BACKOFF: Duration = Duration::from_secs(8);

/// A model's answer to one request.
#[derive(Debug, Clone, PartialEq)]
pub struct Completion {
    /// The assistant message's text.
    pub text: String,
    /// Tokens generated, from the response's `usage` when the server sends it.
    pub completion_tokens: Option<u64>,
    /// The generated tokens' entropy, from `choices[0].logprobs` when the
    /// server sends them (see [`super::entropy`]).
    pub entropy: Option<ResponseEntropy>,
    /// Attempts it took (1 when the first one was answered).
    pub attempts: u32,
    /// From sending the answered attempt to its answer.
    pub latency: Duration,
}

/// Why a request got no answer; every variant names the URL.
#[derive(Debug, thiserror::Error)]
pub enum VlmError {
    #[error("{url}: HTTP {status} after {attempts} attempt(s): {body}")]
    Status {
        url: String,
        status: u16,
        attempts: u32,
        body: String,
    },
    #[error("{url}: {cause} after {attempts} attempt(s)")]
    Transport {
        url: String,
        cause: String,
        attempts: u32,
        /// No connection could be made (refused, no route): nothing listens there.
        connect: bool,
    },
    #[error("{url}: the answer is not a chat completion: {detail}")]
    Protocol { url: String, detail: String },
}

impl VlmError {
    /// Attempts made before giving up.
    pub fn attempts(&self) -> u32 {
        match self {
            VlmError::Status { attempts, .. } | VlmError::Transport { attempts, .. } => *attempts,
            VlmError::Protocol { .. } => 1,
        }
    }

    /// The server could not be reached at all (every attempt was refused or
    /// found no route), as when it has died; a timeout or a dropped
    /// connection is not this.
    pub fn unreachable(&self) -> bool {
        matches!(self, VlmError::Transport { connect: true, .. })
    }
}

/// What the client did, for the run's report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct VlmStats {
    /// Decisions sent.
    pub calls: u64,
    /// Decisions that got no answer after every retry (counted unreadable).
    pub failed: u64,
    /// Attempts beyond the first.
    pub retries: u64,
    /// Answers whose text could not be read (failed ones included).
    pub unreadable: u64,
    /// Sum of `usage.completion_tokens` over the answers that had it, and how many did.
    pub completion_tokens: u64,
    pub answers_with_usage: u64,
    /// Sum of answer lengths in characters.
    pub answer_chars: u64,
    /// Sum of the time from sending to the answer, milliseconds (answered calls).
    pub latency_ms: u64,
}

#[derive(Default)]
struct Counters {
    calls: AtomicU64,
    failed: AtomicU64,
    retries: AtomicU64,
    unreadable: AtomicU64,
    completion_tokens: AtomicU64,
    answers_with_usage: AtomicU64,
    answer_chars: AtomicU64,
    latency_ms: AtomicU64,
}

/// The client shared by every episode of a run.
pub struct VlmClient {
    config: VlmConfig,
    url: String,
    api_key: Option<String>,
    http: reqwest::Client,
    runtime: tokio::runtime::Runtime,
    slots: tokio::sync::Semaphore,
    counters: Counters,
}

/// How one attempt ended.
enum Attempt {
    Done(Completion),
    /// Worth another try (the message says why).
    Retry(VlmError),
    Fail(VlmError),
}

impl VlmClient {
    /// A client for `config` (checked first). The API key is read from the
    /// environment variable the config names, once.
    pub fn new(config: VlmConfig) -> anyhow::Result<VlmClient> {
        config.validate()?;
        let api_key = std::env::var(&config.api_key_env).ok().filter(|k| !k.is_empty());
        let http = http_client(&config)?;
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("pigeon-vlm")
            .enable_all()
            .build()?;
        Ok(VlmClient {
            url: config.url(),
            slots: tokio::sync::Semaphore::new(config.max_in_flight),
            config,
            api_key,
            http,
            runtime,
            counters: Counters::default(),
        })
    }

    pub fn config(&self) -> &VlmConfig {
        &self.config
    }

    /// Send `body` and wait for the answer, retrying as the config says.
    /// Called from episode threads (never from inside an async task).
    pub fn complete(&self, body: &Value) -> Result<Completion, VlmError> {
        self.counters.calls.fetch_add(1, Ordering::Relaxed);
        let bytes = serde_json::to_vec(body).expect("a JSON value serializes");
        let result = self.runtime.block_on(self.complete_async(bytes));
        if result.is_err() {
            self.counters.failed.fetch_add(1, Ordering::Relaxed);
        }
        result
    }

    /// Requests holding a slot now (sent and not yet answered, retries'
    /// waits included): at most `max_in_flight`.
    pub fn in_flight(&self) -> usize {
        self.config.max_in_flight - self.slots.available_permits()
    }

    /// The model names the server lists at `GET {endpoint}/v1/models`, with
    /// the same retries as a decision: the check `pigeon eval` makes before
    /// any episode. `Ok(None)` when the server has no such route (404 or
    /// 405): then only a decision can tell.
    pub fn served_models(&self) -> Result<Option<Vec<String>>, VlmError> {
        let url = self.url.trim_end_matches("/chat/completions").to_string() + "/models";
        self.runtime.block_on(async {
            let mut wait = Duration::from_millis(self.config.backoff_ms);
            let mut attempts = 0;
            loop {
                attempts += 1;
                let mut request = self.http.get(&url);
                if let Some(key) = &self.api_key {
                    request = request.bearer_auth(key);
                }
                let failed = match request.send().await {
                    Ok(r)
                        if r.status() == reqwest::StatusCode::NOT_FOUND
                            || r.status() == reqwest::StatusCode::METHOD_NOT_ALLOWED =>
                    {
                        return Ok(None);
                    }
                    Ok(r) if r.status().is_success() => {
                        let text = r.text().await.unwrap_or_default();
                        return model_list(&text).map(Some).map_err(|detail| VlmError::Protocol {
                            url: url.clone(),
                            detail,
                        });
                    }
                    Ok(r) => {
                        let status = r.status();
                        let e = VlmError::Status {
                            url: url.clone(),
                            status: status.as_u16(),
                            attempts,
                            body: r.text().await.unwrap_or_default().chars().take(300).collect(),
                        };
                        if !(status.is_server_error() || status == reqwest::StatusCode::TOO_MANY_REQUESTS) {
                            return Err(e);
                        }
                        e
                    }
                    Err(e) => match send_failure(&url, &e, attempts) {
                        (e, true) => e,
                        (e, false) => return Err(e),
                    },
                };
                if attempts > self.config.retries {
                    return Err(failed);
                }
                tokio::time::sleep(wait).await;
                wait = (wait * 2).min(MAX_BACKOFF);
            }
        })
    }

    /// Count an answer whose text could not be read.
    pub fn count_unreadable(&self) {
        self.counters.unreadable.fetch_add(1, Ordering::Relaxed);
    }

    /// The counters so far.
    pub fn stats(&self) -> VlmStats {
        let c = &self.counters;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        VlmStats {
            calls: get(&c.calls),
            failed: get(&c.failed),
            retries: get(&c.retries),
            unreadable: get(&c.unreadable),
            completion_tokens: get(&c.completion_tokens),
            answers_with_usage: get(&c.answers_with_usage),
            answer_chars: get(&c.answer_chars),
            latency_ms: get(&c.latency_ms),
        }
    }

    async fn complete_async(&self, body: Vec<u8>) -> Result<Completion, VlmError> {
        let _slot = self.slots.acquire().await.expect("the semaphore is never closed");
        let mut wait = Duration::from_millis(self.config.backoff_ms);
        let mut attempts = 0;
        loop {
            attempts += 1;
            let started = Instant::now();
            match self.attempt(&body, attempts).await {
                Attempt::Done(mut c) => {
                    c.attempts = attempts;
                    c.latency = started.elapsed();
                    self.record_answer(&c, c.latency);
                    return Ok(c);
                }
                Attempt::Fail(e) => return Err(e),
                Attempt::Retry(e) if attempts > self.config.retries => return Err(e),
                Attempt::Retry(e) => {
                    tracing::debug!(error = %e, ?wait, "retrying the VLM request");
                    self.counters.retries.fetch_add(1, Ordering::Relaxed);
                    tokio::time::sleep(wait).await;
                    wait = (wait * 2).min(MAX_BACKOFF);
                }
            }
        }
    }

    async fn attempt(&self, body: &[u8], attempts: u32) -> Attempt {
        let mut request = self
            .http
            .post(&self.url)
            .header(reqwest::header::CONTENT_TYPE, "application/json")
            .body(body.to_vec());
        if let Some(key) = &self.api_key {
            request = request.bearer_auth(key);
        }
        let url = || self.url.clone();
        let response = match request.send().await {
            Ok(r) => r,
            Err(e) => {
                return match send_failure(&self.url, &e, attempts) {
                    (e, true) => Attempt::Retry(e),
                    (e, false) => Attempt::Fail(e),
                };
            }
        };
        let status = response.status();
        let text = match response.text().await {
            Ok(t) => t,
            Err(e) => {
                return Attempt::Retry(VlmError::Transport {
                    url: url(),
                    cause: error_chain(&e),
                    attempts,
                    connect: false,
                });
            }
        };
        if !status.is_success() {
            let e = VlmError::Status {
                url: url(),
                status: status.as_u16(),
                attempts,
                body: text.chars().take(300).collect(),
            };
            let busy = status.is_server_error() || status == reqwest::StatusCode::TOO_MANY_REQUESTS;
            return if busy { Attempt::Retry(e) } else { Attempt::Fail(e) };
        }
        match parse_completion(&text) {
            Ok(c) => Attempt::Done(c),
            Err(detail) => Attempt::Fail(VlmError::Protocol { url: url(), detail }),
        }
    }

    fn record_answer(&self, c: &Completion, latency: Duration) {
        let counters = &self.counters;
        counters
            .answer_chars
            .fetch_add(c.text.chars().count() as u64, Ordering::Relaxed);
        counters
            .latency_ms
            .fetch_add(latency.as_millis() as u64, Ordering::Relaxed);
        if let Some(t) = c.completion_tokens {
            counters.completion_tokens.fetch_add(t, Ordering::Relaxed);
            counters.answers_with_usage.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// A request that got no response, and whether another try may get one. A
/// server certificate the client does not trust is final (waiting does not
/// make it trusted: no retry), and when its issuer is unknown the message
/// says what to give.
fn send_failure(url: &str, e: &reqwest::Error, attempts: u32) -> (VlmError, bool) {
    let mut cause = error_chain(e);
    // rustls's words for every certificate verdict (UnknownIssuer, Expired,
    // NotValidForName, ...); reqwest hands the error over only as text
    let untrusted = cause.contains("invalid peer certificate");
    if cause.contains("UnknownIssuer") {
        cause.push_str(
            " (the server's certificate does not chain to a trusted root: give its CA as `ca_file`, or --vlm-ca-file)",
        );
    }
    let error = VlmError::Transport {
        url: url.to_string(),
        cause,
        attempts,
        connect: e.is_connect(),
    };
    (error, !untrusted)
}

/// The HTTP client for `config`: its timeout, and for an `https` endpoint
/// the public webpki roots plus the certificates of `ca_file`.
fn http_client(config: &VlmConfig) -> anyhow::Result<reqwest::Client> {
    let mut builder = reqwest::Client::builder().timeout(Duration::from_secs_f64(config.timeout_s));
    for cert in config.ca_certificates()? {
        builder = builder.add_root_certificate(cert);
    }
    builder.build().map_err(|e| match &config.ca_file {
        // the roots are parsed here, so a PEM block that decodes to
        // something other than a certificate fails now, not at the handshake
        Some(path) => anyhow::anyhow!(
            "vlm `ca_file`: {}: not a usable CA certificate ({})",
            path.display(),
            error_chain(&e)
        ),
        None => e.into(),
    })
}

/// The text of the first choice of a chat completion (a string, or a list
/// of text parts as some servers send), its token usage and, when it came
/// with logprobs, its token entropy.
pub fn parse_completion(body: &str) -> Result<Completion, String> {
    let v: Value = serde_json::from_str(body).map_err(|e| format!("not JSON ({e})"))?;
    let choice = v.get("choices").and_then(|c| c.get(0));
    let message = choice.and_then(|c| c.get("message")).ok_or("no `choices[0].message`")?;
    let text = match message.get("content") {
        Some(Value::String(s)) => s.clone(),
        Some(Value::Array(parts)) => parts
            .iter()
            .filter_map(|p| p.get("text").and_then(Value::as_str))
            .collect::<Vec<_>>()
            .join(""),
        // a refusal or an empty message is an answer that reads as nothing
        Some(Value::Null) | None => String::new(),
        Some(_) => return Err("`choices[0].message.content` is neither a string nor a list".into()),
    };
    let completion_tokens = v
        .get("usage")
        .and_then(|u| u.get("completion_tokens"))
        .and_then(Value::as_u64);
    Ok(Completion {
        text,
        completion_tokens,
        entropy: choice.and_then(response_entropy),
        attempts: 1,
        latency: Duration::ZERO,
    })
}

/// The `id`s of an OpenAI model list (`{"data": [{"id": ...}, ...]}`).
fn model_list(body: &str) -> Result<Vec<String>, String> {
    let v: Value = serde_json::from_str(body).map_err(|e| format!("the model list is not JSON ({e})"))?;
    let data = v
        .get("data")
        .and_then(Value::as_array)
        .ok_or("the model list has no `data` array")?;
    Ok(data
        .iter()
        .filter_map(|m| m.get("id").and_then(Value::as_str).map(str::to_string))
        .collect())
}

/// An error and its causes on one line (reqwest hides the useful part, such
/// as "connection refused", in its sources). Also the deploy server's
/// detector client's, which talks over the same HTTP client.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        out.push_str(": ");
        out.push_str(&s.to_string());
        source = s.source();
    }
    out
}
