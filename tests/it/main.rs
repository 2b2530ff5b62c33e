//! pigeon's integration tests, one binary: each module is one area's tests
//! (named so `cargo test sim_motion` or `cargo test render` selects them),
//! linked once against the library and its heavy dependencies (arrow,
//! parquet, axum, mcap) instead of once per file. The modules without tests
//! of their own are shared helpers.

mod counting_alloc;
mod dataset_common;
mod render_common;
mod truth_fixtures;

mod agent_boundary;
mod agent_maps_alloc;
mod agent_schemas;
mod cli_log;
mod cli_scene_args;
mod collect;
mod dataset_atomic;
mod dataset_layouts;
mod dataset_manifest;
mod dataset_validate;
mod deploy_api;
mod deploy_boundary;
mod procthor_cli;
mod procthor_errors;
mod procthor_import;
mod render_alloc;
mod render_cli;
mod render_fixture;
mod render_occlusion;
mod render_reference;
mod reward_golden;
mod reward_props;
mod scene_native;
mod scene_procedural;
mod server_handlers;
mod server_load;
mod server_stall;
mod sim_env;
mod sim_metrics;
mod sim_motion;
mod sim_oracle;
mod sim_sampler;
mod sim_schema;
mod sim_view;
mod truth_accuracy;
mod truth_corners;
mod truth_distance;
mod truth_layers;
mod truth_procedural;
