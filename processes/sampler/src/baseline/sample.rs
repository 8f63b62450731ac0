//! A baseline's job: the cloud checked, its faces found, and one draw per wanted candidate by
//! the skill's draw loop under a baseline's [`Rules`].

use nalgebra::Point3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::messages::{Candidate, MAX_MODEL_POINTS, Point3f, SkillKind};

use super::grasp::grasp;
use super::pull_push::{pull, push};
use super::rules::Rules;
use super::setup::Setup;
use crate::candidate::Draw;
use crate::geometry::{FaceOptions, ObjectFaces};
use crate::job::{SampleError, SampleJob};

/// Up to `job.n_candidates` candidates by `rules`, each passing [`Candidate::validate`] with
/// its palms clear of the table at the start (and at the goal where the subgoal is known).
/// Fewer come back when draws run out of tries; an error when none does.
pub(super) fn sample<R: Rules>(
    setup: &Setup,
    rules: &R,
    job: &SampleJob,
) -> Result<Vec<Candidate>, SampleError> {
    let n_points = job.cloud.len();
    if n_points == 0 || n_points > MAX_MODEL_POINTS {
        return Err(SampleError::BadCloud(format!(
            "{n_points} points, allowed 1..={MAX_MODEL_POINTS}"
        )));
    }
    if !job.cloud.iter().all(Point3f::is_finite) {
        return Err(SampleError::BadCloud("a point is not finite".into()));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(job.seed);
    let points: Vec<Point3<f64>> = job.cloud.iter().map(Point3::from).collect();
    let faces = ObjectFaces::new(points, &FaceOptions::of(&setup.config), &mut rng)
        .ok_or_else(|| SampleError::BadCloud("empty".into()))?;
    let mut out = Vec::with_capacity(job.n_candidates);
    let mut last_err = None;
    for _ in 0..job.n_candidates {
        match draw(setup, rules, job, &faces, &mut rng) {
            Ok(draw) => out.push(draw.to_candidate(n_points)),
            Err(e @ SampleError::NoFace { .. }) => return Err(e),
            Err(e) => last_err = Some(e),
        }
    }
    match (out.is_empty(), last_err) {
        (true, Some(e)) => Err(e),
        _ => Ok(out),
    }
}

/// One candidate's draw, retried until its palms clear the table.
fn draw<R: Rules>(
    setup: &Setup,
    rules: &R,
    job: &SampleJob,
    faces: &ObjectFaces,
    rng: &mut ChaCha8Rng,
) -> Result<Draw, SampleError> {
    match job.skill {
        SkillKind::PullRight | SkillKind::PullLeft => {
            pull(setup, rules, job.skill, faces, job.transform_to_go, rng)
        }
        SkillKind::PushRight | SkillKind::PushLeft => {
            push(setup, rules, job.skill, faces, job.transform_to_go, rng)
        }
        SkillKind::Grasp => grasp(setup, rules, faces, job.transform_to_go, rng),
    }
}
