//! The problem-file loader. `problems`: mutated files never panic, and every problem of a file
//! that parses gets exactly one entry. `problems_consistency`: in a file of valid problems, one
//! number made non-finite or out of `f64` range (`NaN`, `Infinity`, `1e400`) refuses that problem
//! alone, naming its id, and keeps the others.

use arbitrary::Unstructured;
use shared_types::config::Config;
use world::problems::{Entry, GenerateSettings, Problem, generate, load};

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::mutate_text;

pub(super) const SPEC: TargetSpec = TargetSpec {
    name: "problems",
    about: "problems::load on mutated problem files",
    build: || Box::new(Problems::new()),
    test_cases: 2000,
};

pub(super) const CONSISTENCY_SPEC: TargetSpec = TargetSpec {
    name: "problems_consistency",
    about: "problems::load: one bad number refuses only its problem, by id",
    build: || Box::new(Consistency::new()),
    test_cases: 1500,
};

/// Numbers a JSON writer may emit that are not finite `f64`s.
const NOT_FINITE: &[&str] = &[
    "1e400",
    "-1e400",
    "1E+999",
    "NaN",
    "Infinity",
    "-Infinity",
    "123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890123456789012345678901234567890.5",
];

/// Valid problems of every skeleton the evaluation uses, and the config they were made with.
fn valid_problems(config: &Config) -> Vec<Problem> {
    let mut out = Vec::new();
    for (skeleton, seed) in [
        (vec!["pull_right", "grasp"], 1),
        (vec!["grasp", "pull_right"], 2),
        (vec!["push_left"], 3),
    ] {
        let settings = GenerateSettings {
            skeleton: skeleton.into_iter().map(String::from).collect(),
            objects: 2,
            per_object: 2,
            seed,
        };
        out.extend(generate(&settings, config).unwrap_or_default());
    }
    out
}

fn file_of(problems: &[String]) -> String {
    format!("{{\"problems\": [{}]}}", problems.join(",\n"))
}

struct Problems {
    config: Config,
    base: String,
}

impl Problems {
    fn new() -> Self {
        let config = Config::default_config();
        let problems = valid_problems(&config);
        let texts: Vec<String> = problems
            .iter()
            .take(3)
            .filter_map(|p| serde_json::to_string_pretty(p).ok())
            .collect();
        Problems {
            base: file_of(&texts),
            config,
        }
    }
}

impl FuzzTarget for Problems {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let text = if u.ratio(15, 16)? {
            mutate_text(u, &self.base)?
        } else {
            u.arbitrary::<String>()?
        };
        if let Ok(entries) = load(&text, &self.config) {
            for e in &entries {
                if let Entry::Valid(v) = e {
                    let p = &v.problem;
                    ensure(
                        p.start.validate("start").is_ok()
                            && p.goal.validate("goal").is_ok()
                            && p.object.validate().is_ok()
                            && !v.skills.is_empty(),
                        || format!("accepted problem {:?}", p.id),
                    )?;
                }
            }
        }
        Ok(())
    }
}

struct Consistency {
    config: Config,
    /// Each valid problem's id and JSON text.
    problems: Vec<(String, String)>,
}

impl Consistency {
    fn new() -> Self {
        let config = Config::default_config();
        let problems = valid_problems(&config)
            .into_iter()
            .filter_map(|p| Some((p.id.clone(), serde_json::to_string(&p).ok()?)))
            .collect();
        Consistency { config, problems }
    }
}

/// Byte spans of the numbers of a problem's JSON text (after a `[` or `,`, so ids are skipped).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let after_separator = i > 0 && matches!(bytes[i - 1], b'[' | b',');
        if after_separator && (bytes[i].is_ascii_digit() || bytes[i] == b'-') {
            let a = i;
            while i < bytes.len()
                && (bytes[i].is_ascii_digit()
                    || matches!(bytes[i], b'.' | b'e' | b'E' | b'-' | b'+'))
            {
                i += 1;
            }
            spans.push((a, i));
        } else {
            i += 1;
        }
    }
    spans
}

impl FuzzTarget for Consistency {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        if self.problems.is_empty() {
            return Err(CaseError::Violation(
                "no valid problem to start from".into(),
            ));
        }
        let n = u.int_in_range(1..=self.problems.len().min(5))?;
        let mut chosen = Vec::with_capacity(n);
        for _ in 0..n {
            let k = u.choose_index(self.problems.len())?;
            if !chosen.contains(&k) {
                chosen.push(k);
            }
        }
        let bad = u.choose_index(chosen.len())?;
        let mut texts = Vec::with_capacity(chosen.len());
        let mut bad_id = String::new();
        for (i, &k) in chosen.iter().enumerate() {
            let (id, text) = &self.problems[k];
            let mut text = text.clone();
            if i == bad {
                let spans = number_spans(&text);
                let (a, b) = *u.choose(&spans)?;
                text.replace_range(a..b, u.choose(NOT_FINITE)?);
                bad_id = id.clone();
            }
            texts.push(text);
        }
        let file = file_of(&texts);
        let entries = load(&file, &self.config).map_err(|e| {
            CaseError::Violation(format!(
                "one bad number in {bad_id:?} refused the file: {e}"
            ))
        })?;
        ensure(entries.len() == texts.len(), || {
            format!("{} entries for {} problems", entries.len(), texts.len())
        })?;
        for e in &entries {
            match e {
                Entry::Invalid { id, reason, .. } => ensure(*id == bad_id, || {
                    format!("{id:?} refused ({reason}), only {bad_id:?} has a bad number")
                })?,
                Entry::Valid(v) => ensure(v.problem.id != bad_id, || {
                    format!("{bad_id:?} with a non-finite number was accepted")
                })?,
            }
        }
        Ok(())
    }
}
