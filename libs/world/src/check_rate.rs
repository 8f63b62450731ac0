//! The planner's feasibility checks on fixed jobs, in-process (`rpo bench checks`): camera-like
//! clouds of cuboids in the pull and grasp start regions, one sampler job's candidates on each
//! (masks registered as a registration worker does), run through the planner's own batch check
//! on a [`CheckPool`]; and how each check's time is spread.

use std::time::{Duration, Instant};

use cloud::table::register_to_table;
use nalgebra::{Isometry3, Point3};
use planner::search::{CheckPool, Evaluation, GoalTolerance, SampleJob, Search};
use planner::skills::{MotionPlanner, SkillCandidate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot::RobotModel;
use sampler::synthetic::{camera_like_cloud, resting_pose};
use shared_types::config::Config;
use shared_types::messages::{SamplerKind, SkillKind};

/// Why the fixed jobs could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CheckRateError {
    /// The sampler cannot be built.
    #[error("sampler: {0}")]
    Sampler(#[from] sampler::SetupError),
    /// The sampler proposed nothing on any cloud.
    #[error("the {} sampler gave no candidates", .0.name())]
    NoCandidates(SamplerKind),
}

/// One fixed job: a node's cloud, the job and its candidates (masks registered).
pub struct FixedJob {
    cloud: Vec<Point3<f64>>,
    job: SampleJob,
    /// The job's candidates, masks registered to subgoals.
    pub candidates: Vec<Result<SkillCandidate, &'static str>>,
}

/// The jobs: for pull (right) and grasp, `objects` cuboids resting in the skill's start region,
/// a camera-like cloud of each and one sampler job's candidates, masks registered to subgoals
/// the way a registration worker does.
pub fn fixed_jobs(
    kind: SamplerKind,
    objects: usize,
    seed: u64,
    config: &Config,
    model: &RobotModel,
) -> Result<Vec<FixedJob>, CheckRateError> {
    let sampler = sampler::new_sampler(
        kind,
        model,
        &config.sampler,
        sampler::SamplerContext::of(config),
    )?;
    let registration = config.registration.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut jobs = Vec::new();
    for skill in [SkillKind::PullRight, SkillKind::Grasp] {
        let region = config.regions.start(skill);
        for k in 0..objects {
            let dims = [0; 3].map(|_| rng.random_range(0.04..=0.12));
            let pose = resting_pose(
                &dims,
                rng.random_range(region.x_m.0..=region.x_m.1),
                rng.random_range(region.y_m.0..=region.y_m.1),
                rng.random_range(-region.yaw_rad..=region.yaw_rad),
            );
            let cloud_seed = seed ^ (k as u64).wrapping_mul(0x9e37) ^ skill as u64;
            let wire = camera_like_cloud(
                &dims,
                &pose,
                config.camera.downsample_points,
                0.001,
                cloud_seed,
            );
            let cloud: Vec<Point3<f64>> = wire.iter().map(Point3::from).collect();
            let job = sampler::SampleJob {
                skill,
                cloud: &wire,
                n_candidates: config.planner.candidates_per_job,
                transform_to_go: None,
                seed: rng.random(),
            };
            let Ok(sampled) = sampler.sample(&job) else {
                continue;
            };
            let candidates = sampled
                .iter()
                .map(|c| {
                    let mut candidate = SkillCandidate::from_wire(skill, c, cloud.len());
                    if candidate.transform.is_none() {
                        candidate.transform =
                            register_to_table(&cloud, &candidate.mask, &registration)
                                .ok()
                                .map(|fit| fit.transform);
                    }
                    Ok(candidate)
                })
                .collect();
            jobs.push(FixedJob {
                job: SampleJob {
                    node: 0,
                    step: 0,
                    skill,
                    cloud: cloud.clone(),
                    transform_to_go: None,
                },
                cloud,
                candidates,
            });
        }
    }
    if jobs.is_empty() {
        return Err(CheckRateError::NoCandidates(kind));
    }
    Ok(jobs)
}

/// A fresh search per job (its skill twice, so a feasible candidate grows a child and none
/// ends the search); the time of every job's `evaluate_batch` on `pool` and the verdicts.
pub fn check_all(
    planner: &MotionPlanner,
    jobs: &[FixedJob],
    pool: &CheckPool,
) -> (Duration, Vec<Vec<Evaluation>>) {
    let mut searches: Vec<Search> = jobs.iter().filter_map(|j| search(planner, j)).collect();
    let clock = Instant::now();
    let verdicts = searches
        .iter_mut()
        .zip(jobs)
        .map(|(search, j)| search.evaluate_batch(pool, &j.job, &j.candidates, || true))
        .collect();
    (clock.elapsed(), verdicts)
}

fn search<'a>(planner: &'a MotionPlanner, job: &FixedJob) -> Option<Search<'a>> {
    Search::new(
        planner,
        &[job.job.skill, job.job.skill],
        job.cloud.clone(),
        Isometry3::identity(),
        GoalTolerance {
            pos_m: 0.0,
            ori_rad: 0.0,
        },
    )
    .ok()
}

/// How the checks' time is spread: each check's own time on one thread, and the least time a
/// pool of two could take with the jobs one at a time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Spread {
    /// Per-check times (ms): mean, median, 90th percentile, max.
    pub check_ms: [f64; 4],
    /// Sum of the checks' times over the sum of each job's bound with two threads, max(half
    /// the job, its longest check): the best two threads could do.
    pub two_thread_bound: f64,
}

/// Each check's own time on one thread, and the best two threads could do with the jobs one at a
/// time.
pub fn spread(planner: &MotionPlanner, jobs: &[FixedJob]) -> Spread {
    let mut all = Vec::new();
    let (mut serial, mut bound) = (0.0, 0.0);
    for j in jobs {
        let Some(search) = search(planner, j) else {
            continue;
        };
        let times: Vec<f64> = j
            .candidates
            .iter()
            .flatten()
            .map(|c| {
                let clock = Instant::now();
                let _ = search.check(&j.job, c);
                clock.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let sum: f64 = times.iter().sum();
        let longest = times.iter().copied().fold(0.0, f64::max);
        serial += sum;
        bound += (sum / 2.0).max(longest);
        all.extend(times);
    }
    all.sort_by(f64::total_cmp);
    let at = |q: f64| {
        all.get(((all.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    Spread {
        check_ms: [
            all.iter().sum::<f64>() / all.len().max(1) as f64,
            at(0.5).unwrap_or(0.0),
            at(0.9).unwrap_or(0.0),
            all.last().copied().unwrap_or(0.0),
        ],
        two_thread_bound: serial / bound.max(f64::MIN_POSITIVE),
    }
}
