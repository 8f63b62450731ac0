//! Training the learned samplers (`docs/architecture.md` §8): `rpo train --skill S --data DIR
//! --out MODEL`.
//!
//! Reads an `rpo datagen` dataset ([`data`]), validates on object sizes held out of training
//! (`dataset::split::is_validation_size`, or a separate `--validation` dataset), trains the
//! `model` crate's CVAE with its seeded, resumable [`Trainer`] and writes `MODEL.safetensors`,
//! `MODEL.json` (architecture, variant, points, dataset manifest hash, seed, epochs, final
//! metrics, timings, the per-epoch history) and the learning curve `MODEL.png` ([`curve`]).
//! After every epoch the run's state is checkpointed to `MODEL.checkpoint.*`; `--resume`
//! continues an interrupted run exactly where it stopped.
//!
//! One model per skill family: `grasp`, and `pull` and `push` trained on the right arm's data
//! (`pull_right`, `push_right`); the learned sampler serves the left arm by mirroring the cloud
//! in y. The same seed on one thread (`RAYON_NUM_THREADS=1`) gives the same weights.

pub mod curve;
pub mod data;

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use model::io::{self, ModelInfo};
use model::train::{EpochReport, Event, Outcome, StopReason, TrainConfig, TrainError, Trainer};
use model::{EncoderKind, LatentMode, LossTerms, ModelConfig, SubgoalMode};
use serde::{Deserialize, Serialize};
use serde_json::json;
use shared_types::InputError;
use shared_types::messages::SkillKind;
use thiserror::Error;

/// Why a training run stopped without a model.
#[derive(Debug, Error)]
pub enum TrainingError {
    /// A bad argument, dataset or checkpoint (exit code 2 in `rpo`).
    #[error("{0}")]
    Input(#[from] InputError),
    /// Training itself failed.
    #[error("training: {0}")]
    Train(#[source] TrainError),
    /// The model could not be written.
    #[error("writing the model: {0}")]
    Save(#[from] io::SaveError),
    /// The learning curve could not be drawn.
    #[error(transparent)]
    Curve(#[from] report::chart::ChartError),
    /// The run's description could not be written as JSON.
    #[error("writing the run info: {0}")]
    Json(#[from] serde_json::Error),
}

/// What training functions return.
pub type Result<T, E = TrainingError> = std::result::Result<T, E>;

/// Bad input (exit code 2 in `rpo`).
fn input(msg: impl Into<String>) -> TrainingError {
    TrainingError::Input(InputError::new(msg))
}

use data::{Source, SplitData};

/// Arguments of `rpo train`.
#[derive(Debug, Clone, clap::Args)]
pub struct TrainArgs {
    /// Skill: grasp, pull_right or push_right (the left arm's pull and push are served by
    /// mirroring the right arm's model in y).
    #[arg(long)]
    pub skill: String,
    /// Dataset directory written by `rpo datagen` (data.npz + manifest.json).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// A separate validation dataset (e.g. `rpo datagen --split test`); its object sizes are
    /// left out of training. Default: the validation sizes of `--data`.
    #[arg(long, value_name = "DIR")]
    pub validation: Option<PathBuf>,
    /// Model stem: writes MODEL.safetensors, MODEL.json and MODEL.png, and checkpoints to
    /// MODEL.checkpoint.safetensors / .json after every epoch.
    #[arg(long, value_name = "MODEL")]
    pub out: PathBuf,
    /// Variant as latent/subgoal/encoder: latent joint, conditional or independent; subgoal
    /// mask or direct_t; encoder gat or pointnet2. Default: joint/mask/gat for grasp,
    /// joint/direct_t/gat for pull and push (a mask says nothing about an SE(2) move).
    #[arg(long)]
    pub variant: Option<String>,
    /// Most epochs (default 60; with --resume: the resumed run's, or this many in all).
    #[arg(long)]
    pub epochs: Option<usize>,
    /// Seed of the weights, the shuffling and the latent noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Records per training step.
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    /// Epochs without a better validation loss before stopping.
    #[arg(long, default_value_t = 8)]
    pub patience: usize,
    /// Adam step size.
    #[arg(long, default_value_t = 1e-3)]
    pub learning_rate: f64,
    /// KL weight at the end of its ramp.
    #[arg(long, default_value_t = 0.01)]
    pub beta: f64,
    /// Width of the per-point features.
    #[arg(long, default_value_t = 64)]
    pub hidden: usize,
    /// Message-passing layers per stack.
    #[arg(long, default_value_t = 2)]
    pub layers: usize,
    /// Dimension of each latent variable.
    #[arg(long, default_value_t = 16)]
    pub latent_dim: usize,
    /// Continue the run checkpointed at MODEL.checkpoint (the architecture and training
    /// settings are the checkpoint's; only --epochs may change).
    #[arg(long)]
    pub resume: bool,
}

/// Default most epochs of a fresh run.
pub const DEFAULT_EPOCHS: usize = 60;

/// The name a skill's model is saved and looked up under: one model per skill family.
pub fn model_skill(skill: SkillKind) -> &'static str {
    skill.family()
}

/// What a run needs to know on `--resume` that the checkpoint does not hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunInfo {
    skill: String,
    data_hash: String,
    validation_hash: Option<String>,
}

/// `MODEL.checkpoint`: the checkpoint's stem.
pub fn checkpoint_stem(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".checkpoint");
    PathBuf::from(s)
}

fn run_info_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".checkpoint.run.json");
    PathBuf::from(s)
}

/// `MODEL.png`: the learning curve.
pub fn curve_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".png");
    PathBuf::from(s)
}

/// Parses `latent/subgoal/encoder`.
pub fn parse_variant(text: &str) -> Result<(LatentMode, SubgoalMode, EncoderKind)> {
    let parts: Vec<&str> = text.split('/').collect();
    let bad = || {
        input(format!(
            "--variant {text:?}: expected latent/subgoal/encoder, e.g. joint/mask/gat \
             (latent: joint, conditional, independent; subgoal: mask, direct_t; encoder: gat, pointnet2)"
        ))
    };
    let [latent, subgoal, encoder] = parts[..] else {
        return Err(bad());
    };
    let parse = |s: &str| serde_json::Value::String(s.to_owned());
    Ok((
        serde_json::from_value(parse(latent)).map_err(|_| bad())?,
        serde_json::from_value(parse(subgoal)).map_err(|_| bad())?,
        serde_json::from_value(parse(encoder)).map_err(|_| bad())?,
    ))
}

/// The skill of `--skill`, refusing the left arm's (served by mirroring).
fn parse_skill(name: &str) -> Result<SkillKind> {
    let skill = SkillKind::from_name(name).ok_or_else(|| {
        input(format!(
            "--skill {name:?}: unknown skill (grasp, pull_right or push_right)"
        ))
    })?;
    match skill {
        SkillKind::PullLeft | SkillKind::PushLeft => Err(input(format!(
            "--skill {name}: the left arm is served by mirroring the right arm's model in y; \
             train {} instead",
            name.replace("left", "right")
        ))),
        _ => Ok(skill),
    }
}

/// The architecture of a fresh run.
fn model_config(args: &TrainArgs, skill: SkillKind, points: usize) -> Result<ModelConfig> {
    let pull_or_push = skill != SkillKind::Grasp;
    let (latent, subgoal, encoder) = match &args.variant {
        Some(v) => parse_variant(v)?,
        None if pull_or_push => (LatentMode::Joint, SubgoalMode::DirectT, EncoderKind::Gat),
        None => (LatentMode::Joint, SubgoalMode::Mask, EncoderKind::Gat),
    };
    if pull_or_push && subgoal == SubgoalMode::Mask {
        return Err(input(format!(
            "--variant: a {} model predicts T directly (subgoal direct_t); the table-contact \
             mask of an SE(2) move is the face the object already rests on",
            model_skill(skill)
        )));
    }
    let defaults = ModelConfig::default();
    let config = ModelConfig {
        num_points: points,
        hidden: args.hidden,
        layers: args.layers,
        latent_dim: args.latent_dim,
        latent,
        subgoal,
        encoder,
        knn_k: defaults.knn_k.min(points),
        contact_points: defaults.contact_points.min(points),
        mask_top_k: defaults.mask_top_k.min(points),
        ..defaults
    };
    config
        .validate()
        .map_err(|e| input(format!("model: {e}")))?;
    Ok(config)
}

/// The trainer of this invocation: resumed from the checkpoint, or fresh.
fn trainer(args: &TrainArgs, skill: SkillKind, run: &RunInfo, points: usize) -> Result<Trainer> {
    let stem = checkpoint_stem(&args.out);
    let (weights, json) = io::paths(&stem);
    if args.resume {
        if !json.exists() {
            return Err(input(format!(
                "--resume: no checkpoint at {} (start the run without --resume)",
                json.display()
            )));
        }
        check_run_info(args, run)?;
        let mut trainer = Trainer::resume(&stem).map_err(|e| input(format!("--resume: {e}")))?;
        if trainer.model().config().num_points != points {
            return Err(input(format!(
                "--resume: {} takes {} points, --data has {points}",
                json.display(),
                trainer.model().config().num_points
            )));
        }
        if let Some(e) = args.epochs {
            trainer.set_epochs(e);
        }
        return Ok(trainer);
    }
    if json.exists() || weights.exists() {
        return Err(input(format!(
            "{} exists: pass --resume to continue that run, or remove {} and {} to start anew",
            json.display(),
            json.display(),
            weights.display()
        )));
    }
    let config = model_config(args, skill, points)?;
    let train = TrainConfig {
        epochs: args.epochs.unwrap_or(DEFAULT_EPOCHS),
        batch_size: args.batch,
        learning_rate: args.learning_rate,
        beta_max: args.beta,
        patience: args.patience,
        seed: args.seed,
        ..TrainConfig::default()
    };
    train.validate().map_err(|e| input(e.to_string()))?;
    let trainer = Trainer::new(&config, &train).map_err(|e| input(e.to_string()))?;
    let text = serde_json::to_string_pretty(run)?;
    let path = run_info_path(&args.out);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| input(format!("--out {}: {e}", args.out.display())))?;
    }
    std::fs::write(&path, text)
        .map_err(|e| input(format!("--out {}: cannot write: {e}", path.display())))?;
    Ok(trainer)
}

/// Refuses to resume a run on other data than it started on.
fn check_run_info(args: &TrainArgs, run: &RunInfo) -> Result<()> {
    let path = run_info_path(&args.out);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| input(format!("--resume: {}: {e}", path.display())))?;
    let started: RunInfo = serde_json::from_str(&text).map_err(|e| {
        input(format!(
            "--resume: {}: not a run description: {e}",
            path.display()
        ))
    })?;
    if started.skill != run.skill {
        return Err(input(format!(
            "--resume: the checkpoint trains {}, --skill is {}",
            started.skill, run.skill
        )));
    }
    if started.data_hash != run.data_hash || started.validation_hash != run.validation_hash {
        return Err(input(format!(
            "--resume: the checkpoint was trained on dataset {} (validation {:?}), --data {} is {} (validation {:?})",
            started.data_hash,
            started.validation_hash,
            args.data.display(),
            run.data_hash,
            run.validation_hash
        )));
    }
    Ok(())
}

/// `rpo train`.
pub fn run(args: &TrainArgs) -> Result<()> {
    let skill = parse_skill(&args.skill)?;
    let data = Source::read(&args.data, skill).map_err(|e| input(e.to_string()))?;
    let validation = args
        .validation
        .as_deref()
        .map(|dir| Source::read(dir, skill))
        .transpose()
        .map_err(|e| input(e.to_string()))?;
    let split = data::split(&data, validation.as_ref()).map_err(|e| input(e.to_string()))?;
    let run_info = RunInfo {
        skill: skill.name().into(),
        data_hash: data.manifest.hash.clone(),
        validation_hash: validation.as_ref().map(|v| v.manifest.hash.clone()),
    };
    let mut trainer = trainer(args, skill, &run_info, data.points())?;
    let config = trainer.model().config().clone();
    eprintln!(
        "train {} ({}, {} parameters, {} points): {} records of {} object sizes, validating on {} \
         records of {} other sizes; {} thread(s); checkpoint {}.*",
        model_skill(skill),
        config.variant_name(),
        trainer.model().params().count(),
        config.num_points,
        split.counts.train_records,
        split.counts.train_sizes,
        split.counts.validation_records,
        split.counts.validation_sizes,
        rayon::current_num_threads(),
        checkpoint_stem(&args.out).display()
    );
    if split.validation.is_empty() {
        eprintln!(
            "warning: no validation records (the data holds no validation size): no early stop, the last epoch's weights are kept"
        );
    }
    let resumed_at = trainer.epoch();
    let mut progress = Progress::new(split.counts.train_records, trainer.config().epochs);
    let outcome = trainer
        .run(
            &split.train,
            &split.validation,
            Some(&checkpoint_stem(&args.out)),
            |e| progress.on(e),
        )
        .map_err(|e| match e {
            TrainError::Load(_) | TrainError::Config { .. } => input(e.to_string()),
            e => TrainingError::Train(e),
        })?;
    progress.finish();
    let info = model_info(
        &trainer,
        skill,
        &data,
        validation.as_ref(),
        &split,
        &outcome,
        &progress.timing(resumed_at, trainer.history()),
    );
    io::save(trainer.model(), &info, &args.out)?;
    let png = curve_path(&args.out);
    curve::draw(&png, trainer.history(), outcome.best_epoch)?;
    let (weights, json) = io::paths(&args.out);
    println!(
        "{} {}: {} epochs ({}), kept epoch {} -> {}, {}, {}",
        model_skill(skill),
        config.variant_name(),
        outcome.epochs,
        match outcome.stop {
            StopReason::EpochsDone => "all run",
            StopReason::Stalled => "validation loss stalled",
        },
        // Counted from 1 here as in the progress lines (the JSON counts from 0).
        outcome
            .best_epoch
            .map_or("(the last)".to_string(), |e| (e + 1).to_string()),
        weights.display(),
        json.display(),
        png.display()
    );
    Ok(())
}

/// Training speed over the epochs this process ran.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timing {
    /// Mean wall time of an epoch, validation included (s).
    pub seconds_per_epoch: f64,
    /// Training records per second of training steps.
    pub records_per_s: f64,
    /// Threads of the tensor kernels' pool.
    pub threads: usize,
    /// Epochs this process ran (a resumed run counts only its own).
    pub epochs_timed: usize,
}

/// The description saved beside the weights.
fn model_info(
    trainer: &Trainer,
    skill: SkillKind,
    data: &Source,
    validation: Option<&Source>,
    split: &SplitData,
    outcome: &Outcome,
    timing: &Timing,
) -> ModelInfo {
    let mut info = trainer.model_info(model_skill(skill));
    let dataset = |s: &Source| {
        json!({
            "dir": s.dir.display().to_string(),
            "manifest_hash": s.manifest.hash,
            "skill": s.manifest.skill.name(),
            "split": s.manifest.split,
            "seed": s.manifest.seed,
            "records": s.records.len(),
        })
    };
    let extra = &mut info.extra;
    extra.insert("trained_skill".into(), json!(skill.name()));
    extra.insert(
        "variant".into(),
        json!(trainer.model().config().variant_name()),
    );
    extra.insert("dataset".into(), dataset(data));
    if let Some(v) = validation {
        extra.insert("validation_dataset".into(), dataset(v));
    }
    extra.insert("split".into(), json!(split.counts));
    extra.insert("stop".into(), json!(outcome.stop));
    extra.insert("best_epoch".into(), json!(outcome.best_epoch));
    extra.insert("timing".into(), json!(timing));
    extra.insert("history".into(), json!(trainer.history()));
    info.metrics
        .insert("seconds_per_epoch".into(), timing.seconds_per_epoch);
    info.metrics
        .insert("records_per_s".into(), timing.records_per_s);
    info
}

/// The progress bar over one epoch's steps, and a line per epoch.
struct Progress {
    bar: ProgressBar,
    records: usize,
    epochs: usize,
    epoch_started: Instant,
    last_step: Instant,
    train_seconds: f64,
    records_trained: usize,
}

impl Progress {
    fn new(records: usize, epochs: usize) -> Progress {
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {bar:25} {pos}/{len} steps {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        let now = Instant::now();
        Progress {
            bar,
            records,
            epochs,
            epoch_started: now,
            last_step: now,
            train_seconds: 0.0,
            records_trained: 0,
        }
    }

    fn on(&mut self, event: Event<'_>) {
        match event {
            Event::Step {
                epoch,
                step,
                steps,
                terms,
            } => {
                if step == 0 {
                    self.bar.set_length(steps as u64);
                    self.bar.set_position(0);
                    self.bar
                        .set_prefix(format!("epoch {}/{}", epoch + 1, self.epochs));
                }
                self.bar.set_position(step as u64 + 1);
                self.bar.set_message(terms_line(terms));
                self.last_step = Instant::now();
            }
            Event::Epoch(report) => {
                let train_s = (self.last_step - self.epoch_started).as_secs_f64();
                self.train_seconds += train_s;
                self.records_trained += self.records;
                let line = epoch_line(report, self.epochs, self.records as f64 / train_s.max(1e-9));
                if self.bar.is_hidden() {
                    eprintln!("{line}");
                } else {
                    self.bar.println(line);
                }
                self.epoch_started = Instant::now();
            }
        }
    }

    fn finish(&self) {
        self.bar.finish_and_clear();
    }

    /// The timing of the epochs from `first` on (those this process ran).
    fn timing(&self, first: usize, history: &[EpochReport]) -> Timing {
        let own: Vec<&EpochReport> = history.iter().filter(|r| r.epoch >= first).collect();
        Timing {
            seconds_per_epoch: own.iter().map(|r| r.seconds).sum::<f64>() / own.len().max(1) as f64,
            records_per_s: self.records_trained as f64 / self.train_seconds.max(1e-9),
            threads: rayon::current_num_threads(),
            epochs_timed: own.len(),
        }
    }
}

/// The loss terms of a step, short.
fn terms_line(t: &LossTerms) -> String {
    format!(
        "loss {:.3} (mask {:.3} palm {:.4}/{:.3} T {:.3} exist {:.3} kl {:.2})",
        t.total, t.mask, t.palm_position, t.palm_rotation, t.transform, t.existence, t.kl
    )
}

/// One epoch's line: losses, validation metrics, speed.
pub fn epoch_line(r: &EpochReport, epochs: usize, records_per_s: f64) -> String {
    let mut line = format!(
        "epoch {}/{}: train {:.4}",
        r.epoch + 1,
        epochs,
        r.train.reconstruction
    );
    if let Some(v) = &r.validation {
        line.push_str(&format!(" | validation {:.4}", v.loss.reconstruction));
        if let (Some(p), Some(rc)) = (v.mask_precision, v.mask_recall) {
            line.push_str(&format!(" mask top-k precision {p:.3} recall {rc:.3}"));
        }
        if let (Some(mm), Some(deg)) = (v.transform_position_mm, v.transform_angle_deg) {
            line.push_str(&format!(" T {mm:.1} mm {deg:.1}°"));
        }
        line.push_str(&format!(
            " palm {:.1} mm {:.1}° existence {:.3}",
            v.palm_position_mm, v.palm_angle_deg, v.existence_accuracy
        ));
    }
    line.push_str(&format!(
        " | {:.1} s, {records_per_s:.0} records/s{}",
        r.seconds,
        if r.improved { " *" } else { "" }
    ));
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_parse_and_bad_ones_name_the_form() {
        assert_eq!(
            parse_variant("conditional/direct_t/pointnet2").unwrap(),
            (
                LatentMode::Conditional,
                SubgoalMode::DirectT,
                EncoderKind::Pointnet2
            )
        );
        for bad in ["joint", "joint/mask", "joint/mask/gcn", "a/b/c/d", ""] {
            let e = parse_variant(bad).unwrap_err().to_string();
            assert!(e.contains("latent/subgoal/encoder"), "{bad}: {e}");
            assert!(shared_types::input::is_input(
                &parse_variant(bad).unwrap_err()
            ));
        }
    }

    #[test]
    fn the_left_arm_and_unknown_skills_are_refused_and_pull_needs_direct_t() {
        assert!(
            parse_skill("pull_left")
                .unwrap_err()
                .to_string()
                .contains("pull_right")
        );
        assert!(parse_skill("fly").is_err());
        assert_eq!(parse_skill("push_right").unwrap(), SkillKind::PushRight);
        let args = TrainArgs {
            skill: "pull_right".into(),
            data: PathBuf::new(),
            validation: None,
            out: PathBuf::new(),
            variant: Some("joint/mask/gat".into()),
            epochs: None,
            seed: 0,
            batch: 64,
            patience: 8,
            learning_rate: 1e-3,
            beta: 0.01,
            hidden: 64,
            layers: 2,
            latent_dim: 16,
            resume: false,
        };
        let e = model_config(&args, SkillKind::PullRight, 100).unwrap_err();
        assert!(e.to_string().contains("direct_t"), "{e}");
        let c = model_config(
            &TrainArgs {
                variant: None,
                ..args.clone()
            },
            SkillKind::PullRight,
            100,
        )
        .unwrap();
        assert_eq!(c.variant_name(), "joint/direct_t/gat");
        let c = model_config(
            &TrainArgs {
                variant: None,
                ..args
            },
            SkillKind::Grasp,
            10,
        )
        .unwrap();
        assert_eq!((c.num_points, c.knn_k, c.mask_top_k), (10, 10, 10));
    }

    #[test]
    fn companion_files_sit_beside_the_model() {
        let out = Path::new("models/grasp");
        assert_eq!(checkpoint_stem(out), Path::new("models/grasp.checkpoint"));
        assert_eq!(curve_path(out), Path::new("models/grasp.png"));
        assert_eq!(
            run_info_path(out),
            Path::new("models/grasp.checkpoint.run.json")
        );
    }
}
