//! Why a task run stopped without a plan, as the plan result's reason names it.

use std::fmt;

use shared_types::messages::{SamplerKind, SkillKind, Status};

use crate::search::Search;

/// How many rejection reasons a stop reason names.
const TOP_REJECTIONS: usize = 4;

/// Why a task run ended without a plan.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    /// The wall-clock budget ran out.
    BudgetSpent {
        /// The budget (s).
        budget_s: f64,
        /// The tree when it ran out.
        tree: TreeSummary,
    },
    /// The task's sample cap was reached.
    SampleCap {
        /// The cap.
        max_samples: u64,
        /// The tree when it was reached.
        tree: TreeSummary,
    },
    /// Every node the tree grew was dropped as barren, and no job is in flight.
    NoNodeLeft {
        /// Nodes dropped.
        barren: usize,
        /// Failed sampler jobs after which a node is dropped.
        barren_after: u32,
        /// The tree at the end.
        tree: TreeSummary,
    },
    /// Jobs waited for a worker of a kind none of which was alive.
    NoWorker {
        /// The kind of worker the jobs wanted.
        wanted: WantedWorker,
        /// How long they waited (s).
        waited_s: f64,
    },
    /// The scene the task's cloud was taken of was reset while it ran (the driver gave up on
    /// it): no plan of it could be executed any more.
    Abandoned {
        /// The trace id of the scene that replaced it.
        scene: u64,
    },
    /// The process was asked to stop (SIGINT / SIGTERM).
    Interrupted,
}

impl StopReason {
    /// The plan result's status: `Ok` when the search ran its course (planned or not),
    /// `Failed` when it could not run.
    pub fn status(&self) -> Status {
        match self {
            StopReason::BudgetSpent { .. }
            | StopReason::SampleCap { .. }
            | StopReason::NoNodeLeft { .. } => Status::Ok,
            StopReason::NoWorker { .. }
            | StopReason::Abandoned { .. }
            | StopReason::Interrupted => Status::Failed,
        }
    }
}

impl fmt::Display for StopReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StopReason::BudgetSpent { budget_s, tree } => write!(
                f,
                "budget of {budget_s:.1} s spent after {} samples ({tree})",
                tree.samples
            ),
            StopReason::SampleCap { max_samples, tree } => {
                write!(f, "sample cap of {max_samples} reached ({tree})")
            }
            StopReason::NoNodeLeft {
                barren,
                barren_after,
                tree,
            } => write!(
                f,
                "no node left to sample after {} samples: {barren} node(s) dropped after \
                 {barren_after} sampler jobs each came back without a candidate ({tree})",
                tree.samples
            ),
            StopReason::NoWorker { wanted, waited_s } => {
                write!(f, "no {wanted} alive for {waited_s:.1} s")
            }
            StopReason::Abandoned { scene } => write!(
                f,
                "abandoned: the scene was reset (trace {scene:#x}) while the task ran"
            ),
            StopReason::Interrupted => f.write_str("interrupted"),
        }
    }
}

/// The kind of worker a task's jobs wait for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WantedWorker {
    /// A sampler worker of this flavour (any if `None`).
    Sampler(Option<SamplerKind>),
    /// A registration worker.
    Registration,
}

impl fmt::Display for WantedWorker {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WantedWorker::Sampler(flavour) => write!(
                f,
                "sampler worker of kind {}",
                flavour.map_or("any", |k| k.name())
            ),
            WantedWorker::Registration => f.write_str("registration worker"),
        }
    }
}

/// The search tree's size and its most frequent rejections, shown as
/// `nodes per step 1/12/3; 2:grasp joint_limit 429, …`.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeSummary {
    /// Candidates evaluated.
    pub samples: u64,
    /// Nodes per skeleton step, as `1/12/3`.
    pub nodes_per_step: String,
    /// The most frequent rejections, most frequent first.
    pub top_rejections: Vec<RejectionCount>,
}

/// How often candidates for one skeleton step were rejected for one reason.
#[derive(Debug, Clone, PartialEq)]
pub struct RejectionCount {
    /// The skeleton step (0-based).
    pub step: usize,
    /// Its skill.
    pub skill: Option<SkillKind>,
    /// The reason's code.
    pub code: &'static str,
    /// How many.
    pub count: u64,
}

impl TreeSummary {
    /// The summary of `search` now.
    pub fn of(search: &Search<'_>) -> Self {
        let mut v: Vec<(&(usize, &'static str), &u64)> = search.rejections().iter().collect();
        v.sort_by(|a, b| b.1.cmp(a.1));
        let top_rejections = v
            .into_iter()
            .take(TOP_REJECTIONS)
            .map(|(&(step, code), &count)| RejectionCount {
                step,
                skill: (step < search.len()).then(|| search.skill(step)),
                code,
                count,
            })
            .collect();
        TreeSummary {
            samples: search.samples(),
            nodes_per_step: search.buffer_sizes(),
            top_rejections,
        }
    }
}

impl fmt::Display for TreeSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "nodes per step {}; ", self.nodes_per_step)?;
        if self.top_rejections.is_empty() {
            return f.write_str("no candidate arrived");
        }
        for (i, r) in self.top_rejections.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{r}")?;
        }
        Ok(())
    }
}

impl fmt::Display for RejectionCount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let skill = self.skill.map_or("?", |s| s.name());
        write!(f, "{}:{skill} {} {}", self.step + 1, self.code, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> TreeSummary {
        TreeSummary {
            samples: 812,
            nodes_per_step: "1/12/3".into(),
            top_rejections: vec![
                RejectionCount {
                    step: 1,
                    skill: Some(SkillKind::Grasp),
                    code: "joint_limit",
                    count: 429,
                },
                RejectionCount {
                    step: 0,
                    skill: Some(SkillKind::PullRight),
                    code: "ik",
                    count: 17,
                },
            ],
        }
    }

    #[test]
    fn stop_reasons_read_as_the_results_file_has_always_shown_them() {
        let cases = [
            (
                StopReason::BudgetSpent {
                    budget_s: 0.3,
                    tree: tree(),
                },
                "budget of 0.3 s spent after 812 samples (nodes per step 1/12/3; 2:grasp \
                 joint_limit 429, 1:pull_right ik 17)",
            ),
            (
                StopReason::SampleCap {
                    max_samples: 800,
                    tree: TreeSummary {
                        top_rejections: vec![],
                        ..tree()
                    },
                },
                "sample cap of 800 reached (nodes per step 1/12/3; no candidate arrived)",
            ),
            (
                StopReason::NoNodeLeft {
                    barren: 2,
                    barren_after: 4,
                    tree: tree(),
                },
                "no node left to sample after 812 samples: 2 node(s) dropped after 4 sampler \
                 jobs each came back without a candidate (nodes per step 1/12/3; 2:grasp \
                 joint_limit 429, 1:pull_right ik 17)",
            ),
            (
                StopReason::NoWorker {
                    wanted: WantedWorker::Sampler(Some(SamplerKind::Heuristic)),
                    waited_s: 5.0,
                },
                "no sampler worker of kind heuristic alive for 5.0 s",
            ),
            (
                StopReason::NoWorker {
                    wanted: WantedWorker::Sampler(None),
                    waited_s: 0.2,
                },
                "no sampler worker of kind any alive for 0.2 s",
            ),
            (
                StopReason::NoWorker {
                    wanted: WantedWorker::Registration,
                    waited_s: 5.0,
                },
                "no registration worker alive for 5.0 s",
            ),
            (StopReason::Interrupted, "interrupted"),
        ];
        for (reason, text) in cases {
            assert_eq!(reason.to_string(), text);
        }
        assert_eq!(StopReason::Interrupted.status(), Status::Failed);
        assert_eq!(
            StopReason::SampleCap {
                max_samples: 1,
                tree: tree()
            }
            .status(),
            Status::Ok
        );
    }
}
