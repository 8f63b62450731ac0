//! Wall time per stage, one type behind every timing table (in the manner of rapier's
//! `counters`): a stage enum lists its stages once, [`Counters`] holds a timer per stage that
//! is started and stopped around the work, and can be switched off.
//!
//! ```
//! use shared_types::counters::{Counters, Stage};
//!
//! #[derive(Debug, Clone, Copy, PartialEq, Eq)]
//! enum Step { Load, Solve }
//! impl Stage for Step {
//!     const ALL: &'static [Step] = &[Step::Load, Step::Solve];
//!     fn name(self) -> &'static str {
//!         match self { Step::Load => "load", Step::Solve => "solve" }
//!     }
//! }
//!
//! let mut c = Counters::<Step>::new();
//! let answer = c.time(Step::Solve, || 6 * 7);
//! let t = c.start(Step::Load);
//! c.stop(t);
//! assert_eq!(answer, 42);
//! assert_eq!(c.seconds().len(), 2);
//! ```

use std::collections::BTreeMap;
use std::marker::PhantomData;
use std::time::{Duration, Instant};

/// A list of stages whose time is counted.
pub trait Stage: Copy + Eq + 'static {
    /// Every stage, in the order tables show them.
    const ALL: &'static [Self];
    /// The stage's name in tables and JSON (`snake_case`).
    fn name(self) -> &'static str;
}

/// A started timer of one stage; hand it back to [`Counters::stop`].
#[derive(Debug)]
#[must_use = "a started timer counts nothing until it is stopped"]
pub struct Timer<S> {
    stage: S,
    started: Option<Instant>,
}

/// Wall time summed per stage of `S`; switched off, it reads no clock and counts nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct Counters<S: Stage> {
    times: Vec<Duration>,
    enabled: bool,
    stages: PhantomData<S>,
}

impl<S: Stage> Default for Counters<S> {
    fn default() -> Self {
        Counters::new()
    }
}

impl<S: Stage> Counters<S> {
    /// Counters of every stage at zero, switched on.
    pub fn new() -> Self {
        Counters {
            times: vec![Duration::ZERO; S::ALL.len()],
            enabled: true,
            stages: PhantomData,
        }
    }

    /// Counters that count nothing.
    pub fn disabled() -> Self {
        Counters {
            enabled: false,
            ..Counters::new()
        }
    }

    /// Whether the counters count.
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    fn index(stage: S) -> usize {
        S::ALL.iter().position(|&s| s == stage).unwrap_or(0)
    }

    /// Starts timing `stage`.
    pub fn start(&self, stage: S) -> Timer<S> {
        Timer {
            stage,
            started: self.enabled.then(Instant::now),
        }
    }

    /// Stops `timer`, adding its time to its stage; returns that time.
    pub fn stop(&mut self, timer: Timer<S>) -> Duration {
        let d = timer.started.map_or(Duration::ZERO, |t| t.elapsed());
        self.add(timer.stage, d);
        d
    }

    /// Runs `f`, counting its time in `stage`.
    pub fn time<R>(&mut self, stage: S, f: impl FnOnce() -> R) -> R {
        let t = self.start(stage);
        let r = f();
        self.stop(t);
        r
    }

    /// Adds `d` to `stage` (a time measured elsewhere).
    pub fn add(&mut self, stage: S, d: Duration) {
        if self.enabled {
            self.times[Self::index(stage)] += d;
        }
    }

    /// The time counted in `stage`.
    pub fn get(&self, stage: S) -> Duration {
        self.times[Self::index(stage)]
    }

    /// The time of every stage together.
    pub fn total(&self) -> Duration {
        self.times.iter().sum()
    }

    /// Adds another's times, stage by stage.
    pub fn merge(&mut self, other: &Counters<S>) {
        for (a, b) in self.times.iter_mut().zip(&other.times) {
            *a += *b;
        }
    }

    /// Each stage's time in seconds, by name (for JSON).
    pub fn seconds(&self) -> BTreeMap<&'static str, f64> {
        S::ALL
            .iter()
            .map(|&s| (s.name(), self.get(s).as_secs_f64()))
            .collect()
    }

    /// `(name, time)` of every stage, in the stage order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, Duration)> + '_ {
        S::ALL.iter().map(|&s| (s.name(), self.get(s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum T {
        A,
        B,
    }

    impl Stage for T {
        const ALL: &'static [T] = &[T::A, T::B];
        fn name(self) -> &'static str {
            match self {
                T::A => "a",
                T::B => "b",
            }
        }
    }

    #[test]
    fn stages_sum_their_own_time_and_merge() {
        let mut c = Counters::<T>::new();
        c.add(T::A, Duration::from_millis(3));
        c.add(T::B, Duration::from_millis(5));
        c.add(T::A, Duration::from_millis(1));
        let mut d = Counters::<T>::new();
        d.merge(&c);
        d.merge(&c);
        assert_eq!(d.get(T::A), Duration::from_millis(8));
        assert_eq!(d.total(), Duration::from_millis(18));
        assert_eq!(d.seconds()["b"], 0.010);
    }

    #[test]
    fn switched_off_counters_count_nothing() {
        let mut c = Counters::<T>::disabled();
        let t = c.start(T::A);
        assert_eq!(c.stop(t), Duration::ZERO);
        c.add(T::B, Duration::from_secs(1));
        assert_eq!(c.total(), Duration::ZERO);
        assert_eq!(c.time(T::A, || 7), 7);
    }
}
