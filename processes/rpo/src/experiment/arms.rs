//! The arms of an experiment: which sampler (and for a learned one, which model) proposes.

use std::path::{Path, PathBuf};

use anyhow::Result;
use robot::RobotModel;
use sampler::{CandidateSampler, SamplerContext};
use serde::Serialize;
use shared_types::config::{Config, SamplerConfig};
use shared_types::messages::{SamplerKind, SkillKind};

use shared_types::InputError;

/// One arm: a sampler kind with its options.
#[derive(Debug, Clone, Serialize)]
pub struct Arm {
    /// The name in tables and charts: the kind, or a learned model's variant
    /// (`GAT-joint-mask`).
    pub name: String,
    /// The sampler kind.
    pub kind: SamplerKind,
    /// The learned model's stem.
    pub model: Option<PathBuf>,
    #[serde(skip)]
    config: SamplerConfig,
    #[serde(skip)]
    context: SamplerContext,
    #[serde(skip)]
    robot: RobotModel,
}

/// `GAT-joint-mask` for a model description's architecture, `None` if it is not one.
pub fn variant_name(json: &Path) -> Option<String> {
    let text = std::fs::read_to_string(json).ok()?;
    let doc: serde_json::Value = serde_json::from_str(&text).ok()?;
    let c = doc.get("config")?;
    let encoder = match c.get("encoder")?.as_str()? {
        "gat" => "GAT",
        "pointnet2" => "PointNet++",
        other => other,
    };
    let subgoal = match c.get("subgoal")?.as_str()? {
        "direct_t" => "direct-T",
        other => other,
    };
    Some(format!(
        "{encoder}-{}-{subgoal}",
        c.get("latent")?.as_str()?
    ))
}

impl Arm {
    /// The arm `text` names for `skill`: `uniform`, `heuristic`, `learned` (the configured
    /// model) or the stem of a model of the skill's family. Its sampler is built once here, so that a bad model is
    /// refused before any work.
    pub fn parse(text: &str, skill: SkillKind, config: &Config) -> Result<Arm> {
        let stem = match SamplerKind::from_name(text) {
            Some(_) => None,
            None => Some(PathBuf::from(
                text.strip_suffix(".safetensors")
                    .or_else(|| text.strip_suffix(".json"))
                    .unwrap_or(text),
            )),
        };
        let kind = SamplerKind::from_name(text).unwrap_or(SamplerKind::Learned);
        let mut config = config.clone();
        let learned = &mut config.sampler.learned;
        let key = match skill {
            SkillKind::Grasp => &mut learned.grasp,
            SkillKind::PullRight | SkillKind::PullLeft => &mut learned.pull,
            SkillKind::PushRight | SkillKind::PushLeft => &mut learned.push,
        };
        if let Some(stem) = &stem {
            *key = stem.display().to_string();
        } else if kind == SamplerKind::Learned && key.is_empty() {
            return Err(InputError(format!(
                "--arm learned: no sampler.learned model for {} is configured; name its stem instead (e.g. config/models/{})",
                skill.name(),
                skill.family()
            ))
            .into());
        }
        // Only the skill's own model is loaded.
        let own = key.clone();
        learned.grasp.clear();
        learned.pull.clear();
        learned.push.clear();
        match skill {
            SkillKind::Grasp => learned.grasp = own,
            SkillKind::PullRight | SkillKind::PullLeft => learned.pull = own,
            SkillKind::PushRight | SkillKind::PushLeft => learned.push = own,
        }
        let model = match kind {
            SamplerKind::Learned => learned.stem(skill),
            _ => None,
        };
        let variant = model
            .as_ref()
            .and_then(|stem| variant_name(&stem.with_extension("json")));
        let name = match (&model, variant) {
            // The configured model: the one `rpo eval --sampler learned` uses.
            (Some(_), Some(v)) if stem.is_none() => format!("learned ({v})"),
            (Some(_), Some(v)) => v,
            (Some(stem), None) => format!("learned {}", stem.display()),
            (None, _) => kind.name().to_string(),
        };
        let arm = Arm {
            name,
            kind,
            model,
            config: config.sampler.clone(),
            context: SamplerContext::of(&config),
            robot: RobotModel::from_urdf(&config.robot_urdf()?)?,
        };
        arm.sampler()?;
        Ok(arm)
    }

    /// The learned grasp models in `dir` (each `NAME.json` beside a `NAME.safetensors`), in
    /// name order; none if `dir` does not exist.
    pub fn variants_in(dir: &Path, config: &Config) -> Result<Vec<Arm>> {
        let dir = if dir.is_relative() && !dir.exists() {
            // Like the configured model stems: the bundled folder from anywhere.
            Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../..")
                .join(dir)
        } else {
            dir.to_path_buf()
        };
        let Ok(entries) = std::fs::read_dir(&dir) else {
            return Ok(Vec::new());
        };
        let mut stems: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension().is_some_and(|x| x == "json")
                    && p.with_extension("safetensors").exists()
                    && !p.to_string_lossy().contains(".checkpoint")
            })
            .map(|p| p.with_extension(""))
            .collect();
        stems.sort();
        stems
            .iter()
            .map(|s| Arm::parse(&s.display().to_string(), SkillKind::Grasp, config))
            .collect()
    }

    /// A fresh sampler of this arm; an input error (exit 2) if it cannot be built.
    pub fn sampler(&self) -> Result<Box<dyn CandidateSampler>> {
        sampler::new_sampler(self.kind, &self.robot, &self.config, self.context)
            .map_err(|e| InputError(format!("arm {}: {e}", self.name)).into())
    }

    /// This arm's sampler in `slot`, built there the first time.
    pub fn sampler_in<'a>(
        &self,
        slot: &'a mut Option<Box<dyn CandidateSampler>>,
    ) -> Result<&'a dyn CandidateSampler> {
        if slot.is_none() {
            *slot = Some(self.sampler()?);
        }
        slot.as_deref()
            .ok_or_else(|| anyhow::anyhow!("arm {}: no sampler", self.name))
    }
}
