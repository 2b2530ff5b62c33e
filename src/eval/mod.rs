//! Checkpoint validation (docs/eval.md): a served VLM answers the agent's
//! decisions on held-out episodes and the run is reported (SR, SPL,
//! SoftSPL, distance to goal with 95 % intervals; the model's replies;
//! time), compared with other runs, recorded as MCAP files, or checked
//! offline on a corpus's validation rows.
//!
//! Episodes are played by [`crate::rollout::run_episode`], the loop the
//! collector and `pigeon agent run` use, with the `vlm` policy
//! ([`crate::policy::vlm`]); this module adds the concurrent runner with
//! resume, the per-episode VLM figures, the reports and the recordings.

mod calls;
pub mod compare;
mod config;
mod markdown;
pub mod offline;
mod plot;
mod policy;
mod record;
pub mod recording;
mod report;
mod run;
mod stats;

pub use calls::EpisodeCalls;
pub use config::{EvalConfig, EvalSettings, RecordSettings};
pub use markdown::render as render_markdown;
pub use plot::draw as draw_plot;
pub use policy::EvalPolicy;
pub use record::{EvalEpisode, read_records};
pub use report::{CallFigures, Group, IntervalMethod, REPORT_FORMAT_VERSION, Report, RunInfo, Timing};
pub use run::{EvalOutcome, EvalRequest, RunIdentity, check_endpoint, run, write_atomically, write_reports};
pub use stats::{Interval, bootstrap_mean, wilson};
