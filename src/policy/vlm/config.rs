//! How to reach the served model: the `[vlm]` table of a TOML config, with
//! command-line flags over it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use serde::{Deserialize, Serialize};

use crate::codec::{ImageEncoding, ImageOptions};

/// Settings of the `vlm` policy. The defaults suit a local vLLM or SGLang
/// server: greedy decoding (so a deterministic server gives the same
/// episode twice), generous timeouts for a 7B model answering four images,
/// a few retries for a server that is restarting or shedding load, and the
/// top 5 logprobs of every token for the report's entropy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VlmConfig {
    /// Base URL of the OpenAI-compatible server (`http://localhost:8000`,
    /// or `https://...`); requests go to `{endpoint}/v1/chat/completions` (a
    /// trailing `/v1` is accepted too).
    pub endpoint: String,
    /// The served model name (vLLM's `--served-model-name`).
    pub model: String,
    /// Sampling temperature; 0 is greedy.
    pub temperature: f32,
    /// Most tokens the model may generate per decision.
    pub max_tokens: u32,
    /// Seconds one request may take before it is abandoned (and retried).
    pub timeout_s: f64,
    /// Retries after a 5xx, a 429, a timeout or a connection error (not after
    /// a TLS certificate the client does not trust); then the decision counts
    /// as unreadable.
    pub retries: u32,
    /// Wait before the first retry, milliseconds; doubled each time, at most 8 s.
    pub backoff_ms: u64,
    /// Requests in flight at once across all episodes.
    pub max_in_flight: usize,
    /// Environment variable holding the API key, sent as a bearer token when set.
    pub api_key_env: String,
    /// How the images are sent: `png` (lossless, and for the simulator's
    /// renders both smaller and 6-10x faster to encode than JPEG) or `jpeg`
    /// (at `jpeg_quality`, byte for byte as a JPEG corpus with that quality
    /// stored them: choose it to show a checkpoint exactly its training
    /// images' compression).
    pub image_encoding: ImageEncoding,
    /// JPEG quality of the images sent when `image_encoding` is `jpeg`.
    pub jpeg_quality: u8,
    /// Ask for each generated token's most likely alternatives
    /// (`logprobs: true`), from which the report's mean token entropy is
    /// computed. A server that ignores the request still works (the entropy
    /// is then absent); one that refuses it (an HTTP 400 on every call)
    /// needs `logprobs = false`.
    pub logprobs: bool,
    /// Alternatives per token with `logprobs`, 1 to 20 (OpenAI's range, and
    /// vLLM's default `--max-logprobs`): the entropy is over these plus the
    /// probability they leave over.
    pub top_logprobs: u32,
    /// A PEM file of one or more CA certificates an `https` endpoint's
    /// certificate may chain to, besides the public roots built in: a
    /// cluster's own CA, or a server's self-signed certificate. Read when the
    /// client is made; relative to the config file's folder when it came
    /// from one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ca_file: Option<PathBuf>,
}

/// The most alternatives per token a request may ask for.
pub const MAX_TOP_LOGPROBS: u32 = 20;

impl Default for VlmConfig {
    fn default() -> Self {
        VlmConfig {
            endpoint: String::new(),
            model: String::new(),
            temperature: 0.0,
            max_tokens: 1024,
            timeout_s: 120.0,
            retries: 4,
            backoff_ms: 500,
            max_in_flight: 8,
            api_key_env: "OPENAI_API_KEY".to_string(),
            image_encoding: ImageEncoding::Png,
            jpeg_quality: 90,
            logprobs: true,
            top_logprobs: 5,
            ca_file: None,
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    vlm: VlmConfig,
}

impl VlmConfig {
    /// The `[vlm]` table of `path` (other tables are an error, so a typo
    /// does not pass silently).
    pub fn from_toml_file(path: &Path) -> Result<VlmConfig> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let file: File = toml::from_str(&text).with_context(|| format!("{}: not a vlm config", path.display()))?;
        let mut config = file.vlm;
        config.paths_relative_to(path);
        Ok(config)
    }

    /// Take a relative `ca_file` from the folder of `config_file`, the TOML
    /// it was read from, so a config and its CA can move together; a path
    /// given on the command line stays relative to the working directory.
    pub fn paths_relative_to(&mut self, config_file: &Path) {
        if let Some(ca) = &self.ca_file
            && ca.is_relative()
        {
            let base = config_file.parent().unwrap_or(Path::new("."));
            self.ca_file = Some(base.join(ca));
        }
    }

    /// The certificates of `ca_file` (none without one), read now. The
    /// error names the key and the file and says what is wrong with it.
    pub fn ca_certificates(&self) -> Result<Vec<reqwest::Certificate>> {
        let Some(path) = &self.ca_file else {
            return Ok(Vec::new());
        };
        let pem = std::fs::read(path).map_err(|e| anyhow!("vlm `ca_file`: cannot read {}: {e}", path.display()))?;
        let certs = reqwest::Certificate::from_pem_bundle(&pem).map_err(|e| {
            anyhow!(
                "vlm `ca_file`: {}: a PEM certificate in it does not decode ({})",
                path.display(),
                super::client::error_chain(&e)
            )
        })?;
        if certs.is_empty() {
            bail!(
                "vlm `ca_file`: {} holds no PEM certificate (a `-----BEGIN CERTIFICATE-----` block)",
                path.display()
            );
        }
        Ok(certs)
    }

    /// How the request's images are compressed.
    pub fn image_options(&self) -> ImageOptions {
        ImageOptions {
            encoding: self.image_encoding,
            jpeg_quality: self.jpeg_quality,
        }
    }

    /// The chat-completions URL.
    pub fn url(&self) -> String {
        let base = self.endpoint.trim_end_matches('/');
        let base = base.strip_suffix("/v1").unwrap_or(base);
        format!("{base}/v1/chat/completions")
    }

    /// Refuse settings that cannot work, naming the key. Touches no file:
    /// `ca_file` is read when the client is made (a deploy config is checked
    /// before its relative paths are resolved).
    pub fn validate(&self) -> Result<()> {
        if !(self.endpoint.starts_with("http://") || self.endpoint.starts_with("https://")) {
            bail!(
                "vlm `endpoint`: '{}' is not an http:// or https:// URL (give --endpoint)",
                self.endpoint
            );
        }
        if self.model.trim().is_empty() {
            bail!("vlm `model`: empty (give --model, the served model name)");
        }
        if !(self.temperature.is_finite() && self.temperature >= 0.0) {
            bail!("vlm `temperature`: {} is not a finite number >= 0", self.temperature);
        }
        if self.max_tokens == 0 {
            bail!("vlm `max_tokens`: must be at least 1");
        }
        if !(self.timeout_s.is_finite() && self.timeout_s > 0.0) {
            bail!(
                "vlm `timeout_s`: {} is not a positive number of seconds",
                self.timeout_s
            );
        }
        if self.max_in_flight == 0 {
            bail!("vlm `max_in_flight`: must be at least 1");
        }
        if !(1..=100).contains(&self.jpeg_quality) {
            bail!("vlm `jpeg_quality`: {} is not in 1..=100", self.jpeg_quality);
        }
        if self.logprobs && !(1..=MAX_TOP_LOGPROBS).contains(&self.top_logprobs) {
            bail!(
                "vlm `top_logprobs`: {} is not in 1..={MAX_TOP_LOGPROBS} (or set `logprobs = false`)",
                self.top_logprobs
            );
        }
        Ok(())
    }
}
