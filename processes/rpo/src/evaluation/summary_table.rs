//! The markdown summary `rpo eval` prints: per skeleton (and `all`) the problems, the valid ones,
//! planning success, how many plans were executed, and the rates over those executions.

use std::fmt::Write as _;

use crate::evaluation::runner::{ProblemResult, summarize};

/// The summary table of `results`, one row per skeleton and one for `all`. The sticking-contact
/// and goal rates are over the executed plans, so their count stands beside them.
pub fn summary_table(results: &[ProblemResult]) -> String {
    let mut out = String::from(
        "| skeleton | problems | valid | planning success | executed | sticking contact | goal reached | median time s | median samples | missed goal by class |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for (name, s) in summarize(results) {
        let executed = results
            .iter()
            .filter(|r| r.valid && r.executed && (name == "all" || r.skeleton == name))
            .count();
        let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.2}"));
        let classes: Vec<String> = s
            .failure_classes
            .iter()
            .map(|(c, n)| format!("{c} {n}"))
            .collect();
        // Writing into a String cannot fail.
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {:.2} | {executed} | {:.2} | {:.2} | {} | {} | {} |",
            s.problems,
            s.valid,
            s.planning_success,
            s.sticking_contact_success,
            s.goal_reached_rate,
            f(s.median_planning_time_s),
            f(s.median_samples),
            classes.join(", ")
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(id: &str, skeleton: &str, planned: bool, sticking: bool) -> ProblemResult {
        ProblemResult {
            planned,
            executed: planned,
            sticking_contact: sticking,
            goal_reached: sticking,
            samples: 10,
            planning_time_s: 1.0,
            ..ProblemResult::failed(id, skeleton, String::new())
        }
    }

    /// Issue 14: the sticking-contact and goal rates divide by the executed plans, and the table
    /// did not say how many there were (1.00 of one plan read like 1.00 of fifty).
    #[test]
    fn the_table_prints_how_many_plans_the_rates_are_over() {
        let results = vec![
            result("a", "pg", true, true),
            result("b", "pg", true, false),
            result("c", "pg", false, false),
            result("d", "gp", true, true),
            result("e", "gp", false, false),
        ];
        let table = summary_table(&results);
        let row = |name: &str| {
            table
                .lines()
                .find(|l| l.starts_with(&format!("| {name} |")))
                .unwrap_or_else(|| panic!("no row {name} in\n{table}"))
                .split('|')
                .map(str::trim)
                .collect::<Vec<_>>()
        };
        let header = row("skeleton");
        let col = header.iter().position(|h| *h == "executed").unwrap();
        assert_eq!(row("pg")[col], "2");
        assert_eq!(row("gp")[col], "1");
        assert_eq!(row("all")[col], "3");
        assert_eq!(header[col + 1], "sticking contact");
        assert_eq!(row("pg")[col + 1], "0.50");
    }
}
