//! The dispatcher, the top layer of the skills: [`MotionPlanner`] owns the robot, the table and
//! the tunables, hands a skill instance to its skill (pull, push, grasp) for segments, and the
//! segments to the path follower for a checked joint trajectory.

use nalgebra::Isometry3;
use robot::collision::{CollisionChecker, Environment};
use robot::{IkOptions, Joints, RobotModel};
use shared_types::config::{Config, SkillsConfig};
use shared_types::messages::SkillKind;
use thiserror::Error;

use super::checks::{SkillChecks, SkillWorld, check_finite, within_reach};
use super::follow::{PartialPlan, PathFollower, SkillPlan};
use super::object::ObjectGeometry;
use super::params::SkillParams;
use super::verdict::Infeasible;
use super::wrist::WristTurns;
use super::{grasp, pull, push};

/// Plans and checks skills for one robot on one table.
pub struct MotionPlanner {
    model: RobotModel,
    checker: CollisionChecker,
    table: Environment,
    skills: SkillsConfig,
    world: SkillWorld,
    home: (Joints, Joints),
    ik: IkOptions,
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

impl MotionPlanner {
    /// A planner for `model` on `table`, arms starting from `home`, with the tunables `skills`
    /// and the table extent, friction and grasp region of `world`.
    pub fn new(
        model: RobotModel,
        table: Environment,
        home: (Joints, Joints),
        skills: SkillsConfig,
        world: SkillWorld,
    ) -> Self {
        let checker = CollisionChecker::new(&model, skills.collision_margin_m);
        let ik = IkOptions {
            restarts: 0,
            ..IkOptions::default()
        };
        MotionPlanner {
            model,
            checker,
            table,
            skills,
            world,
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
            config.skills.clone(),
            SkillWorld::from_config(config),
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

    /// The tunables (`[skills]`).
    pub fn skills(&self) -> &SkillsConfig {
        &self.skills
    }

    /// The table extent, friction and grasp region the checks use.
    pub fn world(&self) -> &SkillWorld {
        &self.world
    }

    /// The checks stage.
    fn checks(&self) -> SkillChecks<'_> {
        SkillChecks {
            skills: &self.skills,
            world: &self.world,
            table: &self.table,
            model: &self.model,
        }
    }

    /// The path-following stage.
    fn follower(&self) -> PathFollower<'_> {
        PathFollower {
            skills: &self.skills,
            model: &self.model,
            checker: &self.checker,
            table: &self.table,
            home: self.home,
            ik: self.ik,
        }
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
        let checks = self.checks();
        let segments = match params.skill {
            SkillKind::PullRight | SkillKind::PullLeft => pull::segments(&checks, params, object)?,
            SkillKind::PushRight | SkillKind::PushLeft => push::segments(&checks, params, object)?,
            SkillKind::Grasp => {
                let (Some(right), Some(left)) = (params.palm_right, params.palm_left) else {
                    return Err(Infeasible::BadParams("grasp needs both palm poses".into()));
                };
                let begun = self.begin_grasp(&right, &left, object, start, step)?;
                return self.finish_grasp(begun, *t, object);
            }
        };
        let start = start.unwrap_or(self.home);
        let follower = self.follower();
        WristTurns::retrying(|turns| {
            follower.solve(&segments, object, start, step, params.transform, turns)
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
        let approach = grasp::approach(&self.checks(), right, left, object)?;
        let start = start.unwrap_or(self.home);
        let follower = self.follower();
        let mut plan = follower.enter(&approach, object, start, step, turns)?;
        follower.follow(&mut plan, std::slice::from_ref(&approach), object)?;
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
        let rest = grasp::carry(&self.checks(), &begun.right, &begun.left, object, t)?;
        let follower = self.follower();
        let finish = |begun: &GraspStart| {
            let mut plan = begun.plan.clone();
            follower
                .follow(&mut plan, &rest, object)
                .and_then(|()| follower.leave(plan, object, transform))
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
                begun.plan.step(),
                turns,
            )?;
            finish(&again)
        })
    }

    /// Whether `skill`'s precondition on the object's position holds (the grasp region for a
    /// grasp; pull and push have none), so a search can drop nodes no such step can leave.
    pub fn precondition_holds(&self, skill: SkillKind, object: &ObjectGeometry) -> bool {
        self.checks().precondition_holds(skill, object)
    }
}
