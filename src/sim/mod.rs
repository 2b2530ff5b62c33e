//! The simulator (SPEC §5): what the agent sees (`render`) and, on other
//! branches, how it moves and how episodes are scored.

pub mod render;
