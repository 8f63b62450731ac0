//! The targets, one module per reader or family, and the list the runner and the tests walk.

mod config;
mod meshes;
mod messages;
mod npz;
mod planner;
mod ply;
mod problems;
mod samplers;
mod urdf;

use arbitrary::Unstructured;

/// Why a case did not hold.
#[derive(Debug)]
pub enum CaseError {
    /// The input ran out before the case was made (not a finding).
    Input(arbitrary::Error),
    /// The code under test accepted something that breaks its property.
    Violation(String),
}

impl From<arbitrary::Error> for CaseError {
    fn from(e: arbitrary::Error) -> Self {
        CaseError::Input(e)
    }
}

/// A property over structured inputs made from bytes.
pub trait FuzzTarget {
    /// Makes one input from `u` and checks the property on it (a panic is a finding too).
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError>;
}

/// A target by name: how to build it (setup once per run) and how many cases the default test
/// run does.
pub struct TargetSpec {
    /// Name on the command line and in the table.
    pub name: &'static str,
    /// What it feeds and what it checks.
    pub about: &'static str,
    /// Builds the target (loads the robot, makes models, …).
    pub build: fn() -> Box<dyn FuzzTarget>,
    /// Cases of the default test run (a few thousand; fewer where one case runs a sampler).
    pub test_cases: u64,
}

/// Every target.
pub const TARGETS: &[TargetSpec] = &[
    problems::SPEC,
    problems::CONSISTENCY_SPEC,
    config::SPEC,
    npz::NPY_SPEC,
    npz::NPZ_SPEC,
    ply::SPEC,
    meshes::SPEC,
    urdf::SPEC,
    messages::CLOUD_SPEC,
    messages::EXECUTE_SPEC,
    messages::PLAN_SPEC,
    messages::REGISTER_SPEC,
    messages::RESET_SPEC,
    messages::SAMPLE_SPEC,
    messages::CANDIDATE_SPEC,
    messages::SCENE_SPEC,
    samplers::UNIFORM_SPEC,
    samplers::HEURISTIC_SPEC,
    samplers::LEARNED_SPEC,
    planner::SPEC,
];

/// The target called `name`.
pub fn target(name: &str) -> Option<&'static TargetSpec> {
    TARGETS.iter().find(|t| t.name == name)
}

/// `Err(Violation)` with `message` unless `ok`.
pub(crate) fn ensure(ok: bool, message: impl FnOnce() -> String) -> Result<(), CaseError> {
    if ok {
        Ok(())
    } else {
        Err(CaseError::Violation(message()))
    }
}

#[cfg(test)]
mod tests;
