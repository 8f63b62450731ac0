//! The samplers (uniform, heuristic, learned with tiny random models) on arbitrary finite clouds:
//! cuboid clouds at any pose and size, clouds with outliers, far out, tiny, all one point, on a
//! line or a plane; any skill, count and transform to go. A sampler never panics, and every
//! candidate it returns validates against the cloud.

use std::path::{Path, PathBuf};

use arbitrary::{Result as GenResult, Unstructured};
use model::io::{ModelInfo, save};
use model::{Cvae, LatentMode, ModelConfig, SubgoalMode};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use robot::RobotModel;
use sampler::synthetic::{cuboid_cloud, resting_pose};
use sampler::{CandidateSampler, SampleJob, SamplerContext, new_sampler};
use shared_types::config::Config;
use shared_types::messages::{MAX_MODEL_POINTS, Point3f, SamplerKind, SkillKind};

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::f64_finite;

pub(super) const UNIFORM_SPEC: TargetSpec = TargetSpec {
    name: "sampler_uniform",
    about: "Uniform::sample on arbitrary finite clouds, skills and transforms to go",
    build: || Box::new(Samplers::baseline(SamplerKind::Uniform)),
    test_cases: 2000,
};

pub(super) const HEURISTIC_SPEC: TargetSpec = TargetSpec {
    name: "sampler_heuristic",
    about: "Heuristic::sample on arbitrary finite clouds, skills and transforms to go",
    build: || Box::new(Samplers::baseline(SamplerKind::Heuristic)),
    test_cases: 2000,
};

pub(super) const LEARNED_SPEC: TargetSpec = TargetSpec {
    name: "sampler_learned",
    about: "Learned::sample (tiny random models) on arbitrary finite clouds",
    build: || Box::new(Samplers::learned()),
    // One case decodes a batch of draws: a few tens of cases/s in a test build.
    test_cases: 500,
};

/// Points per cloud of the tiny learned models (the camera's default).
const MODEL_POINTS: usize = 100;

struct Samplers {
    sampler: Option<Box<dyn CandidateSampler>>,
    /// Most candidates a case asks for (the learned sampler decodes one draw per candidate).
    max_candidates: usize,
    /// Where the learned models were written (removed on drop).
    model_dir: Option<PathBuf>,
}

impl Samplers {
    fn baseline(kind: SamplerKind) -> Samplers {
        let config = Config::default_config();
        let sampler = RobotModel::bundled().ok().and_then(|robot| {
            new_sampler(kind, &robot, &config.sampler, SamplerContext::of(&config)).ok()
        });
        Samplers {
            sampler,
            max_candidates: 24,
            model_dir: None,
        }
    }

    fn learned() -> Samplers {
        let dir = std::env::temp_dir().join(format!("rpo-fuzz-models-{}", std::process::id()));
        let made = std::fs::create_dir_all(&dir).ok().and_then(|_| {
            Some((
                tiny_model(&dir, "grasp", LatentMode::Joint, SubgoalMode::Mask)?,
                tiny_model(&dir, "pull", LatentMode::Conditional, SubgoalMode::DirectT)?,
                tiny_model(&dir, "push", LatentMode::Joint, SubgoalMode::DirectT)?,
            ))
        });
        let sampler = made.and_then(|(grasp, pull, push)| {
            let mut config = Config::default_config();
            config.camera.downsample_points = MODEL_POINTS;
            let l = &mut config.sampler.learned;
            (l.grasp, l.pull, l.push) = (stem(&grasp), stem(&pull), stem(&push));
            (l.top_k, l.agreement_draws) = (15, 3);
            let robot = RobotModel::bundled().ok()?;
            let context = SamplerContext::of(&config);
            new_sampler(SamplerKind::Learned, &robot, &config.sampler, context).ok()
        });
        Samplers {
            sampler,
            max_candidates: 8,
            model_dir: Some(dir),
        }
    }
}

impl Drop for Samplers {
    fn drop(&mut self) {
        if let Some(dir) = &self.model_dir {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

/// A model stem as `[sampler.learned]` names it.
fn stem(path: &Path) -> String {
    path.display().to_string()
}

/// A randomly initialised model of a few hundred parameters, saved as `dir/key`.
fn tiny_model(dir: &Path, key: &str, latent: LatentMode, subgoal: SubgoalMode) -> Option<PathBuf> {
    let config = ModelConfig {
        num_points: MODEL_POINTS,
        hidden: 8,
        layers: 1,
        heads: 2,
        latent_dim: 4,
        latent,
        subgoal,
        ..ModelConfig::default()
    };
    let cvae = Cvae::new(&config, 11).ok()?;
    let stem = dir.join(key);
    save(&cvae, &ModelInfo::new(&cvae, key, 11), &stem).ok()?;
    Some(stem)
}

fn finite32(v: f64) -> f32 {
    (v as f32).clamp(f32::MIN, f32::MAX)
}

/// An arbitrary finite cloud.
pub(super) fn cloud(u: &mut Unstructured<'_>) -> GenResult<Vec<Point3f>> {
    let n = match u.int_in_range(0..=3u8)? {
        0 => u.int_in_range(0..=MAX_MODEL_POINTS + 2)?,
        _ => MODEL_POINTS,
    };
    let mut points = match u.int_in_range(0..=9u8)? {
        0 => {
            let p = Point3f::new(
                finite32(f64_finite(u)?),
                finite32(f64_finite(u)?),
                finite32(f64_finite(u)?),
            );
            vec![p; n]
        }
        1 => (0..n)
            .map(|i| Point3f::new(0.3 + i as f32 * 1e-3, 0.0, 0.02))
            .collect(),
        2 => {
            let z = finite32(f64_finite(u)?);
            (0..n)
                .map(|_| {
                    Ok(Point3f::new(
                        finite32(f64_finite(u)?),
                        finite32(f64_finite(u)?),
                        z,
                    ))
                })
                .collect::<GenResult<_>>()?
        }
        3 => (0..n)
            .map(|_| {
                Ok(Point3f::new(
                    finite32(f64_finite(u)?),
                    finite32(f64_finite(u)?),
                    finite32(f64_finite(u)?),
                ))
            })
            .collect::<GenResult<_>>()?,
        _ => {
            let dims = [
                f64::from(u.int_in_range(1..=400u32)?) / 1000.0,
                f64::from(u.int_in_range(1..=400u32)?) / 1000.0,
                f64::from(u.int_in_range(1..=400u32)?) / 1000.0,
            ];
            let (x, y) = if u.ratio(3, 4)? {
                (
                    f64::from(u.int_in_range(0..=800u32)?) / 1000.0,
                    f64::from(u.int_in_range(-600..=600i32)?) / 1000.0,
                )
            } else {
                (f64_finite(u)?, f64_finite(u)?)
            };
            let yaw = f64::from(u.int_in_range(-314..=314i32)?) / 100.0;
            let noise = f64::from(u.int_in_range(0..=20u32)?) / 1000.0;
            let mut pose = resting_pose(&dims, x, y, yaw);
            if u.ratio(1, 4)? {
                pose.rotation = random_rotation(u)? * pose.rotation;
            }
            cuboid_cloud(&dims, &pose, n, noise, u.arbitrary()?)
        }
    };
    // A few outliers, anywhere.
    if !points.is_empty() && u.ratio(1, 4)? {
        for _ in 0..u.int_in_range(1..=5u8)? {
            let k = u.choose_index(points.len())?;
            points[k] = Point3f::new(
                finite32(f64_finite(u)?),
                finite32(f64_finite(u)?),
                finite32(f64_finite(u)?),
            );
        }
    }
    Ok(points)
}

pub(super) fn random_rotation(u: &mut Unstructured<'_>) -> GenResult<UnitQuaternion<f64>> {
    let axis = Vector3::new(
        f64::from(u.int_in_range(-100..=100i32)?),
        f64::from(u.int_in_range(-100..=100i32)?),
        f64::from(u.int_in_range(-100..=100i32)?),
    );
    let angle = f64::from(u.int_in_range(-314..=314i32)?) / 100.0;
    Ok(
        nalgebra::Unit::try_new(axis, 1e-9).map_or(UnitQuaternion::identity(), |a| {
            UnitQuaternion::from_axis_angle(&a, angle)
        }),
    )
}

fn transform_to_go(u: &mut Unstructured<'_>) -> GenResult<Option<Isometry3<f64>>> {
    if u.ratio(1, 2)? {
        return Ok(None);
    }
    let t = if u.ratio(3, 4)? {
        Translation3::new(
            f64::from(u.int_in_range(-300..=300i32)?) / 1000.0,
            f64::from(u.int_in_range(-300..=300i32)?) / 1000.0,
            f64::from(u.int_in_range(-30..=30i32)?) / 1000.0,
        )
    } else {
        Translation3::new(f64_finite(u)?, f64_finite(u)?, f64_finite(u)?)
    };
    Ok(Some(Isometry3::from_parts(t, random_rotation(u)?)))
}

impl FuzzTarget for Samplers {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let Some(sampler) = &self.sampler else {
            return Err(CaseError::Violation(
                "the sampler could not be built".into(),
            ));
        };
        let cloud = cloud(u)?;
        let job = SampleJob {
            skill: *u.choose(&SkillKind::ALL)?,
            cloud: &cloud,
            n_candidates: u.int_in_range(1..=self.max_candidates)?,
            transform_to_go: transform_to_go(u)?,
            seed: u.arbitrary()?,
        };
        if let Ok(candidates) = sampler.sample(&job) {
            ensure(candidates.len() <= job.n_candidates, || {
                format!(
                    "{} candidates for {} wanted",
                    candidates.len(),
                    job.n_candidates
                )
            })?;
            for c in &candidates {
                c.validate(cloud.len()).map_err(|e| {
                    CaseError::Violation(format!(
                        "{:?} {:?}: candidate does not validate: {e}",
                        sampler.kind(),
                        job.skill
                    ))
                })?;
            }
        }
        Ok(())
    }
}
