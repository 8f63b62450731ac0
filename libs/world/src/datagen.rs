//! Data generation by rejection sampling with privileged object knowledge
//! (`docs/architecture.md` §7): start states of a [`World`] are run on a [`TrialPool`] and
//! consumed in index order until enough records are in, so the same seed gives the same
//! records whatever the number of threads.

use std::time::{Duration, Instant};

use dataset::record::Record;
use indicatif::ProgressBar;
use shared_types::progress;

use crate::tally::Tally;
use crate::trials::{Flow, TrialError, TrialPool};
use crate::world::World;

/// A finished generation: the records (in start-state order) and the counts behind them.
#[derive(Debug, Clone)]
pub struct Generated {
    /// The records.
    pub records: Vec<Record>,
    /// Counts over the consumed start states.
    pub tally: Tally,
    /// Wall time.
    pub elapsed: Duration,
    /// Whether the wanted count was reached (else the start-state cap was hit).
    pub complete: bool,
}

/// Generates `wanted` records from start states `0, 1, …` of `seed` on `pool`, at most
/// `max_start_states` of them. `bar` follows the records.
pub fn generate(
    world: &World,
    wanted: usize,
    seed: u64,
    pool: &TrialPool,
    max_start_states: u64,
    bar: &ProgressBar,
) -> Result<Generated, TrialError> {
    let clock = Instant::now();
    let mut records = Vec::with_capacity(wanted);
    let mut tally = Tally::default();
    let mut complete = wanted == 0;
    if !complete {
        pool.run(
            max_start_states,
            || (),
            |_, i| world.episode(seed, i),
            |_, episode| {
                complete = tally.consume(episode, &mut records, wanted);
                progress::set(bar, records.len() as u64);
                bar.set_message(format!(
                    "{}/{} candidates accepted ({:.1} %), {} start states",
                    tally.accepted,
                    tally.candidates,
                    100.0 * tally.acceptance_ratio(),
                    tally.start_states
                ));
                Ok::<_, TrialError>(if complete { Flow::Enough } else { Flow::More })
            },
        )?;
    }
    Ok(Generated {
        records,
        tally,
        elapsed: clock.elapsed(),
        complete,
    })
}
