//! pigeon: training data, verifiable rewards and checkpoint validation for
//! VLM object navigation by Points of Interest (PIGEON).
//!
//! Modules follow the data flow of docs/architecture.md: `scene` -> ground truth ->
//! simulator -> agent <-> policy -> rollout -> collect -> dataset; `reward` and `server` score what a
//! trainer samples; `codec` compresses the pictures that leave the program;
//! `cli` is the command line over all of them.

pub mod agent;
pub mod cli;
pub mod codec;
pub mod collect;
pub mod dataset;
pub mod deploy;
pub mod eval;
pub mod grid;
pub mod policy;
pub mod reward;
pub mod rollout;
pub mod scene;
pub mod server;
pub mod sim;
pub mod truth;
