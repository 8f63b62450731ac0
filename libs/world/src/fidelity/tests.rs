//! Failure classes and percentiles of the fidelity benchmark.

use nalgebra::Isometry3;

use super::*;
use crate::judge::ExecutionOutcome;

fn sample(pos_mm: f64, ori_deg: f64) -> Executed {
    Executed {
        start_id: 0,
        candidate: 0,
        dims: [0.05; 3],
        start_pose: Isometry3::identity(),
        params: planner::skills::SkillParams {
            skill: SkillKind::PushLeft,
            palm_right: None,
            palm_left: Some(Isometry3::identity()),
            transform: Isometry3::identity(),
        },
        outcome: ExecutionOutcome {
            achieved: Isometry3::identity(),
            pos_error_m: pos_mm * 1e-3,
            ori_error_rad: ori_deg.to_radians(),
            on_intended_face: true,
            steps: Vec::new(),
            sticking: true,
            max_speed_mps: 0.1,
            lowest_z_m: -1e-4,
            speed_ok: true,
            above_table: true,
            sane: true,
            left_table: false,
        },
        ori_one_minus_qw: 0.0,
        rejection: None,
        mask_points: Vec::new(),
    }
}

#[test]
fn misses_take_the_first_class_that_applies() {
    let tol = FidelityTolerances::default();
    assert_eq!(miss_of(&sample(9.9, 14.9), &tol), None);
    assert_eq!(
        miss_of(&sample(10.1, 1.0), &tol),
        Some(FailureClass::Slipped)
    );
    assert_eq!(
        miss_of(&sample(1.0, 15.1), &tol),
        Some(FailureClass::Slipped)
    );
    let mut s = sample(20.0, 0.0);
    s.outcome.sticking = false;
    assert_eq!(miss_of(&s, &tol), Some(FailureClass::ContactLost));
    s.outcome.on_intended_face = false;
    assert_eq!(miss_of(&s, &tol), Some(FailureClass::Toppled));
    // Contact judged lost but the pose within: not a miss.
    let mut s = sample(1.0, 0.0);
    s.outcome.sticking = false;
    assert_eq!(miss_of(&s, &tol), None);
    let mut s = sample(1.0, 0.0);
    s.outcome.above_table = false;
    s.outcome.sane = false;
    assert_eq!(
        miss_of(&s, &tol),
        Some(FailureClass::PhysicsDiverged),
        "even within the pose"
    );
    let mut s = sample(f64::NAN, 0.0);
    assert_eq!(miss_of(&s, &tol), Some(FailureClass::PhysicsDiverged));
    s.outcome.left_table = true;
    assert_eq!(miss_of(&s, &tol), Some(FailureClass::LeftTable));
}

#[test]
fn summary_counts_and_percentiles() {
    let tol = FidelityTolerances::default();
    let mut samples: Vec<Executed> = (1..=10).map(|k| sample(2.0 * k as f64, 0.0)).collect();
    samples[0].rejection = Some("exec_pos_error");
    let r = summarise(SkillKind::PushLeft, &samples, &tol, (3.0, 0.005));
    assert_eq!(r.samples, 10);
    assert_eq!(r.within, 5, "2..=10 mm are within 1 cm");
    assert!((r.fraction - 0.5).abs() < 1e-12);
    assert_eq!(r.misses.get("slipped"), Some(&5));
    assert_eq!(r.sticking_of_within, 1.0);
    assert_eq!(r.datagen_accepted, 9);
    assert!((r.pos_error_mm.p50 - 10.0).abs() < 1e-9);
    assert!((r.pos_error_mm.p90 - 18.0).abs() < 1e-9);
    assert!((r.pos_error_mm.max - 20.0).abs() < 1e-9);
    assert!((r.lowest_z_mm.0 + 0.1).abs() < 1e-9);
    assert_eq!(r.target, 0.9);
    assert_eq!(target_of(SkillKind::Grasp), 0.97);
}
