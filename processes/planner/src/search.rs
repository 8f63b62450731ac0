//! The multi-step tree search over a plan skeleton (`docs/architecture.md` §10, the original `PointCloudTree`),
//! free of any transport: the caller asks it which node to sample next, feeds it the candidates
//! (and the registered subgoals of mask-only candidates) that come back, and it checks each for
//! feasibility, grows the tree, and reports a plan once a leaf reaches the goal.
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

use crate::skills::{
    GraspStart, Infeasible, MotionPlanner, ObjectGeometry, SkillParams, SkillPlan,
};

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

/// A candidate as the search consumes it (from a sampler's `Candidate`).
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateIn {
    /// Right palm contact pose, if the skill uses it.
    pub palm_right: Option<Isometry3<f64>>,
    /// Left palm contact pose, if the skill uses it.
    pub palm_left: Option<Isometry3<f64>>,
    /// The subgoal, when the sampler gave one.
    pub transform: Option<Isometry3<f64>>,
    /// The table-contact mask (one flag per cloud point), when the subgoal must be registered.
    pub mask: Vec<bool>,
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

    /// The transformation still to go from `node`, as the last step's skill can apply it.
    fn to_go(&self, node: usize, skill: SkillKind) -> Isometry3<f64> {
        let n = &self.nodes[node];
        let t = self.goal * n.total.inverse();
        match skill {
            SkillKind::Grasp => t,
            _ => project_se2(&t, &centroid(&n.cloud)),
        }
    }

    /// Checks a candidate for `job` and grows the tree. A candidate without a subgoal (a mask
    /// to register) is checked as far as it can be without one (a grasp up to its squeeze);
    /// if that holds it returns [`Evaluation::NeedsRegistration`] for
    /// [`Search::evaluate_registered`]. Every call counts one sample.
    pub fn evaluate(&mut self, job: &SampleJob, candidate: &CandidateIn) -> Evaluation {
        if self.solution.is_some() {
            return Evaluation::Rejected("search_done");
        }
        self.samples += 1;
        let mut params = SkillParams {
            skill: job.skill,
            palm_right: candidate.palm_right,
            palm_left: candidate.palm_left,
            transform: Isometry3::identity(),
        };
        match job.transform_to_go.or(candidate.transform) {
            Some(t) => params.transform = t,
            None if !candidate.mask.iter().any(|m| *m) => {
                return self.reject(job.step, "no_subgoal");
            }
            None => {
                let begun = match (job.skill, params.palm_right, params.palm_left) {
                    (SkillKind::Grasp, Some(right), Some(left)) => {
                        let parent = &self.nodes[job.node];
                        match self.planner.begin_grasp(
                            &right,
                            &left,
                            &parent.geometry,
                            None,
                            job.step as u32,
                        ) {
                            Ok(b) => Some(Box::new(b)),
                            Err(e) => return self.reject(job.step, infeasible_code(&e)),
                        }
                    }
                    _ => None,
                };
                return Evaluation::NeedsRegistration(Pending { params, begun });
            }
        }
        let parent = &self.nodes[job.node];
        match self
            .planner
            .plan(&params, &parent.geometry, None, job.step as u32)
        {
            Ok(plan) => self.grow(job, params, plan),
            Err(e) => self.reject(job.step, infeasible_code(&e)),
        }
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
            Ok(plan) => self.grow(job, params, plan),
            Err(e) => self.reject(job.step, infeasible_code(&e)),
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

    /// Position (m) and orientation (rad) error of a total transform against the goal.
    pub fn goal_error(&self, total: &Isometry3<f64>) -> (f64, f64) {
        let c = self.root_centroid;
        let pos = ((total * c) - (self.goal * c)).norm();
        let ori = total.rotation.angle_to(&self.goal.rotation);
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

fn infeasible_code(e: &Infeasible) -> &'static str {
    e.code()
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
mod tests {
    use super::*;

    use crate::skills::{palm_from_axes, transform_about};
    use rand::SeedableRng;
    use shared_types::config::Config;

    fn planner() -> MotionPlanner {
        MotionPlanner::from_config(&Config::default_config()).unwrap()
    }

    /// Surface points of an axis-aligned box resting on the table at (x, y).
    fn box_cloud(x: f64, y: f64, d: [f64; 3]) -> Vec<Point3<f64>> {
        let mut pts = Vec::new();
        let n = 5;
        for i in 0..=n {
            for j in 0..=n {
                let u = i as f64 / n as f64 - 0.5;
                let v = j as f64 / n as f64 - 0.5;
                for s in [-0.5, 0.5] {
                    pts.push(Point3::new(s * d[0], u * d[1], v * d[2]));
                    pts.push(Point3::new(u * d[0], s * d[1], v * d[2]));
                    pts.push(Point3::new(u * d[0], v * d[1], s * d[2]));
                }
            }
        }
        pts.iter()
            .map(|p| Point3::new(p.x + x, p.y + y, p.z + d[2] / 2.0))
            .collect()
    }

    fn tolerance() -> GoalTolerance {
        GoalTolerance {
            pos_m: 0.02,
            ori_rad: 15f64.to_radians(),
        }
    }

    fn top_palm(c: Point3<f64>, h: f64) -> Isometry3<f64> {
        // Palm on the top face: normal up, fingers along +x.
        palm_from_axes(
            [0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [c.x, c.y, h],
        )
    }

    #[test]
    fn one_step_pull_reaches_the_goal_with_the_transformation_to_go() {
        let planner = planner();
        let d = [0.06, 0.08, 0.05];
        let cloud = box_cloud(0.4, -0.15, d);
        let c = centroid(&cloud);
        let goal = transform_about(
            [c.x, c.y, c.z],
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
            [c.x + 0.05, c.y + 0.03, c.z],
        );
        let mut search =
            Search::new(&planner, &[SkillKind::PullRight], cloud, goal, tolerance()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let job = search.next_job(&mut rng).unwrap();
        assert_eq!(job.step, 0);
        let to_go = job.transform_to_go.unwrap();
        assert!((to_go.translation.vector - goal.translation.vector).norm() < 1e-9);
        let candidate = CandidateIn {
            palm_right: Some(top_palm(c, d[2])),
            palm_left: None,
            transform: None,
            mask: vec![],
        };
        let e = search.evaluate(&job, &candidate);
        assert!(matches!(e, Evaluation::Goal(_)), "{e:?}");
        let plan = search.solution().unwrap();
        assert_eq!(plan.len(), 1);
        let (pos, ori) = search.solution_error().unwrap();
        assert!(pos < 1e-9 && ori < 1e-9);
        let wps = concatenate(&plan, 0.1);
        assert!(wps.windows(2).all(|w| w[1].t_s > w[0].t_s));
        assert!(search.next_job(&mut rng).is_none(), "done");
    }

    #[test]
    fn infeasible_candidates_are_rejected_with_their_reason_and_grow_nothing() {
        let planner = planner();
        let d = [0.06, 0.08, 0.05];
        let cloud = box_cloud(0.4, -0.15, d);
        let c = centroid(&cloud);
        let mut search = Search::new(
            &planner,
            &[SkillKind::PullRight, SkillKind::Grasp],
            cloud,
            Isometry3::identity(),
            tolerance(),
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let job = search.next_job(&mut rng).unwrap();
        assert_eq!(job.step, 0);
        assert!(job.transform_to_go.is_none(), "not the last step");
        // Palm inside the table.
        let bad = CandidateIn {
            palm_right: Some(top_palm(c, -0.05)),
            palm_left: None,
            transform: Some(Isometry3::translation(0.02, 0.0, 0.0)),
            mask: vec![],
        };
        let e = search.evaluate(&job, &bad);
        assert!(matches!(e, Evaluation::Rejected(_)), "{e:?}");
        assert_eq!(search.nodes(), 1);
        // A mask-only candidate needs registration first.
        let masked = CandidateIn {
            palm_right: Some(top_palm(c, d[2])),
            palm_left: None,
            transform: None,
            mask: vec![true; 3],
        };
        assert!(matches!(
            search.evaluate(&job, &masked),
            Evaluation::NeedsRegistration(_)
        ));
        // A feasible pull that leaves the object outside the grasp region grows nothing.
        let short = CandidateIn {
            transform: Some(Isometry3::translation(0.03, 0.02, 0.0)),
            mask: vec![],
            ..masked
        };
        assert_eq!(
            search.evaluate(&job, &short),
            Evaluation::Rejected("next_precondition")
        );
        // A good pull into the grasp region becomes a child in the grasp buffer.
        let good = CandidateIn {
            transform: Some(Isometry3::translation(0.0, 0.1, 0.0)),
            ..short
        };
        assert!(matches!(search.evaluate(&job, &good), Evaluation::Child(1)));
        assert_eq!(search.samples(), 4);
    }

    #[test]
    fn a_masked_grasp_is_checked_up_to_its_squeeze_before_it_is_registered() {
        let planner = planner();
        let d = [0.08, 0.08, 0.12];
        let cloud = box_cloud(0.4, 0.0, d);
        let n = cloud.len();
        let mut search = Search::new(
            &planner,
            &[SkillKind::Grasp, SkillKind::PullRight],
            cloud,
            Isometry3::identity(),
            tolerance(),
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let job = search.next_job(&mut rng).unwrap();
        assert!(job.transform_to_go.is_none());
        // Palms on the ±y faces, fingers forward (+x).
        let right = palm_from_axes(
            [0.0, 0.0, 1.0],
            [0.0, -1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.4, -0.04, 0.06],
        );
        let left = palm_from_axes(
            [0.0, 0.0, -1.0],
            [0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.4, 0.04, 0.06],
        );
        let mut mask = vec![false; n];
        mask[..10].fill(true);
        // Palms sunk into the table fail before any registration.
        let sunk = Isometry3::translation(0.0, 0.0, -0.07);
        let low = CandidateIn {
            palm_right: Some(sunk * right),
            palm_left: Some(sunk * left),
            transform: None,
            mask: mask.clone(),
        };
        assert_eq!(
            search.evaluate(&job, &low),
            Evaluation::Rejected("palm_table")
        );
        // Good palms wait for their subgoal; a failed registration grows nothing.
        let good = CandidateIn {
            palm_right: Some(right),
            palm_left: Some(left),
            transform: None,
            mask,
        };
        let Evaluation::NeedsRegistration(pending) = search.evaluate(&job, &good) else {
            panic!("the grasp's start is feasible");
        };
        search.registration_failed(&job);
        assert_eq!(search.rejections()[&(0, "registration_failed")], 1);
        // Registered: tip the box forward onto its side, about the grasp axis.
        let tip = transform_about(
            [0.4, 0.0, 0.06],
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
            [0.4, 0.0, 0.04],
        );
        assert_eq!(
            search.evaluate_registered(&job, pending, tip),
            Evaluation::Child(1)
        );
        assert_eq!(search.buffer_sizes(), "1/1");
        assert_eq!(
            search.samples(),
            2,
            "one per candidate: registrations add none"
        );
    }

    #[test]
    fn a_node_whose_sampler_never_finds_a_candidate_stops_being_sampled() {
        let planner = planner();
        let d = [0.06, 0.08, 0.05];
        let cloud = box_cloud(0.4, -0.15, d);
        let c = centroid(&cloud);
        let skeleton = [SkillKind::PullRight, SkillKind::Grasp];
        let mut search = Search::new(
            &planner,
            &skeleton,
            cloud.clone(),
            Isometry3::identity(),
            tolerance(),
        )
        .unwrap()
        .with_barren_after(2);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let job = search.next_job(&mut rng).unwrap();
        search.sampler_answered(0);
        let pull = CandidateIn {
            palm_right: Some(top_palm(c, d[2])),
            palm_left: None,
            transform: Some(Isometry3::translation(0.0, 0.1, 0.0)),
            mask: vec![],
        };
        assert!(matches!(search.evaluate(&job, &pull), Evaluation::Child(1)));
        // The child's grasp sampler comes back empty twice: it leaves its buffer.
        assert!(!search.sampler_failed(1));
        assert_eq!(search.buffer_sizes(), "1/1");
        assert!(search.sampler_failed(1));
        assert_eq!(search.buffer_sizes(), "1/0");
        assert_eq!(search.barren(), 1);
        for _ in 0..20 {
            assert_eq!(search.next_job(&mut rng).unwrap().node, 0);
        }
        // The root once had candidates: failures never make it barren.
        for _ in 0..5 {
            assert!(!search.sampler_failed(0));
        }
        assert!(!search.exhausted());
        assert_eq!(search.rejections()[&(1, "sampler_failed")], 2);
        assert_eq!(search.rejections()[&(0, "sampler_failed")], 5);
        assert_eq!(search.samples(), 8, "1 pull + 7 failed jobs");

        // A root that never gets a candidate exhausts the search.
        let mut search = Search::new(
            &planner,
            &skeleton,
            cloud,
            Isometry3::identity(),
            tolerance(),
        )
        .unwrap()
        .with_barren_after(3);
        for _ in 0..2 {
            assert!(!search.sampler_failed(0));
            assert!(!search.exhausted());
        }
        assert!(search.sampler_failed(0));
        assert!(search.exhausted());
        assert!(search.next_job(&mut rng).is_none());
    }

    #[test]
    fn se2_projection_keeps_yaw_and_centroid_motion() {
        let c = Point3::new(0.4, 0.1, 0.03);
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4);
        let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.05);
        let t = transform_about([c.x, c.y, c.z], yaw * tilt, [0.45, 0.0, 0.035]);
        let p = project_se2(&t, &c);
        let moved = p * c;
        assert!((moved - Point3::new(0.45, 0.0, 0.03)).norm() < 1e-9);
        assert!(p.rotation.angle_to(&yaw) < 1e-9);
    }
}
