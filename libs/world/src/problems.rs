//! Planning problems: the file format (also the input format for a user's own problems), their
//! per-problem validation, and the generator of `rpo problems`.
//!
//! File: `{"problems":[{"id":"p0","object":{"shape":"cuboid","dims":[x,y,z]},
//! "start":{"pos":[..],"quat_xyzw":[..]},"goal":{...},"skeleton":["pull_right","grasp"]}]}`.
//! A problem is checked on its own: unknown skills, non-finite numbers, a start or goal that is
//! not a stable resting pose of the object, or one off the table make that problem invalid with a
//! reason, and the other problems still run.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::seq::IndexedRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shared_types::config::Config;
use shared_types::messages::{MAX_PLAN_STEPS, SkillKind};
use shared_types::{ObjectShape, Pose7};

use crate::start_state::{SkillRegion, sample_xy};
use dataset::split::{Split, sizes_of};
use shared_types::config::RegionsConfig;

/// How a problem was built: its seed and the witness plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Witness {
    /// Seed of the problem's random stream; the construction is a function of it, the object
    /// and the skeleton.
    pub seed: u64,
    /// Start states drawn before the one whose plan worked (0: the first).
    pub attempt: u32,
    /// The witness plan, step by step.
    pub steps: Vec<WitnessStep>,
}

/// One executed step of a witness plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WitnessStep {
    /// The skill.
    pub skill: String,
    /// Right palm at first contact (world frame), if used.
    pub palm_right: Option<Pose7>,
    /// Left palm at first contact, if used.
    pub palm_left: Option<Pose7>,
    /// The step's subgoal T (object_end = T · object_start).
    pub transform: Pose7,
    /// Where the object came to rest.
    pub reached: Pose7,
}

/// Why a problem file, a skeleton or generated problems are refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProblemsError {
    /// The text is not JSON.
    #[error("not JSON: {0}")]
    NotJson(String),
    /// The document has no `problems` list.
    #[error("no \"problems\" list")]
    NoList,
    /// A skeleton names an unknown skill.
    #[error("unknown skill {0:?} (pg, gp, pgp, or a comma list of {skills})", skills = SkillKind::ALL.map(|s| s.name()).join(", "))]
    UnknownSkill(String),
    /// A skeleton is empty or too long.
    #[error("a skeleton has 1 to {MAX_PLAN_STEPS} steps")]
    SkeletonLength,
    /// The configured edge range holds no test-split size.
    #[error("object.min_edge_m..object.max_edge_m = {min}..{max} holds no test size")]
    NoTestSize {
        /// Configured smallest edge (m).
        min: f64,
        /// Configured largest edge (m).
        max: f64,
    },
    /// A family gave no test-split object in many draws.
    #[error("no test-split object among {draws} draws of {family}")]
    NoTestObject {
        /// The family's name.
        family: &'static str,
        /// Draws tried.
        draws: usize,
    },
    /// The bundled demo problem does not validate under this configuration.
    #[error("the demo problem is invalid: {0}")]
    Demo(String),
}

/// Largest tilt between a pose and the nearest stable pose for it to count as resting (rad).
pub const STABLE_ANGLE_RAD: f64 = 0.05;
/// Largest height difference from the resting height (m).
pub const STABLE_HEIGHT_M: f64 = 0.005;

/// One problem as written in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Problem {
    /// Identifier (unique within the file).
    pub id: String,
    /// The object's family (`shapes::Family` name, or `mesh:<file>`), for per-family reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<String>,
    /// The object.
    pub object: ObjectShape,
    /// Start pose of the object (a stable resting pose on the table).
    pub start: Pose7,
    /// Goal pose of the object (a stable resting pose on the table).
    pub goal: Pose7,
    /// The plan skeleton, skill names in order.
    pub skeleton: Vec<String>,
    /// How the problem was built by construction (`rpo problems`): the seed that replays the
    /// witness plan, and that plan's steps. Absent in problems made at random or by hand.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub witness: Option<Witness>,
}

/// A problem checked and ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidProblem {
    /// The problem as given.
    pub problem: Problem,
    /// Its skills.
    pub skills: Vec<SkillKind>,
    /// The skeleton's short name (e.g. `pgp`), for summaries.
    pub skeleton_name: String,
}

/// One entry of a problem file: checked, or the reason it cannot run.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry {
    /// Ready to run.
    Valid(Box<ValidProblem>),
    /// Invalid, with its id (or index) and why.
    Invalid {
        /// The problem's id, or `#<index>` if it has none.
        id: String,
        /// Skeleton text, for summaries (`?` if unreadable).
        skeleton_name: String,
        /// Why.
        reason: String,
    },
}

impl Entry {
    /// The problem's id.
    pub fn id(&self) -> &str {
        match self {
            Entry::Valid(v) => &v.problem.id,
            Entry::Invalid { id, .. } => id,
        }
    }
}

/// Short name of a skeleton: `p` pull_right, `pl` pull_left, `s` push_right, `sl` push_left,
/// `g` grasp; the well-known ones read `pg`, `gp`, `pgp`.
pub fn skeleton_name(skills: &[SkillKind]) -> String {
    skills
        .iter()
        .map(|s| match s {
            SkillKind::PullRight => "p",
            SkillKind::PullLeft => "pl",
            SkillKind::PushRight => "s",
            SkillKind::PushLeft => "sl",
            SkillKind::Grasp => "g",
        })
        .collect::<Vec<_>>()
        .join("")
}

/// Parses a `--skeleton` value: `pg`, `gp`, `pgp` or a comma list of skill names.
pub fn parse_skeleton(text: &str) -> Result<Vec<SkillKind>, ProblemsError> {
    let skills: Vec<SkillKind> = match text {
        "pg" => vec![SkillKind::PullRight, SkillKind::Grasp],
        "gp" => vec![SkillKind::Grasp, SkillKind::PullRight],
        "pgp" => vec![SkillKind::PullRight, SkillKind::Grasp, SkillKind::PullRight],
        list => list
            .split(',')
            .map(|name| {
                SkillKind::from_name(name.trim())
                    .ok_or_else(|| ProblemsError::UnknownSkill(name.to_string()))
            })
            .collect::<Result<_, _>>()?,
    };
    if skills.is_empty() || skills.len() > MAX_PLAN_STEPS {
        return Err(ProblemsError::SkeletonLength);
    }
    Ok(skills)
}

/// Replaces the bare `NaN`, `Infinity` and `-Infinity` tokens some JSON writers emit, and the
/// numbers out of `f64` range (`1e400`), outside strings, by strings, so one such number makes
/// one problem invalid instead of the whole file.
fn quote_non_finite(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            rest = &rest[c.len_utf8()..];
            continue;
        }
        if c == '"' {
            in_string = true;
        }
        let token = ["-Infinity", "Infinity", "NaN"]
            .into_iter()
            .find(|t| rest.starts_with(t));
        if let Some(t) = token {
            out.push('"');
            out.push_str(t);
            out.push('"');
            rest = &rest[t.len()..];
        } else if c == '-' || c.is_ascii_digit() {
            let n = number_len(rest);
            let number = &rest[..n];
            if number.parse::<f64>().is_ok_and(|v| !v.is_finite()) {
                out.push('"');
                out.push_str(number);
                out.push('"');
            } else {
                out.push_str(number);
            }
            rest = &rest[n..];
        } else {
            out.push(c);
            rest = &rest[c.len_utf8()..];
        }
    }
    out
}

/// Bytes of the JSON number at the start of `text` (`-`, digits, fraction, exponent), at least
/// one.
fn number_len(text: &str) -> usize {
    let b = text.as_bytes();
    let digits = |mut i: usize| {
        while b.get(i).is_some_and(u8::is_ascii_digit) {
            i += 1;
        }
        i
    };
    let mut i = digits(usize::from(b.first() == Some(&b'-')));
    if b.get(i) == Some(&b'.') {
        i = digits(i + 1);
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        i = digits(i);
    }
    i.max(1)
}

/// Reads a problem file; an unreadable file or a missing `problems` list is an error, a bad
/// problem only makes its own entry invalid.
pub fn load(text: &str, config: &Config) -> Result<Vec<Entry>, ProblemsError> {
    let doc: serde_json::Value = serde_json::from_str(&quote_non_finite(text))
        .map_err(|e| ProblemsError::NotJson(e.to_string()))?;
    let list = doc
        .get("problems")
        .and_then(|p| p.as_array())
        .ok_or(ProblemsError::NoList)?;
    let mut seen = std::collections::BTreeSet::new();
    Ok(list
        .iter()
        .enumerate()
        .map(|(i, value)| {
            let id = value
                .get("id")
                .and_then(|v| v.as_str())
                .map_or(format!("#{i}"), str::to_string);
            let skeleton_name = value
                .get("skeleton")
                .and_then(|s| serde_json::from_value::<Vec<String>>(s.clone()).ok())
                .and_then(|names| {
                    names
                        .iter()
                        .map(|n| SkillKind::from_name(n))
                        .collect::<Option<Vec<_>>>()
                })
                .map_or("?".to_string(), |s| skeleton_name(&s));
            let invalid = |reason: String| Entry::Invalid {
                id: id.clone(),
                skeleton_name: skeleton_name.clone(),
                reason,
            };
            if !seen.insert(id.clone()) {
                return invalid(format!("duplicate id {id:?}"));
            }
            match check(value, config) {
                Ok(v) => Entry::Valid(Box::new(v)),
                Err(reason) => invalid(reason),
            }
        })
        .collect())
}

fn check(value: &serde_json::Value, config: &Config) -> Result<ValidProblem, String> {
    for key in ["start", "goal"] {
        if let Some(pose) = value.get(key) {
            let finite = ["pos", "quat_xyzw"].iter().all(|k| {
                pose.get(k)
                    .and_then(|v| v.as_array())
                    .is_none_or(|a| a.iter().all(|x| x.is_number()))
            });
            if !finite {
                return Err(format!("{key} contains a non-finite number"));
            }
        }
    }
    let problem: Problem =
        serde_json::from_value(value.clone()).map_err(|e| format!("malformed problem: {e}"))?;
    let skills = problem
        .skeleton
        .iter()
        .map(|n| SkillKind::from_name(n).ok_or_else(|| format!("unknown skill {n:?}")))
        .collect::<Result<Vec<_>, _>>()?;
    if skills.is_empty() || skills.len() > MAX_PLAN_STEPS {
        return Err(format!(
            "the skeleton must have 1 to {MAX_PLAN_STEPS} steps"
        ));
    }
    problem
        .object
        .validate()
        .map_err(|e| format!("object: {e}"))?;
    for (what, pose) in [("start", &problem.start), ("goal", &problem.goal)] {
        pose.validate("pose").map_err(|e| format!("{what}: {e}"))?;
        on_table(&pose.to_isometry(), config).map_err(|e| format!("{what}: {e}"))?;
        stable(&problem.object, &pose.to_isometry()).map_err(|e| format!("{what}: {e}"))?;
    }
    let skeleton_name = skeleton_name(&skills);
    Ok(ValidProblem {
        problem,
        skills,
        skeleton_name,
    })
}

fn on_table(pose: &Isometry3<f64>, config: &Config) -> Result<(), String> {
    let t = &config.table;
    let p = pose.translation.vector;
    let inside = (p.x - t.center_xy_m[0]).abs() <= t.size_xy_m[0] / 2.0
        && (p.y - t.center_xy_m[1]).abs() <= t.size_xy_m[1] / 2.0;
    if inside {
        Ok(())
    } else {
        Err(format!(
            "({:.3}, {:.3}) is off the table (centre {:?}, size {:?})",
            p.x, p.y, t.center_xy_m, t.size_xy_m
        ))
    }
}

/// Whether `pose` rests on one of the object's stable faces (tilt and height within tolerance).
pub(crate) fn stable(shape: &ObjectShape, pose: &Isometry3<f64>) -> Result<(), String> {
    let down = pose.rotation.inverse() * -Vector3::z();
    let poses = simulator::stable_poses(shape);
    let best = poses
        .iter()
        .map(|s| {
            let s_down = s.pose.rotation.inverse() * -Vector3::z();
            (down.angle(&s_down), s.pose.translation.z)
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    match best {
        Some((angle, z)) if angle <= STABLE_ANGLE_RAD => {
            let dz = pose.translation.z - z;
            if dz.abs() <= STABLE_HEIGHT_M {
                Ok(())
            } else {
                Err(format!(
                    "not resting on the table: centroid at z = {:.4} m, the face needs {:.4} m",
                    pose.translation.z, z
                ))
            }
        }
        Some((angle, _)) => Err(format!(
            "not a stable pose: {:.1} deg from the nearest resting face",
            angle.to_degrees()
        )),
        None => Err("the object has no stable pose".into()),
    }
}

/// Settings of problem generation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GenerateSettings {
    /// The skeleton.
    pub skeleton: Vec<String>,
    /// Distinct object sizes (test split).
    pub objects: usize,
    /// Problems per object.
    pub per_object: usize,
    /// Seed.
    pub seed: u64,
}

/// Where the object may be when skill `skill` starts (or, for the goal, after the skeleton).
pub(crate) fn region(regions: &RegionsConfig, skill: SkillKind) -> SkillRegion {
    let r = regions.start(skill);
    match skill {
        // Each arm pulls on its own side of the table and a little beyond the middle.
        SkillKind::PullRight => SkillRegion {
            y_m: (r.y_m.0, 0.1),
            ..r
        },
        SkillKind::PullLeft => SkillRegion {
            y_m: (-0.1, r.y_m.1),
            ..r
        },
        SkillKind::Grasp => {
            let g = regions.grasp();
            r.within(g.x_m, g.y_m).unwrap_or(r)
        }
        _ => r,
    }
}

/// A resting pose of `shape` on stable pose `face`, at `xy` and yaw `yaw`.
pub(crate) fn resting(face: &Isometry3<f64>, xy: (f64, f64), yaw: f64) -> Isometry3<f64> {
    Translation3::new(xy.0, xy.1, face.translation.z)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * face.rotation
}

/// Problems on cuboid sizes of the test split (never used in training), seeded.
///
/// Start: a stable face drawn by its resting probability, a random yaw, a position in the first
/// skill's start region. Goal: with a grasp in the skeleton, a face neighbouring the start face
/// (a grasp turns the object a quarter turn), else the start face; a random yaw; a position in
/// the region where the last skill leaves the object (the grasp region if the skeleton ends with
/// a grasp, else the last skill's start region).
pub fn generate(
    settings: &GenerateSettings,
    config: &Config,
) -> Result<Vec<Problem>, ProblemsError> {
    let skills = settings
        .skeleton
        .iter()
        .map(|n| SkillKind::from_name(n).ok_or_else(|| ProblemsError::UnknownSkill(n.clone())))
        .collect::<Result<Vec<_>, _>>()?;
    let (Some(first), Some(last)) = (skills.first(), skills.last()) else {
        return Err(ProblemsError::SkeletonLength);
    };
    let sizes = test_sizes(config)?;
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);
    let has_grasp = skills.contains(&SkillKind::Grasp);
    let name = skeleton_name(&skills);
    let mut problems = Vec::new();
    for k in 0..settings.objects {
        let Some(&dims) = sizes.choose(&mut rng) else {
            break;
        };
        let shape = ObjectShape::Cuboid { dims };
        let faces = simulator::stable_poses(&shape);
        for j in 0..settings.per_object {
            let start_face = {
                let u: f64 = rng.random();
                let mut acc = 0.0;
                faces
                    .iter()
                    .find(|f| {
                        acc += f.probability;
                        u <= acc
                    })
                    .unwrap_or(&faces[0])
            };
            let start_down = start_face.pose.rotation.inverse() * -Vector3::z();
            let goal_faces: Vec<_> = faces
                .iter()
                .filter(|f| {
                    let down = f.pose.rotation.inverse() * -Vector3::z();
                    if has_grasp {
                        down.dot(&start_down).abs() < 0.1
                    } else {
                        down.dot(&start_down) > 0.99
                    }
                })
                .collect();
            let goal_face = goal_faces.choose(&mut rng).copied().unwrap_or(start_face);
            let r0 = region(&config.regions, *first);
            let start = resting(
                &start_face.pose,
                sample_xy(&r0, &mut rng),
                rng.random_range(-PI..PI),
            );
            let r1 = region(&config.regions, *last);
            let goal = resting(
                &goal_face.pose,
                sample_xy(&r1, &mut rng),
                rng.random_range(-PI..PI),
            );
            problems.push(Problem {
                id: format!("{name}-o{k:02}-{j:02}"),
                family: None,
                object: shape.clone(),
                start: Pose7::from_isometry(&start),
                goal: Pose7::from_isometry(&goal),
                skeleton: settings.skeleton.clone(),
                witness: None,
            });
        }
    }
    Ok(problems)
}

/// The test-split sizes of the configured edge range (none is an error).
pub fn test_sizes(config: &Config) -> Result<Vec<[f64; 3]>, ProblemsError> {
    let o = &config.object;
    let sizes = sizes_of(Split::Test, o.min_edge_m, o.max_edge_m);
    if sizes.is_empty() {
        return Err(ProblemsError::NoTestSize {
            min: o.min_edge_m,
            max: o.max_edge_m,
        });
    }
    Ok(sizes)
}

/// The demo's problem: a pull → grasp → pull on a test-split cuboid.
pub fn demo_problem(config: &Config) -> Result<ValidProblem, ProblemsError> {
    let text = serde_json::json!({"problems": [{
        "id": "demo",
        "object": {"shape": "cuboid", "dims": DEMO_DIMS},
        "start": {"pos": [0.33, -0.12, DEMO_DIMS[2] / 2.0], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]},
        // A quarter turn about y puts the object on its x face.
        "goal": {"pos": [0.35, -0.1, DEMO_DIMS[0] / 2.0],
                 "quat_xyzw": [0.0, std::f64::consts::FRAC_1_SQRT_2, 0.0, std::f64::consts::FRAC_1_SQRT_2]},
        "skeleton": ["pull_right", "grasp", "pull_right"],
    }]})
    .to_string();
    match load(&text, config)?.pop() {
        Some(Entry::Valid(p)) => Ok(*p),
        Some(Entry::Invalid { reason, .. }) => Err(ProblemsError::Demo(reason)),
        None => Err(ProblemsError::NoList),
    }
}

/// Cuboid of the demo: a test-split size (never seen in training), tall enough for the palms
/// to grasp it clear of the table on both faces it rests on.
pub const DEMO_DIMS: [f64; 3] = [0.075, 0.065, 0.08];

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> Config {
        Config::default_config()
    }

    #[test]
    fn generated_problems_are_valid_and_use_test_sizes_only() {
        let settings = GenerateSettings {
            skeleton: vec!["pull_right".into(), "grasp".into(), "pull_right".into()],
            objects: 3,
            per_object: 4,
            seed: 7,
        };
        let problems = generate(&settings, &config()).unwrap();
        assert_eq!(problems.len(), 12);
        assert_eq!(problems, generate(&settings, &config()).unwrap(), "seeded");
        let text = serde_json::to_string(&serde_json::json!({ "problems": problems })).unwrap();
        let entries = load(&text, &config()).unwrap();
        for e in &entries {
            let Entry::Valid(v) = e else { panic!("{e:?}") };
            assert_eq!(v.skeleton_name, "pgp");
            let ObjectShape::Cuboid { dims } = v.problem.object else {
                panic!()
            };
            assert!(dataset::split::is_test_size(&dims));
            // The grasp turns the object onto a neighbouring face.
            let a = v.problem.start.to_isometry().rotation.inverse() * -Vector3::z();
            let b = v.problem.goal.to_isometry().rotation.inverse() * -Vector3::z();
            assert!(a.dot(&b).abs() < 0.1);
        }
    }

    /// Issue 14: a NaN made only its problem invalid, but a `1e400` (out of `f64` range) made
    /// the whole file "not JSON"; both now refuse their own problem by id.
    #[test]
    fn a_bad_problem_gets_its_reason_and_the_others_stay_valid() {
        let good = r#"{"id":"ok","object":{"shape":"cuboid","dims":[0.05,0.06,0.07]},
            "start":{"pos":[0.4,0.0,0.035],"quat_xyzw":[0,0,0,1]},
            "goal":{"pos":[0.3,0.1,0.035],"quat_xyzw":[0,0,0,1]},"skeleton":["pull_right"]}"#;
        let cases = [
            (
                r#""skeleton":["pull_right"]"#,
                r#""skeleton":["fly"]"#,
                "unknown skill",
            ),
            (
                r#""pos":[0.3,0.1,0.035]"#,
                r#""pos":[NaN,0.1,0.035]"#,
                "non-finite",
            ),
            (
                r#""pos":[0.3,0.1,0.035]"#,
                r#""pos":[1e400,0.1,0.035]"#,
                "non-finite",
            ),
            (
                r#""quat_xyzw":[0,0,0,1]},"skeleton""#,
                r#""quat_xyzw":[0,0,0,-1E+999]},"skeleton""#,
                "non-finite",
            ),
            (
                r#""dims":[0.05,0.06,0.07]"#,
                r#""dims":[0.05,1e400,0.07]"#,
                "malformed problem",
            ),
            (
                r#""pos":[0.3,0.1,0.035]"#,
                r#""pos":[3.0,0.1,0.035]"#,
                "off the table",
            ),
            (
                r#""pos":[0.3,0.1,0.035]"#,
                r#""pos":[0.3,0.1,0.2]"#,
                "not resting",
            ),
            (
                r#""goal":{"pos":[0.3,0.1,0.035],"quat_xyzw":[0,0,0,1]}"#,
                r#""goal":{"pos":[0.3,0.1,0.035],"quat_xyzw":[0.3826834,0,0,0.9238795]}"#,
                "not a stable pose",
            ),
        ];
        for (from, to, why) in cases {
            let bad = good
                .replace(r#""id":"ok""#, r#""id":"bad""#)
                .replacen(from, to, 1);
            assert_ne!(bad, good.replace(r#""id":"ok""#, r#""id":"bad""#), "{why}");
            let text = format!(r#"{{"problems":[{good},{bad}]}}"#);
            let entries = load(&text, &config()).unwrap();
            assert!(
                matches!(&entries[0], Entry::Valid(_)),
                "{why}: {:?}",
                entries[0]
            );
            match &entries[1] {
                Entry::Invalid { id, reason, .. } => {
                    assert_eq!(id, "bad");
                    assert!(reason.contains(why), "{why}: {reason}");
                }
                e => panic!("{why}: accepted {e:?}"),
            }
        }
        assert!(load("{}", &config()).is_err());
        assert!(load("not json", &config()).is_err());
    }

    #[test]
    fn the_demo_problem_is_valid_on_a_test_size() {
        let demo = demo_problem(&config()).unwrap();
        assert!(dataset::split::is_test_size(&DEMO_DIMS));
        assert_eq!(demo.skeleton_name, "pgp");
    }

    #[test]
    fn skeleton_names_parse() {
        assert_eq!(
            parse_skeleton("pgp").unwrap(),
            vec![SkillKind::PullRight, SkillKind::Grasp, SkillKind::PullRight]
        );
        assert_eq!(
            parse_skeleton("push_left,grasp").unwrap(),
            vec![SkillKind::PushLeft, SkillKind::Grasp]
        );
        assert!(parse_skeleton("pull,grasp").is_err());
        assert_eq!(skeleton_name(&parse_skeleton("gp").unwrap()), "gp");
    }
}
