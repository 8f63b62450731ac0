//! Bounded warnings: a stream of bad messages (a misbehaving peer sending garbage many times a
//! second) must not turn into an unbounded stream of log lines. A [`Throttle`] lets a few
//! through per window and counts the rest, which the next admitted line reports.

use std::time::{Duration, Instant};

/// Admits at most `burst` events per `window`; the others are counted.
#[derive(Debug, Clone)]
pub struct Throttle {
    burst: u32,
    window: Duration,
    window_start: Option<Instant>,
    in_window: u32,
    suppressed: u64,
}

impl Throttle {
    /// At most `burst` (at least one) admitted events per `window`.
    pub fn new(burst: u32, window: Duration) -> Self {
        Throttle {
            burst: burst.max(1),
            window,
            window_start: None,
            in_window: 0,
            suppressed: 0,
        }
    }

    /// A throttle of warnings about rejected messages: 5 lines every 10 s.
    pub fn for_rejections() -> Self {
        Throttle::new(5, Duration::from_secs(10))
    }

    /// Whether to log this event: `Some(n)` with the events suppressed since the last admitted
    /// one (to mention in the line), `None` to stay quiet.
    pub fn admit(&mut self) -> Option<u64> {
        self.admit_at(Instant::now())
    }

    fn admit_at(&mut self, now: Instant) -> Option<u64> {
        let fresh = self
            .window_start
            .is_none_or(|t| now.saturating_duration_since(t) >= self.window);
        if fresh {
            self.window_start = Some(now);
            self.in_window = 0;
        }
        if self.in_window < self.burst {
            self.in_window += 1;
            Some(std::mem::take(&mut self.suppressed))
        } else {
            self.suppressed += 1;
            None
        }
    }
}

/// The note a line admitted by a [`Throttle`] ends with: empty, or how many were not logged.
pub fn suppressed_note(suppressed: u64) -> String {
    if suppressed == 0 {
        String::new()
    } else {
        format!(" ({suppressed} more like it not logged)")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 14, defect 8: every rejected message was one warning, without bound.
    #[test]
    fn a_flood_of_events_is_logged_a_few_times_per_window_and_counted() {
        let mut t = Throttle::new(3, Duration::from_secs(10));
        let t0 = Instant::now();
        let admitted: Vec<u64> = (0..10_000).filter_map(|_| t.admit_at(t0)).collect();
        assert_eq!(admitted, vec![0, 0, 0]);
        // The next window's first line reports what was left out.
        let later = t0 + Duration::from_secs(11);
        assert_eq!(t.admit_at(later), Some(9_997));
        assert_eq!(t.admit_at(later), Some(0));
        assert_eq!(suppressed_note(0), "");
        assert_eq!(suppressed_note(4), " (4 more like it not logged)");
    }
}
