//! The default test run: each target for its `test_cases` (scaled by `RPO_FUZZ_CASES` when
//! set, e.g. `RPO_FUZZ_CASES=100000`), seed 0, no finding allowed.

use crate::runner::{RunSettings, run_target};

fn holds(name: &str) {
    let spec = super::target(name).unwrap_or_else(|| panic!("no target {name}"));
    let cases = std::env::var("RPO_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(spec.test_cases);
    let mut target = (spec.build)();
    let report = run_target(
        target.as_mut(),
        RunSettings {
            cases,
            seed: 0,
            first_case: 0,
        },
    );
    assert!(
        report.clean(),
        "{name}: {} panics, {} broken properties in {} cases (replay: rpo-fuzz --target {name} --seed 0 --case N): {:#?}",
        report.panics,
        report.violations,
        report.cases,
        report.findings
    );
    assert!(
        report.short_inputs < report.cases / 2,
        "{name}: {} of {} cases ran out of input",
        report.short_inputs,
        report.cases
    );
}

#[test]
fn problem_files_never_panic_and_valid_problems_are_sound() {
    holds("problems");
}

#[test]
fn one_bad_number_refuses_only_its_problem_by_id() {
    holds("problems_consistency");
}

#[test]
fn config_text_and_set_overrides_never_panic_and_accepted_configs_round_trip() {
    holds("config");
}

#[test]
fn npy_headers_never_panic_and_accepted_shapes_match_their_bytes() {
    holds("npy");
}

#[test]
fn npz_datasets_never_panic_nor_allocate_what_their_headers_claim() {
    holds("npz");
}

#[test]
fn mesh_files_never_panic_and_what_they_accept_is_usable() {
    holds("mesh_files");
}

#[test]
fn ply_files_never_panic_nor_reserve_for_declared_counts() {
    holds("ply");
}

#[test]
fn urdf_text_never_panics_and_accepted_robots_are_finite() {
    holds("urdf");
}

#[test]
fn cloud_messages_validate_soundly() {
    holds("msg_cloud");
}

#[test]
fn execute_messages_validate_soundly() {
    holds("msg_execute");
}

#[test]
fn plan_messages_validate_soundly() {
    holds("msg_plan");
}

#[test]
fn register_messages_validate_soundly() {
    holds("msg_register");
}

#[test]
fn reset_messages_validate_soundly() {
    holds("msg_reset");
}

#[test]
fn sample_messages_validate_soundly() {
    holds("msg_sample");
}

#[test]
fn candidate_messages_validate_soundly() {
    holds("msg_candidate");
}

#[test]
fn scene_messages_validate_soundly() {
    holds("msg_scene");
}

#[test]
fn the_uniform_sampler_never_panics_on_finite_clouds() {
    holds("sampler_uniform");
}

#[test]
fn the_heuristic_sampler_never_panics_on_finite_clouds() {
    holds("sampler_heuristic");
}

#[test]
fn the_learned_sampler_never_panics_on_finite_clouds() {
    holds("sampler_learned");
}

#[test]
fn the_planner_never_panics_on_finite_clouds_and_skill_parameters() {
    holds("planner_skills");
}

#[test]
fn every_target_has_a_test_and_a_unique_name() {
    let mut names: Vec<&str> = super::TARGETS.iter().map(|t| t.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), super::TARGETS.len());
    let source = include_str!("tests.rs");
    for name in names {
        assert!(
            source.contains(&format!("holds(\"{name}\")")),
            "{name} has no test"
        );
    }
}
