//! The policy an evaluated episode runs with: the `vlm` policy, with its
//! calls counted for the report, each decision handed to the recording, and
//! a run-wide stop once the endpoint cannot be reached any more.

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::agent::{Decision, Policy, Reply};
use crate::policy::vlm::{CallOutcome, VlmPolicy, fallback};

use super::calls::EpisodeCalls;
use super::recording::Recorder;

/// `VlmPolicy` plus the episode's counters.
pub struct EvalPolicy<'a> {
    inner: VlmPolicy,
    /// The episode's figures so far.
    pub calls: EpisodeCalls,
    /// Set (for every episode of the run) when a call found nothing
    /// listening at the endpoint after its retries.
    stop: &'a AtomicBool,
    /// This episode got an answer it did not earn (the endpoint was gone):
    /// its record must not be kept.
    pub abandoned: bool,
    recorder: Option<&'a RefCell<Recorder>>,
}

impl<'a> EvalPolicy<'a> {
    pub fn new(inner: VlmPolicy, stop: &'a AtomicBool, recorder: Option<&'a RefCell<Recorder>>) -> Self {
        EvalPolicy {
            inner,
            calls: EpisodeCalls::default(),
            stop,
            abandoned: false,
            recorder,
        }
    }
}

impl Policy for EvalPolicy<'_> {
    fn decide(&mut self, decision: &Decision) -> Reply {
        if self.stop.load(Ordering::Relaxed) {
            // the run is over; finish this episode quickly and drop it
            self.abandoned = true;
            return Reply {
                unreadable: true,
                ..Reply::of(fallback(decision.task))
            };
        }
        let (reply, outcome): (Reply, CallOutcome) = self.inner.decide_traced(decision);
        if outcome.unreachable {
            self.abandoned = true;
            self.stop.store(true, Ordering::Relaxed);
            return reply;
        }
        self.calls.count(decision, &reply, &outcome);
        if let Some(recorder) = self.recorder {
            recorder.borrow_mut().decision(decision, &reply, &outcome);
        }
        reply
    }
}
