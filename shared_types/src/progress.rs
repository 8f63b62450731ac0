//! The one way a long command shows progress: a bar on a terminal, and where there is none (a
//! log, CI) a line at every twentieth of the work instead.
//!
//! ```
//! let bar = shared_types::progress::bar("datagen grasp", 40, "records");
//! for _ in 0..40 {
//!     shared_types::progress::advance(&bar, 1);
//! }
//! bar.finish_and_clear();
//! ```

use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// Work shorter than this prints no progress lines.
const QUIET: Duration = Duration::from_secs(2);

/// A progress bar over `total` items of `unit` (e.g. `"records"`), labelled `label`. Hidden
/// without a terminal; [`advance`] then prints lines. The message (`set_message`) follows the
/// counts.
pub fn bar(label: &str, total: u64, unit: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{prefix}} [{{elapsed_precise}}] {{bar:30}} {{pos}}/{{len}} {unit} ({{per_sec}}, eta {{eta}}) {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.to_string());
    bar
}

/// Counts `n` more finished items on `bar`; without a terminal, where the bar is hidden, it
/// prints a line each time another twentieth of the total is done (none in the first two
/// seconds: short work says nothing).
pub fn advance(bar: &ProgressBar, n: u64) {
    let before = bar.position();
    bar.inc(n);
    if !bar.is_hidden() || bar.elapsed() < QUIET {
        return;
    }
    let (done, total) = (bar.position(), bar.length().unwrap_or(0));
    let step = (total / 20).max(1);
    if done / step != before / step || (done == total && before != total) {
        eprintln!(
            "{}: {done}/{total} ({:.0} %), {:.0} s{}",
            bar.prefix(),
            100.0 * done as f64 / total.max(1) as f64,
            bar.elapsed().as_secs_f64(),
            match bar.message() {
                m if m.is_empty() => String::new(),
                m => format!(", {m}"),
            }
        );
    }
}

/// Moves `bar` to `position` (items can finish in batches), printing as [`advance`] does.
pub fn set(bar: &ProgressBar, position: u64) {
    let now = bar.position();
    if position > now {
        advance(bar, position - now);
    } else {
        bar.set_position(position);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bar_counts_what_is_advanced_and_set() {
        let b = bar("test", 10, "items");
        advance(&b, 3);
        set(&b, 7);
        assert_eq!(b.position(), 7);
        set(&b, 5);
        assert_eq!(b.position(), 5);
    }
}
