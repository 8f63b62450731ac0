//! Every message's `validate()` on arbitrary field values: it never panics, and a message it
//! accepts is one its receiver can use as is (counts match the slices, numbers are finite and in
//! range, codes decode, a budget converts to a `Duration`, a shape has stable poses).

use std::time::Duration;

use arbitrary::{Result as GenResult, Unstructured};
use shared_types::messages::{
    Candidate, CloudHeader, ExecuteHeader, JointWaypoint, MAX_MODEL_POINTS, MAX_PLAN_STEPS,
    MAX_SCENE_BODIES, MaskedPoint, MeshWord, MsgHeader, PlanRequest, Point3f,
    RegisterRequestHeader, ResetRequest, SampleRequestHeader, SceneState, ShapeDesc, SkillKind,
};
use shared_types::{ObjectShape, Pose7};

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::{f32_any, f64_any, f64_finite, u32_edge};

fn header(u: &mut Unstructured<'_>) -> GenResult<MsgHeader> {
    Ok(MsgHeader {
        trace_id: u.arbitrary()?,
        seq: u.arbitrary()?,
        t_origin_ns: u.arbitrary()?,
        t_send_ns: u.arbitrary()?,
    })
}

/// A pose: mostly a unit quaternion at a finite position, sometimes anything.
fn pose(u: &mut Unstructured<'_>) -> GenResult<Pose7> {
    let mut p = Pose7 {
        pos: [f64_finite(u)?, f64_finite(u)?, f64_finite(u)?],
        quat_xyzw: [
            f64_finite(u)?,
            f64_finite(u)?,
            f64_finite(u)?,
            f64_finite(u)?,
        ],
    };
    let n = p.quat_xyzw.iter().map(|v| v * v).sum::<f64>().sqrt();
    if u.ratio(3, 4)? && n.is_finite() && n > 1e-6 {
        p.quat_xyzw.iter_mut().for_each(|v| *v /= n);
    }
    if u.ratio(1, 8)? {
        let k = u.choose_index(7)?;
        let v = f64_any(u)?;
        match k {
            0..=2 => p.pos[k] = v,
            _ => p.quat_xyzw[k - 3] = v,
        }
    }
    Ok(p)
}

fn point(u: &mut Unstructured<'_>) -> GenResult<Point3f> {
    let mut p = Point3f::new(
        f64_finite(u)? as f32,
        f64_finite(u)? as f32,
        f64_finite(u)? as f32,
    );
    if u.ratio(1, 64)? {
        p.y = f32_any(u)?;
    }
    Ok(p)
}

fn points(u: &mut Unstructured<'_>, max: usize) -> GenResult<Vec<Point3f>> {
    let n = u.int_in_range(0..=max)?;
    (0..n).map(|_| point(u)).collect()
}

/// A count that usually matches `len`, sometimes is off by one or anything.
fn count_for(u: &mut Unstructured<'_>, len: usize) -> GenResult<u32> {
    Ok(match u.int_in_range(0..=5u8)? {
        0 => u32_edge(u)?,
        1 => (len as u32).wrapping_add(1),
        2 => (len as u32).wrapping_sub(1),
        _ => len as u32,
    })
}

/// A shape description and its payload: near-valid meshes (an octahedron with one fault or
/// none), degenerate vertex layouts, random triangles, and counts that disagree with the payload.
fn shape_desc(u: &mut Unstructured<'_>) -> GenResult<(ShapeDesc, Vec<MeshWord>)> {
    let mut d = ShapeDesc {
        kind: *u.choose(&[1, 1, 2, 2, 3, 3, 4, 4, 0, 5, u32::MAX])?,
        ..ShapeDesc::default()
    };
    for v in &mut d.params {
        *v = if u.ratio(7, 8)? {
            f64::from(u.int_in_range(-100..=1200i32)?) / 1000.0
        } else {
            f64_any(u)?
        };
    }
    if d.kind == 4 && u.ratio(1, 2)? {
        let (mut desc, mut words) = ShapeDesc::from_shape(&ObjectShape::octahedron(
            f64::from(u.int_in_range(1..=600u16)?) / 1000.0,
        ));
        match u.int_in_range(0..=5u8)? {
            0 => {}
            1 => {
                let k = u.choose_index(words.len())?;
                words[k].0[u.int_in_range(0..=2usize)?] = u.arbitrary()?;
            }
            2 => {
                words.pop();
            }
            3 => desc.n_triangles = u32_edge(u)?,
            4 => desc.n_vertices = u32_edge(u)?,
            _ => words.swap(0, 6),
        }
        return Ok((desc, words));
    }
    let n = u.int_in_range(0..=256usize)?;
    let layout = u.int_in_range(0..=3u8)?;
    let mut words = Vec::with_capacity(n);
    for i in 0..n {
        words.push(MeshWord::vertex(&match layout {
            // On a line, in a plane, all one point: hulls without volume.
            0 => [i as f64 * 0.01, 0.0, 0.0],
            1 => [f64_finite(u)? * 0.1, f64_finite(u)? * 0.1, 0.0],
            2 => [0.02, 0.02, 0.02],
            _ => [
                f64_finite(u)? * 0.1,
                f64_finite(u)? * 0.1,
                f64_finite(u)? * 0.1,
            ],
        }));
    }
    let triangles = if d.kind == 4 {
        u.int_in_range(0..=64usize)?
    } else {
        0
    };
    for _ in 0..triangles {
        let mut t = [0u32; 3];
        for k in &mut t {
            *k = u.int_in_range(0..=n as u32)?;
        }
        words.push(MeshWord::triangle(&t));
    }
    d.n_vertices = if u.ratio(7, 8)? {
        n as u32
    } else {
        u32_edge(u)?
    };
    d.n_triangles = if u.ratio(7, 8)? {
        triangles as u32
    } else {
        u32_edge(u)?
    };
    Ok((d, words))
}

macro_rules! spec {
    ($name:ident, $target:literal, $about:literal, $ty:ident) => {
        pub(super) const $name: TargetSpec = TargetSpec {
            name: $target,
            about: $about,
            build: || Box::new($ty),
            test_cases: 4000,
        };
    };
}

spec!(
    CLOUD_SPEC,
    "msg_cloud",
    "CloudHeader::validate: sampled count within the models' points, lengths, finite points",
    Cloud
);
struct Cloud;
impl FuzzTarget for Cloud {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let pts = points(u, 400)?;
        let n_sampled = count_for(u, pts.len().min(MAX_MODEL_POINTS + 2))?;
        let h = CloudHeader {
            header: header(u)?,
            n_sampled,
            n_full: count_for(u, pts.len().saturating_sub(n_sampled as usize))?,
            render_ns: u.arbitrary()?,
        };
        if h.validate(&pts).is_ok() {
            let n = h.n_sampled as usize;
            ensure(
                (1..=MAX_MODEL_POINTS).contains(&n)
                    && pts.len() == n + h.n_full as usize
                    && pts.iter().all(Point3f::is_finite),
                || format!("accepted cloud {n}+{} of {} points", h.n_full, pts.len()),
            )?;
        }
        Ok(())
    }
}

spec!(
    EXECUTE_SPEC,
    "msg_execute",
    "ExecuteHeader::validate: waypoint count, finite joints, strictly increasing bounded times",
    Execute
);
struct Execute;
impl FuzzTarget for Execute {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let n = u.int_in_range(0..=40usize)?;
        let mut t = 0.0;
        let mut waypoints = Vec::with_capacity(n);
        for _ in 0..n {
            t += if u.ratio(7, 8)? {
                f64::from(u.int_in_range(1..=2000u32)?) / 1000.0
            } else {
                f64_any(u)?
            };
            let mut w = JointWaypoint {
                t_s: t,
                step: u.arbitrary()?,
                expect_contact: u.arbitrary()?,
                ..JointWaypoint::default()
            };
            for q in w.q_right.iter_mut().chain(w.q_left.iter_mut()) {
                *q = if u.ratio(15, 16)? {
                    f64_finite(u)?
                } else {
                    f64_any(u)?
                };
            }
            waypoints.push(w);
        }
        let h = ExecuteHeader {
            header: header(u)?,
            scene_id: u.arbitrary()?,
            n_waypoints: count_for(u, n)?,
            reset_object: *u.choose(&[0, 1, 2])?,
            object_pose: pose(u)?,
            settle_after_s: if u.ratio(3, 4)? {
                f64::from(u.int_in_range(0..=12u8)?)
            } else {
                f64_any(u)?
            },
        };
        if h.validate(&waypoints).is_ok() {
            let times_ok = waypoints
                .windows(2)
                .all(|w| w[0].t_s.is_finite() && w[0].t_s < w[1].t_s);
            let last = waypoints.last().map_or(f64::NAN, |w| w.t_s);
            ensure(
                !waypoints.is_empty()
                    && waypoints.len() == h.n_waypoints as usize
                    && times_ok
                    && last.is_finite()
                    && last <= 600.0
                    && (0.0..=10.0).contains(&h.settle_after_s)
                    && (h.reset_to().is_none() || h.object_pose.validate("pose").is_ok()),
                || format!("accepted execute request {h:?}"),
            )?;
        }
        Ok(())
    }
}

spec!(
    PLAN_SPEC,
    "msg_plan",
    "PlanRequest::validate: skeleton codes, flavour, goal pose, a budget that is a Duration",
    Plan
);
struct Plan;
impl FuzzTarget for Plan {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let mut r = PlanRequest {
            header: header(u)?,
            n_steps: u32_edge(u)? % if u.ratio(3, 4)? { 10 } else { u32::MAX },
            sampler_flavour: *u.choose(&[0, 1, 2, 3, 4, u32::MAX])?,
            execute: u.arbitrary()?,
            reserved: u.arbitrary()?,
            goal_transform: pose(u)?,
            budget_s: if u.ratio(3, 4)? {
                f64::from(u.int_in_range(0..=100_000u32)?) / 10.0
            } else {
                f64_any(u)?
            },
            max_samples: u.arbitrary()?,
            seed: u.arbitrary()?,
            ..PlanRequest::default()
        };
        for s in &mut r.skeleton {
            *s = *u.choose(&[1, 2, 3, 4, 5, 1, 5, 0, 6, u32::MAX])?;
        }
        if r.validate().is_ok() {
            let skills = r.skills();
            ensure(
                skills
                    .as_ref()
                    .is_ok_and(|s| (1..=MAX_PLAN_STEPS).contains(&s.len())),
                || format!("accepted plan request with skeleton {skills:?}"),
            )?;
            ensure(Duration::try_from_secs_f64(r.budget_s).is_ok(), || {
                format!("accepted budget {} s", r.budget_s)
            })?;
            ensure(r.goal_transform.validate("goal").is_ok(), || {
                "accepted a bad goal".into()
            })?;
        }
        Ok(())
    }
}

spec!(
    REGISTER_SPEC,
    "msg_register",
    "RegisterRequestHeader::validate: point count, finite points, at least one masked",
    Register
);
struct Register;
impl FuzzTarget for Register {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let pts = points(u, 200)?;
        let masked: Vec<MaskedPoint> = pts
            .into_iter()
            .map(|p| {
                Ok(MaskedPoint {
                    p,
                    mask: if u.ratio(1, 4)? { u.arbitrary()? } else { 0 },
                })
            })
            .collect::<GenResult<_>>()?;
        let h = RegisterRequestHeader {
            header: header(u)?,
            target_worker: u.arbitrary()?,
            n_points: count_for(u, masked.len())?,
            reserved: u.arbitrary()?,
        };
        if h.validate(&masked).is_ok() {
            ensure(
                masked.len() == h.n_points as usize
                    && masked.iter().any(MaskedPoint::masked)
                    && masked.iter().all(|m| m.p.is_finite()),
                || format!("accepted register request of {} points", masked.len()),
            )?;
        }
        Ok(())
    }
}

spec!(
    RESET_SPEC,
    "msg_reset",
    "ResetRequest::validate: the shape decodes and has stable poses, pose and settle time",
    Reset
);
struct Reset;
impl FuzzTarget for Reset {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let (shape, mesh) = shape_desc(u)?;
        let r = ResetRequest {
            header: header(u)?,
            shape,
            pose: pose(u)?,
            settle_s: if u.ratio(3, 4)? {
                f64::from(u.int_in_range(0..=12u8)?)
            } else {
                f64_any(u)?
            },
        };
        if r.validate(&mesh).is_ok() {
            let shape = r.shape.to_shape(&mesh);
            ensure(
                shape.as_ref().is_ok_and(|s| s.validate().is_ok())
                    && (0.0..=10.0).contains(&r.settle_s),
                || format!("accepted reset {:?} settle {}", shape, r.settle_s),
            )?;
            if let Ok(shape) = shape {
                // What the simulator does first with a reset's shape.
                let poses = simulator::stable_poses(&shape);
                ensure(
                    poses.iter().all(|p| {
                        p.probability.is_finite()
                            && p.pose.translation.vector.iter().all(|v| v.is_finite())
                    }),
                    || format!("non-finite stable pose of {shape:?}"),
                )?;
            }
        }
        Ok(())
    }
}

spec!(
    SAMPLE_SPEC,
    "msg_sample",
    "SampleRequestHeader::validate: skill code, point and candidate counts, transform to go",
    Sample
);
struct Sample;
impl FuzzTarget for Sample {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let n_points = u.int_in_range(0..=MAX_MODEL_POINTS + 4)?;
        let h = SampleRequestHeader {
            header: header(u)?,
            target_worker: u.arbitrary()?,
            skill: *u.choose(&[0, 1, 2, 3, 4, 5, 6, u32::MAX])?,
            n_candidates: u32_edge(u)?,
            n_points: count_for(u, n_points)?,
            has_transform_to_go: *u.choose(&[0, 1, 2])?,
            transform_to_go: pose(u)?,
            seed: u.arbitrary()?,
        };
        if h.validate(n_points).is_ok() {
            ensure(
                SkillKind::from_code(h.skill).is_some()
                    && (1..=MAX_MODEL_POINTS).contains(&n_points)
                    && (1..=1024).contains(&h.n_candidates)
                    && (h.transform_to_go().is_none()
                        || h.transform_to_go.validate("to go").is_ok()),
                || format!("accepted sample request {h:?} for {n_points} points"),
            )?;
        }
        Ok(())
    }
}

spec!(
    CANDIDATE_SPEC,
    "msg_candidate",
    "Candidate::validate: palms, transform, a mask within the cloud whose count matches, score",
    CandidateCheck
);
struct CandidateCheck;
impl FuzzTarget for CandidateCheck {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let n_points = if u.ratio(1, 16)? {
            u.arbitrary::<u16>()? as usize
        } else {
            u.int_in_range(0..=MAX_MODEL_POINTS)?
        };
        let mut c = Candidate {
            palm_right: pose(u)?,
            palm_left: pose(u)?,
            has_transform: *u.choose(&[0, 1, 2])?,
            transform: pose(u)?,
            score: f32_any(u)?,
            ..Candidate::default()
        };
        let within = n_points.min(MAX_MODEL_POINTS);
        for (i, m) in c.mask.iter_mut().enumerate() {
            let p = if i < within { 4 } else { 64 };
            if u.ratio(1, p)? {
                *m = u.arbitrary()?;
            }
        }
        let set = c.masked_indices().count();
        c.n_masked = count_for(u, set)?;
        if c.validate(n_points).is_ok() {
            let inside = c.masked_indices().filter(|&i| i < within).count();
            ensure(
                inside == c.n_masked as usize
                    && c.masked_indices().all(|i| i < within)
                    && c.score.is_finite()
                    && c.palm_right.validate("r").is_ok()
                    && c.palm_left.validate("l").is_ok(),
                || format!("accepted candidate of {} masked for {n_points}", c.n_masked),
            )?;
        }
        Ok(())
    }
}

spec!(
    SCENE_SPEC,
    "msg_scene",
    "SceneState::validate: body count, shape, finite non-negative body params, known kinds",
    Scene
);
struct Scene;
impl FuzzTarget for Scene {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let (object_shape, mesh) = shape_desc(u)?;
        let mut s = SceneState {
            header: header(u)?,
            object_shape,
            object_pose: pose(u)?,
            ..SceneState::default()
        };
        let n = u.int_in_range(0..=MAX_SCENE_BODIES)?;
        for b in s.bodies.iter_mut().take(n) {
            b.body_id = u.arbitrary()?;
            b.kind = *u.choose(&[1, 2, 1, 2, 0, 3])?;
            for p in &mut b.params {
                *p = if u.ratio(15, 16)? {
                    f64_finite(u)?.abs()
                } else {
                    f64_any(u)?
                };
            }
            b.pose = pose(u)?;
        }
        s.n_bodies = count_for(u, n)?;
        if s.validate(&mesh).is_ok() {
            ensure(
                s.bodies().len() == s.n_bodies as usize
                    && s.object_shape.to_shape(&mesh).is_ok()
                    && s.bodies()
                        .iter()
                        .all(|b| b.params.iter().all(|p| p.is_finite() && *p >= 0.0)),
                || format!("accepted scene of {} bodies", s.n_bodies),
            )?;
        }
        Ok(())
    }
}
