//! The IK path follower: from a skill's palm [`Segment`]s to a checked joint trajectory. IK at
//! every waypoint (seeded by the previous one), joint jump, limit, velocity and singularity
//! checks, collision checks against the table, the object (moving with the skill) and the other
//! arm; free-space transfers from home and back. The layer above the skills, below the
//! dispatcher (`motion`).

use nalgebra::Isometry3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use robot::collision::{CollisionChecker, Environment, PalmContact};
use robot::{Arm, DOF, IkError, IkOptions, IkSolver, Joints, RobotModel};
use shared_types::config::SkillsConfig;
use shared_types::messages::JointWaypoint;

use super::object::ObjectGeometry;
use super::segment::{Segment, fit, interpolate};
use super::verdict::Infeasible;
use super::wrist::WristTurns;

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

/// The path follower of one motion planner: its tunables, robot, collision checker, table and
/// home poses, borrowed.
#[derive(Clone, Copy)]
pub(super) struct PathFollower<'a> {
    /// The tunables (`[skills]`).
    pub skills: &'a SkillsConfig,
    /// The robot.
    pub model: &'a RobotModel,
    /// The robot's collision checker.
    pub checker: &'a CollisionChecker,
    /// The table as an obstacle.
    pub table: &'a Environment,
    /// Where the arms start and end.
    pub home: (Joints, Joints),
    /// IK settings of a followed waypoint.
    pub ik: IkOptions,
}

/// The joint that changes most between `a` and `b`, and by how much (rad).
fn largest_change(a: &Joints, b: &Joints) -> (usize, f64) {
    (0..DOF)
        .map(|k| (k, (b[k] - a[k]).abs()))
        .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best })
}

impl PathFollower<'_> {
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
        if sigma < self.skills.min_singular_value {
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
        let vmax_r = self.model.right.velocity_limits() * self.skills.velocity_fraction;
        let vmax_l = self.model.left.velocity_limits() * self.skills.velocity_fraction;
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
        let o = self.skills;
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

    /// The plan of a skill's `segments` from `start`: the way onto the first segment (its
    /// wrist joints turned as `turns` asks), the segments, the way home.
    pub(super) fn solve(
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
        let o = self.skills;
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
        nalgebra::Translation3::new(0.0, 0.0, self.skills.depart_m) * p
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
            speed_mps: self.skills.free_speed_mps,
            angular_speed_rps: self.skills.angular_speed_rps,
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
        let o = self.skills;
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
        let gain = self.skills.null_space_gain;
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
        if jump > self.skills.jump_threshold_rad {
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
        let o = self.skills;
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

/// The palm and object poses at the end of the last followed segment.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LastPalms {
    right: Option<Isometry3<f64>>,
    left: Option<Isometry3<f64>>,
    object: Option<Isometry3<f64>>,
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

impl PartialPlan {
    /// The skeleton step its waypoints are tagged with.
    pub(super) fn step(&self) -> u32 {
        self.step
    }
}

fn waypoint(t: f64, q: &(Joints, Joints), step: u32, contact: bool) -> JointWaypoint {
    let arm = |j: &Joints| std::array::from_fn(|k| j[k]);
    JointWaypoint::new(t, arm(&q.0), arm(&q.1), step).expecting_contact(contact)
}

#[cfg(test)]
mod tests {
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
