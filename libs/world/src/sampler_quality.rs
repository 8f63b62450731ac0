//! Sampling quality: the fraction of candidates the planner's motion check finds feasible, on
//! cuboid clouds in each skill's start region (`docs/architecture.md` §5), with grasp subgoals registered from
//! their masks the way the planner gets them ([`register_to_table`]), and the first failed check
//! of every infeasible candidate (for a grasp: in which phase, and for a collision: which link
//! hit what).

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_6};

use cloud::table::register_to_table;
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use planner::skills::{Infeasible, MotionPlanner, ObjectGeometry, SkillCandidate, SkillParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::collision::Obstacle;
use robot::{Arm, IkOptions, IkSolver, Joints};
use shared_types::config::RegistrationConfig;
use shared_types::messages::{Point3f, SkillKind};

use sampler::synthetic::{camera_like_cloud, resting_pose};
use sampler::{CandidateSampler, SampleJob};

/// Where the measured objects start (`[regions]` of the config).
pub type StartRegion = shared_types::config::Region;

/// What a feasibility measurement found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeasibilityReport {
    /// Objects (clouds) sampled on.
    pub objects: usize,
    /// Candidates asked for.
    pub asked: usize,
    /// Candidates returned.
    pub returned: usize,
    /// Candidates the motion check accepted.
    pub feasible: usize,
    /// Why the others failed: the sampler's error, `registration`, or the planner's verdict
    /// code ([`Infeasible::code`]), with counts.
    pub failures: BTreeMap<String, usize>,
    /// The planner's verdicts in detail: code, grasp phase, and the colliding pair
    /// (`collision/rotate/Right:palm-table`), with counts.
    pub details: BTreeMap<String, usize>,
}

impl FeasibilityReport {
    /// Feasible candidates per candidate asked for.
    pub fn fraction(&self) -> f64 {
        self.feasible as f64 / self.asked.max(1) as f64
    }

    fn fail(&mut self, code: impl Into<String>, n: usize) {
        *self.failures.entry(code.into()).or_insert(0) += n;
    }
}

/// Makes an object's cloud from its dims, pose and a seed.
pub type CloudMaker<'a> = dyn Fn(&[f64; 3], &Isometry3<f64>, u64) -> Vec<Point3f> + 'a;

/// A feasibility measurement: the planner that judges, the registration that turns masks into
/// subgoals and where the clouds come from.
pub struct Measurement<'a> {
    /// The motion check.
    pub planner: &'a MotionPlanner,
    /// Mask registration settings (the planner's: `RegistrationConfig::from_config`).
    pub registration: RegistrationConfig,
    /// The clouds (e.g. rendered by the cameras); [`Measurement::new`] uses
    /// [`camera_like_cloud`] (100 points, 1 mm noise).
    pub clouds: Box<CloudMaker<'a>>,
}

impl<'a> Measurement<'a> {
    /// A measurement with synthetic camera-like clouds.
    pub fn new(planner: &'a MotionPlanner, registration: RegistrationConfig) -> Measurement<'a> {
        Measurement {
            planner,
            registration,
            clouds: Box::new(|dims, pose, seed| camera_like_cloud(dims, pose, 100, 0.001, seed)),
        }
    }

    /// Samples `per_object` candidates of `skill` on `objects` random cuboids (edges U[0.03,
    /// 0.15] m) resting in `region`, and plans each. With `last_step` every job carries a
    /// transformation to go (for a grasp: a quarter turn about the grasp axis onto a
    /// neighbouring face and a yaw within ±π/6; otherwise a short SE(2) move), so only palms
    /// are sampled. Seeded.
    #[allow(clippy::too_many_arguments)] // the measurement's knobs, all named at the call
    pub fn run(
        &self,
        sampler: &dyn CandidateSampler,
        skill: SkillKind,
        region: &StartRegion,
        objects: usize,
        per_object: usize,
        last_step: bool,
        seed: u64,
    ) -> FeasibilityReport {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut report = FeasibilityReport {
            objects,
            asked: objects * per_object,
            ..Default::default()
        };
        for k in 0..objects {
            let dims = [0; 3].map(|_| rng.random_range(0.03..=0.15));
            let pose = resting_pose(
                &dims,
                rng.random_range(region.x_m.0..=region.x_m.1),
                rng.random_range(region.y_m.0..=region.y_m.1),
                rng.random_range(-region.yaw_rad..=region.yaw_rad),
            );
            let cloud = (self.clouds)(&dims, &pose, seed ^ (k as u64).wrapping_mul(0x9e37));
            let points: Vec<Point3<f64>> = cloud.iter().map(Point3::from).collect();
            let Some(geometry) = ObjectGeometry::from_cloud(&points) else {
                report.fail("degenerate_cloud", per_object);
                continue;
            };
            let to_go = last_step.then(|| to_go(skill, &dims, &pose, &mut rng));
            let job = SampleJob {
                skill,
                cloud: &cloud,
                n_candidates: per_object,
                transform_to_go: to_go,
                seed: rng.random(),
            };
            let candidates = match sampler.sample(&job) {
                Ok(c) => c,
                Err(e) => {
                    report.fail(format!("sampler: {e}"), per_object);
                    continue;
                }
            };
            report.returned += candidates.len();
            if candidates.len() < per_object {
                report.fail("sampler: too few", per_object - candidates.len());
            }
            for c in &candidates {
                let Some(params) = candidate_params(skill, c, &points, &self.registration) else {
                    report.fail("registration", 1);
                    continue;
                };
                match self.planner.plan(&params, &geometry, None, 0) {
                    Ok(_) => report.feasible += 1,
                    Err(e) => {
                        report.fail(e.code(), 1);
                        let detail = self.describe(&e, &params, &geometry);
                        *report.details.entry(detail).or_insert(0) += 1;
                    }
                }
            }
        }
        report
    }

    fn describe(&self, e: &Infeasible, params: &SkillParams, geometry: &ObjectGeometry) -> String {
        describe(self.planner, e, params, geometry)
    }
}

/// `code[/phase][/arm:link-obstacle]` of a verdict.
pub fn describe(
    planner: &MotionPlanner,
    e: &Infeasible,
    params: &SkillParams,
    geometry: &ObjectGeometry,
) -> String {
    let waypoint = match e {
        Infeasible::Ik { waypoint, .. }
        | Infeasible::JointLimit { waypoint, .. }
        | Infeasible::JointJump { waypoint, .. }
        | Infeasible::Singularity { waypoint, .. }
        | Infeasible::Collision { waypoint, .. } => Some(*waypoint),
        _ => None,
    };
    let mut out = e.code().to_string();
    if let Some(w) = waypoint
        && params.skill == SkillKind::Grasp
    {
        out.push('/');
        out.push_str(grasp_phase(planner, params, geometry, w));
    }
    match e {
        Infeasible::Collision { collision, .. } => {
            let what = match (&collision.obstacle, &collision.other_link) {
                (Obstacle::OtherArm, Some(o)) => o.clone(),
                (o, _) => format!("{o:?}").to_lowercase(),
            };
            out.push_str(&format!("/{:?}:{}-{what}", collision.arm, collision.link));
        }
        Infeasible::JointLimit { arm, joint, .. } => out.push_str(&format!("/{arm:?}:j{joint}")),
        Infeasible::Ik { arm, .. } => out.push_str(&format!("/{arm:?}")),
        Infeasible::PalmTable { arm, at } => out.push_str(&format!("/{arm:?}:{at}")),
        _ => {}
    }
    out
}

/// The skill parameters of candidate `c` on the cloud `points`: its own T, or its mask
/// registered to the table in-process (what a registration worker does for the planner);
/// `None` when the mask does not register.
pub fn candidate_params(
    skill: SkillKind,
    c: &shared_types::messages::Candidate,
    points: &[Point3<f64>],
    registration: &RegistrationConfig,
) -> Option<SkillParams> {
    let candidate = SkillCandidate::from_wire(skill, c, points.len());
    let t = match candidate.transform {
        Some(t) => t,
        None => {
            register_to_table(points, &candidate.mask, registration)
                .ok()?
                .transform
        }
    };
    Some(candidate.params(t))
}

/// The waypoint count of the planner's palm interpolation from `a` to `b`.
fn steps(a: &Isometry3<f64>, b: &Isometry3<f64>, lin: f64, ang: f64) -> usize {
    let d = (b.translation.vector - a.translation.vector).norm();
    let r = a.rotation.angle_to(&b.rotation);
    (d / lin).ceil().max((r / ang).ceil()).max(1.0) as usize
}

/// The waypoint count of the planner's object path from `a` to `b` about `c`.
fn object_steps(
    a: &Isometry3<f64>,
    b: &Isometry3<f64>,
    c: &Point3<f64>,
    lin: f64,
    ang: f64,
) -> usize {
    let d = (b * c - a * c).norm();
    let r = a.rotation.angle_to(&b.rotation);
    (d / lin).ceil().max((r / ang).ceil()).max(1.0) as usize
}

fn along_normal(palm: &Isometry3<f64>, d: f64) -> Isometry3<f64> {
    Translation3::from(palm.rotation * Vector3::y() * d) * palm
}

/// The phase of a grasp that waypoint `w` of the planner's trajectory belongs to, from the
/// lengths of the planner's segments (the first transfer's length replays its IK of the raised
/// pre-pose; a transfer that fell back to a Cartesian line shifts the labels).
fn grasp_phase(
    mp: &MotionPlanner,
    params: &SkillParams,
    geometry: &ObjectGeometry,
    w: usize,
) -> &'static str {
    let (Some(right), Some(left)) = (params.palm_right, params.palm_left) else {
        return "?";
    };
    let o = mp.skills();
    let (lin, ang) = (o.cart_step_m, o.ang_step_rad);
    let raise = |p: &Isometry3<f64>| Translation3::new(0.0, 0.0, o.depart_m) * p;
    let (rpre, lpre) = (
        along_normal(&right, o.pre_pose_m),
        along_normal(&left, o.pre_pose_m),
    );
    let home = mp.home();
    let ik = |arm: Arm, target: &Isometry3<f64>, seed: &Joints| {
        let options = IkOptions {
            restarts: 40,
            nullspace_gain: 0.1,
            ..IkOptions::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0x5eed);
        IkSolver::new(mp.model().arm(arm), options)
            .solve(target, seed, Some(seed), &mut rng)
            .map(|s| s.q)
            .unwrap_or(*seed)
    };
    let qr = ik(Arm::Right, &raise(&rpre), &home.0);
    let ql = ik(Arm::Left, &raise(&lpre), &home.1);
    let transfer = (((qr - home.0).amax().max((ql - home.1).amax()) / 0.05).ceil() as usize).max(1);
    let half = o.squeeze_m / 2.0;
    let (rp, lp) = (along_normal(&right, -half), along_normal(&left, -half));
    let descend =
        1 + steps(&raise(&rpre), &rpre, lin, ang).max(steps(&raise(&lpre), &lpre, lin, ang));
    let approach = 1 + steps(&rpre, &rp, lin, ang).max(steps(&lpre, &lp, lin, ang));
    let c = geometry.centroid();
    let t = params.transform;
    let lift = Isometry3::translation(0.0, 0.0, o.lift_m);
    let ca = o.carry_ang_step_rad;
    let up = object_steps(&Isometry3::identity(), &lift, &c, lin, ca);
    let turn = object_steps(&lift, &(lift * t), &c, lin, ca);
    let down = object_steps(&(lift * t), &t, &c, lin, ca);
    let release = steps(
        &(t * rp),
        &along_normal(&(t * right), o.pre_pose_m),
        lin,
        ang,
    )
    .max(steps(
        &(t * lp),
        &along_normal(&(t * left), o.pre_pose_m),
        lin,
        ang,
    ));
    let post = along_normal(&(t * right), o.pre_pose_m);
    let depart = steps(&post, &raise(&post), lin, ang);
    let phases = [
        (1 + transfer, "transfer"),
        (descend, "descend"),
        (approach, "approach"),
        (up, "lift"),
        (turn, "rotate"),
        (down, "place"),
        (release, "release"),
        (depart, "depart"),
    ];
    let mut end = 0;
    for (n, name) in phases {
        end += n;
        if w < end {
            return name;
        }
    }
    "return"
}

/// A transformation to go for a last step on the cuboid `dims` at `pose`: for a grasp a quarter
/// turn (either way) about the horizontal body axis closest to world y, then a yaw within
/// ±π/6, resting on the table with the centroid's x, y kept; for a pull or push an SE(2) move
/// of up to 5 cm and ±0.3 rad.
pub fn to_go(
    skill: SkillKind,
    dims: &[f64; 3],
    pose: &Isometry3<f64>,
    rng: &mut impl Rng,
) -> Isometry3<f64> {
    let c = Point3::from(pose.translation.vector);
    let about = |rot: UnitQuaternion<f64>, to: Vector3<f64>| {
        Translation3::from(to) * rot * Translation3::from(-c.coords)
    };
    if skill != SkillKind::Grasp {
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.random_range(-0.3..=0.3));
        let shift = Vector3::new(
            rng.random_range(-0.05..=0.05),
            rng.random_range(-0.05..=0.05),
            0.0,
        );
        return about(rot, c.coords + shift);
    }
    let axis = (0..3)
        .map(|k| pose.rotation * Vector3::ith(k, 1.0))
        .filter(|a| a.z.abs() < 0.5)
        .max_by(|a, b| a.y.abs().total_cmp(&b.y.abs()))
        .unwrap_or(Vector3::y());
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let rot = UnitQuaternion::from_axis_angle(
        &Vector3::z_axis(),
        rng.random_range(-FRAC_PI_6..=FRAC_PI_6),
    ) * UnitQuaternion::from_axis_angle(&Unit::new_normalize(axis), sign * FRAC_PI_2);
    let lowest = (0..8)
        .map(|i| {
            let v = Vector3::new(
                if i & 1 == 0 { -0.5 } else { 0.5 } * dims[0],
                if i & 2 == 0 { -0.5 } else { 0.5 } * dims[1],
                if i & 4 == 0 { -0.5 } else { 0.5 } * dims[2],
            );
            (rot * pose.rotation * v).z
        })
        .fold(f64::INFINITY, f64::min);
    about(rot, Vector3::new(c.x, c.y, -lowest))
}

#[cfg(test)]
mod tests;
