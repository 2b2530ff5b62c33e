//! Policies that answer the agent's decisions (SPEC §7): `oracle` and
//! `epsilon` judge candidates with ground truth, `random` picks blindly.
//! The trait lives with the agent, which calls it; it is re-exported here.

pub use crate::agent::Policy;
