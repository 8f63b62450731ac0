//! `rpo bench samplers --kind learned`, in-process part: where the time of one learned job goes
//! (faces, graph, decoder, top-k, palms) on the benchmark cloud, on this thread, without IPC.

use std::time::{Duration, Instant};

use anyhow::Result;
use robot::RobotModel;
use sampler::learned::JobStage;
use sampler::{Learned, SampleJob, SamplerContext};
use serde::Serialize;
use shared_types::config::Config;
use shared_types::messages::SkillKind;

use crate::input;

/// Candidates asked per job of the split (the 32-candidate job).
pub const SPLIT_CANDIDATES: usize = 32;

/// Median times of one job, ms.
#[derive(Debug, Clone, Serialize)]
pub struct JobSplit {
    /// Skill asked for.
    pub skill: String,
    /// The model's variant.
    pub variant: String,
    /// Candidates asked per job.
    pub asked: usize,
    /// Mean candidates returned per job.
    pub returned: f64,
    /// Mean latent draws decoded per job.
    pub draws: f64,
    /// Jobs timed.
    pub jobs: usize,
    /// The cloud's face segmentation for snapping grasps (ms, median).
    pub faces_ms: f64,
    /// The cloud's features, kNN graph and geometry projection (ms, median).
    pub graph_ms: f64,
    /// The decoder over the batch (ms, median).
    pub decoder_ms: f64,
    /// Masks: top-k and agreement (ms, median).
    pub top_k_ms: f64,
    /// Palms: proposals, poses, SE(2) projection, clearance (ms, median).
    pub palms_ms: f64,
    /// The whole job (ms, median).
    pub total_ms: f64,
    /// Candidates per second of one thread running jobs back to back.
    pub candidates_per_s: f64,
}

fn median_ms(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v.get(v.len() / 2).map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

/// Loads the configured learned model for `skill` (bad input if it does not load or fit).
pub fn learned_sampler(config: &Config) -> Result<Learned> {
    let robot = RobotModel::from_urdf(&config.robot_urdf()?)?;
    Learned::new(&robot, &config.sampler, SamplerContext::of(config))
        .map_err(|e| input(e.to_string()))
}

/// The cloud the job split is timed on: the cameras' view (100 points, 1 mm noise) of an
/// 8 × 6 × 9 cm box resting in the grasp region, which every skill can act on (the pool
/// benchmark's cloud is a bare box at the origin, which no learned candidate clears the table
/// of, so every job would run all its refills).
pub fn job_cloud() -> Vec<shared_types::messages::Point3f> {
    let dims = [0.08, 0.06, 0.09];
    sampler::synthetic::camera_like_cloud(
        &dims,
        &sampler::synthetic::resting_pose(&dims, 0.4, 0.0, 0.2),
        100,
        0.001,
        7,
    )
}

/// Times `jobs` jobs of [`SPLIT_CANDIDATES`] candidates of `skill` on [`job_cloud`] (after a
/// few unmeasured ones); `to_go` makes them last-step jobs with that transformation to go.
pub fn job_split(
    learned: &Learned,
    skill: SkillKind,
    jobs: usize,
    to_go: Option<nalgebra::Isometry3<f64>>,
) -> Result<JobSplit> {
    let model = learned.model(skill).ok_or_else(|| {
        input(format!(
            "no learned model for {} is configured",
            skill.name()
        ))
    })?;
    let cloud = job_cloud();
    let job = |seed| SampleJob {
        skill,
        cloud: &cloud,
        n_candidates: SPLIT_CANDIDATES,
        transform_to_go: to_go,
        seed,
    };
    for seed in 0..5 {
        let _ = learned.sample_timed(&job(seed));
    }
    let mut faces = Vec::new();
    let (mut graph, mut decoder, mut top_k, mut palms, mut total) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut returned, mut draws) = (0usize, 0usize);
    let clock = Instant::now();
    for seed in 0..jobs as u64 {
        let started = Instant::now();
        let (candidates, t) = learned.sample_timed(&job(1000 + seed));
        let candidates = candidates.unwrap_or_default();
        total.push(started.elapsed());
        faces.push(t.stages.get(JobStage::Faces));
        graph.push(t.stages.get(JobStage::Graph));
        decoder.push(t.stages.get(JobStage::Decoder));
        top_k.push(t.stages.get(JobStage::TopK));
        palms.push(t.stages.get(JobStage::Palms));
        returned += candidates.len();
        draws += t.draws;
    }
    let seconds = clock.elapsed().as_secs_f64();
    let n = jobs.max(1) as f64;
    Ok(JobSplit {
        skill: skill.name().into(),
        variant: model.cvae.config().variant_name(),
        asked: SPLIT_CANDIDATES,
        returned: returned as f64 / n,
        draws: draws as f64 / n,
        jobs,
        faces_ms: median_ms(faces),
        graph_ms: median_ms(graph),
        decoder_ms: median_ms(decoder),
        top_k_ms: median_ms(top_k),
        palms_ms: median_ms(palms),
        total_ms: median_ms(total),
        candidates_per_s: returned as f64 / seconds.max(1e-9),
    })
}

/// The split of a free job and of a last-step job of `skill` (T to go: the bench cloud's far
/// face turned down for a grasp, a 5 cm / 0.3 rad planar move for pull and push), 200 jobs each.
pub fn splits(learned: &Learned, skill: SkillKind) -> Result<Vec<JobSplit>> {
    let cloud: Vec<nalgebra::Point3<f64>> = job_cloud().iter().map(Into::into).collect();
    let c = nalgebra::Point3::from(
        cloud
            .iter()
            .fold(nalgebra::Vector3::zeros(), |a, p| a + p.coords)
            / cloud.len() as f64,
    );
    let to_go = match skill {
        SkillKind::Grasp => sampler::face_down_of(&cloud, &c, &nalgebra::Vector3::x()),
        _ => robot::transform_about(
            c.coords.into(),
            nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), 0.3),
            [c.x + 0.05, c.y, c.z],
        ),
    };
    let free = job_split(learned, skill, 200, None)?;
    let mut last = job_split(learned, skill, 200, Some(to_go))?;
    last.skill = format!("{} (last step)", last.skill);
    Ok(vec![free, last])
}

/// Prints the split table.
pub fn print_split(rows: &[JobSplit]) {
    println!(
        "| learned job | variant | asked | returned | draws | faces ms | graph ms | decoder ms | top-k ms | palms ms | total ms | candidates/s (1 thread) |"
    );
    println!("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        println!(
            "| {} | {} | {} | {:.1} | {:.0} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} |",
            r.skill,
            r.variant,
            r.asked,
            r.returned,
            r.draws,
            r.faces_ms,
            r.graph_ms,
            r.decoder_ms,
            r.top_k_ms,
            r.palms_ms,
            r.total_ms,
            r.candidates_per_s
        );
    }
}
