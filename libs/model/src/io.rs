//! The weights file (`NAME.safetensors`) and its description (`NAME.json`): save and checked load.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use candle_core::{Device, Tensor};
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, EncoderKind, LatentMode, ModelConfig, SubgoalMode};
use crate::cvae::Cvae;
use crate::error::ModelError;

/// Version of the `NAME.json` layout.
pub const FORMAT_VERSION: u32 = 1;

/// The description saved beside the weights: architecture, variant and provenance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// Layout version, [`FORMAT_VERSION`].
    pub format: u32,
    /// Skill the model samples for (e.g. `grasp`, `pull`).
    pub skill: String,
    /// Architecture and variant.
    pub config: ModelConfig,
    /// Seed of the weight initialisation (and of the training run).
    pub seed: u64,
    /// Epochs trained.
    pub epochs: usize,
    /// Scalar parameters in the weights file.
    pub parameters: usize,
    /// Final metrics, by name.
    #[serde(default)]
    pub metrics: BTreeMap<String, f64>,
    /// Anything else the trainer records (dataset, timings, …).
    #[serde(default)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

impl ModelInfo {
    /// A description of `model` for `skill`, untrained.
    pub fn new(model: &Cvae, skill: &str, seed: u64) -> Self {
        Self {
            format: FORMAT_VERSION,
            skill: skill.to_owned(),
            config: model.config().clone(),
            seed,
            epochs: 0,
            parameters: model.params().count(),
            metrics: BTreeMap::new(),
            extra: BTreeMap::new(),
        }
    }
}

/// What the caller requires of a model it loads; `None` accepts anything.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Expect {
    /// The skill name.
    pub skill: Option<String>,
    /// Points per cloud.
    pub num_points: Option<usize>,
    /// Latent split.
    pub latent: Option<LatentMode>,
    /// Subgoal representation.
    pub subgoal: Option<SubgoalMode>,
    /// Per-point network.
    pub encoder: Option<EncoderKind>,
}

/// Errors of writing a model.
#[derive(Debug, thiserror::Error)]
pub enum SaveError {
    /// The file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The weights could not be serialised.
    #[error("{}: cannot encode the weights: {source}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: safetensors::SafeTensorError,
    },
    /// The description could not be serialised.
    #[error("{}: cannot encode the description: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// A weight could not be read back from the model.
    #[error("{}: cannot read weight `{name}`: {source}", path.display())]
    Tensor {
        /// The file.
        path: PathBuf,
        /// The weight.
        name: String,
        /// The cause.
        #[source]
        source: Box<candle_core::Error>,
    },
}

/// Errors of loading a model; each names the file and the problem on one line.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file is missing or unreadable.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The description is not valid JSON of the expected layout.
    #[error("{}: not a model description: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// The description's layout version is not this crate's.
    #[error("{}: format {found}, this build reads format {FORMAT_VERSION}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Version found.
        found: u32,
    },
    /// The described architecture is invalid.
    #[error("{}: {source}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: ConfigError,
    },
    /// The description does not match what the caller expects.
    #[error("{}: {key} is {found}, expected {expected}", path.display())]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// What differs.
        key: &'static str,
        /// Value in the file.
        found: String,
        /// Value expected.
        expected: String,
    },
    /// The weights file is truncated or not a safetensors file.
    #[error("{}: not a readable safetensors file: {source}", path.display())]
    Safetensors {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: safetensors::SafeTensorError,
    },
    /// A weight the architecture needs is absent.
    #[error("{}: tensor `{name}` is missing", path.display())]
    MissingTensor {
        /// The file.
        path: PathBuf,
        /// The weight.
        name: String,
    },
    /// The file holds a tensor the architecture does not have.
    #[error("{}: tensor `{name}` is not part of a {variant} model", path.display())]
    UnexpectedTensor {
        /// The file.
        path: PathBuf,
        /// The tensor.
        name: String,
        /// The variant described.
        variant: String,
    },
    /// A weight has the wrong shape.
    #[error("{}: tensor `{name}` has shape {found:?}, expected {expected:?}", path.display())]
    Shape {
        /// The file.
        path: PathBuf,
        /// The weight.
        name: String,
        /// Shape in the file.
        found: Vec<usize>,
        /// Shape the architecture needs.
        expected: Vec<usize>,
    },
    /// A weight is not f32.
    #[error("{}: tensor `{name}` is {found}, expected F32", path.display())]
    Dtype {
        /// The file.
        path: PathBuf,
        /// The weight.
        name: String,
        /// Its dtype.
        found: String,
    },
    /// A weight holds NaN or infinity.
    #[error("{}: tensor `{name}` holds a NaN or infinite value", path.display())]
    NotFinite {
        /// The file.
        path: PathBuf,
        /// The weight.
        name: String,
    },
    /// The model could not be built from the description.
    #[error("{}: cannot build the model: {source}", path.display())]
    Build {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: ModelError,
    },
}

/// `stem.safetensors` and `stem.json` (appended: `run/grasp.ckpt` → `run/grasp.ckpt.json`).
pub fn paths(stem: &Path) -> (PathBuf, PathBuf) {
    let with = |ext: &str| {
        let mut name = stem.as_os_str().to_owned();
        name.push(ext);
        PathBuf::from(name)
    };
    (with(".safetensors"), with(".json"))
}

/// Encodes named f32 tensors as a safetensors buffer.
pub(crate) fn encode_tensors(
    tensors: &BTreeMap<String, Tensor>,
    path: &Path,
) -> Result<Vec<u8>, SaveError> {
    let mut bytes: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::with_capacity(tensors.len());
    for (name, t) in tensors {
        let values = t
            .flatten_all()
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(|source| SaveError::Tensor {
                path: path.to_owned(),
                name: name.clone(),
                source: Box::new(source),
            })?;
        bytes.push((
            name.clone(),
            t.dims().to_vec(),
            values.iter().flat_map(|v| v.to_le_bytes()).collect(),
        ));
    }
    let views = bytes
        .iter()
        .map(|(name, shape, data)| {
            Ok((
                name.as_str(),
                TensorView::new(Dtype::F32, shape.clone(), data)?,
            ))
        })
        .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()
        .map_err(|source| SaveError::Encode {
            path: path.to_owned(),
            source,
        })?;
    safetensors::serialize(views, None).map_err(|source| SaveError::Encode {
        path: path.to_owned(),
        source,
    })
}

/// Writes `bytes` to `path` through a temporary sibling (created exclusively under a random
/// name, so no existing file is touched) renamed over it.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SaveError> {
    use std::io::Write;
    use std::os::unix::fs::PermissionsExt;
    let err = |source| SaveError::Write {
        path: path.to_owned(),
        source,
    };
    let dir = match path.parent().filter(|d| !d.as_os_str().is_empty()) {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(err)?;
            dir.to_path_buf()
        }
        None => PathBuf::from("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".rpo-")
        .suffix(".partial")
        .permissions(std::fs::Permissions::from_mode(0o644))
        .tempfile_in(dir)
        .map_err(err)?;
    tmp.write_all(bytes).map_err(err)?;
    tmp.persist(path).map_err(|e| err(e.error))?;
    Ok(())
}

/// Saves the weights to `stem.safetensors` and `info` to `stem.json`.
pub fn save(model: &Cvae, info: &ModelInfo, stem: &Path) -> Result<(), SaveError> {
    let (weights, json) = paths(stem);
    let tensors = model
        .params()
        .vars()
        .iter()
        .map(|(k, v)| (k.clone(), v.as_tensor().clone()))
        .collect();
    write_atomic(&weights, &encode_tensors(&tensors, &weights)?)?;
    let text = serde_json::to_string_pretty(info).map_err(|source| SaveError::Json {
        path: json.clone(),
        source,
    })?;
    write_atomic(&json, text.as_bytes())
}

/// Decodes a safetensors buffer into f32 tensors by name, refusing other dtypes.
pub(crate) fn decode_tensors(
    bytes: &[u8],
    path: &Path,
) -> Result<HashMap<String, Tensor>, LoadError> {
    let st = SafeTensors::deserialize(bytes).map_err(|source| LoadError::Safetensors {
        path: path.to_owned(),
        source,
    })?;
    let mut out = HashMap::new();
    for (name, view) in st.tensors() {
        if view.dtype() != Dtype::F32 {
            return Err(LoadError::Dtype {
                path: path.to_owned(),
                name,
                found: view.dtype().to_string(),
            });
        }
        let values: Vec<f32> = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        if values.iter().any(|v| !v.is_finite()) {
            return Err(LoadError::NotFinite {
                path: path.to_owned(),
                name,
            });
        }
        let t =
            Tensor::from_vec(values, view.shape(), &Device::Cpu).map_err(|e| LoadError::Build {
                path: path.to_owned(),
                source: e.into(),
            })?;
        out.insert(name, t);
    }
    Ok(out)
}

/// Requires every described tensor, with its shape, and nothing more.
pub(crate) fn check_shapes(
    shapes: &BTreeMap<String, Vec<usize>>,
    tensors: &HashMap<String, Tensor>,
    path: &Path,
    config: &ModelConfig,
) -> Result<(), LoadError> {
    for (name, shape) in shapes {
        let Some(t) = tensors.get(name) else {
            return Err(LoadError::MissingTensor {
                path: path.to_owned(),
                name: name.clone(),
            });
        };
        if t.dims() != shape.as_slice() {
            return Err(LoadError::Shape {
                path: path.to_owned(),
                name: name.clone(),
                found: t.dims().to_vec(),
                expected: shape.clone(),
            });
        }
    }
    if let Some(name) = tensors.keys().filter(|k| !shapes.contains_key(*k)).min() {
        return Err(LoadError::UnexpectedTensor {
            path: path.to_owned(),
            name: name.clone(),
            variant: config.variant_name(),
        });
    }
    Ok(())
}

/// Copies `tensors` into `model`'s variables, requiring every variable, its shape and nothing more.
pub(crate) fn assign(
    model: &Cvae,
    tensors: &HashMap<String, Tensor>,
    path: &Path,
) -> Result<(), LoadError> {
    for (name, var) in model.params().vars() {
        let Some(t) = tensors.get(name) else {
            return Err(LoadError::MissingTensor {
                path: path.to_owned(),
                name: name.clone(),
            });
        };
        if t.dims() != var.dims() {
            return Err(LoadError::Shape {
                path: path.to_owned(),
                name: name.clone(),
                found: t.dims().to_vec(),
                expected: var.dims().to_vec(),
            });
        }
        var.set(t).map_err(|e| LoadError::Build {
            path: path.to_owned(),
            source: e.into(),
        })?;
    }
    if let Some(name) = tensors
        .keys()
        .filter(|k| !model.params().vars().contains_key(*k))
        .min()
    {
        return Err(LoadError::UnexpectedTensor {
            path: path.to_owned(),
            name: name.clone(),
            variant: model.config().variant_name(),
        });
    }
    Ok(())
}

fn check<T: PartialEq + std::fmt::Debug>(
    path: &Path,
    key: &'static str,
    found: &T,
    expected: &Option<T>,
) -> Result<(), LoadError> {
    match expected {
        Some(e) if e != found => Err(LoadError::Mismatch {
            path: path.to_owned(),
            key,
            found: format!("{found:?}"),
            expected: format!("{e:?}"),
        }),
        _ => Ok(()),
    }
}

/// Reads and checks `stem.json` against `expect`.
pub fn load_info(stem: &Path, expect: &Expect) -> Result<ModelInfo, LoadError> {
    let (_, json) = paths(stem);
    let text = std::fs::read_to_string(&json).map_err(|source| LoadError::Read {
        path: json.clone(),
        source,
    })?;
    let info: ModelInfo = serde_json::from_str(&text).map_err(|source| LoadError::Json {
        path: json.clone(),
        source,
    })?;
    if info.format != FORMAT_VERSION {
        return Err(LoadError::Format {
            path: json,
            found: info.format,
        });
    }
    info.config.validate().map_err(|source| LoadError::Config {
        path: json.clone(),
        source,
    })?;
    check(&json, "skill", &info.skill, &expect.skill)?;
    check(
        &json,
        "num_points",
        &info.config.num_points,
        &expect.num_points,
    )?;
    check(&json, "latent", &info.config.latent, &expect.latent)?;
    check(&json, "subgoal", &info.config.subgoal, &expect.subgoal)?;
    check(&json, "encoder", &info.config.encoder, &expect.encoder)?;
    Ok(info)
}

/// Loads `stem.json` and `stem.safetensors`, checking the description against `expect` and every
/// weight against the architecture it describes.
pub fn load(stem: &Path, expect: &Expect) -> Result<(Cvae, ModelInfo), LoadError> {
    let info = load_info(stem, expect)?;
    let (weights, _) = paths(stem);
    let bytes = std::fs::read(&weights).map_err(|source| LoadError::Read {
        path: weights.clone(),
        source,
    })?;
    let tensors = decode_tensors(&bytes, &weights)?;
    // Every tensor is checked against the described shapes before the model is built, so that a
    // description cannot make the loader allocate more than the weights file holds.
    let shapes = Cvae::parameter_shapes(&info.config).map_err(|source| LoadError::Build {
        path: weights.clone(),
        source,
    })?;
    check_shapes(&shapes, &tensors, &weights, &info.config)?;
    let model = Cvae::new(&info.config, info.seed).map_err(|source| LoadError::Build {
        path: weights.clone(),
        source,
    })?;
    assign(&model, &tensors, &weights)?;
    Ok((model, info))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::cuboid_dataset;
    use crate::test_support::tiny_config;

    fn saved(dir: &Path) -> (Cvae, PathBuf) {
        let model = Cvae::new(&tiny_config(), 4).unwrap();
        let stem = dir.join("grasp");
        save(&model, &ModelInfo::new(&model, "grasp", 4), &stem).unwrap();
        (model, stem)
    }

    fn one_line_naming(err: &LoadError, file: &str) -> String {
        let text = err.to_string();
        assert!(!text.contains('\n'), "not one line: {text}");
        assert!(text.contains(file), "does not name {file}: {text}");
        text
    }

    /// Rewrites the weights file with `edit` applied to its tensors.
    fn rewrite(stem: &Path, edit: impl FnOnce(&mut BTreeMap<String, Tensor>)) {
        let (weights, _) = paths(stem);
        let mut tensors: BTreeMap<String, Tensor> =
            decode_tensors(&std::fs::read(&weights).unwrap(), &weights)
                .unwrap()
                .into_iter()
                .collect();
        edit(&mut tensors);
        std::fs::write(&weights, encode_tensors(&tensors, &weights).unwrap()).unwrap();
    }

    #[test]
    fn a_saved_model_loads_with_identical_outputs() {
        let dir = tempfile::tempdir().unwrap();
        let (model, stem) = saved(dir.path());
        let (loaded, info) = load(
            &stem,
            &Expect {
                skill: Some("grasp".into()),
                num_points: Some(32),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(info.skill, "grasp");
        assert_eq!(info.parameters, model.params().count());
        let cloud = cuboid_dataset(1, 32, 5).remove(0).points;
        let z: Vec<f32> = (0..4 * model.latent_width())
            .map(|i| (i as f32).cos())
            .collect();
        assert_eq!(
            model.infer_with_latents(&cloud, &z).unwrap(),
            loaded.infer_with_latents(&cloud, &z).unwrap()
        );
        assert!(
            dir.path().join("grasp.safetensors").exists() && dir.path().join("grasp.json").exists()
        );
    }

    #[test]
    fn missing_files_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let err = load(&dir.path().join("none"), &Expect::default()).unwrap_err();
        assert!(matches!(err, LoadError::Read { .. }));
        one_line_naming(&err, "none.json");
        let (_, stem) = saved(dir.path());
        std::fs::remove_file(dir.path().join("grasp.safetensors")).unwrap();
        one_line_naming(
            &load(&stem, &Expect::default()).unwrap_err(),
            "grasp.safetensors",
        );
    }

    #[test]
    fn truncated_and_foreign_weights_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let (_, stem) = saved(dir.path());
        let weights = dir.path().join("grasp.safetensors");
        let bytes = std::fs::read(&weights).unwrap();
        for cut in [0, 5, 9, bytes.len() / 2, bytes.len() - 1] {
            std::fs::write(&weights, &bytes[..cut]).unwrap();
            let err = load(&stem, &Expect::default()).unwrap_err();
            assert!(
                matches!(err, LoadError::Safetensors { .. }),
                "cut at {cut}: {err}"
            );
            one_line_naming(&err, "grasp.safetensors");
        }
        std::fs::write(&weights, b"PK\x03\x04 this is a zip, not weights").unwrap();
        one_line_naming(
            &load(&stem, &Expect::default()).unwrap_err(),
            "grasp.safetensors",
        );
        // A valid safetensors file of some other model.
        let mut other = BTreeMap::new();
        other.insert(
            "encoder.conv1.weight".to_string(),
            Tensor::zeros((3, 3), candle_core::DType::F32, &Device::Cpu).unwrap(),
        );
        std::fs::write(&weights, encode_tensors(&other, &weights).unwrap()).unwrap();
        let err = load(&stem, &Expect::default()).unwrap_err();
        assert!(matches!(err, LoadError::MissingTensor { .. }), "{err}");
        one_line_naming(&err, "grasp.safetensors");
    }

    #[test]
    fn a_tensor_missing_extra_or_of_the_wrong_shape_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let (_, stem) = saved(dir.path());
        rewrite(&stem, |t| {
            t.insert(
                "joint.head.mask.bias".into(),
                Tensor::zeros(2, candle_core::DType::F32, &Device::Cpu).unwrap(),
            );
        });
        let err = load(&stem, &Expect::default()).unwrap_err();
        assert!(matches!(err, LoadError::Shape { .. }), "{err}");
        assert!(one_line_naming(&err, "grasp.safetensors").contains("joint.head.mask.bias"));

        let (_, stem) = saved(dir.path());
        rewrite(&stem, |t| {
            t.remove("joint.decoder.latent.weight");
        });
        let err = load(&stem, &Expect::default()).unwrap_err();
        assert!(one_line_naming(&err, "grasp.safetensors").contains("joint.decoder.latent.weight"));

        let (_, stem) = saved(dir.path());
        rewrite(&stem, |t| {
            t.insert(
                "palms.head.palms.bias".into(),
                Tensor::zeros(14, candle_core::DType::F32, &Device::Cpu).unwrap(),
            );
        });
        let err = load(&stem, &Expect::default()).unwrap_err();
        assert!(matches!(err, LoadError::UnexpectedTensor { .. }), "{err}");
    }

    #[test]
    fn nan_or_infinite_weights_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        for bad in [f32::NAN, f32::INFINITY] {
            let (_, stem) = saved(dir.path());
            rewrite(&stem, |t| {
                let w = t["joint.encoder.input.bias"].clone();
                let mut v = w.to_vec1::<f32>().unwrap();
                v[3] = bad;
                t.insert(
                    "joint.encoder.input.bias".into(),
                    Tensor::from_vec(v, w.shape(), &Device::Cpu).unwrap(),
                );
            });
            let err = load(&stem, &Expect::default()).unwrap_err();
            assert!(matches!(err, LoadError::NotFinite { .. }), "{err}");
            assert!(
                one_line_naming(&err, "grasp.safetensors").contains("joint.encoder.input.bias")
            );
        }
    }

    #[test]
    fn a_description_that_does_not_match_the_callers_expectation_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let (_, stem) = saved(dir.path());
        let cases = [
            (
                Expect {
                    skill: Some("pull".into()),
                    ..Default::default()
                },
                "skill",
            ),
            (
                Expect {
                    num_points: Some(100),
                    ..Default::default()
                },
                "num_points",
            ),
            (
                Expect {
                    latent: Some(LatentMode::Conditional),
                    ..Default::default()
                },
                "latent",
            ),
            (
                Expect {
                    subgoal: Some(SubgoalMode::DirectT),
                    ..Default::default()
                },
                "subgoal",
            ),
            (
                Expect {
                    encoder: Some(EncoderKind::Pointnet2),
                    ..Default::default()
                },
                "encoder",
            ),
        ];
        for (expect, key) in cases {
            let err = load(&stem, &expect).unwrap_err();
            assert!(matches!(err, LoadError::Mismatch { .. }), "{err}");
            assert!(one_line_naming(&err, "grasp.json").contains(key));
        }
    }

    #[test]
    fn a_broken_or_inconsistent_description_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let (_, stem) = saved(dir.path());
        let json = dir.path().join("grasp.json");
        let text = std::fs::read_to_string(&json).unwrap();
        for broken in [
            String::new(),
            "{".to_string(),
            text.replace("\"skill\"", "\"skil\""),
            text.replace("\"hidden\": 16", "\"hidden\": 17"),
            text.replace("\"format\": 1", "\"format\": 99"),
            text.replace("\"latent\": \"joint\"", "\"latent\": \"jointly\""),
        ] {
            std::fs::write(&json, &broken).unwrap();
            let err = load(&stem, &Expect::default()).unwrap_err();
            one_line_naming(&err, "grasp.json");
        }
        // The architecture in the file differs from the weights: a shape error on the weights.
        std::fs::write(&json, text.replace("\"hidden\": 16", "\"hidden\": 8")).unwrap();
        let err = load(&stem, &Expect::default()).unwrap_err();
        assert!(matches!(err, LoadError::Shape { .. }), "{err}");
        // A description of a far larger model than the weights file holds is refused unbuilt.
        let huge = text
            .replace("\"hidden\": 16", "\"hidden\": 4096")
            .replace("\"layers\": 1", "\"layers\": 64");
        std::fs::write(&json, huge).unwrap();
        let err = load(&stem, &Expect::default()).unwrap_err();
        assert!(matches!(err, LoadError::Shape { .. }), "{err}");
        one_line_naming(&err, "grasp.safetensors");
    }
}
