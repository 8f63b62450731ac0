//! The `rpo` command line: JSON output of the scene tools, automatic launching of the world
//! processes for a capture, and clean one-line errors (exit code 2) on bad input.

mod common;

use std::time::Duration;

use common::{bin, rpo, run_with_timeout, services_under, unique_prefix};

const T: Duration = Duration::from_secs(120);

fn assert_clean_error(out: &std::process::Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "expected exit 2, stderr: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "panicked: {stderr}");
    assert_eq!(
        stderr.trim().lines().count(),
        1,
        "expected one line: {stderr}"
    );
    assert!(stderr.contains(needle), "expected {needle:?} in: {stderr}");
}

#[test]
fn stable_poses_json_for_cuboid_and_cylinder() {
    let out = rpo(
        &[
            "scene",
            "stable-poses",
            "--shape",
            "cuboid",
            "--dims",
            "0.05",
            "0.1",
            "0.15",
        ],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let poses: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(poses.len(), 6);
    let probs: Vec<f64> = poses
        .iter()
        .map(|p| p["probability"].as_f64().unwrap())
        .collect();
    assert!((probs.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(
        probs.windows(2).all(|w| w[0] >= w[1]),
        "sorted by probability: {probs:?}"
    );
    assert_eq!(poses[0]["quat_xyzw"].as_array().unwrap().len(), 4);
    let z = poses[0]["pos"][2].as_f64().unwrap();
    assert!(
        (z - 0.025).abs() < 1e-6,
        "resting on the largest face, centroid at 2.5 cm: {z}"
    );

    let out = rpo(
        &[
            "scene",
            "stable-poses",
            "--shape",
            "cylinder",
            "--radius",
            "0.03",
            "--height",
            "0.1",
        ],
        T,
    );
    assert!(out.status.success());
    let poses: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(poses.len(), 3, "two caps and the side");
}

#[test]
fn bad_input_is_one_clean_line() {
    let out = rpo(
        &[
            "scene",
            "stable-poses",
            "--shape",
            "cuboid",
            "--dims",
            "0.1",
            "-0.1",
            "0.1",
        ],
        T,
    );
    assert_clean_error(&out, "object.dims");
    let out = rpo(
        &[
            "scene",
            "stable-poses",
            "--shape",
            "cylinder",
            "--radius",
            "0.1",
        ],
        T,
    );
    assert_clean_error(&out, "--height");
    let out = rpo(&["--set", "camera.widht_px=3", "status"], T);
    assert_clean_error(&out, "widht_px");
    let out = rpo(&["--set", "physics.dt_s=-1", "status"], T);
    assert_clean_error(&out, "physics.dt_s");
    let dir = std::env::temp_dir().join(unique_prefix("cfg"));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[ipc\nservice_prefix = ").unwrap();
    let out = rpo(&["--config", bad.to_str().unwrap(), "status"], T);
    assert_clean_error(&out, "invalid config");
    let out = run_with_timeout(
        std::process::Command::new(bin("simulator")).args(["--config", bad.to_str().unwrap()]),
        T,
    );
    assert_clean_error(&out, "invalid config");
    let out = run_with_timeout(
        std::process::Command::new(bin("camera")).args(["--set", "camera.vfov_deg=0"]),
        T,
    );
    assert_clean_error(&out, "camera.vfov_deg");
    let ply = dir.join("x.ply");
    for pose in [
        r#"{"pos":[0.4,NaN,0.02],"quat_xyzw":[0,0,0,1]}"#,
        r#"{"pos":[0.4,0,0.02],"quat_xyzw":[0,0,0,3]}"#,
        r#"{"pos":[0.4,0,0.02]}"#,
    ] {
        let out = rpo(
            &[
                "camera",
                "capture",
                "--dims",
                "0.1",
                "0.1",
                "0.1",
                "--pose-json",
                pose,
                "--out",
                ply.to_str().unwrap(),
            ],
            T,
        );
        assert_clean_error(&out, "--pose-json");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn constructed_problems_carry_witnesses_that_replay_and_a_broken_one_is_named() {
    let dir = std::env::temp_dir().join(unique_prefix("replay"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| dir.join(name).display().to_string();
    let built = path("built.json");
    let o = rpo(
        &[
            "problems",
            "--skeleton",
            "pg",
            "--objects",
            "1",
            "--per-object",
            "2",
            "--seed",
            "4",
            "--out",
            &built,
        ],
        T,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut doc: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&built).unwrap()).unwrap();
    assert_eq!(doc["format"], "rpo-problems/2");
    let problems = doc["problems"].as_array().unwrap().clone();
    assert!(!problems.is_empty(), "no problem built");
    for p in &problems {
        let steps = p["witness"]["steps"].as_array().unwrap();
        assert_eq!(steps.len(), 2, "one witness step per skill: {p}");
        // The goal is where the witness plan's last step left the object.
        assert_eq!(steps[1]["reached"], p["goal"]);
    }
    let o = rpo(&["problems", "--replay", &built], T);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        stdout.contains(&format!("{n} of {n} witnesses replay", n = problems.len())),
        "{stdout}"
    );

    // A goal moved 5 cm is reported by problem id, and the run fails.
    let moved = path("moved.json");
    let x = doc["problems"][0]["goal"]["pos"][0].as_f64().unwrap();
    doc["problems"][0]["goal"]["pos"][0] = serde_json::json!(x + 0.05);
    std::fs::write(&moved, doc.to_string()).unwrap();
    let o = rpo(&["problems", "--replay", &moved], T);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{stdout}");
    let id = problems[0]["id"].as_str().unwrap();
    assert!(
        stdout.contains(&format!(
            "{id}: NO LONGER REPLAYS: reaches another goal (50.0 mm"
        )),
        "{stdout}"
    );

    // No witness, or another format: one line, exit 2.
    let bare = path("bare.json");
    doc["problems"][0]
        .as_object_mut()
        .unwrap()
        .remove("witness");
    std::fs::write(&bare, doc.to_string()).unwrap();
    assert_clean_error(
        &rpo(&["problems", "--replay", &bare], T),
        "has no witness seed",
    );
    let random = path("random.json");
    let o = rpo(
        &[
            "problems",
            "--random",
            "--skeleton",
            "pg",
            "--objects",
            "1",
            "--per-object",
            "1",
            "--out",
            &random,
        ],
        T,
    );
    assert!(o.status.success());
    assert_clean_error(
        &rpo(&["problems", "--replay", &random], T),
        "format \"rpo-problems/1\"",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn problems_for_several_skeletons_share_objects_and_seed() {
    let dir = std::env::temp_dir().join(unique_prefix("problems"));
    std::fs::create_dir_all(&dir).unwrap();
    let path = |name: &str| dir.join(name).display().to_string();
    let write = |out: &str, skeletons: &[&str]| {
        let mut args = vec![
            "problems",
            "--objects",
            "2",
            "--per-object",
            "2",
            "--seed",
            "3",
        ];
        for s in skeletons {
            args.extend(["--skeleton", s]);
        }
        args.extend(["--out", out]);
        rpo(&args, T)
    };
    let read = |out: &str| -> Vec<serde_json::Value> {
        let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(out).unwrap()).unwrap();
        doc["problems"].as_array().unwrap().clone()
    };
    let (both, pg, gp) = (path("both.json"), path("pg.json"), path("gp.json"));
    for (out, skeletons) in [(&both, &["pg", "gp"][..]), (&pg, &["pg"]), (&gp, &["gp"])] {
        let o = write(out, skeletons);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    // One file holds exactly what the separate runs write, in the order given.
    let (pg_list, gp_list) = (read(&pg), read(&gp));
    let mut separate = pg_list.clone();
    separate.extend(gp_list.clone());
    assert_eq!(read(&both), separate);
    // Construction may give up a slot (an object too low to grasp), never add one.
    assert!(!pg_list.is_empty() && pg_list.len() <= 4 && gp_list.len() <= 4);
    let objects = |list: &[serde_json::Value]| {
        let mut o: Vec<String> = list.iter().map(|p| p["object"].to_string()).collect();
        o.dedup();
        o
    };
    assert_eq!(objects(&pg_list), objects(&gp_list), "same objects");
    // A skeleton given twice would repeat problem ids.
    let o = write(&path("twice.json"), &["pg", "pull_right,grasp"]);
    assert_clean_error(&o, "given twice");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn robot_fk_ik_round_trip_and_bad_input() {
    let home = [
        "0.413", "-1.325", "-1.040", "-0.053", "-0.484", "0.841", "-1.546",
    ];
    let mut args = vec!["robot", "fk", "--arm", "right", "--joints"];
    args.extend(home);
    let out = rpo(&args, T);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let pose = String::from_utf8(out.stdout).unwrap();
    let fk: serde_json::Value = serde_json::from_str(&pose).unwrap();
    let out = rpo(
        &["robot", "ik", "--arm", "right", "--pose-json", pose.trim()],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ik: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(ik["pos_error_m"].as_f64().unwrap() < 1e-4);
    let joints: Vec<String> = ik["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.to_string())
        .collect();
    let mut args = vec!["robot", "fk", "--arm", "right", "--joints"];
    args.extend(joints.iter().map(String::as_str));
    let again: serde_json::Value = serde_json::from_slice(&rpo(&args, T).stdout).unwrap();
    for k in 0..3 {
        let d = again["pos"][k].as_f64().unwrap() - fk["pos"][k].as_f64().unwrap();
        assert!(d.abs() < 1e-4, "IK(FK(q)) lands on the pose");
    }

    assert_clean_error(
        &rpo(
            &["robot", "fk", "--arm", "right", "--joints", "1", "2", "3"],
            T,
        ),
        "expected 7 joint values",
    );
    assert_clean_error(
        &rpo(
            &[
                "robot",
                "ik",
                "--arm",
                "left",
                "--pose-json",
                r#"{"pos":[0.4,NaN,0.1],"quat_xyzw":[0,0,0,1]}"#,
            ],
            T,
        ),
        "--pose-json",
    );
    let out = rpo(
        &[
            "robot",
            "ik",
            "--arm",
            "left",
            "--pose-json",
            r#"{"pos":[3,0,0],"quat_xyzw":[0,0,0,1]}"#,
        ],
        T,
    );
    assert_eq!(
        out.status.code(),
        Some(1),
        "unreachable is a failure, not bad input"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("no IK solution"));
}

#[test]
fn capture_launches_the_world_when_none_is_running() {
    let prefix = unique_prefix("capture");
    let dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let ply = dir.join("cloud.ply");
    let set_prefix = format!("ipc.service_prefix={prefix}");
    let out = rpo(
        &[
            "--set",
            &set_prefix,
            "--set",
            "camera.width_px=320",
            "--set",
            "camera.height_px=240",
            "camera",
            "capture",
            "--shape",
            "cuboid",
            "--dims",
            "0.1",
            "0.06",
            "0.05",
            "--pose-json",
            r#"{"pos":[0.42,0.0,0.025],"quat_xyzw":[0,0,0,1]}"#,
            "--out",
            ply.to_str().unwrap(),
        ],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["points"], 100);
    let text = std::fs::read_to_string(&ply).unwrap();
    assert!(text.starts_with("ply"));
    assert!(text.contains("element vertex 100"));
    assert!(
        services_under(&prefix).is_empty(),
        "capture stopped what it launched and left nothing behind"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Numbers out of range end with exit 2 and one line before any work starts (they panicked on
/// a negative duration, or ran out of memory reserving records or problems).
#[test]
fn out_of_range_numbers_are_refused_before_any_work() {
    let dir = std::env::temp_dir().join(unique_prefix("numbers"));
    let out_dir = dir.join("data");
    let out_dir = out_dir.to_str().unwrap();
    let problems = dir.join("p.json");
    let problems = problems.to_str().unwrap();
    let cases: [(&[&str], &str); 5] = [
        (&["demo", "--budget-s=-1"], "--budget-s"),
        (
            &["eval", "--problems", problems, "--samplers", "40"],
            "--samplers",
        ),
        (&["demo", "--budget-s", "NaN"], "--budget-s"),
        (
            &[
                "datagen",
                "--skill",
                "grasp",
                "--records",
                "100000000000000000",
                "--out",
                out_dir,
            ],
            "--records",
        ),
        (
            &[
                "problems",
                "--objects",
                "100000",
                "--per-object",
                "100000",
                "--out",
                problems,
            ],
            "--per-object",
        ),
    ];
    for (args, needle) in cases {
        let out = rpo(args, T);
        assert_clean_error(&out, needle);
    }
    assert!(!std::path::Path::new(problems).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 21: problems by construction on a family of meshes, carried in the file with their
/// shape, replay from their witnesses (a mesh's vertices read back exactly); an unknown family
/// is one line.
#[test]
fn problems_on_prisms_are_built_carry_their_mesh_and_replay() {
    let dir = std::env::temp_dir().join(unique_prefix("prisms"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("prisms.json");
    let file_s = file.to_str().unwrap();
    let out = rpo(
        &[
            "problems",
            "--skeleton",
            "pg",
            "--shapes",
            "prisms",
            "--objects",
            "3",
            "--per-object",
            "2",
            "--seed",
            "1",
            "--out",
            file_s,
        ],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let problems = doc["problems"].as_array().unwrap();
    assert!(!problems.is_empty(), "no prism problem built: {doc}");
    for p in problems {
        assert_eq!(p["object"]["shape"], "convex_mesh", "{p}");
        assert!(p["object"]["vertices"].as_array().unwrap().len() >= 6);
    }
    assert_eq!(doc["generator"][0]["construction"]["shapes"][0], "prisms");
    let replay = rpo(&["problems", "--replay", file_s], T);
    let stdout = String::from_utf8_lossy(&replay.stdout);
    assert!(
        replay.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    assert!(
        stdout.contains(&format!("{0} of {0} witnesses replay", problems.len())),
        "{stdout}"
    );
    assert_clean_error(
        &rpo(
            &["problems", "--shapes", "cuboids,spheres", "--out", file_s],
            T,
        ),
        "unknown shape family \"spheres\"",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 21: the privileged fidelity bench runs on another family.
#[test]
fn fidelity_runs_on_another_family() {
    let dir = std::env::temp_dir().join(unique_prefix("fid"));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("fid.json");
    let run = rpo(
        &[
            "bench",
            "fidelity",
            "--shapes",
            "prisms",
            "--skill",
            "push_right",
            "--samples",
            "3",
            "--out",
            out.to_str().unwrap(),
        ],
        T,
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(doc["args"]["shapes"], "prisms");
    assert_eq!(doc["skills"][0]["samples"], 3, "{doc}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 25, finding 6: products of in-range options built 2·10⁹ trials up front, attempts
/// and draws were unbounded, far-out joint angles gave a pose of zeros, and summed counts
/// wrapped.
#[test]
fn products_of_options_far_out_joints_and_huge_counts_are_bounded() {
    let dir = std::env::temp_dir().join(unique_prefix("products"));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let problems = dir.join("p.json");
    let problems = problems.to_str().unwrap();
    let joints = ["1e308", "0", "0", "0", "0", "0", "0"];
    let mut fk = vec!["robot", "fk", "--arm", "right", "--joints"];
    fk.extend(joints);
    let cases: [(&[&str], &str); 4] = [
        (
            &[
                "experiment",
                "single-step",
                "--skill",
                "pull_right",
                "--objects",
                "10000",
                "--starts",
                "100000",
                "--arm",
                "uniform",
                "--out",
                out,
            ],
            "trials, allowed at most 1000000",
        ),
        (
            &["problems", "--attempts", "4000000000", "--out", problems],
            "--attempts",
        ),
        (
            &["problems", "--draws", "4000000000", "--out", problems],
            "--draws",
        ),
        (&fk, "outside its limits"),
    ];
    for (args, needle) in cases {
        assert_clean_error(&rpo(args, T), needle);
    }
    assert!(!std::path::Path::new(problems).exists());
    assert!(!std::path::Path::new(out).join("trials.jsonl").exists());

    // Two tasks each counting u64::MAX sampler jobs: the sum saturates.
    let task = serde_json::json!({
        "executed": false,
        "planning_time_s": 1.0,
        "timings": {"sampler_jobs": u64::MAX, "registration_jobs": 1},
    });
    let results = dir.join("results.json");
    std::fs::write(
        &results,
        serde_json::json!({"results": [task.clone(), task]}).to_string(),
    )
    .unwrap();
    let shown = rpo(
        &["bench", "task", "--results", results.to_str().unwrap()],
        T,
    );
    let stdout = String::from_utf8_lossy(&shown.stdout);
    assert!(
        shown.status.success(),
        "{}",
        String::from_utf8_lossy(&shown.stderr)
    );
    assert!(
        stdout.contains(&format!("{} sampler jobs", u64::MAX)),
        "the sum saturates: {stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Bad runs are refused before anything starts: a file none of whose problems is valid (it
/// launched the set and exited 0), an unwritable results file (found after the first problem),
/// a shape with no resting pose (it printed `[]` with exit 0).
#[test]
fn hopeless_runs_are_refused_before_the_set_starts() {
    let prefix = unique_prefix("hopeless");
    let set = format!("ipc.service_prefix={prefix}");
    let dir = std::env::temp_dir().join(&prefix);
    std::fs::create_dir_all(&dir).unwrap();
    let invalid = dir.join("invalid.json");
    std::fs::write(
        &invalid,
        r#"{"problems": [{"id": "a", "object": {"shape": "cuboid", "dims": [0.05, 0.05, 0.05]},
            "start": {"pos": [0.4, 0.0, 0.025], "quat_xyzw": [0, 0, 0, 1]},
            "goal": {"pos": [0.4, 0.0, 0.025], "quat_xyzw": [0, 0, 0, 1]},
            "skeleton": ["fly"]}]}"#,
    )
    .unwrap();
    let out = rpo(
        &[
            "--set",
            &set,
            "eval",
            "--problems",
            invalid.to_str().unwrap(),
        ],
        T,
    );
    assert_clean_error(&out, "none of its 1 problem(s) is valid");
    assert!(services_under(&prefix).is_empty(), "nothing may start");

    let valid = dir.join("valid.json");
    let made = rpo(
        &[
            "problems",
            "--skeleton",
            "pg",
            "--objects",
            "1",
            "--per-object",
            "1",
            "--out",
            valid.to_str().unwrap(),
        ],
        T,
    );
    assert!(made.status.success());
    let out = rpo(
        &[
            "--set",
            &set,
            "eval",
            "--problems",
            valid.to_str().unwrap(),
            "--out",
            "/nonexistent-rpo-dir/results.json",
        ],
        T,
    );
    assert_clean_error(&out, "--out");
    assert!(services_under(&prefix).is_empty(), "nothing may start");

    let out = rpo(
        &[
            "scene",
            "stable-poses",
            "--shape",
            "cuboid",
            "--dims",
            "0.1",
            "0.1",
            "1e-9",
        ],
        T,
    );
    assert_clean_error(&out, "no stable resting pose");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 21: every bad mesh file is one line naming the file and the fault, exit 2, before any
/// work starts; a good one is inspected (size, pieces, stable poses, the cameras' cloud).
#[test]
fn mesh_files_are_inspected_and_bad_ones_refused_in_one_line() {
    let dir = std::env::temp_dir().join(unique_prefix("meshcli"));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path.to_str().unwrap().to_string()
    };
    // An L-shaped slab in millimetres, as an OBJ with quads.
    let (v, t) = shapes::meshes::extrude(
        &[
            [0.0, 0.0],
            [100.0, 0.0],
            [100.0, 30.0],
            [30.0, 30.0],
            [30.0, 80.0],
            [0.0, 80.0],
        ],
        50.0,
    );
    let mut obj = String::new();
    for p in &v {
        obj.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    for f in &t {
        obj.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    let good = write("ell.obj", obj.as_bytes());
    let cloud = dir.join("ell.ply");
    let out = rpo(
        &[
            "scene",
            "inspect",
            "--mesh",
            &good,
            "--units",
            "mm",
            "--out",
            cloud.to_str().unwrap(),
        ],
        T,
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for needle in [
        "triangle mesh of 20 triangles",
        "size: 100.0 x 80.0 x 50.0 mm",
        "convex piece(s)",
        "stable poses",
        "points (",
    ] {
        assert!(stdout.contains(needle), "{needle:?} missing in {stdout}");
    }
    assert!(std::fs::metadata(&cloud).unwrap().len() > 100);

    let open: String = obj
        .lines()
        .take(obj.lines().count() - 1)
        .collect::<Vec<_>>()
        .join("\n");
    let mut nan = obj.clone();
    nan.replace_range(0..obj.find('\n').unwrap(), "v nan 0 0");
    let flat = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n";
    let garbage: Vec<u8> = (0..4000u32).map(|i| (i * 7919 % 251) as u8).collect();
    let mm = vec!["--units", "mm"];
    let cases: Vec<(String, Vec<&str>, &str)> = vec![
        (write("empty.stl", b""), mm.clone(), "not a valid STL"),
        (write("junk.ply", &garbage), mm.clone(), "not a valid PLY"),
        (write("cut.obj", b"v 0 0 0\nv 1 0"), mm.clone(), ""),
        (write("nan.obj", nan.as_bytes()), mm.clone(), "non-finite"),
        (write("flat.obj", flat.as_bytes()), vec![], "zero volume"),
        (
            write("open.obj", open.as_bytes()),
            mm.clone(),
            "pass --hull",
        ),
        (good.clone(), vec![], "larger than the table"),
        (
            good.clone(),
            vec!["--units", "mm", "--scale", "0.05"],
            "smaller than",
        ),
    ];
    for (path, extra, needle) in &cases {
        let mut args = vec!["scene", "inspect", "--mesh", path.as_str()];
        args.extend(extra);
        let out = rpo(&args, T);
        assert_clean_error(&out, needle);
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(path.as_str()),
            "the line names the file"
        );
    }
    // The open mesh with --hull is its hull; a mesh and families at once are refused.
    let out = rpo(
        &[
            "scene",
            "inspect",
            "--mesh",
            &write("open2.obj", open.as_bytes()),
            "--units",
            "mm",
            "--hull",
        ],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("convex mesh"));
    assert_clean_error(
        &rpo(&["problems", "--mesh", &good, "--shapes", "prisms"], T),
        "--mesh and --shapes",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 21: construction and `--replay` on a family that is not convex (T-shaped slabs): the
/// file carries each triangle mesh and its family, and every witness replays.
#[test]
fn problems_on_t_shapes_carry_their_triangles_and_replay() {
    let dir = std::env::temp_dir().join(unique_prefix("tshapes"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("t.json");
    let file_s = file.to_str().unwrap();
    let out = rpo(
        &[
            "problems",
            "--skeleton",
            "pg",
            "--shapes",
            "t_shapes",
            "--objects",
            "4",
            "--per-object",
            "1",
            "--seed",
            "0",
            "--out",
            file_s,
        ],
        T,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let problems = doc["problems"].as_array().unwrap();
    assert!(!problems.is_empty(), "no T-shape problem built: {doc}");
    for p in problems {
        assert_eq!(p["object"]["shape"], "tri_mesh", "{p}");
        assert_eq!(p["family"], "t_shapes", "{p}");
        assert!(p["object"]["triangles"].as_array().unwrap().len() >= 12);
    }
    let replay = rpo(&["problems", "--replay", file_s], T);
    let stdout = String::from_utf8_lossy(&replay.stdout);
    assert!(
        replay.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&replay.stderr)
    );
    assert!(
        stdout.contains(&format!("{0} of {0} witnesses replay", problems.len())),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
