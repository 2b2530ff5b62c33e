//! `pigeon score`: score a file of model responses offline with the same
//! engine the reward server uses, e.g. to check a checkpoint's outputs.

use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde_json::{Value, json};

use crate::reward::{self, RewardConfig};

/// Arguments of `pigeon score` (the command's help is on `Command::Score`).
#[derive(Debug, clap::Args)]
pub struct ScoreArgs {
    /// JSONL file of {"response", "ground_truth"} lines; `-` reads stdin.
    #[arg(long, value_name = "FILE.jsonl")]
    pub input: PathBuf,

    /// pigeon TOML config; its `[reward]` table sets format_weight, think_tag,
    /// answer_tag and selection_mode (defaults: 0.1, think, answer, soft).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,

    /// Stop at the first line that cannot be scored instead of marking it and going on.
    #[arg(long)]
    pub fail_fast: bool,
}

/// A line that cannot be scored: which field, and why.
struct LineError {
    field: String,
    message: String,
}

/// Run `pigeon score`.
pub fn run(args: ScoreArgs) -> anyhow::Result<()> {
    let cfg = match &args.config {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).with_context(|| format!("cannot read config {}", path.display()))?;
            RewardConfig::from_toml_str(&text).with_context(|| format!("config {}", path.display()))?
        }
        None => RewardConfig::default(),
    };
    let from_stdin = args.input == Path::new("-");
    let name = if from_stdin {
        "<stdin>".to_string()
    } else {
        args.input.display().to_string()
    };
    let input: Box<dyn BufRead> = if from_stdin {
        Box::new(io::stdin().lock())
    } else {
        let file = File::open(&args.input).with_context(|| format!("cannot open {name}"))?;
        Box::new(BufReader::with_capacity(1 << 20, file))
    };
    let mut out = BufWriter::with_capacity(1 << 16, io::stdout().lock());
    let (scored, failed) = score_lines(input, &mut out, &cfg, &name, args.fail_fast)?;
    out.flush().context("cannot write results to stdout")?;
    tracing::debug!(scored, failed, input = %name, "scored");
    if failed > 0 {
        bail!(
            "{failed} of {} lines in {name} could not be scored (see the errors above)",
            scored + failed
        );
    }
    Ok(())
}

/// Score every line of `input` into `out`; returns (lines scored, lines failed).
fn score_lines(
    mut input: impl BufRead,
    out: &mut impl Write,
    cfg: &RewardConfig,
    name: &str,
    fail_fast: bool,
) -> anyhow::Result<(usize, usize)> {
    let (mut scored, mut failed) = (0usize, 0usize);
    let mut buf = Vec::new();
    for line_no in 1.. {
        buf.clear();
        if input
            .read_until(b'\n', &mut buf)
            .with_context(|| format!("cannot read {name} at line {line_no}"))?
            == 0
        {
            break;
        }
        if buf.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match score_line(&buf, cfg) {
            Ok(score) => {
                serde_json::to_writer(&mut *out, &score)?;
                scored += 1;
            }
            Err(e) => {
                eprintln!("error: {name}:{line_no}: field `{}`: {}", e.field, e.message);
                if fail_fast {
                    bail!("stopped at {name}:{line_no} (--fail-fast)");
                }
                let record = json!({"error": {"line": line_no, "field": e.field, "message": e.message}});
                serde_json::to_writer(&mut *out, &record)?;
                failed += 1;
            }
        }
        out.write_all(b"\n").context("cannot write results to stdout")?;
    }
    Ok((scored, failed))
}

fn score_line(bytes: &[u8], cfg: &RewardConfig) -> Result<reward::Score, LineError> {
    let line_error = |field: &str, message: String| LineError {
        field: field.to_string(),
        message,
    };
    let value: Value =
        serde_json::from_slice(bytes).map_err(|e| line_error("$", format!("the line is not JSON: {e}")))?;
    let Value::Object(map) = value else {
        return Err(line_error(
            "$",
            "the line must be a JSON object {\"response\", \"ground_truth\"}".into(),
        ));
    };
    let response = match map.get("response") {
        Some(Value::String(s)) => s.as_str(),
        Some(_) => return Err(line_error("response", "must be a string".into())),
        None => return Err(line_error("response", "is required".into())),
    };
    let answer = match map.get("ground_truth") {
        Some(Value::String(s)) => reward::parse_answer(s),
        Some(doc @ Value::Object(_)) => reward::parse_answer_value(doc),
        Some(_) => {
            return Err(line_error(
                "ground_truth",
                "must be the answer JSON, as a string or an object".into(),
            ));
        }
        None => return Err(line_error("ground_truth", "is required".into())),
    };
    let answer = answer.map_err(|e| {
        let field = match e.field() {
            "$" => "ground_truth".to_string(),
            inner => format!("ground_truth.{inner}"),
        };
        LineError {
            field,
            message: e.to_string(),
        }
    })?;
    Ok(reward::score(response, &answer, cfg))
}
