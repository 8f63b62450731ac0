//! The model's architecture and variant, as read from `MODEL.json` or a trainer config.

use serde::{Deserialize, Serialize};

/// Errors of a config that does not describe a buildable model.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// A numeric key lies outside its allowed range.
    #[error("model config: `{key}` = {value} is out of range ({allowed})")]
    OutOfRange {
        /// The key, as spelled in the config.
        key: &'static str,
        /// The value found.
        value: String,
        /// The allowed range, in words.
        allowed: &'static str,
    },
}

/// How the latent variables split the distribution (the paper's Fig. 4 ablation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LatentMode {
    /// One latent for the subgoal and the palms together (the paper's choice).
    Joint,
    /// A subgoal CVAE, then a palm CVAE whose decoder also sees the subgoal.
    Conditional,
    /// A subgoal CVAE and a palm CVAE, independent of each other.
    Independent,
}

/// How the subgoal is represented.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SubgoalMode {
    /// A per-point mask of the points that end on the table; T comes from registration.
    Mask,
    /// The subgoal transform T regressed directly from a pooled feature.
    DirectT,
}

/// The per-point network of the encoder and the decoder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EncoderKind {
    /// Graph attention layers over the kNN graph, with residuals.
    Gat,
    /// PointNet++-style set abstraction: kNN grouping, a shared MLP, max-pool, with residuals.
    Pointnet2,
}

/// Architecture and variant of a model: everything needed to build it again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// Points per cloud the model is trained and run on.
    pub num_points: usize,
    /// Neighbours per point in the kNN graph (the point itself included).
    pub knn_k: usize,
    /// Width of the per-point features.
    pub hidden: usize,
    /// Message-passing layers in each stack (encoder and decoder alike).
    pub layers: usize,
    /// Attention heads per GAT layer; must divide `hidden`.
    pub heads: usize,
    /// Dimension of each latent variable.
    pub latent_dim: usize,
    /// Latent split.
    pub latent: LatentMode,
    /// Subgoal representation.
    pub subgoal: SubgoalMode,
    /// Per-point network.
    pub encoder: EncoderKind,
    /// Points labelled as contact around each palm (existence label), and ranked at inference.
    pub contact_points: usize,
    /// Points of the top-k mask at inference and in the validation metrics (orig 15 of 100).
    pub mask_top_k: usize,
    /// Length unit the network sees, in metres: positions are divided by it.
    pub length_scale_m: f32,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            num_points: 100,
            knn_k: 16,
            hidden: 64,
            layers: 2,
            heads: 2,
            latent_dim: 16,
            latent: LatentMode::Joint,
            subgoal: SubgoalMode::Mask,
            encoder: EncoderKind::Gat,
            contact_points: 20,
            mask_top_k: 15,
            length_scale_m: 0.1,
        }
    }
}

impl ModelConfig {
    /// Checks every key against its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(
            ok: bool,
            key: &'static str,
            value: impl ToString,
            allowed: &'static str,
        ) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError::OutOfRange {
                    key,
                    value: value.to_string(),
                    allowed,
                })
            }
        }
        check(
            (2..=100_000).contains(&self.num_points),
            "num_points",
            self.num_points,
            "2..=100000",
        )?;
        check(
            self.knn_k >= 1 && self.knn_k <= self.num_points,
            "knn_k",
            self.knn_k,
            "1..=num_points",
        )?;
        check(
            (1..=4096).contains(&self.hidden),
            "hidden",
            self.hidden,
            "1..=4096",
        )?;
        check(self.layers <= 64, "layers", self.layers, "0..=64")?;
        check(
            self.heads >= 1 && self.hidden.is_multiple_of(self.heads),
            "heads",
            self.heads,
            "1.. and a divisor of hidden",
        )?;
        check(
            (1..=1024).contains(&self.latent_dim),
            "latent_dim",
            self.latent_dim,
            "1..=1024",
        )?;
        check(
            self.contact_points >= 1 && self.contact_points <= self.num_points,
            "contact_points",
            self.contact_points,
            "1..=num_points",
        )?;
        check(
            self.mask_top_k >= 1 && self.mask_top_k <= self.num_points,
            "mask_top_k",
            self.mask_top_k,
            "1..=num_points",
        )?;
        check(
            self.length_scale_m.is_finite() && self.length_scale_m > 0.0,
            "length_scale_m",
            self.length_scale_m,
            "a positive finite number",
        )?;
        Ok(())
    }

    /// The variant as one short string, e.g. `joint/mask/gat`.
    pub fn variant_name(&self) -> String {
        fn name<T: Serialize>(v: &T) -> String {
            serde_json::to_value(v)
                .ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_default()
        }
        format!(
            "{}/{}/{}",
            name(&self.latent),
            name(&self.subgoal),
            name(&self.encoder)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_names_its_variant() {
        let c = ModelConfig::default();
        c.validate().unwrap();
        assert_eq!(c.variant_name(), "joint/mask/gat");
    }

    #[test]
    fn unknown_keys_are_refused_and_bad_ranges_name_the_key() {
        assert!(serde_json::from_str::<ModelConfig>(r#"{"hiden": 3}"#).is_err());
        let c: ModelConfig = serde_json::from_str(r#"{"hidden": 30, "heads": 4}"#).unwrap();
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("`heads`"), "{e}");
        let c: ModelConfig = serde_json::from_str(
            r#"{"latent": "independent", "encoder": "pointnet2", "subgoal": "direct_t"}"#,
        )
        .unwrap();
        assert_eq!(c.variant_name(), "independent/direct_t/pointnet2");
    }
}
