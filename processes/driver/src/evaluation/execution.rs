//! Judging a physics execution against the plan: the executed object transform vs the intended
//! subgoal, whether the object ended on the intended face, whether sticking contact held in each
//! step (active palms' normal force above the threshold), and whether the object stayed sane.

use nalgebra::{Isometry3, Vector3};
use shared_types::messages::{ContactSample, SkillKind};
use simulator::ExecutionReport;

/// Tolerances of the judgement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Palm–object normal force above which a pull or grasp contact counts as held (N).
    pub contact_force_n: f64,
    /// Normal force above which a push contact counts as held (N): a push presses only against
    /// the object's friction on the table (about 0.06 N for 30 g), so this only asks for touch.
    pub push_contact_force_n: f64,
    /// Fraction of a step's contact samples that must hold the force.
    pub contact_fraction: f64,
    /// Largest angle between the intended and the executed down-facing direction (rad).
    pub face_angle_rad: f64,
    /// Object speed above which the execution counts as blown up (m/s).
    pub max_speed_mps: f64,
    /// Depth below the table top that any point of the object may reach (m); deeper counts as
    /// tunnelling.
    pub max_table_penetration_m: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            contact_force_n: 1.0,
            push_contact_force_n: 0.005,
            contact_fraction: 0.8,
            face_angle_rad: 15f64.to_radians(),
            max_speed_mps: 3.0,
            max_table_penetration_m: 0.005,
        }
    }
}

/// Contact through one skill step.
#[derive(Debug, Clone, PartialEq)]
pub struct StepContact {
    /// Step index.
    pub step: u32,
    /// Samples where contact was expected.
    pub samples: usize,
    /// Fraction of them where every active palm pressed with at least the threshold force.
    pub held_fraction: f64,
    /// Whether contact held.
    pub held: bool,
}

/// The verdict on one execution.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutionOutcome {
    /// Executed object transform (final · start⁻¹).
    pub achieved: Isometry3<f64>,
    /// Distance between the executed and intended final object positions (m).
    pub pos_error_m: f64,
    /// Angle between the executed and intended final orientations (rad).
    pub ori_error_rad: f64,
    /// Whether the object rests on the intended face.
    pub on_intended_face: bool,
    /// Contact per step.
    pub steps: Vec<StepContact>,
    /// Whether sticking contact held in every step.
    pub sticking: bool,
    /// Largest object speed (m/s).
    pub max_speed_mps: f64,
    /// Lowest height any point of the object reached (m).
    pub lowest_z_m: f64,
    /// Whether the object stayed slower than the speed bound (did not fly off).
    pub speed_ok: bool,
    /// Whether the object stayed above the table (no tunnelling).
    pub above_table: bool,
    /// Whether the object stayed sane: `speed_ok && above_table`.
    pub sane: bool,
}

fn active(skill: SkillKind) -> (bool, bool) {
    match skill {
        SkillKind::PullRight | SkillKind::PushRight => (true, false),
        SkillKind::PullLeft | SkillKind::PushLeft => (false, true),
        SkillKind::Grasp => (true, true),
    }
}

/// Judges an execution that started with the object at `start` and should have applied the
/// world-frame `intended` transform; `skills[k]` is the skill of step `k`.
pub fn judge(
    start: &Isometry3<f64>,
    report: &ExecutionReport,
    intended: &Isometry3<f64>,
    skills: &[SkillKind],
    tol: &Tolerances,
) -> ExecutionOutcome {
    let end = &report.final_pose;
    let samples: &[ContactSample] = &report.samples;
    let goal = intended * start;
    let pos_error_m = (end.translation.vector - goal.translation.vector).norm();
    let ori_error_rad = end.rotation.angle_to(&goal.rotation);
    let down_achieved = end.rotation.inverse() * -Vector3::z();
    let down_intended = goal.rotation.inverse() * -Vector3::z();
    let on_intended_face = down_achieved.angle(&down_intended) < tol.face_angle_rad;
    let mut steps: Vec<StepContact> = Vec::new();
    for (k, skill) in skills.iter().enumerate() {
        let (r, l) = active(*skill);
        let threshold = match skill {
            SkillKind::PushRight | SkillKind::PushLeft => tol.push_contact_force_n,
            _ => tol.contact_force_n,
        };
        let expected: Vec<&ContactSample> = samples
            .iter()
            .filter(|s| s.step == k as u32 && s.expect_contact == 1)
            .collect();
        let ok = expected
            .iter()
            .filter(|s| (!r || s.force_right_n >= threshold) && (!l || s.force_left_n >= threshold))
            .count();
        let held_fraction = if expected.is_empty() {
            0.0
        } else {
            ok as f64 / expected.len() as f64
        };
        steps.push(StepContact {
            step: k as u32,
            samples: expected.len(),
            held_fraction,
            held: !expected.is_empty() && held_fraction >= tol.contact_fraction,
        });
    }
    let above_table = report.lowest_z_m >= -tol.max_table_penetration_m;
    let speed_ok = report.max_object_speed_mps <= tol.max_speed_mps;
    ExecutionOutcome {
        achieved: end * start.inverse(),
        pos_error_m,
        ori_error_rad,
        on_intended_face,
        sticking: steps.iter().all(|s| s.held),
        steps,
        max_speed_mps: report.max_object_speed_mps,
        lowest_z_m: report.lowest_z_m,
        speed_ok,
        above_table,
        sane: speed_ok && above_table,
    }
}

#[cfg(test)]
mod tests;
