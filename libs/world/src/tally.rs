//! Counts of a generation run: start states, candidates, records and rejection reasons.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::world::{Episode, Outcome, StageTimes};
use dataset::record::Record;

/// What a run has consumed so far, in start-state order.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Tally {
    /// Start states drawn.
    pub start_states: u64,
    /// Start states rejected before any candidate (no room, too few points, ...).
    pub start_states_rejected: u64,
    /// Parameter candidates drawn (the attempts).
    pub candidates: u64,
    /// Candidates accepted (= records).
    pub accepted: u64,
    /// Rejections by code: `Infeasible::code()` of the planner, `sample_*` of parameter
    /// sampling, `exec_*` of the physics execution, `start_*` of start states.
    pub rejections: BTreeMap<String, u64>,
    /// Wall time per stage over the consumed start states (s, summed over workers).
    #[serde(skip)]
    pub times: StageTimes,
}

impl Tally {
    /// Accepted records per candidate.
    pub fn acceptance_ratio(&self) -> f64 {
        if self.candidates == 0 {
            0.0
        } else {
            self.accepted as f64 / self.candidates as f64
        }
    }

    fn reject(&mut self, code: &str) {
        *self.rejections.entry(code.to_string()).or_insert(0) += 1;
    }

    /// Consumes `episode` in order, moving its records into `records` until it holds `wanted`;
    /// returns whether it is full (then the rest of the episode is not counted).
    pub fn consume(&mut self, episode: Episode, records: &mut Vec<Record>, wanted: usize) -> bool {
        self.start_states += 1;
        self.times.merge(&episode.times);
        if let Some(code) = episode.start_rejection {
            self.start_states_rejected += 1;
            self.reject(code);
            return records.len() >= wanted;
        }
        for outcome in episode.outcomes {
            if records.len() >= wanted {
                return true;
            }
            self.candidates += 1;
            match outcome {
                Outcome::Accepted(record) => {
                    self.accepted += 1;
                    records.push(*record);
                }
                Outcome::Rejected(code) => self.reject(code),
            }
        }
        records.len() >= wanted
    }

    /// Stage times as seconds, for the manifest.
    pub fn stage_seconds(&self) -> BTreeMap<&'static str, f64> {
        self.times.seconds()
    }
}
