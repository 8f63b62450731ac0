//! Seeded, resumable training: Adam, a β ramp, per-epoch validation metrics, early stopping and a
//! checkpoint after every epoch.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::time::Instant;

use candle_core::{Tensor, backprop::GradStore};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::batch::Batch;
use crate::config::ModelConfig;
use crate::cvae::{Cvae, Decoded, Noise};
use crate::error::ModelError;
use crate::io::{self, LoadError, ModelInfo, SaveError};
use crate::loss::{LossTerms, loss};
use crate::sample::Sample;

/// Errors of a training run.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// A training config key is out of range.
    #[error("train config: `{key}` = {value} is out of range ({allowed})")]
    Config {
        /// The key.
        key: &'static str,
        /// The value found.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
    /// No training records.
    #[error("train: the training set is empty")]
    EmptyTrainingSet,
    /// The loss became NaN or infinite.
    #[error("train: loss is not finite at epoch {epoch}, step {step}")]
    NotFinite {
        /// Epoch (from 0).
        epoch: usize,
        /// Step within the epoch.
        step: usize,
    },
    /// The model failed on a batch.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A checkpoint could not be written.
    #[error(transparent)]
    Save(#[from] SaveError),
    /// A checkpoint could not be read.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// A tensor operation failed in the optimizer.
    #[error("train: tensor op failed: {0}")]
    Tensor(#[from] candle_core::Error),
}

/// How to train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Most epochs to run.
    pub epochs: usize,
    /// Records per step.
    pub batch_size: usize,
    /// Adam step size.
    pub learning_rate: f64,
    /// KL weight reached at the end of the ramp.
    pub beta_max: f64,
    /// Epochs over which β ramps linearly from 0 to `beta_max`.
    pub beta_ramp_epochs: usize,
    /// Epochs without a better validation loss before stopping.
    pub patience: usize,
    /// Seed of the weights, the shuffling and the latent noise.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            epochs: 60,
            batch_size: 64,
            learning_rate: 1e-3,
            beta_max: 0.01,
            beta_ramp_epochs: 10,
            patience: 8,
            seed: 0,
        }
    }
}

impl TrainConfig {
    /// Checks every key against its range.
    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |key, value: String, allowed| {
            Err(TrainError::Config {
                key,
                value,
                allowed,
            })
        };
        if self.batch_size == 0 {
            return bad("batch_size", self.batch_size.to_string(), "1..");
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return bad(
                "learning_rate",
                self.learning_rate.to_string(),
                "a positive number",
            );
        }
        if !(self.beta_max.is_finite() && self.beta_max >= 0.0) {
            return bad("beta_max", self.beta_max.to_string(), "0 or more");
        }
        if self.patience == 0 {
            return bad("patience", self.patience.to_string(), "1..");
        }
        Ok(())
    }

    /// The KL weight of an epoch (from 0): 0 at the first, `beta_max` from `beta_ramp_epochs` on.
    pub fn beta(&self, epoch: usize) -> f64 {
        if self.beta_ramp_epochs == 0 {
            self.beta_max
        } else {
            self.beta_max * (epoch as f64 / self.beta_ramp_epochs as f64).min(1.0)
        }
    }
}

/// Validation metrics of one epoch (the decoder run on the posterior mean).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Loss terms, mean over the validation records.
    pub loss: LossTerms,
    /// Fraction of the top-k mask points that are true mask points (`mask` mode).
    pub mask_precision: Option<f32>,
    /// Fraction of the true mask points in the top-k (`mask` mode).
    pub mask_recall: Option<f32>,
    /// Distance of the best-ranked palm proposal to the true palm, mm.
    pub palm_position_mm: f32,
    /// Angle between the best-ranked palm proposal and the true palm, degrees.
    pub palm_angle_deg: f32,
    /// Fraction of points whose existence logit has the label's sign.
    pub existence_accuracy: f32,
    /// Position error of the direct T, mm (`direct_t` mode).
    pub transform_position_mm: Option<f32>,
    /// Angle error of the direct T, degrees (`direct_t` mode).
    pub transform_angle_deg: Option<f32>,
}

/// What happened in one epoch.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochReport {
    /// Epoch (from 0).
    pub epoch: usize,
    /// KL weight used.
    pub beta: f64,
    /// Training loss terms, mean over the epoch's steps.
    pub train: LossTerms,
    /// Validation metrics (absent without a validation set).
    pub validation: Option<Metrics>,
    /// Wall time of the epoch, s.
    pub seconds: f64,
    /// Whether the validation loss improved on the best so far.
    pub improved: bool,
}

/// What the progress callback receives.
#[derive(Debug)]
pub enum Event<'a> {
    /// A training step finished.
    Step {
        /// Epoch (from 0).
        epoch: usize,
        /// Step within the epoch.
        step: usize,
        /// Steps in the epoch.
        steps: usize,
        /// The step's loss terms.
        terms: &'a LossTerms,
    },
    /// An epoch finished (and its checkpoint, if any, was written).
    Epoch(&'a EpochReport),
}

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// All configured epochs ran.
    EpochsDone,
    /// The validation loss stalled for `patience` epochs.
    Stalled,
}

/// Adam without weight decay; its moments travel in the checkpoint.
#[derive(Debug)]
struct Adam {
    step: u64,
    moments: BTreeMap<String, (Tensor, Tensor)>,
}

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPSILON: f64 = 1e-8;

impl Adam {
    fn new(model: &Cvae) -> candle_core::Result<Self> {
        let moments = model
            .params()
            .vars()
            .iter()
            .map(|(name, v)| Ok((name.clone(), (v.zeros_like()?, v.zeros_like()?))))
            .collect::<candle_core::Result<_>>()?;
        Ok(Self { step: 0, moments })
    }

    fn apply(&mut self, model: &Cvae, grads: &GradStore, lr: f64) -> candle_core::Result<()> {
        self.step += 1;
        let bc1 = 1.0 - BETA1.powi(self.step as i32);
        let bc2 = 1.0 - BETA2.powi(self.step as i32);
        for (name, var) in model.params().vars() {
            let (Some(g), Some((m, v))) = (grads.get(var), self.moments.get_mut(name)) else {
                continue;
            };
            // A gradient carries the op graph of its step; detached, the moments hold only values.
            let g = g.detach();
            *m = ((&*m * BETA1)? + (&g * (1.0 - BETA1))?)?.detach();
            *v = ((&*v * BETA2)? + (g.sqr()? * (1.0 - BETA2))?)?.detach();
            let denom = ((&*v / bc2)?.sqrt()? + EPSILON)?;
            let update = ((&*m / bc1)? / denom)?;
            var.set(&(var.as_tensor().detach() - (update * lr)?)?.detach())?;
        }
        Ok(())
    }
}

/// The state of a training run; `run` continues it.
#[derive(Debug)]
pub struct Trainer {
    model: Cvae,
    config: TrainConfig,
    adam: Adam,
    rng: ChaCha8Rng,
    epoch: usize,
    best: Option<(usize, f32)>,
    best_weights: BTreeMap<String, Tensor>,
    stalled: usize,
    history: Vec<EpochReport>,
}

/// The description saved beside a checkpoint's tensors.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CheckpointInfo {
    format: u32,
    model: ModelConfig,
    train: TrainConfig,
    epoch: usize,
    adam_step: u64,
    rng_seed: String,
    rng_stream: u64,
    rng_word_pos: String,
    best_epoch: Option<usize>,
    best_loss: Option<f32>,
    stalled: usize,
    history: Vec<EpochReport>,
}

/// The outcome of `run`.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// Why it ended.
    pub stop: StopReason,
    /// Epochs completed in total (resumed ones included).
    pub epochs: usize,
    /// The epoch whose weights the model now holds (the best validated one), if validated.
    pub best_epoch: Option<usize>,
}

fn snapshot(model: &Cvae) -> candle_core::Result<BTreeMap<String, Tensor>> {
    model
        .params()
        .vars()
        .iter()
        .map(|(k, v)| Ok((k.clone(), v.as_tensor().copy()?)))
        .collect()
}

impl Trainer {
    /// A fresh run: weights, shuffling and noise all from `train.seed`.
    pub fn new(model: &ModelConfig, train: &TrainConfig) -> Result<Self, TrainError> {
        train.validate()?;
        let model = Cvae::new(model, train.seed)?;
        let adam = Adam::new(&model)?;
        // The data stream is distinct from the initialisation stream of the same seed.
        let mut rng = ChaCha8Rng::seed_from_u64(train.seed);
        rng.set_stream(1);
        Ok(Self {
            model,
            config: train.clone(),
            adam,
            rng,
            epoch: 0,
            best: None,
            best_weights: BTreeMap::new(),
            stalled: 0,
            history: Vec::new(),
        })
    }

    /// The model being trained (after `run`: the best validated weights).
    pub fn model(&self) -> &Cvae {
        &self.model
    }

    /// The training config.
    pub fn config(&self) -> &TrainConfig {
        &self.config
    }

    /// Sets the most epochs to run (e.g. to extend a resumed run).
    pub fn set_epochs(&mut self, epochs: usize) {
        self.config.epochs = epochs;
    }

    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.epoch
    }

    /// Per-epoch reports so far.
    pub fn history(&self) -> &[EpochReport] {
        &self.history
    }

    /// The description to save with the model for `skill`, with the last epoch's metrics.
    pub fn model_info(&self, skill: &str) -> ModelInfo {
        let mut info = ModelInfo::new(&self.model, skill, self.config.seed);
        info.epochs = self.epoch;
        let best = self
            .best
            .and_then(|(e, _)| self.history.iter().find(|r| r.epoch == e));
        if let Some(report) = best.or(self.history.last()) {
            info.metrics.insert("epoch".into(), report.epoch as f64);
            info.metrics
                .insert("train_loss".into(), f64::from(report.train.total));
            if let Some(v) = &report.validation {
                info.metrics
                    .insert("validation_loss".into(), f64::from(v.loss.reconstruction));
                for (k, x) in [
                    ("mask_precision", v.mask_precision),
                    ("mask_recall", v.mask_recall),
                    ("palm_position_mm", Some(v.palm_position_mm)),
                    ("palm_angle_deg", Some(v.palm_angle_deg)),
                    ("existence_accuracy", Some(v.existence_accuracy)),
                    ("transform_position_mm", v.transform_position_mm),
                    ("transform_angle_deg", v.transform_angle_deg),
                ] {
                    if let Some(x) = x.filter(|x| x.is_finite()) {
                        info.metrics.insert(k.into(), f64::from(x));
                    }
                }
            }
        }
        if let Ok(value) = serde_json::to_value(&self.config) {
            info.extra.insert("train".into(), value);
        }
        info
    }

    /// Trains until `epochs` or a stall, validating on `validation` (may be empty) after each epoch
    /// and writing `checkpoint` (a path stem) after each; `progress` sees every step and epoch.
    pub fn run(
        &mut self,
        train: &[Sample],
        validation: &[Sample],
        checkpoint: Option<&Path>,
        mut progress: impl FnMut(Event<'_>),
    ) -> Result<Outcome, TrainError> {
        if train.is_empty() {
            return Err(TrainError::EmptyTrainingSet);
        }
        let mut stop = StopReason::EpochsDone;
        while self.epoch < self.config.epochs {
            if self.stalled >= self.config.patience {
                stop = StopReason::Stalled;
                break;
            }
            let started = Instant::now();
            let beta = self.config.beta(self.epoch);
            let train_terms = self.train_epoch(train, beta, &mut progress)?;
            let validation = if validation.is_empty() {
                None
            } else {
                Some(evaluate(
                    &self.model,
                    validation,
                    self.config.batch_size,
                    beta,
                )?)
            };
            let improved = match (&validation, self.best) {
                (Some(v), Some((_, best))) => v.loss.reconstruction < best,
                (Some(_), None) => true,
                (None, _) => false,
            };
            if let (true, Some(v)) = (improved, &validation) {
                self.best = Some((self.epoch, v.loss.reconstruction));
                self.best_weights = snapshot(&self.model)?;
                self.stalled = 0;
            } else if validation.is_some() {
                self.stalled += 1;
            }
            let report = EpochReport {
                epoch: self.epoch,
                beta,
                train: train_terms,
                validation,
                seconds: started.elapsed().as_secs_f64(),
                improved,
            };
            self.history.push(report);
            self.epoch += 1;
            if let Some(stem) = checkpoint {
                self.save_checkpoint(stem)?;
            }
            if let Some(report) = self.history.last() {
                progress(Event::Epoch(report));
            }
        }
        if self.stalled >= self.config.patience {
            stop = StopReason::Stalled;
        }
        self.restore_best()?;
        Ok(Outcome {
            stop,
            epochs: self.epoch,
            best_epoch: self.best.map(|(e, _)| e),
        })
    }

    fn restore_best(&self) -> Result<(), TrainError> {
        for (name, var) in self.model.params().vars() {
            if let Some(t) = self.best_weights.get(name) {
                var.set(t)?;
            }
        }
        Ok(())
    }

    fn train_epoch(
        &mut self,
        train: &[Sample],
        beta: f64,
        progress: &mut impl FnMut(Event<'_>),
    ) -> Result<LossTerms, TrainError> {
        let mut order: Vec<usize> = (0..train.len()).collect();
        order.shuffle(&mut self.rng);
        let steps = order.len().div_ceil(self.config.batch_size);
        let mut sum = TermSum::default();
        for (step, chunk) in order.chunks(self.config.batch_size).enumerate() {
            let samples: Vec<&Sample> = chunk.iter().map(|&i| &train[i]).collect();
            let batch = Batch::new(&samples, self.model.config())?;
            let forward = self.model.forward(&batch, Noise::Sample(&mut self.rng))?;
            let (total, terms) = loss(&forward, &batch, beta)?;
            if !terms.total.is_finite() {
                return Err(TrainError::NotFinite {
                    epoch: self.epoch,
                    step,
                });
            }
            let grads = total.backward()?;
            self.adam
                .apply(&self.model, &grads, self.config.learning_rate)?;
            sum.add(&terms, samples.len());
            progress(Event::Step {
                epoch: self.epoch,
                step,
                steps,
                terms: &terms,
            });
        }
        Ok(sum.mean())
    }

    /// Writes weights, optimizer moments, best weights (`stem.safetensors`) and the run's state
    /// (`stem.json`: epoch, RNG position, history) so that `resume` continues exactly.
    pub fn save_checkpoint(&self, stem: &Path) -> Result<(), TrainError> {
        let (weights, json) = io::paths(stem);
        let mut tensors = BTreeMap::new();
        for (name, var) in self.model.params().vars() {
            tensors.insert(format!("weight.{name}"), var.as_tensor().clone());
        }
        for (name, (m, v)) in &self.adam.moments {
            tensors.insert(format!("adam_m.{name}"), m.clone());
            tensors.insert(format!("adam_v.{name}"), v.clone());
        }
        for (name, t) in &self.best_weights {
            tensors.insert(format!("best.{name}"), t.clone());
        }
        io::write_atomic(&weights, &io::encode_tensors(&tensors, &weights)?)?;
        let info = CheckpointInfo {
            format: io::FORMAT_VERSION,
            model: self.model.config().clone(),
            train: self.config.clone(),
            epoch: self.epoch,
            adam_step: self.adam.step,
            rng_seed: self
                .rng
                .get_seed()
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect(),
            rng_stream: self.rng.get_stream(),
            rng_word_pos: self.rng.get_word_pos().to_string(),
            best_epoch: self.best.map(|b| b.0),
            best_loss: self.best.map(|b| b.1),
            stalled: self.stalled,
            history: self.history.clone(),
        };
        let text = serde_json::to_string_pretty(&info).map_err(|source| SaveError::Json {
            path: json.clone(),
            source,
        })?;
        io::write_atomic(&json, text.as_bytes())?;
        Ok(())
    }

    /// Continues a run from the checkpoint at `stem`, exactly where it stopped.
    pub fn resume(stem: &Path) -> Result<Self, TrainError> {
        let (weights, json) = io::paths(stem);
        let text = std::fs::read_to_string(&json).map_err(|source| LoadError::Read {
            path: json.clone(),
            source,
        })?;
        let info: CheckpointInfo =
            serde_json::from_str(&text).map_err(|source| LoadError::Json {
                path: json.clone(),
                source,
            })?;
        let bad = |key: &'static str, found: String| LoadError::Mismatch {
            path: json.clone(),
            key,
            found,
            expected: "a checkpoint written by this build".into(),
        };
        if info.format != io::FORMAT_VERSION {
            return Err(LoadError::Format {
                path: json.clone(),
                found: info.format,
            }
            .into());
        }
        let mut seed = [0u8; 32];
        let hex = info.rng_seed.as_bytes();
        if hex.len() != 64 {
            return Err(bad("rng_seed", info.rng_seed.clone()).into());
        }
        for (i, byte) in seed.iter_mut().enumerate() {
            let pair = std::str::from_utf8(&hex[2 * i..2 * i + 2]).ok();
            *byte = pair
                .and_then(|p| u8::from_str_radix(p, 16).ok())
                .ok_or_else(|| bad("rng_seed", info.rng_seed.clone()))?;
        }
        let word_pos: u128 = info
            .rng_word_pos
            .parse()
            .map_err(|_| bad("rng_word_pos", info.rng_word_pos.clone()))?;
        let bytes = std::fs::read(&weights).map_err(|source| LoadError::Read {
            path: weights.clone(),
            source,
        })?;
        let tensors = io::decode_tensors(&bytes, &weights)?;
        let part = |prefix: &str| -> HashMap<String, Tensor> {
            tensors
                .iter()
                .filter_map(|(k, t)| k.strip_prefix(prefix).map(|n| (n.to_owned(), t.clone())))
                .collect()
        };
        // The weights are checked against the described shapes before the model is built, so
        // that a crafted description cannot make training allocate more than the file holds
        // (hardening 2, finding 7).
        let shapes = Cvae::parameter_shapes(&info.model).map_err(|source| LoadError::Build {
            path: weights.clone(),
            source,
        })?;
        let own = part("weight.");
        io::check_shapes(&shapes, &own, &weights, &info.model)?;
        let mut trainer = Self::new(&info.model, &info.train)?;
        io::assign(&trainer.model, &own, &weights)?;
        let (m, v) = (part("adam_m."), part("adam_v."));
        for (name, (mm, vv)) in trainer.adam.moments.iter_mut() {
            match (m.get(name), v.get(name)) {
                (Some(a), Some(b)) if a.dims() == mm.dims() && b.dims() == vv.dims() => {
                    *mm = a.clone();
                    *vv = b.clone();
                }
                _ => {
                    return Err(LoadError::MissingTensor {
                        path: weights.clone(),
                        name: format!("adam_m/v.{name}"),
                    }
                    .into());
                }
            }
        }
        trainer.adam.step = info.adam_step;
        let best = part("best.");
        if info.best_epoch.is_some() {
            let probe = Cvae::new(&info.model, info.train.seed)?;
            io::assign(&probe, &best, &weights)?;
        }
        trainer.best_weights = best.into_iter().collect();
        let mut rng = ChaCha8Rng::from_seed(seed);
        rng.set_stream(info.rng_stream);
        rng.set_word_pos(word_pos);
        trainer.rng = rng;
        trainer.epoch = info.epoch;
        trainer.best = info.best_epoch.zip(info.best_loss);
        trainer.stalled = info.stalled;
        trainer.history = info.history;
        Ok(trainer)
    }
}

#[derive(Default)]
struct TermSum {
    sum: [f64; 8],
    count: usize,
}

impl TermSum {
    fn add(&mut self, t: &LossTerms, weight: usize) {
        let v = [
            t.total,
            t.kl,
            t.mask,
            t.palm_position,
            t.palm_rotation,
            t.transform,
            t.existence,
            t.reconstruction,
        ];
        for (s, x) in self.sum.iter_mut().zip(v) {
            *s += f64::from(x) * weight as f64;
        }
        self.count += weight;
    }

    fn mean(&self) -> LossTerms {
        let n = self.count.max(1) as f64;
        let m = self.sum.map(|s| (s / n) as f32);
        LossTerms {
            total: m[0],
            kl: m[1],
            mask: m[2],
            palm_position: m[3],
            palm_rotation: m[4],
            transform: m[5],
            existence: m[6],
            reconstruction: m[7],
        }
    }
}

#[derive(Default)]
struct MetricSum {
    precision: f64,
    recall: f64,
    masks: usize,
    position_mm: f64,
    angle_deg: f64,
    palms: usize,
    existence_right: usize,
    existence_total: usize,
    t_position_mm: f64,
    t_angle_deg: f64,
    transforms: usize,
}

/// Angle between two quaternions (the first normalised here), degrees.
fn angle_deg(q: &[f32], t: &[f32]) -> f64 {
    let norm = q
        .iter()
        .map(|v| f64::from(*v).powi(2))
        .sum::<f64>()
        .sqrt()
        .max(1e-12);
    let dot: f64 = q
        .iter()
        .zip(t)
        .map(|(a, b)| f64::from(*a) * f64::from(*b))
        .sum::<f64>()
        / norm;
    2.0 * dot.abs().min(1.0).acos().to_degrees()
}

/// Validation loss and metrics of `model` on `samples`, decoding the posterior mean.
pub fn evaluate(
    model: &Cvae,
    samples: &[Sample],
    batch_size: usize,
    beta: f64,
) -> Result<Metrics, ModelError> {
    let config = model.config();
    let scale = f64::from(config.length_scale_m);
    let mut terms = TermSum::default();
    let mut m = MetricSum::default();
    for chunk in samples.chunks(batch_size.max(1)) {
        let refs: Vec<&Sample> = chunk.iter().collect();
        let batch = Batch::new(&refs, config)?;
        let forward = model.forward(&batch, Noise::Mean)?;
        let (_, t) = loss(&forward, &batch, beta)?;
        terms.add(&t, chunk.len());
        accumulate(&forward.decoded, &batch, config, scale, &mut m)?;
    }
    let avg = |s: f64, n: usize| (s / n.max(1) as f64) as f32;
    Ok(Metrics {
        loss: terms.mean(),
        mask_precision: (m.masks > 0).then(|| avg(m.precision, m.masks)),
        mask_recall: (m.masks > 0).then(|| avg(m.recall, m.masks)),
        palm_position_mm: avg(m.position_mm, m.palms),
        palm_angle_deg: avg(m.angle_deg, m.palms),
        existence_accuracy: avg(m.existence_right as f64, m.existence_total),
        transform_position_mm: (m.transforms > 0).then(|| avg(m.t_position_mm, m.transforms)),
        transform_angle_deg: (m.transforms > 0).then(|| avg(m.t_angle_deg, m.transforms)),
    })
}

fn accumulate(
    d: &Decoded,
    batch: &Batch,
    config: &ModelConfig,
    scale: f64,
    m: &mut MetricSum,
) -> Result<(), ModelError> {
    let n = batch.points;
    let mask = d
        .mask_logits
        .as_ref()
        .map(|t| t.to_vec2::<f32>())
        .transpose()?;
    let transform = d
        .transform
        .as_ref()
        .map(|t| t.to_vec2::<f32>())
        .transpose()?;
    let existence = d.existence_logits.flatten_all()?.to_vec1::<f32>()?;
    let palms = d.palms.flatten_all()?.to_vec1::<f32>()?;
    let target_t = batch.targets.transform.to_vec2::<f32>()?;
    for (b, host) in batch.targets.host.iter().enumerate() {
        if let Some(mask) = &mask {
            let top = crate::sample::top_k_indices(&mask[b], config.mask_top_k);
            let hits = top.iter().filter(|&&i| host.mask[i]).count() as f64;
            let truth = host.mask.iter().filter(|x| **x).count();
            m.precision += hits / top.len().max(1) as f64;
            m.recall += if truth == 0 { 1.0 } else { hits / truth as f64 };
            m.masks += 1;
        }
        if let Some(t) = &transform {
            let dp: f64 = (0..3)
                .map(|a| (f64::from(t[b][a] - target_t[b][a]) * scale).powi(2))
                .sum();
            m.t_position_mm += dp.sqrt() * 1000.0;
            m.t_angle_deg += angle_deg(&t[b][3..7], &target_t[b][3..7]);
            m.transforms += 1;
        }
        let c = host.centroid;
        for side in 0..2 {
            let Some(truth) = host.palms[side] else {
                continue;
            };
            let logit = |i: usize| existence[(b * n + i) * 2 + side];
            let best = (0..n)
                .max_by(|&i, &j| logit(i).total_cmp(&logit(j)).then(j.cmp(&i)))
                .unwrap_or(0);
            let at = ((b * n + best) * 2 + side) * 7;
            let p = &palms[at..at + 7];
            let dp: f64 = (0..3)
                .map(|a| (f64::from(p[a]) * scale + f64::from(c[a]) - f64::from(truth[a])).powi(2))
                .sum();
            m.position_mm += dp.sqrt() * 1000.0;
            m.angle_deg += angle_deg(&p[3..7], &truth[3..7]);
            m.palms += 1;
            for i in 0..n {
                m.existence_right += usize::from((logit(i) > 0.0) == host.existence[side][i]);
                m.existence_total += 1;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{Expect, load, save};
    use crate::synthetic::cuboid_dataset;
    use crate::test_support::{all_variants, tiny_config};

    fn weights(model: &Cvae) -> Vec<f32> {
        model
            .params()
            .vars()
            .values()
            .flat_map(|v| v.flatten_all().unwrap().to_vec1::<f32>().unwrap())
            .collect()
    }

    fn tiny_train() -> TrainConfig {
        TrainConfig {
            epochs: 2,
            batch_size: 16,
            beta_ramp_epochs: 2,
            seed: 3,
            ..TrainConfig::default()
        }
    }

    #[test]
    fn a_short_run_lowers_the_loss_and_writes_a_loadable_model() {
        let config = tiny_config();
        let train = cuboid_dataset(200, 32, 11);
        let validation = cuboid_dataset(40, 32, 12);
        let mut trainer = Trainer::new(&config, &tiny_train()).unwrap();
        let before = evaluate(trainer.model(), &train, 64, 0.0)
            .unwrap()
            .loss
            .reconstruction;
        let (mut steps, mut epochs) = (0, 0);
        let outcome = trainer
            .run(&train, &validation, None, |e| match e {
                Event::Step { .. } => steps += 1,
                Event::Epoch(report) => {
                    epochs += 1;
                    assert!(report.validation.as_ref().unwrap().mask_precision.is_some());
                }
            })
            .unwrap();
        assert_eq!((steps, epochs), (2 * 13, 2));
        assert_eq!(outcome.epochs, 2);
        let after = evaluate(trainer.model(), &train, 64, 0.0)
            .unwrap()
            .loss
            .reconstruction;
        assert!(after < 0.9 * before, "loss {before} → {after}");

        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("grasp");
        save(trainer.model(), &trainer.model_info("grasp"), &stem).unwrap();
        let (loaded, info) = load(
            &stem,
            &Expect {
                skill: Some("grasp".into()),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(info.epochs, 2);
        assert!(info.metrics.contains_key("mask_precision"));
        assert_eq!(weights(&loaded), weights(trainer.model()));
    }

    #[test]
    fn every_variant_trains_a_step_saves_and_loads() {
        let data = cuboid_dataset(6, 32, 2);
        let dir = tempfile::tempdir().unwrap();
        for config in all_variants() {
            let train = TrainConfig {
                epochs: 1,
                batch_size: 4,
                ..tiny_train()
            };
            let mut trainer = Trainer::new(&config, &train).unwrap();
            let initial = weights(trainer.model());
            trainer.run(&data, &data[..2], None, |_| {}).unwrap();
            let name = config.variant_name();
            assert_ne!(weights(trainer.model()), initial, "{name} did not change");
            let stem = dir.path().join(name.replace('/', "_"));
            save(trainer.model(), &trainer.model_info("grasp"), &stem).unwrap();
            let expect = Expect {
                latent: Some(config.latent),
                subgoal: Some(config.subgoal),
                encoder: Some(config.encoder),
                ..Default::default()
            };
            let (loaded, _) = load(&stem, &expect).unwrap();
            let z = vec![0.3; 2 * loaded.latent_width()];
            assert_eq!(
                loaded.infer_with_latents(&data[0].points, &z).unwrap(),
                trainer
                    .model()
                    .infer_with_latents(&data[0].points, &z)
                    .unwrap(),
                "{name}"
            );
        }
    }

    #[test]
    fn the_same_seed_trains_to_the_same_weights() {
        let data = cuboid_dataset(40, 32, 2);
        let run = || {
            let mut t = Trainer::new(&tiny_config(), &tiny_train()).unwrap();
            t.run(&data, &data[..8], None, |_| {}).unwrap();
            weights(t.model())
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn a_resumed_run_continues_exactly() {
        let data = cuboid_dataset(40, 32, 2);
        let validation = cuboid_dataset(8, 32, 3);
        let config = TrainConfig {
            epochs: 3,
            ..tiny_train()
        };
        let mut straight = Trainer::new(&tiny_config(), &config).unwrap();
        straight.run(&data, &validation, None, |_| {}).unwrap();

        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("checkpoint");
        let mut first = Trainer::new(
            &tiny_config(),
            &TrainConfig {
                epochs: 1,
                ..config.clone()
            },
        )
        .unwrap();
        first.run(&data, &validation, Some(&stem), |_| {}).unwrap();
        drop(first);
        let mut resumed = Trainer::resume(&stem).unwrap();
        assert_eq!(resumed.epoch(), 1);
        resumed.set_epochs(3);
        resumed
            .run(&data, &validation, Some(&stem), |_| {})
            .unwrap();
        assert_eq!(weights(resumed.model()), weights(straight.model()));
        let timeless = |h: &[EpochReport]| {
            h.iter()
                .map(|r| EpochReport {
                    seconds: 0.0,
                    ..r.clone()
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(timeless(resumed.history()), timeless(straight.history()));
    }

    #[test]
    fn optimizer_moments_hold_no_op_graph() {
        // Regression: moments built from undetached gradients chained every step's graph and
        // grew a 5 000-record run to 24 GB.
        let data = cuboid_dataset(8, 32, 2);
        let mut trainer = Trainer::new(
            &tiny_config(),
            &TrainConfig {
                epochs: 1,
                batch_size: 4,
                ..tiny_train()
            },
        )
        .unwrap();
        trainer.run(&data, &[], None, |_| {}).unwrap();
        for (m, v) in trainer.adam.moments.values() {
            assert!(!m.track_op() && !v.track_op());
        }
    }

    #[test]
    fn a_checkpoint_beside_a_model_of_the_same_stem_does_not_overwrite_it() {
        let (weights, json) = crate::io::paths(Path::new("run/grasp.checkpoint"));
        assert_eq!(weights, Path::new("run/grasp.checkpoint.safetensors"));
        assert_eq!(json, Path::new("run/grasp.checkpoint.json"));
    }

    #[test]
    fn a_stalled_validation_loss_stops_the_run() {
        let data = cuboid_dataset(16, 32, 2);
        // A step size below every weight's resolution: the weights, and so the loss, never change.
        let config = TrainConfig {
            epochs: 20,
            patience: 2,
            learning_rate: 1e-30,
            ..tiny_train()
        };
        let mut trainer = Trainer::new(&tiny_config(), &config).unwrap();
        let outcome = trainer.run(&data, &data[..4], None, |_| {}).unwrap();
        assert_eq!(outcome.stop, StopReason::Stalled);
        assert_eq!(outcome.epochs, 3);
        assert_eq!(outcome.best_epoch, Some(0));
    }

    /// Hardening 2, finding 7: `rpo train --resume` built the model a checkpoint's JSON
    /// described before it looked at the weights; a crafted description (hidden 4096, 64
    /// layers, the weights of a tiny model) aborted on a 2.9 GB allocation.
    #[test]
    fn a_checkpoint_describing_a_huge_model_is_refused_before_it_is_built() {
        let dir = tempfile::tempdir().unwrap();
        let stem = dir.path().join("checkpoint");
        let data = cuboid_dataset(8, 32, 2);
        let config = TrainConfig {
            epochs: 1,
            ..tiny_train()
        };
        let mut t = Trainer::new(&tiny_config(), &config).unwrap();
        t.run(&data, &data[..4], Some(&stem), |_| {}).unwrap();
        let (_, json) = io::paths(&stem);
        let text = std::fs::read_to_string(&json).unwrap();
        let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        doc["model"]["hidden"] = 4096.into();
        doc["model"]["layers"] = 64.into();
        std::fs::write(&json, doc.to_string()).unwrap();
        match Trainer::resume(&stem) {
            Err(TrainError::Load(e)) => assert!(!e.to_string().is_empty()),
            Err(e) => panic!("refused, but not as a bad checkpoint: {e}"),
            Ok(_) => panic!("a checkpoint of other shapes was resumed"),
        }
    }

    #[test]
    fn beta_ramps_from_zero_and_bad_keys_are_named() {
        let c = TrainConfig {
            beta_max: 0.5,
            beta_ramp_epochs: 4,
            ..TrainConfig::default()
        };
        assert_eq!(c.beta(0), 0.0);
        assert_eq!(c.beta(2), 0.25);
        assert_eq!(c.beta(9), 0.5);
        let err = TrainConfig {
            batch_size: 0,
            ..TrainConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(err.to_string().contains("`batch_size`"));
        assert!(serde_json::from_str::<TrainConfig>(r#"{"epoch": 3}"#).is_err());
        assert!(Trainer::resume(Path::new("/nonexistent/checkpoint")).is_err());
    }
}
