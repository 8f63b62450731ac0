//! Stopping a process (SIGINT, SIGTERM) as an event, in one place. iceoryx2 catches both
//! signals so that WaitSets end cleanly ([`crate::ipc::event_loop`] returns); every other loop
//! receives the stop from the wait it already does: [`sleep`] and [`crate::ipc::Inbox`]'s
//! waits end with [`Stopped`], and a loop between two pieces of work asks [`check`]. Nothing
//! else reads the signal.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Set once a termination signal has been seen (iceoryx2's own flag is cleared by each read).
static STOPPED: AtomicBool = AtomicBool::new(false);

/// How often a [`sleep`] looks for a stop.
const SLICE: Duration = Duration::from_millis(20);

/// The process was asked to stop (SIGINT or SIGTERM).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("interrupted by a signal")]
pub struct Stopped;

/// Whether a stop has arrived (it stays true once seen).
pub fn requested() -> bool {
    if STOPPED.load(Ordering::Relaxed) {
        return true;
    }
    let seen = iceoryx2_bb_posix::signal::SignalHandler::termination_requested();
    if seen {
        STOPPED.store(true, Ordering::Relaxed);
    }
    seen
}

/// `Err(Stopped)` once a stop has arrived.
pub fn check() -> Result<(), Stopped> {
    if requested() { Err(Stopped) } else { Ok(()) }
}

/// Records a stop that a WaitSet reported (it consumed the signal itself).
pub fn note() {
    STOPPED.store(true, Ordering::Relaxed);
}

/// Sleeps for `d`, or until a stop arrives (then `Err(Stopped)`, at most 20 ms late).
pub fn sleep(d: Duration) -> Result<(), Stopped> {
    let end = Instant::now() + d;
    loop {
        check()?;
        let now = Instant::now();
        if now >= end {
            return Ok(());
        }
        std::thread::sleep((end - now).min(SLICE));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sleep_without_a_stop_lasts_its_time() {
        let t = Instant::now();
        assert_eq!(sleep(Duration::from_millis(30)), Ok(()));
        assert!(t.elapsed() >= Duration::from_millis(30));
    }
}
