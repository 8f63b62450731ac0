//! Checking candidates apart from applying them to the tree. [`Search::check`] and
//! [`Search::check_registered`] are pure (`&self`), so the candidates of a job are checked on a
//! [`CheckPool`]'s threads at once; [`Search::apply`] then grows the tree from the verdicts one
//! at a time, in candidate order. A job's children are thus the same, in the same order, and so
//! are the counts, whatever the thread count.

use std::borrow::Borrow;

use nalgebra::Isometry3;
use shared_types::messages::SkillKind;

use super::{CheckPool, Evaluation, Pending, SampleJob, Search};
use crate::skills::{SkillCandidate, SkillParams, SkillPlan};

/// A candidate's verdict, not yet applied to the tree.
#[derive(Debug, Clone)]
pub enum Checked {
    /// Feasible: its parameters and motion.
    Feasible(SkillParams, SkillPlan),
    /// Feasible as far as it can be checked before its subgoal is registered from its mask.
    NeedsRegistration(Pending),
    /// Infeasible, or refused before any check, with the reason's code.
    Rejected(&'static str),
}

/// A registered subgoal for a candidate that waited for it: the job, the candidate's pending
/// check and the subgoal.
pub type Registered = (SampleJob, Pending, Isometry3<f64>);

impl Search<'_> {
    /// Checks `candidate` (converted for `job`'s skill) on `job`'s node, touching nothing. A
    /// candidate without a subgoal (a mask to register) is checked as far as it can be without
    /// one (a grasp up to its squeeze).
    pub fn check(&self, job: &SampleJob, candidate: &SkillCandidate) -> Checked {
        let parent = &self.nodes[job.node];
        let transform = match job.transform_to_go.or(candidate.transform) {
            Some(t) => t,
            None if !candidate.mask.iter().any(|m| *m) => return Checked::Rejected("no_subgoal"),
            None => {
                let params = candidate.params(Isometry3::identity());
                let begun = match (job.skill, params.palm_right, params.palm_left) {
                    (SkillKind::Grasp, Some(right), Some(left)) => {
                        match self.planner.begin_grasp(
                            &right,
                            &left,
                            &parent.geometry,
                            None,
                            job.step as u32,
                        ) {
                            Ok(b) => Some(Box::new(b)),
                            Err(e) => return Checked::Rejected(e.code()),
                        }
                    }
                    _ => None,
                };
                return Checked::NeedsRegistration(Pending { params, begun });
            }
        };
        let params = candidate.params(transform);
        match self
            .planner
            .plan(&params, &parent.geometry, None, job.step as u32)
        {
            Ok(plan) => Checked::Feasible(params, plan),
            Err(e) => Checked::Rejected(e.code()),
        }
    }

    /// Finishes the check of a candidate that waited for its subgoal, `registered`, touching
    /// nothing.
    pub fn check_registered(
        &self,
        job: &SampleJob,
        pending: Pending,
        registered: Isometry3<f64>,
    ) -> Checked {
        let Pending { mut params, begun } = pending;
        params.transform = registered;
        let parent = &self.nodes[job.node];
        let plan = match begun {
            Some(b) => self.planner.finish_grasp(*b, registered, &parent.geometry),
            None => self
                .planner
                .plan(&params, &parent.geometry, None, job.step as u32),
        };
        match plan {
            Ok(plan) => Checked::Feasible(params, plan),
            Err(e) => Checked::Rejected(e.code()),
        }
    }

    /// Applies the verdict of a candidate for `job` to the tree: a feasible one grows a child
    /// (or ends the search at the goal), an infeasible one counts its reason. Counts one
    /// sample.
    pub fn apply(&mut self, job: &SampleJob, checked: Checked) -> Evaluation {
        if self.solution.is_some() {
            return Evaluation::Rejected("search_done");
        }
        self.samples += 1;
        self.apply_verdict(job, checked)
    }

    /// [`Search::apply`] for the verdict of [`Search::check_registered`] (its sample was
    /// counted when its candidate was applied).
    pub fn apply_registered(&mut self, job: &SampleJob, checked: Checked) -> Evaluation {
        if self.solution.is_some() {
            return Evaluation::Rejected("search_done");
        }
        self.apply_verdict(job, checked)
    }

    fn apply_verdict(&mut self, job: &SampleJob, checked: Checked) -> Evaluation {
        match checked {
            Checked::Feasible(params, plan) => self.grow(job, params, plan),
            Checked::NeedsRegistration(pending) => Evaluation::NeedsRegistration(pending),
            Checked::Rejected(code) => self.reject(job.step, code),
        }
    }

    /// Checks a candidate for `job` and grows the tree ([`Search::check`], then
    /// [`Search::apply`]); if it needs its subgoal registered first, returns
    /// [`Evaluation::NeedsRegistration`] for [`Search::evaluate_registered`]. Every call counts
    /// one sample.
    pub fn evaluate(&mut self, job: &SampleJob, candidate: &SkillCandidate) -> Evaluation {
        if self.solution.is_some() {
            return Evaluation::Rejected("search_done");
        }
        let checked = self.check(job, candidate);
        self.apply(job, checked)
    }

    /// Finishes the check of a candidate that waited for its subgoal, `registered` (the sample
    /// was counted by [`Search::evaluate`]).
    pub fn evaluate_registered(
        &mut self,
        job: &SampleJob,
        pending: Pending,
        registered: Isometry3<f64>,
    ) -> Evaluation {
        if self.solution.is_some() {
            return Evaluation::Rejected("search_done");
        }
        let checked = self.check_registered(job, pending, registered);
        self.apply_registered(job, checked)
    }

    /// The candidates of one job: each checked on `pool` (in parallel) while `go_on` says so,
    /// the verdicts then applied in candidate order up to the first candidate left unchecked or
    /// the first that reaches the goal. A candidate refused before any check (`Err(code)`,
    /// e.g. a malformed wire candidate) is counted as a rejection in its place. One evaluation
    /// per applied candidate, in order.
    pub fn evaluate_batch(
        &mut self,
        pool: &CheckPool,
        job: &SampleJob,
        candidates: &[Result<SkillCandidate, &'static str>],
        go_on: impl Fn() -> bool + Sync,
    ) -> Vec<Evaluation> {
        let search = &*self;
        let checked = pool.map(candidates.iter().collect(), |c| {
            go_on().then(|| match c {
                Ok(c) => search.check(job, c),
                Err(code) => Checked::Rejected(code),
            })
        });
        self.apply_in_order(
            checked.into_iter().map(|c| c.map(|c| (job, c))),
            Self::apply,
        )
    }

    /// Registered subgoals of waiting candidates, as [`Search::evaluate_batch`]: checked on
    /// `pool` while `go_on` says so, applied in the order given. One evaluation per applied
    /// subgoal, in order.
    pub fn evaluate_registered_batch(
        &mut self,
        pool: &CheckPool,
        registered: Vec<Registered>,
        go_on: impl Fn() -> bool + Sync,
    ) -> Vec<Evaluation> {
        let search = &*self;
        let checked = pool.map(registered, |(job, pending, t)| {
            go_on().then(|| {
                let c = search.check_registered(&job, pending, t);
                (job, c)
            })
        });
        self.apply_in_order(checked.into_iter(), Self::apply_registered)
    }

    /// Applies `verdicts` with `apply` in order, up to the first missing one or the first that
    /// reaches the goal.
    fn apply_in_order<J: Borrow<SampleJob>>(
        &mut self,
        verdicts: impl Iterator<Item = Option<(J, Checked)>>,
        apply: impl Fn(&mut Self, &SampleJob, Checked) -> Evaluation,
    ) -> Vec<Evaluation> {
        let mut out = Vec::new();
        for item in verdicts {
            let Some((job, c)) = item else { break };
            let e = apply(self, job.borrow(), c);
            let done = matches!(e, Evaluation::Goal(_));
            out.push(e);
            if done {
                break;
            }
        }
        out
    }
}
