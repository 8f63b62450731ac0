//! Runs a target's cases: each from its own seeded byte stream, a panic caught and kept as a
//! finding with its case number, a broken property likewise.

use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use arbitrary::Unstructured;
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::targets::{CaseError, FuzzTarget};

/// How many cases to run, from which seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSettings {
    /// Cases to run.
    pub cases: u64,
    /// The run's seed (case `i` of seed `s` is always the same input).
    pub seed: u64,
    /// The first case's number (a replay runs one case from its number).
    pub first_case: u64,
}

/// What went wrong in one case.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FindingKind {
    /// The target panicked.
    Panic,
    /// The target returned, but what it accepted broke the property.
    Property,
}

/// One finding: its case and what happened.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Finding {
    /// The case's number (replay with the run's seed).
    pub case: u64,
    /// Panic or broken property.
    pub kind: FindingKind,
    /// The panic message or the property's complaint.
    pub message: String,
}

/// The outcome of a run of one target.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Cases run.
    pub cases: u64,
    /// Cases whose input ran out before the target could use it (counted in `cases`).
    pub short_inputs: u64,
    /// Wall time of the cases.
    pub elapsed: Duration,
    /// Panics.
    pub panics: u64,
    /// Broken properties.
    pub violations: u64,
    /// The first findings (at most [`KEPT_FINDINGS`]).
    pub findings: Vec<Finding>,
}

impl Report {
    /// Cases per second.
    pub fn rate(&self) -> f64 {
        self.cases as f64 / self.elapsed.as_secs_f64().max(1e-9)
    }

    /// Whether every case held.
    pub fn clean(&self) -> bool {
        self.panics == 0 && self.violations == 0
    }
}

/// How many findings a report keeps in full.
pub const KEPT_FINDINGS: usize = 5;

thread_local! {
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// The input bytes of case `case` of a run seeded `seed`: mostly under 1 KiB, some up to 64 KiB.
pub fn case_bytes(seed: u64, case: u64) -> Vec<u8> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let len = match rng.random_range(0..10u8) {
        0 => rng.random_range(0..65_536usize),
        1..=3 => rng.random_range(0..8_192usize),
        _ => rng.random_range(0..1_024usize),
    };
    let mut bytes = vec![0u8; len];
    rng.fill_bytes(&mut bytes);
    bytes
}

/// Runs one case without catching anything (for a replay, so the panic shows in full).
pub fn replay_case(target: &mut dyn FuzzTarget, seed: u64, case: u64) -> Result<(), String> {
    let bytes = case_bytes(seed, case);
    match target.case(&mut Unstructured::new(&bytes)) {
        Ok(()) | Err(CaseError::Input(_)) => Ok(()),
        Err(CaseError::Violation(v)) => Err(v),
    }
}

/// Longest one case may run before the watchdog takes it for a hang and aborts the process
/// with one line naming the case (`scripts/fuzz.sh` counts it as an abort).
pub const CASE_TIMEOUT: Duration = Duration::from_secs(20);

/// The watchdog's clock.
static WATCHDOG_EPOCH: OnceLock<Instant> = OnceLock::new();

/// The case running now and when it began (ms since the run's start), for the watchdog.
static CURRENT_CASE: AtomicU64 = AtomicU64::new(u64::MAX);
static CASE_STARTED_MS: AtomicU64 = AtomicU64::new(0);

/// Starts (once per process) a thread that aborts when a case outlives [`CASE_TIMEOUT`].
fn start_watchdog(epoch: Instant) {
    static STARTED: std::sync::Once = std::sync::Once::new();
    STARTED.call_once(|| {
        std::thread::spawn(move || {
            loop {
                std::thread::sleep(Duration::from_millis(500));
                let case = CURRENT_CASE.load(Ordering::Acquire);
                if case == u64::MAX {
                    continue;
                }
                let began = Duration::from_millis(CASE_STARTED_MS.load(Ordering::Acquire));
                if epoch.elapsed().saturating_sub(began) > CASE_TIMEOUT
                    && CURRENT_CASE.load(Ordering::Acquire) == case
                {
                    eprintln!(
                        "rpo-fuzz: case {case} ran past {} s (a hang)",
                        CASE_TIMEOUT.as_secs()
                    );
                    std::process::abort();
                }
            }
        });
    });
}

/// Runs `settings.cases` cases of `target`, catching panics (their messages are kept, the
/// default hook's printing is silenced for the run); a case that hangs aborts the process.
pub fn run_target(target: &mut dyn FuzzTarget, settings: RunSettings) -> Report {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(|info| {
        LAST_PANIC.with(|p| *p.borrow_mut() = Some(info.to_string()));
    }));
    let mut report = Report {
        cases: 0,
        short_inputs: 0,
        elapsed: Duration::ZERO,
        panics: 0,
        violations: 0,
        findings: Vec::new(),
    };
    let start = Instant::now();
    let epoch = *WATCHDOG_EPOCH.get_or_init(Instant::now);
    start_watchdog(epoch);
    for case in settings.first_case..settings.first_case.saturating_add(settings.cases) {
        let bytes = case_bytes(settings.seed, case);
        CASE_STARTED_MS.store(epoch.elapsed().as_millis() as u64, Ordering::Release);
        CURRENT_CASE.store(case, Ordering::Release);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            target.case(&mut Unstructured::new(&bytes))
        }));
        CURRENT_CASE.store(u64::MAX, Ordering::Release);
        report.cases += 1;
        let finding = match outcome {
            Ok(Ok(())) => None,
            Ok(Err(CaseError::Input(_))) => {
                report.short_inputs += 1;
                None
            }
            Ok(Err(CaseError::Violation(message))) => {
                report.violations += 1;
                Some((FindingKind::Property, message))
            }
            Err(_) => {
                report.panics += 1;
                let message = LAST_PANIC
                    .with(|p| p.borrow_mut().take())
                    .unwrap_or_else(|| "panic without a message".into());
                Some((FindingKind::Panic, message))
            }
        };
        if let Some((kind, message)) = finding
            && report.findings.len() < KEPT_FINDINGS
        {
            report.findings.push(Finding {
                case,
                kind,
                message,
            });
        }
    }
    report.elapsed = start.elapsed();
    std::panic::set_hook(previous);
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    struct PanicsOnOddFirstByte;

    impl FuzzTarget for PanicsOnOddFirstByte {
        fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
            let b: u8 = u.arbitrary()?;
            if b % 2 == 1 {
                panic!("odd {b}");
            }
            if b % 4 == 2 {
                return Err(CaseError::Violation("two".into()));
            }
            Ok(())
        }
    }

    #[test]
    fn panics_and_broken_properties_are_counted_with_their_case_and_replay() {
        let settings = RunSettings {
            cases: 200,
            seed: 3,
            first_case: 0,
        };
        let report = run_target(&mut PanicsOnOddFirstByte, settings);
        assert_eq!(report.cases, 200);
        assert!(report.panics > 50 && report.violations > 0, "{report:?}");
        let first = &report.findings[0];
        let replayed = catch_unwind(AssertUnwindSafe(|| {
            replay_case(&mut PanicsOnOddFirstByte, 3, first.case)
        }));
        match first.kind {
            FindingKind::Panic => assert!(replayed.is_err()),
            FindingKind::Property => assert!(matches!(replayed, Ok(Err(_)))),
        }
        assert_eq!(case_bytes(3, 17), case_bytes(3, 17));
        assert_ne!(case_bytes(3, 17), case_bytes(4, 17));
    }
}
