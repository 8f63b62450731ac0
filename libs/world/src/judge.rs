//! Judging a physics execution against the plan: the executed object transform vs the intended
//! subgoal, whether the object ended on the intended face, whether sticking contact held in each
//! step (active palms' normal force above the threshold), and whether the object stayed sane.

use nalgebra::{Isometry3, Vector3};
use shared_types::messages::{ContactSample, SkillKind};
use shared_types::symmetry::Symmetry;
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

impl Tolerances {
    /// The tolerances `config` sets (contact force, speed bound), the rest at their defaults.
    pub fn from_config(config: &shared_types::config::Config) -> Tolerances {
        Tolerances {
            contact_force_n: config.robot.contact_force_threshold_n,
            max_speed_mps: config.physics.max_object_speed_mps,
            ..Tolerances::default()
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
    /// Median over the step's contact samples of the weaker active palm's normal force (N); 0
    /// without samples.
    pub median_force_n: f64,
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
    /// Whether the object ended below the table top (it fell off the table).
    pub left_table: bool,
}

/// Why an execution missed its goal: the first class that applies, in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureClass {
    /// The object ended below the table top: it was pushed or dragged off the table.
    LeftTable,
    /// The simulation blew up: the object moved faster than the speed bound, sank into the
    /// table, or its pose stopped being finite.
    PhysicsDiverged,
    /// The object ended resting on another face than the intended one (it tipped over).
    Toppled,
    /// Off the goal and the palm force fell below the sticking threshold in some step.
    ContactLost,
    /// Off the goal with contact held: the object slid on the palm(s).
    Slipped,
}

impl FailureClass {
    /// Every class, in the order they are tested.
    pub const ALL: [FailureClass; 5] = [
        FailureClass::LeftTable,
        FailureClass::PhysicsDiverged,
        FailureClass::Toppled,
        FailureClass::ContactLost,
        FailureClass::Slipped,
    ];

    /// A short stable name (as in results files).
    pub fn name(self) -> &'static str {
        match self {
            FailureClass::LeftTable => "left_table",
            FailureClass::PhysicsDiverged => "physics_diverged",
            FailureClass::Toppled => "toppled",
            FailureClass::ContactLost => "contact_lost",
            FailureClass::Slipped => "slipped",
        }
    }
}

impl ExecutionOutcome {
    /// The class of a miss of the goal by more than `pos_tol_m` / `ori_tol_rad`, `None` if the
    /// execution is within them; a diverged or fallen object is a failure even within them.
    pub fn failure(&self, pos_tol_m: f64, ori_tol_rad: f64) -> Option<FailureClass> {
        if self.left_table {
            return Some(FailureClass::LeftTable);
        }
        let finite = self.pos_error_m.is_finite() && self.ori_error_rad.is_finite();
        if !self.sane || !finite {
            return Some(FailureClass::PhysicsDiverged);
        }
        if self.pos_error_m <= pos_tol_m && self.ori_error_rad <= ori_tol_rad {
            return None;
        }
        Some(if !self.on_intended_face {
            FailureClass::Toppled
        } else if !self.sticking {
            FailureClass::ContactLost
        } else {
            FailureClass::Slipped
        })
    }
}

fn active(skill: SkillKind) -> (bool, bool) {
    match skill {
        SkillKind::PullRight | SkillKind::PushRight => (true, false),
        SkillKind::PullLeft | SkillKind::PushLeft => (false, true),
        SkillKind::Grasp => (true, true),
    }
}

/// Judges an execution that started with the object at `start` and should have applied the
/// world-frame `intended` transform; `skills[k]` is the skill of step `k`. The object's pose
/// is compared with the goal modulo `symmetry` (the object's, in its frame): a cylinder rolled
/// about its axis is where it should be.
pub fn judge(
    start: &Isometry3<f64>,
    report: &ExecutionReport,
    intended: &Isometry3<f64>,
    skills: &[SkillKind],
    tol: &Tolerances,
    symmetry: &Symmetry,
) -> ExecutionOutcome {
    let end = &report.final_pose;
    let samples: &[ContactSample] = &report.samples;
    let goal = symmetry.nearest_pose(&(intended * start), end);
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
            .filter(|s| s.step == k as u32 && s.expects_contact())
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
        let mut forces: Vec<f64> = expected
            .iter()
            .map(|s| match (r, l) {
                (true, true) => s.force_right_n.min(s.force_left_n),
                (true, false) => s.force_right_n,
                _ => s.force_left_n,
            })
            .collect();
        forces.sort_by(f64::total_cmp);
        steps.push(StepContact {
            step: k as u32,
            samples: expected.len(),
            held_fraction,
            held: !expected.is_empty() && held_fraction >= tol.contact_fraction,
            median_force_n: forces.get(forces.len() / 2).copied().unwrap_or(0.0),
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
        left_table: end.translation.z < 0.0,
    }
}

#[cfg(test)]
mod tests;
