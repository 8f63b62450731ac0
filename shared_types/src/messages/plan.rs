use iceoryx2::prelude::ZeroCopySend;
use nalgebra::Isometry3;

use super::{FixedText, MsgHeader, SamplerKind, SkillKind};
use crate::pose::Pose7;
use crate::symmetry::{Symmetry, SymmetryDesc};
use crate::validate::MessageError;

/// Most steps of a plan skeleton.
pub const MAX_PLAN_STEPS: usize = 8;

/// A planning task for the planner: plan the skeleton on the cloud the camera published under
/// `header.trace_id` (the scene reset's trace), then execute the plan in the simulator.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::PlanRequest.v2")]
pub struct PlanRequest {
    /// Trace (the cloud's) and timing.
    pub header: MsgHeader,
    /// Steps used in `skeleton`.
    pub n_steps: u32,
    /// [`SkillKind`] codes of the skeleton, in order.
    pub skeleton: [u32; MAX_PLAN_STEPS],
    /// [`SamplerKind`] code of the sampler workers to use; 0 for any.
    pub sampler_flavour: u32,
    /// 1: execute the plan found in the simulator.
    pub execute: u32,
    /// Reserved, keep zero.
    pub reserved: u32,
    /// Desired object transform (world frame): object_goal = T_des · object_now.
    pub goal_transform: Pose7,
    /// Wall-clock budget (s); 0 for the planner's configured one.
    pub budget_s: f64,
    /// Candidates evaluated at most; 0 for the planner's configured cap.
    pub max_samples: u64,
    /// Seed of the search's randomness.
    pub seed: u64,
    /// The object's symmetry in the world frame at the start: the goal is met modulo it.
    pub symmetry: SymmetryDesc,
}

impl Default for PlanRequest {
    fn default() -> Self {
        PlanRequest {
            header: MsgHeader::default(),
            n_steps: 0,
            skeleton: [0; MAX_PLAN_STEPS],
            sampler_flavour: 0,
            execute: 1,
            reserved: 0,
            goal_transform: Pose7::IDENTITY,
            budget_s: 0.0,
            max_samples: 0,
            seed: 0,
            symmetry: SymmetryDesc::default(),
        }
    }
}

/// How much a planning task may spend; zeros leave the planner's configured limits.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlanBudget {
    /// Wall-clock budget (s); 0 for the planner's configured one.
    pub budget_s: f64,
    /// Candidates evaluated at most; 0 for the planner's configured cap.
    pub max_samples: u64,
}

impl PlanRequest {
    /// The request a driver sends for one problem: move the object from `start` (its pose in
    /// the cloud of task `trace_id`) to `goal` through `skeleton`, with the sampler workers of
    /// `sampler` (`None`: any), within `budget`, the search seeded by `seed`; the plan found is
    /// executed (see [`PlanRequest::with_execution`]).
    ///
    /// The goal travels as the transform `goal · start⁻¹`. A skeleton longer than
    /// [`MAX_PLAN_STEPS`] keeps its length in `n_steps`, so [`PlanRequest::validate`] rejects it.
    ///
    /// ```
    /// use nalgebra::Isometry3;
    /// use shared_types::messages::{PlanBudget, PlanRequest, SamplerKind, SkillKind};
    /// let start = Isometry3::translation(0.4, 0.0, 0.025);
    /// let goal = Isometry3::translation(0.3, 0.1, 0.025);
    /// let budget = PlanBudget { budget_s: 10.0, ..Default::default() };
    /// let skeleton = [SkillKind::PullRight, SkillKind::Grasp];
    /// let request =
    ///     PlanRequest::for_problem(7, &start, &goal, &skeleton, Some(SamplerKind::Heuristic), budget, 1);
    /// assert_eq!(request.skills().unwrap(), skeleton);
    /// assert!(request.validate().is_ok() && request.executes());
    /// ```
    pub fn for_problem(
        trace_id: u64,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        skeleton: &[SkillKind],
        sampler: Option<SamplerKind>,
        budget: PlanBudget,
        seed: u64,
    ) -> PlanRequest {
        let goal_transform = goal * start.inverse();
        let mut request = PlanRequest {
            header: MsgHeader::new(trace_id, 0),
            n_steps: skeleton.len() as u32,
            sampler_flavour: sampler.map_or(0, |k| k as u32),
            execute: 1,
            goal_transform: Pose7::from_isometry(&goal_transform),
            budget_s: budget.budget_s,
            max_samples: budget.max_samples,
            seed,
            ..Default::default()
        };
        for (slot, s) in request.skeleton.iter_mut().zip(skeleton) {
            *slot = *s as u32;
        }
        request
    }

    /// The request for an object of object-frame symmetry `symmetry` starting at `start`: any
    /// goal pose it maps onto itself by will do.
    pub fn with_symmetry(self, symmetry: &Symmetry, start: &Isometry3<f64>) -> PlanRequest {
        PlanRequest {
            symmetry: SymmetryDesc::from_symmetry(&symmetry.in_world(&start.rotation)),
            ..self
        }
    }

    /// The object's symmetry in the world frame, checked.
    pub fn symmetry(&self) -> Result<Symmetry, MessageError> {
        self.symmetry.to_symmetry()
    }

    /// The request, asking for the plan found to be executed in the simulator or not.
    pub fn with_execution(self, execute: bool) -> PlanRequest {
        PlanRequest {
            execute: u32::from(execute),
            ..self
        }
    }

    /// Whether the plan found is to be executed (`execute` is 1).
    pub fn executes(&self) -> bool {
        self.execute == 1
    }

    /// The sampler flavour asked for: `None` for any (or an unknown code, which
    /// [`PlanRequest::validate`] rejects).
    pub fn sampler(&self) -> Option<SamplerKind> {
        SamplerKind::from_code(self.sampler_flavour)
    }

    /// The skeleton's skills.
    pub fn skills(&self) -> Result<Vec<SkillKind>, MessageError> {
        let n = self.n_steps as usize;
        if n == 0 || n > MAX_PLAN_STEPS {
            return Err(MessageError::OutOfRange {
                field: "plan.n_steps",
                detail: format!("{n}, allowed 1..={MAX_PLAN_STEPS}"),
            });
        }
        self.skeleton[..n]
            .iter()
            .map(|&code| {
                SkillKind::from_code(code).ok_or(MessageError::UnknownCode {
                    field: "plan.skeleton",
                    code,
                })
            })
            .collect()
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), MessageError> {
        self.skills()?;
        if self.sampler_flavour != 0 && SamplerKind::from_code(self.sampler_flavour).is_none() {
            return Err(MessageError::UnknownCode {
                field: "plan.sampler_flavour",
                code: self.sampler_flavour,
            });
        }
        self.goal_transform.validate("plan.goal_transform")?;
        if !self.budget_s.is_finite() || !(0.0..=86_400.0).contains(&self.budget_s) {
            return Err(MessageError::OutOfRange {
                field: "plan.budget_s",
                detail: format!("{} s, allowed [0, 86400]", self.budget_s),
            });
        }
        self.symmetry()?;
        Ok(())
    }
}

/// One step of a found plan.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::PlanStep.v1")]
pub struct PlanStep {
    /// [`SkillKind`] code.
    pub skill: u32,
    /// Waypoints of this step in the executed trajectory.
    pub n_waypoints: u32,
    /// Right palm contact pose (world frame, at the step's start).
    pub palm_right: Pose7,
    /// Left palm contact pose (world frame, at the step's start).
    pub palm_left: Pose7,
    /// The step's object subgoal transform (world frame).
    pub transform: Pose7,
}

impl Default for PlanStep {
    fn default() -> Self {
        PlanStep {
            skill: 0,
            n_waypoints: 0,
            palm_right: Pose7::IDENTITY,
            palm_left: Pose7::IDENTITY,
            transform: Pose7::IDENTITY,
        }
    }
}

/// Where a planning task's wall time went (ns, summed over the task).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("rpo::PlanTimings.v3")]
pub struct PlanTimings {
    /// Camera → planner: the cloud's one-way hop.
    pub cloud_hop_ns: u64,
    /// Sampler jobs answered.
    pub sampler_jobs: u64,
    /// Sum of sampler round trips (job sent → candidates received).
    pub sampler_round_trip_ns: u64,
    /// Sum of the samplers' own compute time.
    pub sampler_compute_ns: u64,
    /// Sampler transport: jobs × 2 × the mean one-way hop of the results that arrived while
    /// the planner waited (send → wake-up).
    pub sampler_transport_ns: u64,
    /// Sampler transport the planner waited for: over the waits that sampler results ended,
    /// wake-up − the first result's send, plus the time its worker sat idle while that job
    /// was on its way (the transport on the task's critical path; the rest overlapped the
    /// planner's or the workers' own work).
    pub sampler_waited_transport_ns: u64,
    /// Registration jobs answered.
    pub registration_jobs: u64,
    /// Sum of registration round trips.
    pub registration_round_trip_ns: u64,
    /// Sum of the registration workers' own compute time.
    pub registration_compute_ns: u64,
    /// Sum of registration transport (as for the samplers).
    pub registration_transport_ns: u64,
    /// Registration transport the planner waited for (as for the samplers).
    pub registration_waited_transport_ns: u64,
    /// Feasibility checks (motion planning) in the planner.
    pub feasibility_ns: u64,
    /// Planner → simulator → planner round trip of the execution.
    pub execute_round_trip_ns: u64,
    /// Simulated physics inside that round trip (the simulator's compute).
    pub execute_compute_ns: u64,
    /// Jobs re-sent to another worker (deadline missed or worker gone).
    pub resent_jobs: u64,
    /// Jobs dropped as poison: sent `planner.job_attempts` times, never answered.
    pub dropped_jobs: u64,
    /// Planning wall time (request received → plan found or given up).
    pub planning_ns: u64,
}

/// User header of a plan result; the payload is the execution's contact samples.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rpo::PlanResultHeader.v3")]
pub struct PlanResultHeader {
    /// Same trace id and seq as the request.
    pub header: MsgHeader,
    /// A [`super::Status`] code: Ok when the search ran (planned or not), Rejected for a bad
    /// request, Failed when it could not run (no cloud, no worker, simulator error).
    pub status: u32,
    /// 1 when a plan reaching the goal was found.
    pub planned: u32,
    /// 1 when the plan was executed.
    pub executed: u32,
    /// Steps in `steps`.
    pub n_steps: u32,
    /// The plan.
    pub steps: [PlanStep; MAX_PLAN_STEPS],
    /// Candidates evaluated (feasibility-checked or rejected on arrival).
    pub samples: u64,
    /// Nodes in the search tree when it stopped.
    pub nodes: u64,
    /// Time breakdown.
    pub timings: PlanTimings,
    /// Object pose when the execution started (simulator's report).
    pub start_pose: Pose7,
    /// Object pose after the execution (simulator's report).
    pub final_pose: Pose7,
    /// Largest object speed during the execution (m/s).
    pub max_object_speed_mps: f64,
    /// Lowest height any point of the object reached during the execution (m).
    pub lowest_z_m: f64,
    /// Contact samples in the payload.
    pub n_contacts: u32,
    /// Reserved, keep zero.
    pub reserved: u32,
    /// Why planning or execution failed.
    pub reason: FixedText,
}

impl PlanResultHeader {
    /// Whether a plan reaching the goal was found (`planned` is 1).
    pub fn planned(&self) -> bool {
        self.planned == 1
    }

    /// Records whether a plan reaching the goal was found.
    pub fn set_planned(&mut self, planned: bool) {
        self.planned = u32::from(planned);
    }

    /// Whether the plan was executed (`executed` is 1).
    pub fn executed(&self) -> bool {
        self.executed == 1
    }

    /// Records whether the plan was executed.
    pub fn set_executed(&mut self, executed: bool) {
        self.executed = u32::from(executed);
    }
}

impl Default for PlanResultHeader {
    fn default() -> Self {
        PlanResultHeader {
            header: MsgHeader::default(),
            status: 0,
            planned: 0,
            executed: 0,
            n_steps: 0,
            steps: [PlanStep::default(); MAX_PLAN_STEPS],
            samples: 0,
            nodes: 0,
            timings: PlanTimings::default(),
            start_pose: Pose7::IDENTITY,
            final_pose: Pose7::IDENTITY,
            max_object_speed_mps: 0.0,
            lowest_z_m: 0.0,
            n_contacts: 0,
            reserved: 0,
            reason: FixedText::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// The request the drivers built field by field (`rpo`'s evaluation runner and soak), kept
    /// here as the reference `for_problem` must reproduce exactly.
    #[allow(clippy::too_many_arguments)] // one argument per input the drivers used
    fn by_hand(
        trace_id: u64,
        start: &Isometry3<f64>,
        goal: &Isometry3<f64>,
        skills: &[SkillKind],
        flavour: u32,
        budget_s: f64,
        max_samples: u64,
        seed: u64,
    ) -> PlanRequest {
        let goal_transform = goal * start.inverse();
        let mut request = PlanRequest {
            header: MsgHeader::new(trace_id, 0),
            n_steps: skills.len() as u32,
            sampler_flavour: flavour,
            execute: 1,
            goal_transform: Pose7::from_isometry(&goal_transform),
            budget_s,
            max_samples,
            seed,
            ..Default::default()
        };
        for (slot, s) in request.skeleton.iter_mut().zip(skills) {
            *slot = *s as u32;
        }
        request
    }

    #[test]
    fn a_problem_request_has_the_fields_the_drivers_set_by_hand() {
        let start = Isometry3::new(
            Vector3::new(0.41, 0.04, 0.0675),
            Vector3::new(0.0, 0.0, 0.3),
        );
        let goal = Isometry3::new(Vector3::new(0.3, -0.1, 0.04), Vector3::new(0.0, 1.2, 0.1));
        let skills = [SkillKind::PullRight, SkillKind::Grasp, SkillKind::PushLeft];
        let budget = PlanBudget {
            budget_s: 12.5,
            max_samples: 400,
        };
        let sampler = Some(SamplerKind::Learned);
        let made = PlanRequest::for_problem(9, &start, &goal, &skills, sampler, budget, 17);
        let mut expected = by_hand(9, &start, &goal, &skills, 3, 12.5, 400, 17);
        expected.header = made.header; // the clock moved on
        assert_eq!(made, expected);
        assert_eq!((made.header.trace_id, made.header.seq), (9, 0));
        assert_eq!(made.skills().unwrap(), skills);
        assert_eq!(made.sampler(), sampler);
        assert!(made.executes() && made.validate().is_ok());

        // The soak's form: no execution, the planner's sample cap.
        let soak = PlanRequest::for_problem(
            9,
            &start,
            &goal,
            &skills[..1],
            Some(SamplerKind::Uniform),
            PlanBudget {
                budget_s: 2.0,
                ..Default::default()
            },
            5u64.wrapping_add(3),
        )
        .with_execution(false);
        let mut expected = by_hand(9, &start, &goal, &skills[..1], 1, 2.0, 0, 8);
        expected.execute = 0;
        expected.header = soak.header;
        assert_eq!(soak, expected);
        assert!(!soak.executes());
        assert!(soak.with_execution(true).executes());
    }

    #[test]
    fn a_problem_request_for_any_sampler_or_too_long_a_skeleton() {
        let at = Isometry3::translation(0.4, 0.0, 0.025);
        let any = PlanRequest::for_problem(
            1,
            &at,
            &at,
            &[SkillKind::Grasp],
            None,
            PlanBudget::default(),
            0,
        );
        assert_eq!((any.sampler_flavour, any.sampler()), (0, None));
        assert_eq!(any.goal_transform, Pose7::IDENTITY);
        let long = [SkillKind::PullLeft; MAX_PLAN_STEPS + 1];
        let r = PlanRequest::for_problem(1, &at, &at, &long, None, PlanBudget::default(), 0);
        assert_eq!(r.n_steps as usize, MAX_PLAN_STEPS + 1);
        assert!(r.validate().is_err());
    }

    #[test]
    fn result_flags_read_as_they_were_set() {
        let mut r = PlanResultHeader::default();
        assert!(!r.planned() && !r.executed());
        r.set_planned(true);
        r.set_executed(true);
        assert_eq!((r.planned, r.executed), (1, 1));
        assert!(r.planned() && r.executed());
        r.set_executed(false);
        assert_eq!(r.executed, 0);
    }

    #[test]
    fn skeleton_and_fields_are_checked() {
        let mut r = PlanRequest {
            n_steps: 2,
            ..Default::default()
        };
        r.skeleton[0] = SkillKind::PullRight as u32;
        r.skeleton[1] = SkillKind::Grasp as u32;
        assert_eq!(
            r.skills().unwrap(),
            vec![SkillKind::PullRight, SkillKind::Grasp]
        );
        assert!(r.validate().is_ok());
        r.skeleton[1] = 99;
        assert!(r.validate().is_err());
        r.skeleton[1] = SkillKind::Grasp as u32;
        r.budget_s = f64::NAN;
        assert!(r.validate().is_err());
        r.budget_s = 1.0;
        r.n_steps = 0;
        assert!(r.validate().is_err());
        r.n_steps = 2;
        r.sampler_flavour = 42;
        assert!(r.validate().is_err());
    }
}
