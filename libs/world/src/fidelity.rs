//! How faithfully physics executes what the planner deems feasible.
//!
//! The samples are the data generator's own ([`World::episode`]): privileged start states and
//! skill parameters that pass the planner's feasibility check, executed with physics and judged;
//! or a sampler's candidates on the cameras' cloud ([`Source::Sampler`]).
//! A sample is *within* when it stayed sane (slower than the speed bound, no point of the object
//! deeper than the penetration bound below the table, still on the table) and ended within
//! [`FidelityTolerances`] (1 cm, 15°) of its intended subgoal. Every miss gets one class, the
//! first that applies of [`FailureClass`]. Beside it: how often sticking contact was judged held
//! among the samples within, and the distribution of the palm force it is judged on. The same
//! seed gives the same samples whatever the number of workers.

use std::collections::BTreeMap;

use indicatif::ProgressBar;
use serde::Serialize;
use shared_types::InputError;
use shared_types::config::Config;
use shared_types::messages::SkillKind;
use shared_types::progress;

use crate::judge::FailureClass;
use crate::trials::{Flow, TrialError, TrialPool};
use crate::world::{Executed, World};

/// Pose tolerances of a faithful execution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FidelityTolerances {
    /// Largest final position error (m).
    pub pos_m: f64,
    /// Largest final orientation error (rad).
    pub ori_rad: f64,
}

impl Default for FidelityTolerances {
    /// A step reaches its subgoal within 1 cm and 15°.
    fn default() -> Self {
        FidelityTolerances {
            pos_m: 0.01,
            ori_rad: 15f64.to_radians(),
        }
    }
}

/// The class of a sample's miss of its subgoal (`FailureClass`), `None` if it is within the
/// tolerances.
pub fn miss_of(e: &Executed, tol: &FidelityTolerances) -> Option<FailureClass> {
    e.outcome.failure(tol.pos_m, tol.ori_rad)
}

/// Percentiles of a sample of values.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    /// Nearest-rank percentiles of `values` (all zero when empty).
    pub fn of(values: &[f64]) -> Percentiles {
        if values.is_empty() {
            return Percentiles::default();
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let at = |p: f64| v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Percentiles {
            p50: at(0.5),
            p90: at(0.9),
            p95: at(0.95),
            p99: at(0.99),
            max: v[v.len() - 1],
        }
    }
}

/// The fidelity of one skill.
#[derive(Debug, Clone, Serialize)]
pub struct SkillFidelity {
    /// The skill.
    pub skill: &'static str,
    /// Feasible samples executed.
    pub samples: usize,
    /// Samples sane and within the pose tolerances.
    pub within: usize,
    /// `within / samples`.
    pub fraction: f64,
    /// The fraction asked of this skill.
    pub target: f64,
    /// Final position error (mm).
    pub pos_error_mm: Percentiles,
    /// Final orientation error (degrees).
    pub ori_error_deg: Percentiles,
    /// Misses by cause.
    pub misses: BTreeMap<&'static str, usize>,
    /// Samples within the pose tolerances although sticking contact was judged lost in a step.
    pub within_without_sticking: usize,
    /// Median palm force of each sample's contact (the weaker active palm, N).
    pub contact_force_n: Percentiles,
    /// Share of the samples within whose sticking contact was judged held.
    pub sticking_of_within: f64,
    /// Samples the data generator accepts (its tighter position and looser orientation bounds).
    pub datagen_accepted: usize,
    /// Largest object speed over all samples (m/s) and the bound.
    pub max_speed_mps: (f64, f64),
    /// Lowest point of the object over all samples (mm, table top at 0) and the bound.
    pub lowest_z_mm: (f64, f64),
    /// Start states drawn.
    pub start_states: u64,
    /// Wall time (s).
    pub elapsed_s: f64,
}

/// The fraction of samples within tolerance asked of a skill.
pub fn target_of(skill: SkillKind) -> f64 {
    match skill {
        SkillKind::PushRight | SkillKind::PushLeft => 0.90,
        _ => 0.97,
    }
}

/// Summarises executed samples of `skill`.
pub fn summarise(
    skill: SkillKind,
    samples: &[Executed],
    tol: &FidelityTolerances,
    bounds: (f64, f64),
) -> SkillFidelity {
    let mut misses = BTreeMap::new();
    let mut within = 0;
    let mut within_without_sticking = 0;
    for e in samples {
        match miss_of(e, tol) {
            Some(m) => *misses.entry(m.name()).or_insert(0) += 1,
            None => {
                within += 1;
                if !e.outcome.sticking {
                    within_without_sticking += 1;
                }
            }
        }
    }
    let forces: Vec<f64> = samples
        .iter()
        .filter_map(|e| e.outcome.steps.first().map(|s| s.median_force_n))
        .collect();
    let pos: Vec<f64> = samples
        .iter()
        .map(|e| e.outcome.pos_error_m * 1e3)
        .collect();
    let ori: Vec<f64> = samples
        .iter()
        .map(|e| e.outcome.ori_error_rad.to_degrees())
        .collect();
    let fraction = if samples.is_empty() {
        0.0
    } else {
        within as f64 / samples.len() as f64
    };
    SkillFidelity {
        skill: skill.name(),
        samples: samples.len(),
        within,
        fraction,
        target: target_of(skill),
        pos_error_mm: Percentiles::of(&pos),
        ori_error_deg: Percentiles::of(&ori),
        misses,
        within_without_sticking,
        contact_force_n: Percentiles::of(&forces),
        sticking_of_within: if within == 0 {
            0.0
        } else {
            (within - within_without_sticking) as f64 / within as f64
        },
        datagen_accepted: samples.iter().filter(|e| e.rejection.is_none()).count(),
        max_speed_mps: (
            samples
                .iter()
                .map(|e| e.outcome.max_speed_mps)
                .fold(0.0, f64::max),
            bounds.0,
        ),
        lowest_z_mm: (
            samples
                .iter()
                .map(|e| e.outcome.lowest_z_m * 1e3)
                .fold(f64::INFINITY, f64::min),
            -bounds.1 * 1e3,
        ),
        start_states: 0,
        elapsed_s: 0.0,
    }
}

/// Runs start states `0, 1, …` of `seed` on `pool` and keeps the first `wanted` executed
/// samples in start-state order (so the result does not depend on the thread count); gives up
/// after `max_start_states`. Returns the samples and the start states consumed.
pub fn collect(
    world: &World,
    source: &Source,
    wanted: usize,
    seed: u64,
    pool: &TrialPool,
    max_start_states: u64,
    bar: &ProgressBar,
) -> Result<(Vec<Executed>, u64), TrialError> {
    let mut taken = Vec::with_capacity(wanted);
    if wanted == 0 {
        return Ok((taken, 0));
    }
    let consumed = pool.run(
        max_start_states,
        || match source {
            Source::Privileged => None,
            Source::Sampler { make, .. } => Some(make()),
        },
        |sampler, i| match (source, sampler) {
            (Source::Sampler { registration, .. }, Some(s)) => {
                world.sampled_episode(seed, i, s.as_ref(), registration)
            }
            _ => world.episode(seed, i),
        },
        |_, episode| {
            let room = wanted - taken.len();
            taken.extend(episode.executions.into_iter().take(room));
            progress::set(bar, taken.len() as u64);
            Ok(if taken.len() >= wanted {
                Flow::Enough
            } else {
                Flow::More
            })
        },
    )?;
    Ok((taken, consumed))
}

/// Where a fidelity run's candidates come from.
pub enum Source {
    /// The data generator's draws from the true object.
    Privileged,
    /// A sampler on the cameras' cloud (one per worker thread, made by `make`), masks registered
    /// with `registration`.
    Sampler {
        /// Makes one thread's sampler.
        make: Box<dyn Fn() -> Box<dyn sampler::CandidateSampler> + Send + Sync>,
        /// Mask registration settings.
        registration: shared_types::config::RegistrationConfig,
    },
}

impl Source {
    /// The source named by `--sampler` under `config`; an input error for an unknown name or a
    /// sampler that cannot be built (e.g. a missing model).
    pub fn parse(name: &str, config: &Config) -> Result<Source, InputError> {
        if name == "privileged" {
            return Ok(Source::Privileged);
        }
        let kind = shared_types::messages::SamplerKind::from_name(name).ok_or_else(|| {
            InputError(format!(
                "--sampler {name:?}: expected privileged or a sampler kind ({})",
                shared_types::messages::SamplerKind::ALL
                    .map(|k| k.name())
                    .join(", ")
            ))
        })?;
        let model = config
            .robot_urdf()
            .map_err(|e| InputError(e.to_string()))
            .and_then(|urdf| {
                robot::RobotModel::from_urdf(&urdf).map_err(|e| InputError(e.to_string()))
            })?;
        let (tunables, context) = (config.sampler.clone(), sampler::SamplerContext::of(config));
        // Built once here so that a bad model is refused before any work.
        sampler::new_sampler(kind, &model, &tunables, context)
            .map_err(|e| InputError(format!("--sampler {name}: {e}")))?;
        Ok(Source::Sampler {
            make: Box::new(move || {
                // Built once above with the same inputs, so it builds again.
                sampler::new_sampler(kind, &model, &tunables, context)
                    .unwrap_or_else(|e| unreachable!("a sampler built once fails again: {e}"))
            }),
            registration: config.registration.clone(),
        })
    }
}

#[cfg(test)]
mod tests;

/// One sample as a JSON object: where the object ended against its goal, contact and cause.
pub fn sample_json(e: &Executed, tol: &FidelityTolerances) -> serde_json::Value {
    let o = &e.outcome;
    let goal = e.params.transform * e.start_pose;
    let end = o.achieved * e.start_pose;
    let d = (end.translation.vector - goal.translation.vector) * 1e3;
    let pose = |p: &nalgebra::Isometry3<f64>| {
        let q = p.rotation.coords;
        serde_json::json!({"pos": p.translation.vector.as_slice(), "quat_xyzw": [q.x, q.y, q.z, q.w]})
    };
    serde_json::json!({
        "skill": e.params.skill.name(),
        "start_id": e.start_id,
        "candidate": e.candidate,
        "dims_m": e.dims,
        "palm_right": e.params.palm_right.as_ref().map(pose),
        "palm_left": e.params.palm_left.as_ref().map(pose),
        "start": pose(&e.start_pose),
        "goal": pose(&goal),
        "end": pose(&end),
        "error_mm": [d.x, d.y, d.z],
        "pos_error_mm": o.pos_error_m * 1e3,
        "ori_error_deg": o.ori_error_rad.to_degrees(),
        "on_intended_face": o.on_intended_face,
        "sticking": o.sticking,
        "held_fraction": o.steps.iter().map(|s| s.held_fraction).collect::<Vec<_>>(),
        "max_speed_mps": o.max_speed_mps,
        "lowest_z_mm": o.lowest_z_m * 1e3,
        "median_force_n": o.steps.iter().map(|s| s.median_force_n).collect::<Vec<_>>(),
        "miss": miss_of(e, tol).map(FailureClass::name),
        "datagen_rejection": e.rejection,
    })
}
