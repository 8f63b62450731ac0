//! The multi-step tree search over a plan skeleton (`docs/architecture.md` §10, the original `PointCloudTree`),
//! free of any transport: the caller asks it which node to sample next, feeds it the candidates
//! (and the registered subgoals of mask-only candidates) that come back, and it checks each for
//! feasibility, grows the tree, and reports a plan once a leaf reaches the goal.
//!
//! A check touches nothing (`check.rs`: [`Search::check`], on `&self`), so a job's candidates
//! are checked together on the threads of a [`CheckPool`] (`pool.rs`), and the tree then grows
//! from their verdicts in candidate order ([`Search::apply`]): the same children, in the same
//! order, whatever the thread count ([`Search::evaluate_batch`]).
//!
//! One node buffer per skeleton step: buffer `i` holds the nodes whose next skill is step `i`
//! (the root, the start cloud, is in buffer 0). A feasible candidate for a node of buffer `i`
//! becomes a child in buffer `i + 1` carrying the parent's cloud moved by the candidate's
//! subgoal T. The last step's subgoal is the transformation still to go,
//! `T_K = T_des · (T_{K−1} ⋯ T_0)⁻¹` (projected onto SE(2) for pull and push), so only its palms
//! are sampled; a leaf whose total transform is within the goal tolerances of `T_des` ends the
//! search.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use shared_types::messages::{JointWaypoint, SkillKind};
use shared_types::symmetry::Symmetry;

use crate::skills::{GraspStart, MotionPlanner, ObjectGeometry, SkillParams, SkillPlan};

mod check;
mod pool;

pub use check::{Checked, Registered};
pub use pool::{CheckPool, CheckPoolError};

/// Tolerances of the goal test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalTolerance {
    /// Largest distance between the planned and desired final centroid (m).
    pub pos_m: f64,
    /// Largest angle between the planned and desired final orientation (rad).
    pub ori_rad: f64,
}

/// What a sampler is asked for one node.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleJob {
    /// The node to expand.
    pub node: usize,
    /// Its skeleton step (index of the skill to apply).
    pub step: usize,
    /// The skill.
    pub skill: SkillKind,
    /// The node's cloud (world frame).
    pub cloud: Vec<Point3<f64>>,
    /// The subgoal to use on the last step (the transformation to go).
    pub transform_to_go: Option<Isometry3<f64>>,
}

/// What became of one candidate.
#[derive(Debug, Clone, PartialEq)]
pub enum Evaluation {
    /// Feasible: a child was added.
    Child(usize),
    /// Feasible, and the child reaches the goal: the search is done.
    Goal(usize),
    /// Feasible as far as it can be checked without its subgoal, which must first come from
    /// registering the mask: send the mask to a registration worker and call
    /// [`Search::evaluate_registered`] with this and the result.
    NeedsRegistration(Pending),
    /// Rejected, with the reason's code.
    Rejected(&'static str),
}

/// A candidate waiting for its registered subgoal: for a grasp, its plan up to the squeeze.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending {
    params: SkillParams,
    begun: Option<Box<GraspStart>>,
}

struct Node {
    step: usize,
    cloud: Vec<Point3<f64>>,
    geometry: ObjectGeometry,
    /// Object transform from the root to this node (world frame).
    total: Isometry3<f64>,
    parent: Option<usize>,
    /// The step that produced this node from its parent.
    via: Option<(SkillParams, SkillPlan)>,
    /// Sampler jobs for this node that came back without a candidate.
    failed_jobs: u32,
    /// Whether a sampler job for this node ever came back with candidates.
    answered: bool,
}

/// One step of a found plan.
#[derive(Debug, Clone)]
pub struct PlannedStep {
    /// Its parameters.
    pub params: SkillParams,
    /// Its motion.
    pub plan: SkillPlan,
}

/// The search state of one planning task.
pub struct Search<'a> {
    planner: &'a MotionPlanner,
    skeleton: Vec<SkillKind>,
    goal: Isometry3<f64>,
    symmetry: Symmetry,
    tolerance: GoalTolerance,
    nodes: Vec<Node>,
    buffers: Vec<Vec<usize>>,
    root_centroid: Point3<f64>,
    solution: Option<usize>,
    samples: u64,
    rejections: std::collections::BTreeMap<(usize, &'static str), u64>,
    barren_after: u32,
    barren: usize,
}

/// Why a search cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// The skeleton is empty.
    #[error("the plan skeleton is empty")]
    EmptySkeleton,
    /// The start cloud is unusable.
    #[error("the start cloud is unusable: {0}")]
    BadCloud(String),
}

/// The SE(2) part of `t`: its yaw about world z and its xy translation, for a rotation about
/// the point `c` (so the object's centroid moves as `t` moves it, height kept).
pub fn project_se2(t: &Isometry3<f64>, c: &Point3<f64>) -> Isometry3<f64> {
    let x = t.rotation * Vector3::x();
    let yaw = x.y.atan2(x.x);
    let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
    let moved = t * c;
    Translation3::new(moved.x, moved.y, c.z) * rot * Translation3::new(-c.x, -c.y, -c.z)
}

impl<'a> Search<'a> {
    /// A search for `skeleton` from the world-frame `cloud` to the desired transform `goal`
    /// (object_goal = goal · object_now).
    pub fn new(
        planner: &'a MotionPlanner,
        skeleton: &[SkillKind],
        cloud: Vec<Point3<f64>>,
        goal: Isometry3<f64>,
        tolerance: GoalTolerance,
    ) -> Result<Search<'a>, SearchError> {
        if skeleton.is_empty() {
            return Err(SearchError::EmptySkeleton);
        }
        if cloud.len() < 4 {
            return Err(SearchError::BadCloud(format!("{} points", cloud.len())));
        }
        if !cloud.iter().all(|p| p.coords.iter().all(|v| v.is_finite())) {
            return Err(SearchError::BadCloud("non-finite points".into()));
        }
        let geometry = ObjectGeometry::from_cloud(&cloud)
            .ok_or_else(|| SearchError::BadCloud("it spans no volume".into()))?;
        let root_centroid = centroid(&cloud);
        let root = Node {
            step: 0,
            cloud,
            geometry,
            total: Isometry3::identity(),
            parent: None,
            via: None,
            failed_jobs: 0,
            answered: false,
        };
        let mut buffers = vec![Vec::new(); skeleton.len()];
        buffers[0].push(0);
        Ok(Search {
            planner,
            skeleton: skeleton.to_vec(),
            goal,
            symmetry: Symmetry::none(),
            tolerance,
            nodes: vec![root],
            buffers,
            root_centroid,
            solution: None,
            samples: 0,
            rejections: Default::default(),
            barren_after: u32::MAX,
            barren: 0,
        })
    }

    /// Meets the goal modulo `symmetry` (the object's, in the world frame at the start): a
    /// leaf whose transform differs from the goal by a rotation of it about the object's
    /// centroid is at the goal, and the last step is sampled towards the nearest such goal.
    pub fn with_symmetry(mut self, symmetry: Symmetry) -> Self {
        self.symmetry = symmetry;
        self
    }

    /// Stops sampling a node once `n` sampler jobs for it came back empty and none with a
    /// candidate (by default a node is sampled for as long as the search runs). Such a node's
    /// jobs cost only transport, as each comes back at once, and take the budget from nodes
    /// that can grow.
    pub fn with_barren_after(mut self, n: u32) -> Self {
        self.barren_after = n.max(1);
        self
    }

    /// The next node to expand: a uniformly chosen non-empty buffer, a uniformly chosen node in
    /// it. `None` once the goal is reached or no node is left to sample ([`Search::exhausted`]).
    pub fn next_job(&self, rng: &mut ChaCha8Rng) -> Option<SampleJob> {
        if self.solution.is_some() {
            return None;
        }
        let filled: Vec<usize> = (0..self.buffers.len())
            .filter(|&i| !self.buffers[i].is_empty())
            .collect();
        if filled.is_empty() {
            return None;
        }
        let step = filled[rng.random_range(0..filled.len())];
        let buffer = &self.buffers[step];
        let node = buffer[rng.random_range(0..buffer.len())];
        let skill = self.skeleton[step];
        let transform_to_go = (step + 1 == self.skeleton.len()).then(|| self.to_go(node, skill));
        Some(SampleJob {
            node,
            step,
            skill,
            cloud: self.nodes[node].cloud.clone(),
            transform_to_go,
        })
    }

    /// The goal equivalent to the desired one under the object's symmetry that is nearest to a
    /// transform `total` (the desired goal turned about the start centroid by a symmetry).
    fn nearest_goal(&self, total: &Isometry3<f64>) -> Isometry3<f64> {
        let s = self
            .symmetry
            .nearest(&(self.goal.rotation.inverse() * total.rotation));
        let c = self.root_centroid.coords;
        self.goal * Translation3::from(c) * s * Translation3::from(-c)
    }

    /// The transformation still to go from `node`, as the last step's skill can apply it.
    fn to_go(&self, node: usize, skill: SkillKind) -> Isometry3<f64> {
        let n = &self.nodes[node];
        let t = self.nearest_goal(&n.total) * n.total.inverse();
        match skill {
            SkillKind::Grasp => t,
            _ => project_se2(&t, &centroid(&n.cloud)),
        }
    }

    /// A candidate for `job` whose registration failed (the sample was counted by
    /// [`Search::evaluate`]).
    pub fn registration_failed(&mut self, job: &SampleJob) {
        self.reject(job.step, "registration_failed");
    }

    /// Adds the child a feasible step makes, or ends the search if it reaches the goal.
    fn grow(&mut self, job: &SampleJob, params: SkillParams, plan: SkillPlan) -> Evaluation {
        let transform = params.transform;
        let parent = &self.nodes[job.node];
        let total = transform * parent.total;
        let cloud: Vec<Point3<f64>> = parent.cloud.iter().map(|p| transform * p).collect();
        let geometry = parent.geometry.transformed(&transform);
        let step = job.step + 1;
        if step < self.skeleton.len()
            && !self
                .planner
                .precondition_holds(self.skeleton[step], &geometry)
        {
            // No instance of the next skill could start from this child.
            return self.reject(job.step, "next_precondition");
        }
        let id = self.nodes.len();
        self.nodes.push(Node {
            step,
            cloud,
            geometry,
            total,
            parent: Some(job.node),
            via: Some((params, plan)),
            failed_jobs: 0,
            answered: false,
        });
        if step < self.skeleton.len() {
            self.buffers[step].push(id);
            return Evaluation::Child(id);
        }
        if self.reaches_goal(&total) {
            self.solution = Some(id);
            Evaluation::Goal(id)
        } else {
            self.reject(job.step, "goal_missed")
        }
    }

    /// Notes that a sampler job for `node` came back with candidates.
    pub fn sampler_answered(&mut self, node: usize) {
        self.nodes[node].answered = true;
    }

    /// Notes that a sampler job for `node` came back without a candidate (counted as one
    /// `sampler_failed` sample). A node that never got a candidate stops being sampled after
    /// the configured number of such jobs; returns whether this made it barren.
    pub fn sampler_failed(&mut self, node: usize) -> bool {
        let step = self.nodes[node].step;
        self.count_rejection(step, "sampler_failed");
        let n = &mut self.nodes[node];
        n.failed_jobs += 1;
        if n.answered || n.failed_jobs != self.barren_after {
            return false;
        }
        self.buffers[step].retain(|&id| id != node);
        self.barren += 1;
        true
    }

    /// Whether no node is left to sample: every node the tree grew is barren.
    pub fn exhausted(&self) -> bool {
        self.solution.is_none() && self.buffers.iter().all(Vec::is_empty)
    }

    /// Nodes no longer sampled because their sampler never found a candidate.
    pub fn barren(&self) -> usize {
        self.barren
    }

    /// Counts a rejection of a candidate for step `step` that happened outside
    /// [`Search::evaluate`] (e.g. a failed registration).
    pub fn count_rejection(&mut self, step: usize, code: &'static str) {
        self.samples += 1;
        *self.rejections.entry((step, code)).or_insert(0) += 1;
    }

    fn reject(&mut self, step: usize, code: &'static str) -> Evaluation {
        *self.rejections.entry((step, code)).or_insert(0) += 1;
        Evaluation::Rejected(code)
    }

    fn reaches_goal(&self, total: &Isometry3<f64>) -> bool {
        let (pos, ori) = self.goal_error(total);
        pos < self.tolerance.pos_m && ori < self.tolerance.ori_rad
    }

    /// Position (m) and orientation (rad) error of a total transform against the goal, modulo
    /// the object's symmetry.
    pub fn goal_error(&self, total: &Isometry3<f64>) -> (f64, f64) {
        let c = self.root_centroid;
        let goal = self.nearest_goal(total);
        let pos = ((total * c) - (goal * c)).norm();
        let ori = total.rotation.angle_to(&goal.rotation);
        (pos, ori)
    }

    /// Candidates evaluated so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Nodes in the tree.
    pub fn nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Nodes per buffer (buffer `i` holds the nodes whose next step is `i`), as `1/12/3`.
    pub fn buffer_sizes(&self) -> String {
        self.buffers
            .iter()
            .map(|b| b.len().to_string())
            .collect::<Vec<_>>()
            .join("/")
    }

    /// Rejections by (skeleton step, code).
    pub fn rejections(&self) -> &std::collections::BTreeMap<(usize, &'static str), u64> {
        &self.rejections
    }

    /// The plan, root first, once the goal is reached.
    pub fn solution(&self) -> Option<Vec<PlannedStep>> {
        let mut id = self.solution?;
        let mut steps = Vec::new();
        while let Some(parent) = self.nodes[id].parent {
            let (params, plan) = self.nodes[id].via.clone()?;
            steps.push(PlannedStep { params, plan });
            id = parent;
        }
        steps.reverse();
        Some(steps)
    }

    /// The planned total transform and its error against the goal, once reached.
    pub fn solution_error(&self) -> Option<(f64, f64)> {
        self.solution
            .map(|id| self.goal_error(&self.nodes[id].total))
    }

    /// The skill of step `i`.
    pub fn skill(&self, i: usize) -> SkillKind {
        self.skeleton[i]
    }

    /// Steps in the skeleton.
    pub fn len(&self) -> usize {
        self.skeleton.len()
    }

    /// Whether the skeleton is empty (never: [`Search::new`] refuses it).
    pub fn is_empty(&self) -> bool {
        self.skeleton.is_empty()
    }

    /// The node a step was taken from (for diagnostics).
    pub fn node_step(&self, node: usize) -> usize {
        self.nodes[node].step
    }
}

/// The mean of a cloud.
pub fn centroid(points: &[Point3<f64>]) -> Point3<f64> {
    let n = points.len().max(1) as f64;
    Point3::from(points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / n)
}

/// The steps' trajectories as one execution: each step's waypoints shifted to start `gap_s`
/// after the previous step ended (every step runs home → home).
pub fn concatenate(steps: &[PlannedStep], gap_s: f64) -> Vec<JointWaypoint> {
    let mut out: Vec<JointWaypoint> = Vec::new();
    for s in steps {
        let shift = out.last().map_or(0.0, |last| last.t_s + gap_s);
        out.extend(s.plan.waypoints.iter().map(|w| JointWaypoint {
            t_s: w.t_s + shift,
            ..*w
        }));
    }
    out
}

#[cfg(test)]
mod tests;
