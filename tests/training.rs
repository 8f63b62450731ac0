//! `rpo train` on a small `rpo datagen` dataset: the loss falls, the model loads, the same seed
//! gives the same weights, a resumed run continues exactly, every variant trains and loads, bad
//! data and checkpoints give one line and exit code 2; and `sampler --kind learned` serves the
//! trained model over iceoryx2 with candidates that pass message validation, or refuses a model
//! that does not fit with one line and exit code 2.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use common::{bin, rpo, run_with_timeout, spawn_ready, unique_prefix};
use iceoryx2::prelude::ipc;
use serde_json::Value;
use shared_types::ipc::{Inbox, Outbox, create_node};
use shared_types::messages::{
    Candidate, CandidatesHeader, MsgHeader, Point3f, SampleRequestHeader, SamplerKind, SkillKind,
    Status, WorkerKind,
};
use shared_types::pool::{PoolEvent, Registry, pool_limits};
use shared_types::services::ServiceNames;

const T: Duration = Duration::from_secs(600);

fn scratch(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    let dir = std::env::temp_dir().join(format!("rpo_train_{tag}_{}_{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 200 grasp records of seed 5 (small cameras, small full clouds): made once for all the test
/// processes of a build of `rpo` (nextest runs each test in a process of its own), under
/// cargo's scratch directory for integration tests.
fn grasp_data() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let stamp = std::fs::metadata(bin("rpo"))
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
            .map_or(0, |d| d.as_nanos());
        let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
        let dir = root.join(format!("train-grasp-200-seed5-{stamp}"));
        let done = |d: &Path| d.join("manifest.json").exists();
        if done(&dir) {
            return dir;
        }
        let lock = root.join(format!("train-grasp-200-seed5-{stamp}.lock"));
        let mine = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&lock)
            .is_ok();
        if !mine {
            // Another test process is making it; make our own if it does not finish.
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(300) {
                if done(&dir) {
                    return dir;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        }
        let tmp = root.join(format!("train-grasp-{stamp}-{}", std::process::id()));
        let out = rpo(
            &[
                "--set",
                "camera.width_px=160",
                "--set",
                "camera.height_px=120",
                "datagen",
                "--skill",
                "grasp",
                "--records",
                "200",
                "--seed",
                "5",
                "--full-points-max",
                "100",
                "--out",
                tmp.to_str().unwrap(),
            ],
            T,
        );
        assert!(out.status.success(), "{}", stderr(&out));
        if std::fs::rename(&tmp, &dir).is_err() {
            // Made by another process meanwhile: the same bytes (same seed).
            assert!(done(&dir));
        }
        dir
    })
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `rpo train` on one thread (deterministic) with `args`.
fn train(args: &[&str]) -> Output {
    run_with_timeout(
        Command::new(bin("rpo"))
            .env("RAYON_NUM_THREADS", "1")
            .arg("train")
            .args(args),
        T,
    )
}

/// A small, fast architecture for the tests.
const SMALL: [&str; 6] = ["--hidden", "16", "--layers", "1", "--latent-dim", "4"];

fn train_ok(data: &Path, out: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "--skill",
        "grasp",
        "--data",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--seed",
        "3",
    ];
    args.extend(extra);
    let o = train(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    json(out)
}

fn json(stem: &Path) -> Value {
    let text = std::fs::read_to_string(format!("{}.json", stem.display())).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn weights(stem: &Path) -> Vec<u8> {
    std::fs::read(format!("{}.safetensors", stem.display())).unwrap()
}

/// Exit code 2 and exactly one line on stderr, containing every one of `needles`.
fn refused(out: &Output, needles: &[&str]) {
    let err = stderr(out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "not one line: {err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
}

#[test]
fn a_short_run_lowers_the_training_loss_and_writes_a_loadable_model_with_its_story() {
    let dir = scratch("short");
    let stem = dir.join("grasp");
    let info = train_ok(grasp_data(), &stem, &["--epochs", "2"]);
    let history = info["extra"]["history"].as_array().unwrap();
    assert_eq!(history.len(), 2);
    let loss = |i: usize| history[i]["train"]["reconstruction"].as_f64().unwrap();
    assert!(
        loss(1) < loss(0),
        "training loss {} -> {}",
        loss(0),
        loss(1)
    );
    assert_eq!(info["epochs"], 2);
    assert_eq!(info["seed"], 3);
    assert_eq!(info["skill"], "grasp");
    assert_eq!(info["config"]["num_points"], 100);
    assert_eq!(info["extra"]["variant"], "joint/mask/gat");
    let manifest = std::fs::read(grasp_data().join("manifest.json")).unwrap();
    let hash = manifest.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    assert_eq!(
        info["extra"]["dataset"]["manifest_hash"],
        format!("{hash:016x}")
    );
    for key in [
        "mask_precision",
        "mask_recall",
        "palm_position_mm",
        "palm_angle_deg",
        "existence_accuracy",
        "records_per_s",
        "seconds_per_epoch",
    ] {
        assert!(info["metrics"][key].as_f64().is_some(), "metric {key}");
    }
    assert!(info["metrics"]["records_per_s"].as_f64().unwrap() > 0.0);
    // Validation is on object sizes never trained on.
    let split = &info["extra"]["split"];
    assert!(split["validation_records"].as_u64().unwrap() > 0);
    assert_eq!(
        split["train_records"].as_u64().unwrap() + split["validation_records"].as_u64().unwrap(),
        200
    );
    let (model, loaded) = model::io::load(
        &stem,
        &model::io::Expect {
            skill: Some("grasp".into()),
            num_points: Some(100),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(loaded.parameters, model.params().count());
    let png = std::fs::read(dir.join("grasp.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_same_seed_gives_the_same_weights_and_a_resumed_run_continues_exactly() {
    let dir = scratch("resume");
    let (a, b, resumed) = (dir.join("a"), dir.join("b"), dir.join("r"));
    let args = ["--epochs", "2"];
    let small: Vec<&str> = SMALL.iter().copied().chain(args).collect();
    train_ok(grasp_data(), &a, &small);
    train_ok(grasp_data(), &b, &small);
    assert_eq!(weights(&a), weights(&b), "one seed, two weights");

    // One epoch, then resumed to two: the same weights as two straight.
    let one: Vec<&str> = SMALL.iter().copied().chain(["--epochs", "1"]).collect();
    train_ok(grasp_data(), &resumed, &one);
    let info = train_ok(grasp_data(), &resumed, &["--resume", "--epochs", "2"]);
    assert_eq!(info["epochs"], 2);
    assert_eq!(weights(&resumed), weights(&a));
    assert_eq!(info["extra"]["timing"]["epochs_timed"], 1);

    // A fresh run over a checkpoint is refused; so is resuming on other data.
    let o = train(&[
        "--skill",
        "grasp",
        "--data",
        grasp_data().to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
    ]);
    refused(&o, &["--resume", "r.checkpoint.json"]);
    let other = dir.join("other");
    copy_dataset(grasp_data(), &other, |m| {
        m.replace("\"seed\": 5", "\"seed\": 6")
    });
    let o = train(&[
        "--skill",
        "grasp",
        "--data",
        other.to_str().unwrap(),
        "--out",
        resumed.to_str().unwrap(),
        "--resume",
    ]);
    refused(&o, &["--resume", "dataset"]);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn every_variant_trains_and_loads() {
    let dir = scratch("variants");
    for latent in ["joint", "conditional", "independent"] {
        for subgoal in ["mask", "direct_t"] {
            for encoder in ["gat", "pointnet2"] {
                let variant = format!("{latent}/{subgoal}/{encoder}");
                let stem = dir.join(variant.replace('/', "_"));
                let mut args: Vec<&str> = SMALL.to_vec();
                args.extend(["--epochs", "1", "--variant", &variant]);
                let info = train_ok(grasp_data(), &stem, &args);
                assert_eq!(info["extra"]["variant"], variant.as_str());
                let (model, _) = model::io::load(&stem, &Default::default()).unwrap();
                assert_eq!(model.config().variant_name(), variant);
            }
        }
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// Copies a dataset directory, editing its manifest.
fn copy_dataset(from: &Path, to: &Path, edit: impl Fn(&str) -> String) {
    std::fs::create_dir_all(to).unwrap();
    std::fs::copy(from.join("data.npz"), to.join("data.npz")).unwrap();
    let m = std::fs::read_to_string(from.join("manifest.json")).unwrap();
    std::fs::write(to.join("manifest.json"), edit(&m)).unwrap();
}

#[test]
fn bad_data_and_bad_checkpoints_are_refused_with_one_line_and_exit_2() {
    let dir = scratch("bad");
    let data = grasp_data().to_str().unwrap().to_string();
    let out = dir.join("m");
    let out_s = out.to_str().unwrap().to_string();
    let run = |skill: &str, data: &str, extra: &[&str]| {
        let mut args = vec!["--skill", skill, "--data", data, "--out", out_s.as_str()];
        args.extend(extra);
        train(&args)
    };
    // A skill mismatch, the left arm, an unknown skill, a mask pull model.
    refused(
        &run("push_right", &data, &[]),
        &["grasp dataset", "push_right"],
    );
    refused(&run("pull_left", &data, &[]), &["mirroring", "pull_right"]);
    refused(&run("fly", &data, &[]), &["--skill"]);
    refused(
        &run("grasp", &data, &["--variant", "joint/mask"]),
        &["--variant"],
    );
    // A manifest of another format version, a missing dataset.
    let old = dir.join("old");
    copy_dataset(grasp_data(), &old, |m| {
        m.replace("\"rpo-datagen/1\"", "\"rpo-datagen/0\"")
    });
    refused(
        &run("grasp", old.to_str().unwrap(), &[]),
        &["rpo-datagen/0", "manifest.json"],
    );
    refused(
        &run("grasp", "/nonexistent/data", &[]),
        &["/nonexistent/data"],
    );
    // An empty dataset.
    let empty = dir.join("empty");
    let mut ds = dataset::Dataset::load(grasp_data()).unwrap();
    ds.records.clear();
    std::fs::create_dir_all(&empty).unwrap();
    ds.save(&empty).unwrap();
    refused(
        &run("grasp", empty.to_str().unwrap(), &[]),
        &["no record", "empty"],
    );
    // A truncated checkpoint, then a foreign one (a model file, not a checkpoint).
    let o = run(
        "grasp",
        &data,
        &["--epochs", "1", "--hidden", "8", "--layers", "1"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let ck = dir.join("m.checkpoint.safetensors");
    let bytes = std::fs::read(&ck).unwrap();
    std::fs::write(&ck, &bytes[..bytes.len() / 3]).unwrap();
    refused(
        &run("grasp", &data, &["--resume", "--epochs", "2"]),
        &["--resume", "m.checkpoint.safetensors"],
    );
    std::fs::copy(dir.join("m.json"), dir.join("m.checkpoint.json")).unwrap();
    std::fs::copy(dir.join("m.safetensors"), &ck).unwrap();
    refused(
        &run("grasp", &data, &["--resume", "--epochs", "2"]),
        &["--resume", "m.checkpoint.json"],
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// The clouds of the first `n` records of the grasp data.
fn clouds(n: usize) -> Vec<Vec<Point3f>> {
    let ds = dataset::Dataset::load(grasp_data()).unwrap();
    ds.records
        .iter()
        .take(n)
        .map(|r| r.points.clone())
        .collect()
}

#[test]
fn the_learned_worker_answers_jobs_over_iceoryx2_with_valid_candidates() {
    let dir = scratch("worker");
    let stem = dir.join("grasp");
    train_ok(grasp_data(), &stem, &["--epochs", "4"]);
    let prefix = unique_prefix("learned");
    let model_set = format!("sampler.learned.grasp={}", stem.display());
    let worker = spawn_ready(
        "sampler",
        &prefix,
        &[
            "--kind",
            "learned",
            "--set",
            &model_set,
            "--set",
            "sampler.learned.pull=\"\"",
            "--set",
            "sampler.learned.push=\"\"",
        ],
    );
    {
        let names = ServiceNames::new(&prefix);
        let config =
            shared_types::config::Config::load(None, &[format!("ipc.service_prefix={prefix}")])
                .unwrap();
        let limits = config.port_limits();
        let node = create_node::<ipc::Service>(&names.node_name("test-client")).unwrap();
        let mut registry = Registry::open(&node, &names, &limits, Duration::from_secs(5)).unwrap();
        let started = Instant::now();
        let id = loop {
            let joined = registry
                .refresh()
                .unwrap()
                .into_iter()
                .find_map(|e| match e {
                    PoolEvent::Joined(w) if w.kind == WorkerKind::Sampler => Some(w),
                    _ => None,
                });
            if let Some(w) = joined {
                assert_eq!(w.flavour, SamplerKind::Learned as u32);
                break w.id;
            }
            assert!(started.elapsed() < Duration::from_secs(30), "no hello");
            std::thread::sleep(Duration::from_millis(20));
        };
        let pool = pool_limits(&limits);
        let jobs: Outbox<ipc::Service, [Point3f], SampleRequestHeader> =
            Outbox::slice(&node, &names.sampler_jobs(id), &pool, 128).unwrap();
        let results: Inbox<ipc::Service, [Candidate], CandidatesHeader> =
            Inbox::slice(&node, &names.sampler_results(), &pool).unwrap();
        let mut answered = 0;
        let mut candidates = 0;
        for (seq, cloud) in clouds(5).iter().enumerate() {
            let header = SampleRequestHeader {
                header: MsgHeader::new(11, seq as u64),
                target_worker: id,
                skill: SkillKind::Grasp as u32,
                n_candidates: 32,
                n_points: cloud.len() as u32,
                seed: seq as u64,
                ..Default::default()
            };
            header.validate(cloud.len()).unwrap();
            jobs.send_slice(header, |h| h.header.stamp(), cloud)
                .unwrap();
            let (reply, got) = results
                .wait_for(Duration::from_secs(20), |s| {
                    (s.user_header().header.seq == seq as u64)
                        .then(|| (*s.user_header(), s.payload().to_vec()))
                })
                .unwrap();
            answered += 1;
            assert_eq!(reply.worker_id, id);
            assert_eq!(reply.n_candidates as usize, got.len());
            assert!(got.len() <= 32);
            if reply.status == Status::Ok as u32 {
                for c in &got {
                    c.validate(cloud.len()).unwrap();
                    assert!(
                        c.transform().is_none(),
                        "a mask model's grasp carries a mask"
                    );
                    // The top 15, snapped onto one face of the cloud (all of a smaller one).
                    assert!((5..=15).contains(&c.n_masked), "{} masked", c.n_masked);
                }
                candidates += got.len();
            } else {
                assert_eq!(reply.status, Status::Failed as u32);
            }
        }
        assert_eq!(answered, 5);
        assert!(candidates > 0, "no job gave a candidate");
    }
    assert_eq!(worker.terminate(), Some(0));
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_learned_worker_refuses_a_model_that_does_not_fit_with_one_line_and_exit_2() {
    let dir = scratch("refuse");
    let stem = dir.join("grasp");
    train_ok(
        grasp_data(),
        &stem,
        &["--epochs", "1", "--hidden", "8", "--layers", "1"],
    );
    let start = |grasp: &str| {
        run_with_timeout(
            Command::new(bin("sampler")).args([
                "--kind",
                "learned",
                "--set",
                &format!("ipc.service_prefix={}", unique_prefix("refuse")),
                "--set",
                &format!("sampler.learned.grasp={grasp}"),
                "--set",
                "sampler.learned.pull=\"\"",
                "--set",
                "sampler.learned.push=\"\"",
            ]),
            Duration::from_secs(60),
        )
    };
    let s = stem.display().to_string();
    // Missing.
    refused(
        &start(&format!("{s}-none")),
        &["sampler.learned.grasp", "grasp-none.json"],
    );
    // Another skill's model under the grasp key.
    let json = std::fs::read_to_string(format!("{s}.json")).unwrap();
    std::fs::write(
        format!("{s}.json"),
        json.replace("\"skill\": \"grasp\"", "\"skill\": \"push\""),
    )
    .unwrap();
    refused(&start(&s), &["grasp.json", "skill"]);
    std::fs::write(format!("{s}.json"), &json).unwrap();
    // Another point count than the camera's.
    let o = run_with_timeout(
        Command::new(bin("sampler")).args([
            "--kind",
            "learned",
            "--set",
            "camera.downsample_points=64",
            "--set",
            &format!("sampler.learned.grasp={s}"),
            "--set",
            "sampler.learned.pull=\"\"",
            "--set",
            "sampler.learned.push=\"\"",
        ]),
        Duration::from_secs(60),
    );
    refused(&o, &["grasp.json", "num_points"]);
    // Truncated weights, and a NaN in them.
    let weights = std::fs::read(format!("{s}.safetensors")).unwrap();
    std::fs::write(format!("{s}.safetensors"), &weights[..weights.len() - 7]).unwrap();
    refused(&start(&s), &["grasp.safetensors"]);
    let header = u64::from_le_bytes(weights[..8].try_into().unwrap()) as usize;
    let mut nan = weights.clone();
    nan[8 + header..8 + header + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(format!("{s}.safetensors"), &nan).unwrap();
    refused(&start(&s), &["grasp.safetensors", "NaN"]);
    std::fs::remove_dir_all(dir).unwrap();
}
