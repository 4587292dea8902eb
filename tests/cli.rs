//! The `kt` command line, run as a user would.

mod common;
use common::Scratch;

use std::process::Command;

fn kt(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_kt")).args(args).output().expect("kt runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `cmd`'s output, retried while the kernel reports the program busy (ETXTBSY): a test on
/// another thread that forks while this one copies an executable holds the copy open for
/// writing in its child until that child's exec, and running the copy then fails.
fn output_of_copied(cmd: &mut Command) -> std::process::Output {
    const ETXTBSY: i32 = 26;
    for _ in 0..200 {
        match cmd.output() {
            Err(e) if e.raw_os_error() == Some(ETXTBSY) => std::thread::sleep(std::time::Duration::from_millis(10)),
            other => return other.expect("the copied kt runs"),
        }
    }
    panic!("the copied kt stayed busy for 2 s")
}

fn last_json(stdout: &str) -> serde_json::Value {
    serde_json::from_str(stdout.lines().last().expect("output")).expect("last line is JSON")
}

#[test]
fn version_names_the_commit_the_program_was_built_from() {
    let (code, out, err) = kt(&["--version"]);
    assert_eq!(code, 0, "{err}");
    let head = Command::new("git")
        .args(["rev-parse", "HEAD"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let prefix = format!("kt {}, commit ", env!("CARGO_PKG_VERSION"));
    let commit = out.trim().strip_prefix(&prefix).unwrap_or_else(|| panic!("kt --version printed {out:?}"));
    assert_eq!(commit.strip_suffix("-dirty").unwrap_or(commit), head, "kt --version printed {out:?}");
}

#[test]
fn robot_prints_the_chain_and_the_flange_pose() {
    let (code, out, err) = kt(&["robot", "--fk", "0,-1.5707963267948966,0,-1.5707963267948966,0,0", "--link", "tool0"]);
    assert_eq!(code, 0, "{err}");
    for name in [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
        "robotiq_85_left_finger_joint",
    ] {
        assert!(out.contains(name), "{name} missing from:\n{out}");
    }
    assert!(out.contains("mimic: robotiq_85_right_finger_joint"));
    // Arm pointing straight up and wrist 1 turned so wrist 2's axis is vertical too: the
    // flange sits above the base at the summed lengths, offset sideways by the link offsets.
    let v = last_json(&out);
    let p: Vec<f64> = v["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let expected = [0.0, 0.13585 - 0.1197 + 0.093 + 0.0823, 0.089159 + 0.425 + 0.39225 + 0.09465];
    for (a, b) in p.iter().zip(expected) {
        assert!((a - b).abs() < 1e-9, "flange at {p:?}, expected {expected:?}");
    }
    let q: Vec<f64> = v["quaternion_xyzw"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((q.iter().map(|x| x * x).sum::<f64>() - 1.0).abs() < 1e-12);
}

#[test]
fn robot_defaults_to_the_tcp() {
    let (code, out, _) = kt(&["robot", "--fk", "0"]);
    assert_eq!(code, 0);
    assert!(out.contains("tool frame: tcp"));
    let (_, flange, _) = kt(&["robot", "--fk", "0", "--link", "tool0"]);
    let (a, b) = (last_json(&out), last_json(&flange));
    let dist: f64 = (0..3)
        .map(|i| (a["position"][i].as_f64().unwrap() - b["position"][i].as_f64().unwrap()).powi(2))
        .sum::<f64>()
        .sqrt();
    assert!((dist - 0.14).abs() < 1e-9, "tcp is {dist} m from the flange");
}

#[test]
fn robot_reports_bad_input() {
    let (code, _, err) = kt(&["robot", "--urdf", "/nonexistent/arm.urdf"]);
    assert_ne!(code, 0);
    assert!(err.contains("/nonexistent/arm.urdf"), "{err}");
    let (code, _, err) = kt(&["robot", "--fk", "0,0,0,0,0,0,0,0,0"]);
    assert_ne!(code, 0);
    assert!(err.contains("9 values but the chain has 7"), "{err}");
    let (code, _, err) = kt(&["robot", "--fk", "0,0,9"]);
    assert_ne!(code, 0);
    assert!(err.contains("elbow_joint"), "{err}");
    let (code, _, err) = kt(&["robot", "--link", "nope", "--fk", "0"]);
    assert_ne!(code, 0);
    assert!(err.contains("no link named \"nope\""), "{err}");
}

#[test]
fn pick_demo_succeeds() {
    let (code, out, err) = kt(&["pick-demo", "--seed", "3"]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("grasped block") && out.trim_end().ends_with("result: SUCCESS"), "{out}");
}

#[test]
fn demos_skip_what_exists_and_clean_partial_files() {
    let out = Scratch::absent("kt-cli-demos");
    let args = [
        "demos",
        "--task",
        "push_buttons",
        "--episodes",
        "2",
        "--split",
        "test",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ];
    let (code, first, err) = kt(&args);
    assert_eq!(code, 0, "{first}\n{err}");
    assert!(first.contains("2 written, 0 already there, 0 failed"), "{first}");
    let dir = out.join("push_buttons");
    std::fs::write(dir.join("test_0009_seed_1.mcap.partial"), b"interrupted").unwrap();
    let (code, second, _) = kt(&args);
    assert_eq!(code, 0);
    assert!(second.contains("0 written, 2 already there"), "{second}");
    let names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert!(names.iter().all(|n| n.starts_with("test_") && n.ends_with(".mcap")));
    let (code, _, err) =
        kt(&["demos", "--task", "push_buttons", "--split", "validation", "--out", out.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("--split must be train or test"), "{err}");
}

/// Every file under `dir`, relative to it, with its bytes.
fn tree(dir: &std::path::Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    fn walk(root: &std::path::Path, dir: &std::path::Path, out: &mut std::collections::BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.insert(p.strip_prefix(root).unwrap().display().to_string(), std::fs::read(&p).unwrap());
            }
        }
    }
    let mut out = Default::default();
    walk(dir, dir, &mut out);
    out
}

#[test]
fn an_installed_kt_finds_its_scenes_without_the_source_tree() {
    // A copy of the program in a folder of its own, run from elsewhere, with no KT_SCENES: it
    // falls back to the scenes embedded at build time.
    let dir = Scratch::new("kt-installed");
    let exe = dir.join("kt");
    std::fs::copy(env!("CARGO_BIN_EXE_kt"), &exe).unwrap();
    let out = output_of_copied(
        Command::new(&exe)
            .args(["run-demo", "--task", "push_buttons", "--seed", "1"])
            .env_remove("KT_SCENES")
            .current_dir(&dir),
    );
    assert!(out.status.success(), "{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    // The embedded copy is the source tree's scenes folder, file for file.
    if std::env::var_os("KT_SCENES").is_none() {
        let source = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
        assert_eq!(tree(&harness::robot::scenes_dir()), tree(&source));
    }
    // A scenes folder beside the program takes precedence, and a broken one is reported.
    std::fs::create_dir_all(dir.join("scenes/ur5")).unwrap();
    std::fs::write(dir.join("scenes/ur5/ur5.urdf"), "<robot name=\"broken\">").unwrap();
    let out = output_of_copied(Command::new(&exe).args(["robot"]).env_remove("KT_SCENES"));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("ur5.urdf"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn bad_counts_and_task_lists_are_refused_by_name() {
    let out = Scratch::absent("kt-cli-flags");
    let o = out.to_str().unwrap();
    // `kt train` on push_buttons with `extra` flags.
    let train_with = |extra: &[&'static str]| {
        let mut args = vec!["train", "--task", "push_buttons", "--demos", o, "--out", o];
        args.extend_from_slice(extra);
        args
    };
    for (args, expected) in [
        (
            vec!["eval", "--task", "push_buttons,push_buttons", "--episodes", "1", "--out", o],
            "names push_buttons twice",
        ),
        (vec!["eval", "--task", "push_buttons", "--episodes", "0", "--out", o], "--episodes must be at least 1"),
        (
            vec!["eval", "--task", "push_buttons", "--episodes", "1", "--shards", "0", "--out", o],
            "--shards must be at least 1",
        ),
        (
            vec!["eval", "--task", "push_buttons", "--episodes", "1", "--jobs", "0", "--out", o],
            "--jobs must be at least 1",
        ),
        (vec!["demos", "--task", "push_buttons", "--episodes", "0", "--out", o], "--episodes must be at least 1"),
        (vec!["robot", "--fk", "nan"], "outside the limits"),
        (
            vec!["train", "--task", "push_buttons", "--demos", o, "--out", o, "--set", "lerning_rate=1e-3"],
            "--set lerning_rate=1e-3: unknown key \"lerning_rate\"",
        ),
        (vec!["bench", "policy", "--set", "use_mask=2"], "key \"model.use_mask\" is 2; it must be true or false"),
        (
            train_with(&["--demo-augmentation-min-distance=-1"]),
            "--demo-augmentation-min-distance must be a finite number of metres, at least 0 (got -1)",
        ),
        (
            train_with(&["--demo-augmentation-min-distance", "NaN"]),
            "--demo-augmentation-min-distance must be a finite number of metres, at least 0 (got NaN)",
        ),
        (train_with(&["--demo-augmentation-min-distance", "0.05"]), "so it needs --demo-augmentation-every K"),
    ] {
        let (code, _, err) = kt(&args);
        assert_ne!(code, 0, "{args:?} was accepted");
        assert!(err.contains(expected), "{args:?}: expected \"{expected}\" in: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(!out.join("episodes.jsonl").exists(), "a refused run wrote episodes");
}

#[test]
fn per_task_checkpoints_give_one_table_through_the_manifest() {
    let root = Scratch::new("kt-cli-manifest");
    let demos = root.join("demos");
    let ckpt = root.join("ckpt");
    let d = demos.to_str().unwrap();
    // Folder names that are not the task names: only the manifest links them.
    let held_out = root.join("held_out");
    let h = held_out.to_str().unwrap();
    for (task, folder) in [("push_buttons", "pb_run"), ("open_drawer", "od_run")] {
        let (code, out, err) = kt(&["demos", "--task", task, "--episodes", "1", "--size", "32", "--out", d]);
        assert_eq!(code, 0, "{out}\n{err}");
        let (code, out, err) =
            kt(&["demos", "--task", task, "--episodes", "1", "--size", "32", "--split", "test", "--out", h]);
        assert_eq!(code, 0, "{out}\n{err}");
        let o = ckpt.join(folder);
        let (code, out, err) = kt(&[
            "train",
            "--task",
            task,
            "--demos",
            &format!("{d}/{task}"),
            "--steps",
            "3",
            "--validation",
            h,
            "--validate-every",
            "2",
            "--set",
            "learning_rate=5e-4",
            "--out",
            o.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}\n{err}");
        // The override, and the preset's value of every other key.
        let written = policy::TrainingConfig::from_json_file(&o.join("config.json")).unwrap();
        assert_eq!(written, policy::TrainingConfig::cpu_small().with_learning_rate(5e-4));
        assert!(out.contains(&format!("recorded in {}", ckpt.join("checkpoints.json").display())), "{out}");
        // Every step's row; the held-out columns filled at step 2 and at the last step.
        let csv = std::fs::read_to_string(o.join("curves.csv")).unwrap();
        let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 4, "{csv}");
        let val_loss = rows[0].iter().position(|&c| c == "val_loss").unwrap();
        let filled: Vec<bool> = rows[1..].iter().map(|r| !r[val_loss].is_empty()).collect();
        assert_eq!(filled, [false, true, true], "{csv}");
        assert!(rows[2][val_loss].parse::<f64>().unwrap().is_finite(), "{csv}");
        assert!(o.join("curves.png").is_file());
    }
    // Resuming with another training key than the checkpoint's is refused, naming it; with the
    // same ones the run goes on (here: it is at its --steps already).
    let pb = ckpt.join("pb_run");
    let pb_demos = format!("{d}/push_buttons");
    let resume = |set: &[&str]| {
        let mut args = vec!["train", "--task", "push_buttons", "--demos", &pb_demos, "--steps", "3", "--resume"];
        args.extend_from_slice(set);
        args.extend_from_slice(&["--out", pb.to_str().unwrap()]);
        kt(&args)
    };
    let (code, _, err) = resume(&[]);
    assert_ne!(code, 0);
    assert!(err.contains("learning_rate 0.0005 (asked: 0.001)"), "{err}");
    let (code, out, err) = resume(&["--set", "learning_rate=5e-4"]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("already at step 3"), "{out}");
    // The checkpoint records the demo frames it trained on: other ones are refused, naming both.
    let state: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(pb.join("state.json")).unwrap()).unwrap();
    assert_eq!(state["demo_augmentation"], serde_json::json!({ "every": 0, "min_distance": 0.0 }), "{state}");
    let (code, _, err) = resume(&[
        "--set",
        "learning_rate=5e-4",
        "--demo-augmentation-every",
        "3",
        "--demo-augmentation-min-distance",
        "0.05",
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains("trained on keyframes only;")
            && err.contains("(asked: a sample every 3 dense frames too unless within 0.05 m of its keyframe)"),
        "{err}"
    );
    // Training demos given as held-out ones are refused by their split.
    let (code, _, err) = kt(&[
        "train",
        "--task",
        "push_buttons",
        "--demos",
        d,
        "--steps",
        "1",
        "--validation",
        d,
        "--out",
        root.join("x").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("train"), "{err}");
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("checkpoints.json")).unwrap()).unwrap();
    assert_eq!(manifest["checkpoints"]["push_buttons"], "pb_run");
    assert_eq!(manifest["checkpoints"]["open_drawer"], "od_run");
    let policy = format!("transporter:{}", ckpt.display());
    // Offline evaluation on the held-out demo: one row per keyframe, in order, against the
    // demo's own keyframes, and one table row per keyframe index.
    let offline = root.join("offline");
    let o = offline.to_str().unwrap();
    let run_offline = |extra: &[&str]| {
        let mut args = vec!["offline", "--task", "push_buttons", "--policy", &policy, "--demos", h, "--out", o];
        args.extend_from_slice(extra);
        kt(&args)
    };
    let (code, out, err) = run_offline(&[]);
    assert_eq!(code, 0, "{out}\n{err}");
    let samples: Vec<harness::demo::Sample> =
        harness::demo::SampleStream::open(&held_out.join("push_buttons")).unwrap().collect::<Result<_, _>>().unwrap();
    let rows: Vec<serde_json::Value> = std::fs::read_to_string(offline.join("offline.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), samples.len());
    for (r, s) in rows.iter().zip(&samples) {
        assert_eq!(r["keyframe"], s.index, "{r}");
        assert_eq!(r["demo_open"], s.action.gripper_open > 0.5, "{r}");
        let demo: Vec<f64> = r["demo_position"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(demo, s.reached_pose.translation.to_array(), "the reached pose is the reference");
        let proposed: Vec<f64> =
            r["proposed_position"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let d = demo.iter().zip(&proposed).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        assert!((r["translation_error"].as_f64().unwrap() - d).abs() < 1e-9, "{r}");
    }
    let table: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(offline.join("offline.json")).unwrap()).unwrap();
    assert_eq!(table["keyframes"].as_array().unwrap().len(), samples.len(), "one demo: a row per keyframe");
    assert!(table["git_commit"].is_string() && table["config"]["model"].is_object(), "{table}");
    // Held-out demos given as training ones are refused by their split.
    let (code, _, err) = run_offline(&["--split", "train"]);
    assert_ne!(code, 0);
    assert!(err.contains("test") && err.contains("train"), "{err}");
    let results = root.join("results");
    let (code, out, err) = kt(&[
        "eval",
        "--task",
        "push_buttons,open_drawer",
        "--policy",
        &policy,
        "--episodes",
        "1",
        "--out",
        results.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    // One folder per task, and one table over both in --out itself.
    for task in ["push_buttons", "open_drawer"] {
        assert!(results.join(task).join("episodes.jsonl").is_file(), "{task}'s folder");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(results.join("summary.json")).unwrap()).unwrap();
    let tasks: Vec<&str> = summary["tasks"].as_array().unwrap().iter().map(|t| t["task"].as_str().unwrap()).collect();
    assert_eq!(tasks.len(), 2, "{summary}");
    assert!(tasks.contains(&"push_buttons") && tasks.contains(&"open_drawer"), "{tasks:?}");
    assert_eq!(std::fs::read_to_string(results.join("episodes.jsonl")).unwrap().lines().count(), 2);
    // One model served to two workers gives the records that every worker with its own copy
    // gives: each observation's keyframe does not depend on what it was batched with, and each
    // answer reaches the worker that asked.
    let mut records = Vec::new();
    for (jobs, batch) in [("2", "2"), ("1", "1")] {
        let dir = root.join(format!("served_{jobs}_{batch}"));
        let (code, out, err) = kt(&[
            "eval",
            "--task",
            "push_buttons",
            "--policy",
            &policy,
            "--episodes",
            "3",
            "--jobs",
            jobs,
            "--inference-batch",
            batch,
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}\n{err}");
        assert_eq!(
            out.contains("forward passes"),
            batch != "1",
            "the server reports its batches only when serving: {out}"
        );
        records.push(std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap());
    }
    assert_eq!(records[0].lines().count(), 3);
    assert_eq!(records[0], records[1]);
    let (code, _, err) =
        kt(&["eval", "--task", "push_buttons", "--policy", &policy, "--episodes", "1", "--inference-batch", "0"]);
    assert_ne!(code, 0);
    assert!(err.contains("--inference-batch must be at least 1"), "{err}");
    // A task the manifest does not list is refused by name before any episode runs.
    let (code, _, err) = kt(&["eval", "--task", "close_jar", "--policy", &policy, "--episodes", "1", "--out", d]);
    assert_ne!(code, 0);
    assert!(
        err.contains("checkpoints.json: no checkpoint for task close_jar (it lists open_drawer, push_buttons)"),
        "{err}"
    );
}

/// `kt bench render --frames 1` with `env` set: exit code and standard error.
fn bench_render_with(env: &[(&str, &str)]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_kt"))
        .args(["bench", "render", "--frames", "1", "--size", "32"])
        // The caller's own choices of backend and driver would decide the cases below.
        .env_remove("WGPU_BACKEND")
        .env_remove("VK_ADD_DRIVER_FILES")
        .envs(env.iter().copied())
        .output()
        .expect("kt runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn drawing_through_gl_unasked_is_warned_of_and_asking_for_it_is_not() {
    const WARNING: &str = "warning: drawing through";
    // No Vulkan driver to be found: wgpu falls back to GL (libegl1 and libgl1-mesa-dri, which
    // setup.sh installs with the Vulkan driver).
    let no_vulkan = [("VK_ICD_FILENAMES", "/nonexistent/icd.json"), ("VK_DRIVER_FILES", "/nonexistent/icd.json")];
    let (code, err) = bench_render_with(&[]);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains(WARNING), "warned on this machine's Vulkan driver: {err}");
    let (code, err) = bench_render_with(&no_vulkan);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains(WARNING) && err.contains("(Gl, ") && err.contains("WGPU_BACKEND=gl"), "{err}");
    let mut asked = no_vulkan.to_vec();
    asked.push(("WGPU_BACKEND", "gl"));
    let (code, err) = bench_render_with(&asked);
    assert_eq!(code, 0, "{err}");
    assert!(!err.contains(WARNING), "warned though GL was asked for: {err}");
    // A command that draws nothing does not warn.
    let out = Command::new(env!("CARGO_BIN_EXE_kt"))
        .arg("tasks")
        .env_remove("WGPU_BACKEND")
        .envs(no_vulkan)
        .output()
        .expect("kt runs");
    assert!(out.status.success() && !String::from_utf8_lossy(&out.stderr).contains(WARNING));
}
