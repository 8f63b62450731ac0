//! `rpo datagen`: the same seed gives byte-identical datasets whatever the worker count, every
//! record is consistent with itself (mask from T and the cloud, palms on the object's surface),
//! the manifest adds up, and bad input gives one clean error line.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::rpo;
use dataset::Dataset;
use nalgebra::{Point3, Vector3};

const T: Duration = Duration::from_secs(600);
const SMALL_CAMERA: [&str; 4] = [
    "--set",
    "camera.width_px=160",
    "--set",
    "camera.height_px=120",
];

fn out_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .subsec_nanos();
    std::env::temp_dir().join(format!("rpo_datagen_{tag}_{}_{nanos}", std::process::id()))
}

fn datagen(skill: &str, records: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let out = out.display().to_string();
    let mut args: Vec<&str> = SMALL_CAMERA.to_vec();
    args.extend([
        "datagen",
        "--skill",
        skill,
        "--records",
        records,
        "--out",
        &out,
    ]);
    args.extend(extra);
    rpo(&args, T)
}

/// Signed distance of a world point to a cuboid's surface at a pose (positive outside).
fn box_distance(dims: &[f64; 3], pose: &nalgebra::Isometry3<f64>, p: &Point3<f64>) -> f64 {
    let l = pose.inverse() * p;
    let q = Vector3::new(
        l.x.abs() - dims[0] / 2.0,
        l.y.abs() - dims[1] / 2.0,
        l.z.abs() - dims[2] / 2.0,
    );
    q.map(|v| v.max(0.0)).norm() + q.max().min(0.0)
}

fn check_records(ds: &Dataset, skill: &str) {
    for (i, r) in ds.records.iter().enumerate() {
        assert_eq!(r.skill.name(), skill);
        assert_eq!(r.points.len(), 100);
        assert!(r.full_points.len() >= 100);
        assert_eq!(
            r.recomputed_mask(),
            r.mask,
            "record {i}: mask vs T and the cloud"
        );
        let start = r.start_pose.to_isometry();
        let palms: Vec<_> = [r.palm_right, r.palm_left].into_iter().flatten().collect();
        assert!(!palms.is_empty());
        for palm in palms {
            let palm = palm.to_isometry();
            let tip = Point3::from(palm.translation.vector);
            let d = box_distance(&r.dims, &start, &tip);
            assert!(
                d.abs() < 0.003,
                "record {i}: palm {d:.4} m from the surface"
            );
            let n = palm.rotation * Vector3::y();
            let out = box_distance(&r.dims, &start, &(tip + n * 0.01));
            assert!(
                out > 0.007,
                "record {i}: palm normal does not point out of the face"
            );
        }
        // The cloud was seen on the object at the start pose.
        for p in &r.points {
            let p = Point3::from(p);
            assert!(
                box_distance(&r.dims, &start, &p).abs() < 0.003,
                "record {i}: stray point"
            );
        }
    }
}

#[test]
fn same_seed_same_dataset_whatever_the_workers() {
    let (a, b) = (out_dir("w1"), out_dir("w2"));
    let run_a = datagen("push_right", "20", &a, &["--seed", "7", "--workers", "1"]);
    assert!(
        run_a.status.success(),
        "{}",
        String::from_utf8_lossy(&run_a.stderr)
    );
    let run_b = datagen("push_right", "20", &b, &["--seed", "7", "--workers", "2"]);
    assert!(
        run_b.status.success(),
        "{}",
        String::from_utf8_lossy(&run_b.stderr)
    );
    let bytes_a = std::fs::read(a.join("data.npz")).unwrap();
    assert_eq!(
        bytes_a,
        std::fs::read(b.join("data.npz")).unwrap(),
        "datasets differ"
    );

    let ds = Dataset::load(&a).unwrap();
    assert_eq!(ds.records.len(), 20);
    check_records(&ds, "push_right");
    let m = ds.manifest.as_ref().unwrap();
    let mb: serde_json::Value =
        serde_json::from_slice(&std::fs::read(b.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(
        m["counts"], mb["counts"],
        "counts independent of the workers"
    );
    assert_eq!(m["rejections"], mb["rejections"]);
    assert_eq!(m["counts"]["records"], 20);
    assert_eq!(m["seed"], 7);
    assert_eq!(m["split"], "train");
    assert_eq!(m["config"]["camera"]["width_px"], 160);
    let candidates = m["counts"]["candidates"].as_u64().unwrap();
    let rejected: u64 = m["rejections"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(k, _)| !k.starts_with("start_"))
        .map(|(_, v)| v.as_u64().unwrap())
        .sum();
    assert_eq!(
        rejected + 20,
        candidates,
        "every candidate is accepted or has a reason"
    );
    let ratio = m["acceptance_ratio"].as_f64().unwrap();
    assert!((ratio - 20.0 / candidates as f64).abs() < 1e-12);
    for d in &ds.records {
        assert!(
            !dataset::split::is_test_size(&d.dims),
            "train run drew a test size"
        );
    }
    for dir in [a, b] {
        std::fs::remove_dir_all(dir).unwrap();
    }
}

#[test]
fn grasp_and_pull_records_are_consistent_and_test_split_draws_test_sizes() {
    for (skill, split) in [("grasp", "test"), ("pull_left", "train")] {
        let dir = out_dir(skill);
        let run = datagen(skill, "3", &dir, &["--seed", "1", "--split", split]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let ds = Dataset::load(&dir).unwrap();
        assert_eq!(ds.records.len(), 3);
        check_records(&ds, skill);
        for r in &ds.records {
            assert_eq!(
                dataset::split::is_test_size(&r.dims),
                split == "test",
                "{skill}: {:?} drawn for {split}",
                r.dims
            );
        }
        std::fs::remove_dir_all(dir).unwrap();
    }
}

fn assert_clean_error(out: &std::process::Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, stderr: {stderr}");
    assert_eq!(
        out.status.code(),
        Some(2),
        "bad input exits with code 2: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "expected one line: {stderr}"
    );
    assert!(stderr.starts_with("error: "), "{stderr}");
    assert!(stderr.contains(needle), "expected {needle:?} in: {stderr}");
}

#[test]
fn bad_input_gives_one_clean_line() {
    let dir = out_dir("bad");
    assert_clean_error(&datagen("juggle", "5", &dir, &[]), "unknown skill");
    assert_clean_error(&datagen("grasp", "0", &dir, &[]), "--records");
    assert_clean_error(
        &datagen("grasp", "5", &dir, &["--workers", "0"]),
        "--workers",
    );
    assert_clean_error(
        &datagen("grasp", "5", &dir, &["--settle-s=-1"]),
        "--settle-s",
    );
    let fidelity = rpo(&["bench", "fidelity", "--skill", "juggle"], T);
    assert_clean_error(&fidelity, "unknown skill");
    let fidelity = rpo(&["bench", "fidelity", "--samples", "0"], T);
    assert_clean_error(&fidelity, "--samples");
    assert!(!dir.exists(), "nothing written for bad arguments");
    // A directory below a regular file cannot be created.
    let file = out_dir("file");
    std::fs::write(&file, b"x").unwrap();
    assert_clean_error(
        &datagen("grasp", "5", &file.join("sub"), &[]),
        "output directory",
    );
    std::fs::remove_file(file).unwrap();
}

/// Issue 21: data generation on other families; a family held out for testing gives no
/// training data (one line, exit 2).
#[test]
fn datagen_draws_other_families_and_never_trains_on_a_held_out_one() {
    let dir = out_dir("prisms");
    let run = datagen(
        "pull_right",
        "3",
        &dir,
        &["--seed", "2", "--shapes", "prisms"],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let ds = Dataset::load(&dir).unwrap();
    assert_eq!(ds.records.len(), 3);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["args"]["shapes"], "prisms");
    // A prism's bounding box: two of its extents are those of its n-gon, not lattice sizes.
    assert!(
        ds.records.iter().any(|r| r
            .dims
            .iter()
            .any(|d| (d * 200.0 - (d * 200.0).round()).abs() > 1e-6)),
        "{:?}",
        ds.records.iter().map(|r| r.dims).collect::<Vec<_>>()
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let refused = datagen("grasp", "3", &dir, &["--shapes", "capsules,frusta"]);
    assert_clean_error(&refused, "held out");
    assert!(!dir.join("data.npz").exists());
}
