//! From palm Cartesian paths to checked joint trajectories: IK at every waypoint (seeded by the
//! previous one), joint jump, limit, velocity and singularity checks, collision checks against
//! the table, the object (moving with the skill) and the other arm.

use nalgebra::{Isometry3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::config::Config;
use shared_types::messages::{ARM_DOF, JointWaypoint, SkillKind};
use thiserror::Error;

use super::object::ObjectGeometry;
use super::params::{SkillOptions, SkillParams};
use robot::collision::{Collision, CollisionChecker, Environment, PalmContact};
use robot::{Arm, DOF, IkError, IkOptions, IkSolver, Joints, RobotModel};

/// Why a skill instance is infeasible: the first failed check.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Infeasible {
    /// A palm touches the table at the start or goal contact pose.
    #[error("{arm:?} palm collides with the table at the {at} pose")]
    PalmTable {
        /// The arm.
        arm: Arm,
        /// "start" or "goal".
        at: &'static str,
    },
    /// No IK solution for a waypoint.
    #[error("{arm:?} arm: no IK solution at waypoint {waypoint}")]
    Ik {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
    },
    /// The waypoint is reachable only outside the joint limits.
    #[error("{arm:?} arm: waypoint {waypoint} needs joint {joint} outside its limits")]
    JointLimit {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
        /// Joint index (chain order).
        joint: usize,
    },
    /// Consecutive waypoints differ too much in a joint.
    #[error("{arm:?} arm: joint {joint} jumps {jump_rad:.3} rad at waypoint {waypoint}")]
    JointJump {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
        /// Joint index.
        joint: usize,
        /// The jump (rad).
        jump_rad: f64,
    },
    /// The arm passes near a singularity.
    #[error("{arm:?} arm: near-singular (sigma_min {sigma:.4}) at waypoint {waypoint}")]
    Singularity {
        /// The arm.
        arm: Arm,
        /// Waypoint index.
        waypoint: usize,
        /// Smallest singular value.
        sigma: f64,
    },
    /// The robot collides.
    #[error("collision at waypoint {waypoint}: {collision}")]
    Collision {
        /// Waypoint index.
        waypoint: usize,
        /// What collided.
        collision: Collision,
    },
    /// A pulled or pushed object would leave the table top.
    #[error(
        "the object leaves the table at waypoint {waypoint} (a point at x {x_m:.3}, y {y_m:.3} m)"
    )]
    OffTable {
        /// Waypoint index of the skill's contact path.
        waypoint: usize,
        /// The point's x (m).
        x_m: f64,
        /// The point's y (m).
        y_m: f64,
    },
    /// A push's line of force passes too far from the object's centroid: it would turn away.
    #[error("push contact {offset_m:.3} m off the object's centre line (at most {allowed_m:.3} m)")]
    PushOffCentre {
        /// Distance of the line of force from the centroid (m).
        offset_m: f64,
        /// The largest allowed (m).
        allowed_m: f64,
    },
    /// The pulled or pushed object would tip over its leading edge under table friction.
    #[error(
        "the object tips at waypoint {waypoint}: its leading edge is {reach_m:.3} m ahead, {needed_m:.3} m needed"
    )]
    Tips {
        /// Waypoint index of the skill's contact path.
        waypoint: usize,
        /// How far ahead of the pivot the leading edge lies (m).
        reach_m: f64,
        /// How far it must (m).
        needed_m: f64,
    },
    /// The subgoal leaves the object standing on an edge or corner, not resting on a face.
    #[error(
        "the object would not rest at the subgoal: its centroid is {inside_m:.3} m inside its support ({margin_m:.3} m needed)"
    )]
    UnstableGoal {
        /// How far inside the support polygon the centroid lies (m; negative: outside).
        inside_m: f64,
        /// The margin asked (m).
        margin_m: f64,
    },
    /// A skill precondition does not hold.
    #[error("precondition: {0}")]
    Precondition(String),
    /// A pull/push subgoal is not a planar motion.
    #[error(
        "subgoal is not SE(2): roll {roll_deg:.1} deg, pitch {pitch_deg:.1} deg, dz {dz_m:.4} m"
    )]
    NotSe2 {
        /// Roll (deg).
        roll_deg: f64,
        /// Pitch (deg).
        pitch_deg: f64,
        /// Height change (m).
        dz_m: f64,
    },
    /// The parameters are malformed (missing palm, NaN).
    #[error("bad skill parameters: {0}")]
    BadParams(String),
}

impl Infeasible {
    /// A short stable code for histograms and files.
    pub fn code(&self) -> &'static str {
        match self {
            Infeasible::PalmTable { .. } => "palm_table",
            Infeasible::Ik { .. } => "ik",
            Infeasible::JointLimit { .. } => "joint_limit",
            Infeasible::JointJump { .. } => "joint_jump",
            Infeasible::Singularity { .. } => "singularity",
            Infeasible::Collision { .. } => "collision",
            Infeasible::OffTable { .. } => "off_table",
            Infeasible::PushOffCentre { .. } => "push_off_centre",
            Infeasible::Tips { .. } => "tips",
            Infeasible::UnstableGoal { .. } => "unstable_goal",
            Infeasible::Precondition(_) => "precondition",
            Infeasible::NotSe2 { .. } => "not_se2",
            Infeasible::BadParams(_) => "bad_params",
        }
    }
}

/// A feasible skill instance: the joint trajectory for both arms.
#[derive(Debug, Clone)]
pub struct SkillPlan {
    /// The trajectory (times from 0).
    pub waypoints: Vec<JointWaypoint>,
    /// Arm configurations at the end.
    pub end_q: (Joints, Joints),
    /// The object's world transform applied by the skill (= the subgoal T).
    pub transform: Isometry3<f64>,
}

/// A stretch of motion: each active arm's palm path, the object's transform so far at each
/// waypoint, whether the palms hold the object.
pub(super) struct Segment {
    pub right: Option<Vec<Isometry3<f64>>>,
    pub left: Option<Vec<Isometry3<f64>>>,
    pub object: Vec<Isometry3<f64>>,
    pub contact: bool,
    pub palms: PalmContact,
    pub speed_mps: f64,
    /// Palm angular speed (rad/s).
    pub angular_speed_rps: f64,
}

/// Plans and checks skills for one robot on one table.
pub struct MotionPlanner {
    model: RobotModel,
    checker: CollisionChecker,
    table: Environment,
    /// Tunables.
    pub options: SkillOptions,
    home: (Joints, Joints),
    ik: IkOptions,
}

/// Palm poses from `a` (excluded) to `b` (included), at most `lin` m and `ang` rad apart.
pub(super) fn interpolate(
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
    lin: f64,
    ang: f64,
) -> Vec<Isometry3<f64>> {
    let d = (b.translation.vector - a.translation.vector).norm();
    let r = a.rotation.angle_to(&b.rotation);
    let n = ((d / lin).ceil().max((r / ang).ceil()).max(1.0)) as usize;
    (1..=n)
        .map(|i| {
            let s = i as f64 / n as f64;
            Isometry3::from_parts(
                a.translation.vector.lerp(&b.translation.vector, s).into(),
                a.rotation.slerp(&b.rotation, s),
            )
        })
        .collect()
}

/// Why a motion planner could not be set up from a configuration.
#[derive(Debug, Error)]
pub enum MotionSetupError {
    /// The robot description could not be read.
    #[error(transparent)]
    Config(#[from] shared_types::config::ConfigError),
    /// The robot description is not the robot.
    #[error(transparent)]
    Robot(#[from] robot::RobotError),
}

/// The joint that changes most between `a` and `b`, and by how much (rad).
fn largest_change(a: &Joints, b: &Joints) -> (usize, f64) {
    (0..DOF)
        .map(|k| (k, (b[k] - a[k]).abs()))
        .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best })
}

impl MotionPlanner {
    /// A planner for `model` on the configured table, arms starting from `home`.
    pub fn new(
        model: RobotModel,
        table: Environment,
        home: (Joints, Joints),
        options: SkillOptions,
    ) -> Self {
        let checker = CollisionChecker::new(&model, options.collision_margin_m);
        let ik = IkOptions {
            restarts: 0,
            ..IkOptions::default()
        };
        MotionPlanner {
            model,
            checker,
            table,
            options,
            home,
            ik,
        }
    }

    /// The planner of a configuration: the robot of `robot.urdf_path` (or the bundled one), the
    /// configured table and home poses, the skills of `[skills]` and `[regions]`.
    pub fn from_config(config: &Config) -> Result<MotionPlanner, MotionSetupError> {
        let model = RobotModel::from_urdf(&config.robot_urdf()?)?;
        Ok(MotionPlanner::with_model(model, config))
    }

    /// [`MotionPlanner::from_config`] with an already-built robot model.
    pub fn with_model(model: RobotModel, config: &Config) -> MotionPlanner {
        let t = &config.table;
        MotionPlanner::new(
            model,
            Environment::with_table(t.center_xy_m, t.size_xy_m, t.thickness_m),
            (
                Joints::from_column_slice(&config.robot.home_right),
                Joints::from_column_slice(&config.robot.home_left),
            ),
            SkillOptions::from_config(config),
        )
    }

    /// The robot model.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The home configuration.
    pub fn home(&self) -> (Joints, Joints) {
        self.home
    }

    /// Plans `params` for `object`, arms starting at `start` (home if `None`); `step` tags the
    /// waypoints. The first failed check is the verdict.
    pub fn plan(
        &self,
        params: &SkillParams,
        object: &ObjectGeometry,
        start: Option<(Joints, Joints)>,
        step: u32,
    ) -> Result<SkillPlan, Infeasible> {
        let t = &params.transform;
        check_finite(t)?;
        within_reach("transform", t)?;
        for palm in [&params.palm_right, &params.palm_left]
            .into_iter()
            .flatten()
        {
            within_reach("palm", palm)?;
        }
        let segments = match params.skill {
            SkillKind::PullRight | SkillKind::PullLeft => {
                super::pull::segments(self, params, object)?
            }
            SkillKind::PushRight | SkillKind::PushLeft => {
                super::push::segments(self, params, object)?
            }
            SkillKind::Grasp => {
                let (Some(right), Some(left)) = (params.palm_right, params.palm_left) else {
                    return Err(Infeasible::BadParams("grasp needs both palm poses".into()));
                };
                let begun = self.begin_grasp(&right, &left, object, start, step)?;
                return self.finish_grasp(begun, *t, object);
            }
        };
        let start = start.unwrap_or(self.home);
        WristTurns::retrying(|turns| {
            self.solve(&segments, object, start, step, params.transform, turns)
        })
    }

    /// The part of a grasp with palms `right`, `left` that does not depend on its subgoal:
    /// the grasp region, the palms' clearance of the table at the start, and the arms' way onto
    /// the faces. [`MotionPlanner::finish_grasp`] completes it once the subgoal is known (e.g.
    /// registered from a mask), with the verdict [`MotionPlanner::plan`] gives the whole grasp.
    pub fn begin_grasp(
        &self,
        right: &Isometry3<f64>,
        left: &Isometry3<f64>,
        object: &ObjectGeometry,
        start: Option<(Joints, Joints)>,
        step: u32,
    ) -> Result<GraspStart, Infeasible> {
        within_reach("palm", right)?;
        within_reach("palm", left)?;
        WristTurns::retrying(|turns| {
            self.begin_grasp_turned(right, left, object, start, step, turns)
        })
    }

    fn begin_grasp_turned(
        &self,
        right: &Isometry3<f64>,
        left: &Isometry3<f64>,
        object: &ObjectGeometry,
        start: Option<(Joints, Joints)>,
        step: u32,
        turns: WristTurns,
    ) -> Result<GraspStart, Infeasible> {
        let approach = super::grasp::approach(self, right, left, object)?;
        let start = start.unwrap_or(self.home);
        let mut plan = self.enter(&approach, object, start, step, turns)?;
        self.follow(&mut plan, std::slice::from_ref(&approach), object)?;
        Ok(GraspStart {
            right: *right,
            left: *left,
            start,
            turns,
            plan,
        })
    }

    /// The rest of a begun grasp by the subgoal `transform`: carry, release, the way home.
    pub fn finish_grasp(
        &self,
        begun: GraspStart,
        transform: Isometry3<f64>,
        object: &ObjectGeometry,
    ) -> Result<SkillPlan, Infeasible> {
        let t = &transform;
        check_finite(t)?;
        within_reach("transform", t)?;
        let rest = super::grasp::carry(self, &begun.right, &begun.left, object, t)?;
        let finish = |begun: &GraspStart| {
            let mut plan = begun.plan.clone();
            self.follow(&mut plan, &rest, object)
                .and_then(|()| self.leave(plan, object, transform))
        };
        let first = match finish(&begun) {
            Err(e) if begun.turns == WristTurns::default() => e,
            done => return done,
        };
        // The carry ran out of a wrist joint's range: the same grasp entered with that joint
        // (and any other that runs out) a turn further round, or the first verdict.
        WristTurns::retrying_after(first, |turns| {
            let again = self.begin_grasp_turned(
                &begun.right,
                &begun.left,
                object,
                Some(begun.start),
                begun.plan.step,
                turns,
            )?;
            finish(&again)
        })
    }

    /// Whether `skill`'s precondition on the object's position holds (the grasp region for a
    /// grasp; pull and push have none), so a search can drop nodes no such step can leave.
    pub fn precondition_holds(&self, skill: SkillKind, object: &ObjectGeometry) -> bool {
        let o = &self.options;
        match skill {
            SkillKind::Grasp => {
                let c = object.centroid();
                c.x > o.grasp_x_m.0
                    && c.x < o.grasp_x_m.1
                    && c.y > o.grasp_y_m.0
                    && c.y < o.grasp_y_m.1
            }
            _ => true,
        }
    }

    /// Checks that a pull/push subgoal is planar (SE(2)).
    pub(super) fn check_se2(&self, t: &Isometry3<f64>) -> Result<(), Infeasible> {
        let (roll, pitch, _) = t.rotation.euler_angles();
        let dz = t.translation.z;
        // Tilt of the transform = angle between its z axis and world z.
        let tilt = (t.rotation * nalgebra::Vector3::z())
            .z
            .clamp(-1.0, 1.0)
            .acos();
        if tilt >= self.options.max_tilt_rad || dz.abs() > self.options.max_dz_m {
            return Err(Infeasible::NotSe2 {
                roll_deg: roll.to_degrees(),
                pitch_deg: pitch.to_degrees(),
                dz_m: dz,
            });
        }
        Ok(())
    }

    /// Palm pose of `arm` checked against the table (start/goal check).
    pub(super) fn palm_table_free(
        &self,
        arm: Arm,
        palm: &Isometry3<f64>,
        at: &'static str,
    ) -> Result<(), Infeasible> {
        // The palm box in the world, from its pose relative to the tip frame.
        let chain = self.model.arm(arm);
        let Some(g) = chain.geometry.iter().find(|g| g.is_palm) else {
            return Ok(());
        };
        let tip_in_link = chain.tip;
        let palm_box = palm * tip_in_link.inverse() * g.local;
        let env = &self.table;
        let shape = match g.shape {
            robot::LinkShape::Cuboid { half_extents } => robot::collision::box_object(half_extents),
            robot::LinkShape::Capsule {
                radius,
                half_length,
            } => parry3d::shape::SharedShape::capsule_z(half_length as f32, radius as f32),
        };
        let d = parry3d::query::distance(
            &cloud::convert::iso_to_pose(&palm_box),
            shape.as_ref(),
            &cloud::convert::iso_to_pose(&env.table.1),
            env.table.0.as_ref(),
        )
        .map(|d| d.distance as f64)
        .unwrap_or(0.0);
        if d <= self.options.collision_margin_m {
            return Err(Infeasible::PalmTable { arm, at });
        }
        Ok(())
    }

    fn ik(
        &self,
        arm: Arm,
        target: &Isometry3<f64>,
        seed: &Joints,
        waypoint: usize,
        global: bool,
    ) -> Result<Joints, Infeasible> {
        let chain = self.model.arm(arm);
        let mut rng = ChaCha8Rng::seed_from_u64(waypoint as u64 ^ 0x5eed);
        let options = if global {
            IkOptions {
                restarts: 40,
                nullspace_gain: 0.1,
                ..self.ik
            }
        } else {
            self.ik
        };
        let preferred = match arm {
            Arm::Right => self.home.0,
            Arm::Left => self.home.1,
        };
        match IkSolver::new(chain, options).solve(target, seed, Some(&preferred), &mut rng) {
            Ok(sol) => Ok(sol.q),
            Err(IkError::NonFinite) => Err(Infeasible::BadParams("palm pose is not finite".into())),
            Err(IkError::NoSolution { .. }) => {
                // Reachable only with the limits lifted? Then the limits are the reason.
                let mut wide = chain.clone();
                for j in &mut wide.joints {
                    j.lower = -2.0 * std::f64::consts::PI;
                    j.upper = 2.0 * std::f64::consts::PI;
                }
                let mut rng = ChaCha8Rng::seed_from_u64(waypoint as u64);
                match IkSolver::new(&wide, options).solve(target, seed, None, &mut rng) {
                    Ok(sol) => {
                        let joint = chain.limit_violation(&sol.q).unwrap_or(0);
                        Err(Infeasible::JointLimit {
                            arm,
                            waypoint,
                            joint,
                        })
                    }
                    Err(_) => Err(Infeasible::Ik { arm, waypoint }),
                }
            }
        }
    }

    fn check_singularity(&self, arm: Arm, q: &Joints, waypoint: usize) -> Result<(), Infeasible> {
        let sigma = self.model.arm(arm).min_singular_value(q);
        if sigma < self.options.min_singular_value {
            return Err(Infeasible::Singularity {
                arm,
                waypoint,
                sigma,
            });
        }
        Ok(())
    }

    fn check_collision(
        &self,
        q: &(Joints, Joints),
        env: &Environment,
        palms: PalmContact,
        waypoint: usize,
    ) -> Result<(), Infeasible> {
        self.checker
            .check(&q.0, &q.1, env, palms)
            .map_err(|collision| Infeasible::Collision {
                waypoint,
                collision,
            })
    }

    fn env_with(&self, object: &ObjectGeometry, t: &Isometry3<f64>) -> Environment {
        self.table
            .clone()
            .with_object(object.shape.clone(), t * object.pose)
    }

    /// A free-space move from `from` to `to`: a straight line in joint space if it is collision
    /// free, otherwise straight lines of both palms in Cartesian space.
    fn transfer(
        &self,
        from: (Joints, Joints),
        to: (Joints, Joints),
        env: &Environment,
        out: &mut Vec<JointWaypoint>,
        t: &mut f64,
        step: u32,
    ) -> Result<(), Infeasible> {
        let mut joint_path = Vec::new();
        let mut tj = *t;
        match self.joint_line(from, to, env, out.len(), &mut joint_path, &mut tj, step) {
            Ok(()) => {
                out.extend(joint_path);
                *t = tj;
                Ok(())
            }
            Err(joint_err) => {
                let mut cart = Vec::new();
                let mut tc = *t;
                // Then a short joint-space move onto `to` exactly (IK may end on another
                // configuration of the same palm pose).
                let landed = self
                    .cartesian_line(from, to, env, out.len(), &mut cart, &mut tc, step)
                    .and_then(|end| {
                        self.joint_line(
                            end,
                            to,
                            env,
                            out.len() + cart.len(),
                            &mut cart,
                            &mut tc,
                            step,
                        )
                    });
                match landed {
                    Ok(()) => {
                        out.extend(cart);
                        *t = tc;
                        Ok(())
                    }
                    Err(_) => Err(joint_err),
                }
            }
        }
    }

    #[allow(clippy::too_many_arguments)] // a private step of `follow`, its state passed along
    fn joint_line(
        &self,
        from: (Joints, Joints),
        to: (Joints, Joints),
        env: &Environment,
        first_index: usize,
        out: &mut Vec<JointWaypoint>,
        t: &mut f64,
        step: u32,
    ) -> Result<(), Infeasible> {
        let vmax_r = self.model.right.velocity_limits() * self.options.velocity_fraction;
        let vmax_l = self.model.left.velocity_limits() * self.options.velocity_fraction;
        let dr = to.0 - from.0;
        let dl = to.1 - from.1;
        let n = ((dr.amax().max(dl.amax()) / 0.05).ceil() as usize).max(1);
        let dt = (0..DOF)
            .map(|k| (dr[k].abs() / vmax_r[k]).max(dl[k].abs() / vmax_l[k]))
            .fold(0.0f64, f64::max)
            .max(0.1)
            / n as f64;
        for i in 1..=n {
            let s = i as f64 / n as f64;
            let q = (from.0 + dr * s, from.1 + dl * s);
            self.check_collision(&q, env, PalmContact::default(), first_index + out.len())?;
            *t += dt;
            out.push(waypoint(*t, &q, step, false));
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn cartesian_line(
        &self,
        from: (Joints, Joints),
        to: (Joints, Joints),
        env: &Environment,
        first_index: usize,
        out: &mut Vec<JointWaypoint>,
        t: &mut f64,
        step: u32,
    ) -> Result<(Joints, Joints), Infeasible> {
        let o = &self.options;
        let (ra, rb) = (self.model.right.fk(&from.0), self.model.right.fk(&to.0));
        let (la, lb) = (self.model.left.fk(&from.1), self.model.left.fk(&to.1));
        let pr = interpolate(&ra, &rb, o.cart_step_m, o.ang_step_rad);
        let pl = interpolate(&la, &lb, o.cart_step_m, o.ang_step_rad);
        let n = pr.len().max(pl.len());
        let at = |p: &[Isometry3<f64>], k: usize| p[(k * p.len() / n).min(p.len() - 1)];
        let mut q = from;
        for k in 0..n {
            let index = first_index + out.len();
            let (tr, tl) = (at(&pr, k), at(&pl, k));
            let mut next = q;
            if from.0 != to.0 {
                next.0 = self.ik(Arm::Right, &tr, &q.0, index, false)?;
            }
            if from.1 != to.1 {
                next.1 = self.ik(Arm::Left, &tl, &q.1, index, false)?;
            }
            for (arm, a, b) in [(Arm::Right, &q.0, &next.0), (Arm::Left, &q.1, &next.1)] {
                let (joint, jump) = largest_change(a, b);
                if jump > o.jump_threshold_rad {
                    return Err(Infeasible::JointJump {
                        arm,
                        waypoint: index,
                        joint,
                        jump_rad: jump,
                    });
                }
            }
            self.check_collision(&next, env, PalmContact::default(), index)?;
            *t += 0.02f64.max(o.cart_step_m / o.free_speed_mps);
            q = next;
            out.push(waypoint(*t, &q, step, false));
        }
        Ok(q)
    }

    fn solve(
        &self,
        segments: &[Segment],
        object: &ObjectGeometry,
        start: (Joints, Joints),
        step: u32,
        transform: Isometry3<f64>,
        turns: WristTurns,
    ) -> Result<SkillPlan, Infeasible> {
        let first = segments
            .first()
            .ok_or_else(|| Infeasible::BadParams("empty skill".into()))?;
        let mut plan = self.enter(first, object, start, step, turns)?;
        self.follow(&mut plan, segments, object)?;
        self.leave(plan, object, transform)
    }

    /// The start of a plan: a free-space transfer from `start` to above the first segment's
    /// first palm poses, then down to them (palms clear of the object); the wrist joints of the
    /// entry configuration are turned by whole turns as `turns` asks.
    pub(super) fn enter(
        &self,
        first: &Segment,
        object: &ObjectGeometry,
        start: (Joints, Joints),
        step: u32,
        turns: WristTurns,
    ) -> Result<PartialPlan, Infeasible> {
        let o = &self.options;
        let mut plan = PartialPlan {
            out: vec![waypoint(0.0, &start, step, false)],
            t: 0.0,
            q: start,
            palm_prev: (None, None),
            last: None,
            step,
        };
        // Enter from above the pre-pose, palms clear of the object.
        let raise = |p: &Isometry3<f64>| self.raised(p);
        let entry_path = |path: &Option<Vec<Isometry3<f64>>>| -> Result<Option<Vec<Isometry3<f64>>>, Infeasible> {
            let Some(path) = path else { return Ok(None) };
            let pre = path.first().ok_or_else(|| Infeasible::BadParams("empty palm path".into()))?;
            let mut v = vec![raise(pre)];
            v.extend(interpolate(&raise(pre), pre, o.cart_step_m, o.ang_step_rad));
            Ok(Some(v))
        };
        let (er, el, ne) = fit(entry_path(&first.right)?, entry_path(&first.left)?);
        let object_at = *first
            .object
            .first()
            .ok_or_else(|| Infeasible::BadParams("empty skill".into()))?;
        let entry = self.free_segment(er, el, vec![object_at; ne]);
        // Free-space transfer to the first (raised pre-)pose.
        let q = plan.q;
        let mut pre = q;
        for (arm, path) in [(Arm::Right, &entry.right), (Arm::Left, &entry.left)] {
            if let Some(path) = path {
                let target = path
                    .first()
                    .ok_or_else(|| Infeasible::BadParams("empty palm path".into()))?;
                let seed = if arm == Arm::Right { q.0 } else { q.1 };
                let sol = self.ik(arm, target, &seed, 0, true)?;
                let sol = turns.apply(self.model.arm(arm), arm, sol)?;
                self.check_singularity(arm, &sol, 0)?;
                if arm == Arm::Right {
                    pre.0 = sol
                } else {
                    pre.1 = sol
                }
            }
        }
        let env0 = self.env_with(object, &object_at);
        self.check_collision(&pre, &env0, entry.palms, plan.out.len())?;
        self.transfer(q, pre, &env0, &mut plan.out, &mut plan.t, step)?;
        plan.q = pre;
        plan.palm_prev = (
            entry.right.as_ref().map(|p| p[0]),
            entry.left.as_ref().map(|p| p[0]),
        );
        self.follow(&mut plan, std::slice::from_ref(&entry), object)?;
        Ok(plan)
    }

    /// `p` lifted by the entry / exit height above its pre- or post-pose.
    fn raised(&self, p: &Isometry3<f64>) -> Isometry3<f64> {
        nalgebra::Translation3::new(0.0, 0.0, self.options.depart_m) * p
    }

    /// A segment of free motion (no contact) at the free speeds.
    fn free_segment(
        &self,
        right: Option<Vec<Isometry3<f64>>>,
        left: Option<Vec<Isometry3<f64>>>,
        object: Vec<Isometry3<f64>>,
    ) -> Segment {
        Segment {
            right,
            left,
            object,
            contact: false,
            palms: PalmContact::default(),
            speed_mps: self.options.free_speed_mps,
            angular_speed_rps: self.options.angular_speed_rps,
        }
    }

    /// Follows the palm paths of `segments` from where `plan` stands: IK at every waypoint
    /// (seeded by the previous one), jump, singularity, collision and joint speed checks.
    pub(super) fn follow(
        &self,
        plan: &mut PartialPlan,
        segments: &[Segment],
        object: &ObjectGeometry,
    ) -> Result<(), Infeasible> {
        let o = &self.options;
        let vmax = (
            self.model.right.velocity_limits() * o.velocity_fraction,
            self.model.left.velocity_limits() * o.velocity_fraction,
        );
        let PartialPlan {
            out,
            t,
            q,
            palm_prev,
            last,
            step,
        } = plan;
        for seg in segments {
            let n = seg.object.len();
            for k in 0..n {
                let index = out.len();
                let mut next = *q;
                let mut dist: f64 = 0.0;
                let mut ang: f64 = 0.0;
                for (arm, path) in [(Arm::Right, &seg.right), (Arm::Left, &seg.left)] {
                    let Some(path) = path else { continue };
                    let target = &path[k];
                    let prev = if arm == Arm::Right {
                        &mut palm_prev.0
                    } else {
                        &mut palm_prev.1
                    };
                    if let Some(p) = prev {
                        dist = dist.max((target.translation.vector - p.translation.vector).norm());
                        ang = ang.max(p.rotation.angle_to(&target.rotation));
                    }
                    *prev = Some(*target);
                    let seed = if arm == Arm::Right { q.0 } else { q.1 };
                    let sol = self.follow_ik(arm, target, &seed, index)?;
                    if arm == Arm::Right {
                        next.0 = sol
                    } else {
                        next.1 = sol
                    }
                }
                let env = self.env_with(object, &seg.object[k]);
                self.check_collision(&next, &env, seg.palms, index)?;
                // The palm speeds are upper bounds: a waypoint whose joints would pass their
                // velocity limits takes longer (a real discontinuity is a joint jump).
                let mut dt = (dist / seg.speed_mps)
                    .max(ang / seg.angular_speed_rps)
                    .max(0.02);
                for (a, b, vmax) in [(&q.0, &next.0, &vmax.0), (&q.1, &next.1, &vmax.1)] {
                    for j in 0..DOF {
                        dt = dt.max((b[j] - a[j]).abs() / vmax[j]);
                    }
                }
                *t += dt;
                *q = next;
                out.push(waypoint(*t, q, *step, seg.contact));
            }
            *last = Some(LastPalms {
                right: seg.right.as_ref().and_then(|p| p.last().copied()),
                left: seg.left.as_ref().and_then(|p| p.last().copied()),
                object: seg.object.last().copied(),
            });
        }
        Ok(())
    }

    /// IK of `arm` at waypoint `index` of a followed path, seeded by the previous waypoint's
    /// joints `seed`: no joint may jump more than the threshold, and the solution must keep
    /// clear of singularities.
    fn follow_ik(
        &self,
        arm: Arm,
        target: &Isometry3<f64>,
        seed: &Joints,
        index: usize,
    ) -> Result<Joints, Infeasible> {
        let mut sol = self.ik(arm, target, seed, index, false)?;
        let gain = self.options.null_space_gain;
        if gain > 0.0 {
            // Drift toward the middle of the joint ranges along the arm's self-motion, then
            // back onto the target exactly.
            let centred = self.model.arm(arm).centred_in_null_space(&sol, gain);
            if let Ok(q) = self.ik(arm, target, &centred, index, false) {
                sol = q;
            }
        }
        let delta = sol - seed;
        let (joint, jump) = delta
            .iter()
            .enumerate()
            .fold((0, 0.0f64), |(bj, bv), (j, v)| {
                if v.abs() > bv { (j, v.abs()) } else { (bj, bv) }
            });
        if jump > self.options.jump_threshold_rad {
            return Err(Infeasible::JointJump {
                arm,
                waypoint: index,
                joint,
                jump_rad: jump,
            });
        }
        self.check_singularity(arm, &sol, index)?;
        Ok(sol)
    }

    /// The end of a plan: up from the last palm poses, then a free-space transfer home, clear
    /// of the object at its goal `transform`.
    pub(super) fn leave(
        &self,
        mut plan: PartialPlan,
        object: &ObjectGeometry,
        transform: Isometry3<f64>,
    ) -> Result<SkillPlan, Infeasible> {
        let o = &self.options;
        let last = plan
            .last
            .ok_or_else(|| Infeasible::BadParams("empty skill".into()))?;
        // Leave above the post-pose, palms clear of the object.
        let raise = |p: &Isometry3<f64>| self.raised(p);
        let exit_path = |post: Option<Isometry3<f64>>| {
            post.map(|post| interpolate(&post, &raise(&post), o.cart_step_m, o.ang_step_rad))
        };
        let (xr, xl, nx) = fit(exit_path(last.right), exit_path(last.left));
        let exit = self.free_segment(xr, xl, vec![last.object.unwrap_or(transform); nx]);
        self.follow(&mut plan, std::slice::from_ref(&exit), object)?;
        // Back home, clear of the object at its goal.
        let env_end = self.env_with(object, &transform);
        let PartialPlan {
            mut out,
            mut t,
            q,
            step,
            ..
        } = plan;
        self.transfer(q, self.home, &env_end, &mut out, &mut t, step)?;
        Ok(SkillPlan {
            waypoints: out,
            end_q: self.home,
            transform,
        })
    }
}

/// A subgoal with a NaN or infinite component is malformed.
/// Farthest a palm or a subgoal's translation may lie from the robot's origin (m): far beyond
/// either arm's reach and the table, and short enough that a path of 1 cm steps stays small
/// (a candidate's 1e30 m subgoal overflowed the path's allocation).
pub const MAX_EXTENT_M: f64 = 10.0;

/// `pose` (a palm or a subgoal) lies within [`MAX_EXTENT_M`] of the origin.
fn within_reach(what: &str, pose: &Isometry3<f64>) -> Result<(), Infeasible> {
    let d = pose.translation.vector.norm();
    if d <= MAX_EXTENT_M {
        Ok(())
    } else {
        Err(Infeasible::BadParams(format!(
            "{what} {d:.3e} m from the origin, beyond {MAX_EXTENT_M} m"
        )))
    }
}

fn check_finite(t: &Isometry3<f64>) -> Result<(), Infeasible> {
    if t.translation
        .vector
        .iter()
        .chain(t.rotation.coords.iter())
        .all(|v| v.is_finite())
    {
        Ok(())
    } else {
        Err(Infeasible::BadParams("transform is not finite".into()))
    }
}

/// A palm path of each arm (`None`: that arm does not move) and their common length.
type PalmPaths = (
    Option<Vec<Isometry3<f64>>>,
    Option<Vec<Isometry3<f64>>>,
    usize,
);

/// Pads two palm paths to the same length with their last poses.
fn fit(a: Option<Vec<Isometry3<f64>>>, b: Option<Vec<Isometry3<f64>>>) -> PalmPaths {
    let n = a
        .as_ref()
        .map_or(0, Vec::len)
        .max(b.as_ref().map_or(0, Vec::len));
    let pad = |v: Option<Vec<Isometry3<f64>>>| {
        v.map(|mut v| {
            let end = *v.last().unwrap_or(&Isometry3::identity());
            v.resize(n, end);
            v
        })
    };
    (pad(a), pad(b), n)
}

/// The palm and object poses at the end of the last followed segment.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LastPalms {
    right: Option<Isometry3<f64>>,
    left: Option<Isometry3<f64>>,
    object: Option<Isometry3<f64>>,
}

/// A grasp checked and planned up to its squeeze (see [`MotionPlanner::begin_grasp`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspStart {
    right: Isometry3<f64>,
    left: Isometry3<f64>,
    /// Where the arms started.
    start: (Joints, Joints),
    /// The wrist turns of its entry configuration.
    turns: WristTurns,
    plan: PartialPlan,
}

/// The joints (chain order) whose range exceeds a full turn, so that one pose has two
/// configurations a turn apart: the forearm roll (j4) and the palm roll (j6).
const WRAPPING_JOINTS: [usize; 2] = [4, 6];

/// Which wrapping joints of each arm's entry configuration are turned a full turn (towards the
/// middle of their range). A path that runs out of a wrapping joint's range from one entry may
/// fit from the other: the same palm path, that joint shifted by 2π throughout.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct WristTurns {
    /// Bit `2·arm + k`: joint `WRAPPING_JOINTS[k]` of `arm` turned.
    turned: u8,
}

impl WristTurns {
    fn bit(arm: Arm, joint: usize) -> Option<u8> {
        let k = WRAPPING_JOINTS.iter().position(|&j| j == joint)?;
        Some(1 << (2 * arm as usize + k))
    }

    /// The first success of `attempt` over the turns that its failures ask for, starting with
    /// none; else the verdict without turns.
    fn retrying<T>(
        mut attempt: impl FnMut(WristTurns) -> Result<T, Infeasible>,
    ) -> Result<T, Infeasible> {
        match attempt(WristTurns::default()) {
            Err(first) => Self::retrying_after(first, attempt),
            done => done,
        }
    }

    /// After the verdict `first` without turns: the first success of `attempt` over the turns
    /// the failures ask for, else `first`.
    fn retrying_after<T>(
        first: Infeasible,
        mut attempt: impl FnMut(WristTurns) -> Result<T, Infeasible>,
    ) -> Result<T, Infeasible> {
        let mut turns = WristTurns::default();
        let mut last = first.clone();
        while let Some(next) = turns.retry_after(&last) {
            turns = next;
            match attempt(turns) {
                Err(e) => last = e,
                done => return done,
            }
        }
        Err(first)
    }

    /// The turns to try after `e`: one more turned joint when `e` is the range of a wrapping
    /// joint not yet turned; `None` when nothing is left to try.
    pub(super) fn retry_after(self, e: &Infeasible) -> Option<WristTurns> {
        let Infeasible::JointLimit { arm, joint, .. } = e else {
            return None;
        };
        let bit = Self::bit(*arm, *joint)?;
        (self.turned & bit == 0).then_some(WristTurns {
            turned: self.turned | bit,
        })
    }

    /// `q` of `arm` with its turned joints a full turn towards the middle of their range; a
    /// joint limit error if that leaves the range (this entry has no such twin).
    pub(super) fn apply(
        self,
        chain: &robot::ArmChain,
        arm: Arm,
        mut q: Joints,
    ) -> Result<Joints, Infeasible> {
        for joint in WRAPPING_JOINTS {
            let Some(bit) = Self::bit(arm, joint) else {
                continue;
            };
            if self.turned & bit == 0 {
                continue;
            }
            let (lo, hi) = (chain.joints[joint].lower, chain.joints[joint].upper);
            let turn = if q[joint] > 0.5 * (lo + hi) {
                -1.0
            } else {
                1.0
            };
            q[joint] += turn * 2.0 * std::f64::consts::PI;
            if q[joint] < lo || q[joint] > hi {
                return Err(Infeasible::JointLimit {
                    arm,
                    waypoint: 0,
                    joint,
                });
            }
        }
        Ok(q)
    }
}

/// A plan under way: its waypoints so far, where the arms and palms stand, and the step tag.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct PartialPlan {
    out: Vec<JointWaypoint>,
    t: f64,
    q: (Joints, Joints),
    palm_prev: (Option<Isometry3<f64>>, Option<Isometry3<f64>>),
    last: Option<LastPalms>,
    step: u32,
}

fn waypoint(t: f64, q: &(Joints, Joints), step: u32, contact: bool) -> JointWaypoint {
    let mut w = JointWaypoint {
        t_s: t,
        step,
        expect_contact: contact as u32,
        ..Default::default()
    };
    for k in 0..ARM_DOF {
        w.q_right[k] = q.0[k];
        w.q_left[k] = q.1[k];
    }
    w
}

/// The rotation about world z by `yaw`.
pub(super) fn yaw_rotation(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw)
}

#[cfg(test)]
mod jump_tests {
    use super::*;

    /// A joint jump names the joint that jumped (Cartesian lines once reported joint 0 always).
    #[test]
    fn the_largest_change_names_its_joint() {
        let a = Joints::from_column_slice(&[0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
        let mut b = a;
        b[4] -= 0.9;
        b[1] += 0.2;
        let (joint, jump) = largest_change(&a, &b);
        assert_eq!(joint, 4);
        assert!((jump - 0.9).abs() < 1e-12);
        assert_eq!(largest_change(&a, &a), (0, 0.0));
    }
}
