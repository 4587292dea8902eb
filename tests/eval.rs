//! Evaluation: the oracle and random baselines, shards, crashes, and resuming.

mod common;
use common::Scratch;

use harness::eval::results::UNRECORDED_RENDERER;
use harness::eval::{
    merge, run_batch, run_batch_until, BatchOptions, PolicyFactory, RandomPolicy, RunInfo, ScriptedPolicy, Shard,
    Summary,
};
use harness::policy::Policy;
use harness::task::{Task, TaskInstance};
use std::sync::Arc;

/// A path for a run's output folder, not yet made.
fn scratch(name: &str) -> Scratch {
    Scratch::absent(&format!("kt-eval-{name}"))
}

fn info(policy: &str, tasks: &[Arc<dyn Task>], episodes: u64) -> RunInfo {
    RunInfo {
        policy: policy.into(),
        tasks: tasks.iter().map(|t| t.name().to_string()).collect(),
        episodes,
        base_seed: 0,
        split: "test".into(),
        variation: "0".into(),
        ignore_collisions_skips_table: false,
        max_keyframes: 25,
        git_commit: "test".into(),
        config: serde_json::json!({}),
        renderers: Vec::new(),
    }
}

fn scripted(_: &dyn Task) -> Result<Box<dyn Policy>, String> {
    Ok(Box::new(ScriptedPolicy::default()))
}

fn random(_: &dyn Task) -> Result<Box<dyn Policy>, String> {
    Ok(Box::new(RandomPolicy::default()))
}

fn run(
    policy: &PolicyFactory,
    tasks: &[Arc<dyn Task>],
    episodes: u64,
    shard: Option<Shard>,
    resume: bool,
    out: &std::path::Path,
) -> Summary {
    let options = BatchOptions { episodes, shard, resume, ..Default::default() };
    let info = info(&policy(tasks[0].as_ref()).unwrap().name(), tasks, episodes);
    run_batch(tasks, policy, &options, info, out, &mut |_| {}).unwrap()
}

#[test]
fn the_scripted_oracle_scores_at_least_95_percent_on_every_task() {
    let tasks = tasks::all();
    let out = scratch("oracle");
    let s = run(&scripted, &tasks, 20, None, false, &out);
    for t in &s.tasks {
        assert_eq!(t.episodes, 20);
        assert!(t.success_rate >= 0.95, "{}: {:.0}% ({:?})", t.task, 100.0 * t.success_rate, t.failures);
        // The summary's interval is the Wilson interval of its own counts (19/20 or 20/20 here;
        // the values are worked out in `wilson_intervals_match_hand_computed_values`).
        let expected = match t.successes {
            20 => (0.83887, 1.0),
            19 => (0.76387, 0.99112),
            k => panic!("{}: {k} successes of 20 passed the 95% check", t.task),
        };
        assert!(
            (t.ci95.0 - expected.0).abs() < 1e-4 && (t.ci95.1 - expected.1).abs() < 1e-4,
            "{}: ci95 {:?} for {}/20, expected {expected:?}",
            t.task,
            t.ci95,
            t.successes
        );
    }
    for f in ["episodes.jsonl", "run.json", "summary.md", "summary.csv", "summary.json", "success.png", "success.svg"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(md.contains("| open_drawer | 20 |") && md.contains("**average**"), "{md}");
}

/// A random policy solves almost nothing. The exception is open_drawer: a straight line (or,
/// after a failed collision-free plan, a path ignoring task objects, as RLBench retries) that
/// sweeps the kinematic arm through the chest knocks a drawer open; 5 of 50 random episodes did
/// (results/oracles).
#[test]
fn a_random_policy_scores_at_most_5_percent_except_by_knocking_a_drawer_open() {
    let tasks = tasks::all();
    let s = run(&random, &tasks, 20, None, false, &scratch("random"));
    let total: usize = s.tasks.iter().filter(|t| t.task != "open_drawer").map(|t| t.successes).sum();
    for t in &s.tasks {
        let limit = if t.task == "open_drawer" { 0.2 } else { 0.05 };
        assert!(t.success_rate <= limit, "{}: random scored {:.0}%", t.task, 100.0 * t.success_rate);
    }
    assert!(total <= 4);
}

#[test]
fn two_shards_merged_equal_the_unsharded_run() {
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap(), tasks::by_name("close_jar").unwrap()];
    let whole = run(&scripted, &tasks, 6, None, false, &scratch("whole"));
    let (a, b) = (scratch("shard0"), scratch("shard1"));
    let s0 = run(&scripted, &tasks, 6, Some(Shard { index: 0, count: 2 }), false, &a);
    run(&scripted, &tasks, 6, Some(Shard { index: 1, count: 2 }), false, &b);
    assert_eq!(s0.tasks[0].episodes, 3);
    let merged = merge(&[&a, &b], &scratch("merged"), false).unwrap();
    assert_eq!(merged, whole);
    // One shard alone, or one shard twice, is not the run: refused, and nothing is written.
    let alone = scratch("alone");
    let e = merge(&[&a], &alone, false).unwrap_err();
    assert!(e.contains("6 of the run's 12 episodes") && e.contains("merge every shard"), "{e}");
    assert!(e.contains(&a.join("episodes.jsonl").display().to_string()), "the folders are not named: {e}");
    assert!(!alone.join("summary.json").exists());
    let e = merge(&[&a, &b, &a], &scratch("twice"), true).unwrap_err();
    assert!(e.contains("in an earlier folder too"), "{e}");
    // Asked for, a partial merge is written and says so: which episodes, and how many.
    let partial = merge(&[&a], &alone, true).unwrap();
    assert_eq!(partial.missing_episodes.len(), 6);
    assert_eq!(partial.tasks.iter().map(|t| t.episodes).sum::<usize>(), 6);
    let md = std::fs::read_to_string(alone.join("summary.md")).unwrap();
    assert!(md.contains("**Partial**: 6 of the run's 12 episodes are missing"), "{md}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(alone.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["missing_episodes"].as_array().unwrap().len(), 6);
    assert!(merged.missing_episodes.is_empty() && !merged.markdown().contains("Partial"));
}

#[test]
fn runs_of_different_tasks_merge_into_one_table() {
    let both: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap(), tasks::by_name("close_jar").unwrap()];
    let whole = run(&scripted, &both, 4, None, false, &scratch("both"));
    let (p, c) = (scratch("only_push"), scratch("only_jar"));
    run(&scripted, &both[..1], 4, None, false, &p);
    // One task's run itself sharded: the merge takes shards and task runs together.
    let (c0, c1) = (scratch("jar0"), scratch("jar1"));
    run(&scripted, &both[1..], 4, Some(Shard { index: 0, count: 2 }), false, &c0);
    run(&scripted, &both[1..], 4, Some(Shard { index: 1, count: 2 }), false, &c1);
    let merged = merge(&[&p, &c0, &c1], &c, false).unwrap();
    assert_eq!(merged, whole);
    assert_eq!(merged.run.tasks, ["push_buttons", "close_jar"]);
    // A task in two folders is an episode given twice; a run of another length is another run.
    let e = merge(&[&p, &c0, &c1, &p], &scratch("twice_task"), false).unwrap_err();
    assert!(e.contains("in an earlier folder too"), "{e}");
    let short = scratch("short");
    run(&scripted, &both[1..], 3, None, false, &short);
    let e = merge(&[&p, &short], &scratch("mixed"), false).unwrap_err();
    assert!(e.contains("a different run"), "{e}");
    // Missing a task's shard is incomplete, as for one task.
    let e = merge(&[&p, &c0], &scratch("holey"), false).unwrap_err();
    assert!(e.contains("2 of the run's 8 episodes"), "{e}");
    // Per-task checkpoints have per-task configs: the merged run keeps each task's.
    let mut info: serde_json::Value = serde_json::from_slice(&std::fs::read(p.join("run.json")).unwrap()).unwrap();
    info["config"] = serde_json::json!({ "scene_res": 24 });
    std::fs::write(p.join("run.json"), info.to_string()).unwrap();
    let merged = merge(&[&p, &c0, &c1], &scratch("configs"), false).unwrap();
    assert_eq!(merged.run.config["per_task"]["push_buttons"]["scene_res"], 24);
    assert_eq!(merged.run.config["per_task"]["close_jar"], whole.run.config);
    assert_eq!(merged.tasks, whole.tasks);
    assert_eq!(merged.run.git_commit, "test", "one commit throughout stays as it is");
    // Folders written by different builds keep every build's commit with its tasks.
    for (dir, commit) in [(&c0, "aaa"), (&c1, "bbb")] {
        let mut info: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("run.json")).unwrap()).unwrap();
        info["git_commit"] = serde_json::json!(commit);
        std::fs::write(dir.join("run.json"), info.to_string()).unwrap();
    }
    let merged = merge(&[&p, &c0, &c1], &scratch("commits"), false).unwrap();
    assert_eq!(merged.run.git_commit, "test (push_buttons); aaa (close_jar); bbb (close_jar)");
    assert!(merged.markdown().contains("commit test (push_buttons); aaa (close_jar); bbb (close_jar)"));
}

/// A scripted run of 3 push_buttons episodes in a fresh folder: its tasks, the folder, its
/// episodes.jsonl and that file's text.
fn three_push_buttons_episodes(name: &str) -> (Vec<Arc<dyn Task>>, Scratch, std::path::PathBuf, String) {
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap()];
    let out = scratch(name);
    run(&scripted, &tasks, 3, None, false, &out);
    let path = out.join("episodes.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
    (tasks, out, path, text)
}

#[test]
fn records_that_do_not_belong_to_the_run_are_refused_naming_the_line() {
    let (tasks, out, path, text) = three_push_buttons_episodes("foreign");
    let resume = BatchOptions { episodes: 3, resume: true, ..Default::default() };
    let rec: serde_json::Value = serde_json::from_str(text.lines().nth(1).unwrap()).unwrap();
    for (what, edit, expected) in [
        ("index outside the run", ("index", serde_json::json!(7)), "outside this run's 3 episodes"),
        ("seed of another index", ("seed", serde_json::json!(12345)), "has seed 12345"),
        ("another task", ("task", serde_json::json!("close_jar")), "not one of this run's"),
    ] {
        let mut bad = rec.clone();
        bad[edit.0] = edit.1;
        let lines: Vec<String> = vec![text.lines().next().unwrap().into(), bad.to_string()];
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let e = run_batch(&tasks, &scripted, &resume, info("scripted", &tasks, 3), &out, &mut |_| {}).unwrap_err();
        assert!(e.contains("episodes.jsonl:2:") && e.contains(expected), "{what}: {e}");
    }
}

/// The scripted oracle, but it panics in one chosen episode.
struct Crashing {
    inner: ScriptedPolicy,
    crash_seed: u64,
    seed: u64,
}

impl Policy for Crashing {
    fn name(&self) -> String {
        "crashing".into()
    }
    fn reset(&mut self, e: &TaskInstance) {
        self.seed = e.seed;
        self.inner.reset(e);
    }
    fn needs_images(&self) -> bool {
        false
    }
    fn act(&mut self, o: &harness::observation::Observation) -> Result<harness::Keyframe, String> {
        if self.seed == self.crash_seed {
            panic!("injected failure");
        }
        self.inner.act(o)
    }
}

#[test]
fn a_panicking_episode_is_recorded_and_the_run_goes_on() {
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap()];
    let crash_seed = harness::demo::Split::Test.episode_seed(0, 2);
    let crashing = move |_: &dyn Task| -> Result<Box<dyn Policy>, String> {
        Ok(Box::new(Crashing { inner: ScriptedPolicy::default(), crash_seed, seed: 0 }))
    };
    let out = scratch("crash");
    let s = run(&crashing, &tasks, 5, None, false, &out);
    assert_eq!(s.tasks[0].episodes, 5);
    assert_eq!(s.tasks[0].successes, 4);
    assert_eq!(s.tasks[0].failures.get("crash"), Some(&1));
    let lines = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let crash = lines.lines().find(|l| l.contains("\"crash\"")).unwrap();
    assert!(crash.contains("injected failure"), "{crash}");
}

#[test]
fn a_run_killed_midway_and_resumed_gives_the_same_summary() {
    let tasks: Vec<Arc<dyn Task>> =
        vec![tasks::by_name("push_buttons").unwrap(), tasks::by_name("reach_and_drag").unwrap()];
    let full = run(&scripted, &tasks, 5, None, false, &scratch("full"));
    // Stop after 4 episodes, with half of the fifth line written.
    let out = scratch("killed");
    run(&scripted, &tasks, 5, None, false, &out);
    let text = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let cut = format!("{}\n{}", lines[..4].join("\n"), &lines[4][..lines[4].len() / 2]);
    std::fs::write(out.join("episodes.jsonl"), cut).unwrap();
    for f in ["summary.md", "summary.json", "summary.csv"] {
        std::fs::remove_file(out.join(f)).unwrap();
    }
    // Without --resume the folder is refused rather than overwritten.
    let refused = run_batch(
        &tasks,
        &scripted,
        &BatchOptions { episodes: 5, ..Default::default() },
        info("scripted", &tasks, 5),
        &out,
        &mut |_| {},
    );
    assert!(refused.unwrap_err().contains("--resume"));
    let mut ran = 0;
    let resumed = run_batch(
        &tasks,
        &scripted,
        &BatchOptions { episodes: 5, resume: true, ..Default::default() },
        info("scripted", &tasks, 5),
        &out,
        &mut |_| ran += 1,
    )
    .unwrap();
    assert_eq!(ran, 6, "only the missing episodes run again");
    assert_eq!(resumed, full);
    let records = std::fs::read_to_string(out.join("episodes.jsonl")).unwrap();
    assert_eq!(records.lines().count(), 10);
}

const SHARD_VARS: [&str; 5] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
];
/// Tells `shard_from_env_child` the `count` argument to pass (absent: `None`).
const CHILD_COUNT_VAR: &str = "KT_TEST_SHARD_COUNT";
const CHILD_PREFIX: &str = "shard_from_env: ";

/// Not a test of its own: `shards_come_from_slurm_or_kubernetes` runs it in a child process
/// whose environment holds exactly the variables of one case, so no test thread ever sees
/// the process environment change (and a CI job that runs inside a Slurm array or a
/// Kubernetes Job does not leak its own variables into the cases).
#[test]
#[ignore = "run by shards_come_from_slurm_or_kubernetes in a child process"]
fn shard_from_env_child() {
    let count = std::env::var(CHILD_COUNT_VAR).ok().map(|c| c.parse().unwrap());
    let result = match Shard::from_env(count) {
        Ok(Some(s)) => serde_json::json!({"shard": [s.index, s.count]}),
        Ok(None) => serde_json::json!({"none": true}),
        Err(e) => serde_json::json!({"error": e}),
    };
    println!("{CHILD_PREFIX}{result}");
}

/// `Shard::from_env(count)` with only `vars` set among the shard variables.
fn shard_from_env(vars: &[(&str, &str)], count: Option<u64>) -> serde_json::Value {
    let mut cmd = std::process::Command::new(std::env::current_exe().unwrap());
    cmd.args(["shard_from_env_child", "--exact", "--ignored", "--nocapture", "--test-threads=1"]);
    for v in SHARD_VARS.iter().chain([&CHILD_COUNT_VAR]) {
        cmd.env_remove(v);
    }
    cmd.envs(vars.iter().copied());
    if let Some(c) = count {
        cmd.env(CHILD_COUNT_VAR, c.to_string());
    }
    let out = cmd.output().expect("the test binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{vars:?} {count:?}: child failed:\n{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find_map(|l| l.split_once(CHILD_PREFIX).map(|(_, r)| r))
        .unwrap_or_else(|| panic!("no result in {stdout}"));
    serde_json::from_str(line).unwrap()
}

#[test]
fn shards_come_from_slurm_or_kubernetes() {
    let shard = |i: u64, n: u64| serde_json::json!({"shard": [i, n]});
    let none = serde_json::json!({"none": true});
    let refused = |v: &serde_json::Value| v.get("error").and_then(|e| e.as_str()).map(String::from);
    let slurm = |i: &'static str, n: &'static str| [("SLURM_ARRAY_TASK_ID", i), ("SLURM_ARRAY_TASK_COUNT", n)];

    // Neither scheduler: no shard, whatever count says; empty variables count as unset.
    assert_eq!(shard_from_env(&[], None), none);
    assert_eq!(shard_from_env(&[], Some(4)), none);
    assert_eq!(shard_from_env(&[("SLURM_ARRAY_TASK_ID", ""), ("JOB_COMPLETION_INDEX", "")], None), none);

    // Slurm job array: index and count from the environment, every index of the array.
    for i in 0..4u64 {
        let id = i.to_string();
        let mut cmd_vars = vec![("SLURM_ARRAY_TASK_ID", id.as_str()), ("SLURM_ARRAY_TASK_COUNT", "4")];
        assert_eq!(shard_from_env(&cmd_vars, None), shard(i, 4), "slurm {i}/4");
        cmd_vars.truncate(1);
        // Without SLURM_ARRAY_TASK_COUNT the given count is used.
        assert_eq!(shard_from_env(&cmd_vars, Some(4)), shard(i, 4), "slurm {i} with count 4");
    }
    for (vars, what) in [
        (slurm("4", "4"), "index == count"),
        (slurm("5", "4"), "index > count"),
        (slurm("0", "0"), "count 0"),
        (slurm("x", "4"), "non-numeric index"),
        (slurm("1", "four"), "non-numeric count"),
        (slurm("-1", "4"), "negative index"),
    ] {
        let r = shard_from_env(&vars, None);
        assert!(refused(&r).is_some(), "slurm {what}: {r}");
    }
    // An index with no count anywhere is refused: unsharded, every array task would run
    // every episode.
    let e = refused(&shard_from_env(&[("SLURM_ARRAY_TASK_ID", "2")], None)).expect("an index without a count");
    assert!(e.contains("SLURM_ARRAY_TASK_COUNT") && e.contains("--shards"), "{e}");
    // Arrays that start elsewhere than 0, or step: shards are numbered from 0 along the array.
    let array = |id: &'static str, min: &'static str, step: &'static str| {
        [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_COUNT", "8"),
            ("SLURM_ARRAY_TASK_MIN", min),
            ("SLURM_ARRAY_TASK_STEP", step),
        ]
    };
    assert_eq!(shard_from_env(&array("1", "1", "1"), None), shard(0, 8), "--array=1-8, first task");
    assert_eq!(shard_from_env(&array("8", "1", "1"), None), shard(7, 8), "--array=1-8, last task");
    assert_eq!(shard_from_env(&array("14", "0", "2"), None), shard(7, 8), "--array=0-14:2, last task");
    assert!(refused(&shard_from_env(&array("3", "0", "2"), None)).is_some(), "an id off the array's step");
    assert!(refused(&shard_from_env(&array("0", "1", "1"), None)).is_some(), "an id below the array's first");

    // Kubernetes indexed Job: the index from JOB_COMPLETION_INDEX, the count given (--shards).
    for n in 1..=5u64 {
        let mut episodes_seen = vec![0; 23];
        for i in 0..n {
            let index = i.to_string();
            let r = shard_from_env(&[("JOB_COMPLETION_INDEX", index.as_str())], Some(n));
            assert_eq!(r, shard(i, n), "kubernetes {i} of {n}");
            // The shards of a run partition its episodes, evenly.
            let s = Shard { index: r["shard"][0].as_u64().unwrap(), count: r["shard"][1].as_u64().unwrap() };
            let mine: Vec<u64> = (0..episodes_seen.len() as u64).filter(|&e| s.includes(e)).collect();
            let even = episodes_seen.len() as u64 / n;
            assert!(mine.len() as u64 == even || mine.len() as u64 == even + 1, "{s:?}: {mine:?}");
            for e in mine {
                episodes_seen[e as usize] += 1;
            }
        }
        assert!(episodes_seen.iter().all(|&c| c == 1), "{n} shards cover episodes {episodes_seen:?} times");
    }
    let e = refused(&shard_from_env(&[("JOB_COMPLETION_INDEX", "1")], None)).expect("an index without a count");
    assert!(e.contains("--shards"), "{e}");
    for (index, count, what) in [("3", 3, "index == count"), ("0", 0, "count 0"), ("abc", 4, "non-numeric index")] {
        let r = shard_from_env(&[("JOB_COMPLETION_INDEX", index)], Some(count));
        assert!(refused(&r).is_some(), "kubernetes {what}: {r}");
    }

    // The command-line form.
    assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
    assert!(Shard::parse("4/4").is_err() && Shard::parse("0/0").is_err() && Shard::parse("x").is_err());
}

/// 95% Wilson score intervals worked out by hand, z = 1.959964 (z^2 = 3.841459):
///   centre = (p + z^2/2n) / (1 + z^2/n),  half = z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n).
/// - 8/10: centre = (0.8 + 0.192073) / 1.384146 = 0.716742,
///   half = 1.959964 * sqrt(0.016 + 0.009604) / 1.384146 = 0.226576 -> [0.49017, 0.94332];
/// - 0/10: centre = half = 0.192073 / 1.384146 = 0.138765 -> [0, 0.27753];
/// - 10/10: by symmetry with 0/10 -> [0.72247, 1];
/// - 50/100: centre 0.5, half = 1.959964 * sqrt(0.0025 + 0.000096) / 1.038415 = 0.096169
///   -> [0.40383, 0.59617];
/// - 19/20: centre = (0.95 + 0.096037) / 1.192073 = 0.877495, half = 1.959964 *
///   sqrt(0.002375 + 0.002401) / 1.192073 = 0.113623 -> [0.76387, 0.99112];
/// - 20/20: by symmetry with 0/20, centre = half = 0.096037 / 1.192073 -> [0.83887, 1].
#[test]
fn wilson_intervals_match_hand_computed_values() {
    use harness::eval::stats::wilson95;
    for (k, n, lo, hi) in [
        (8, 10, 0.49017, 0.94332),
        (0, 10, 0.0, 0.27753),
        (10, 10, 0.72247, 1.0),
        (50, 100, 0.40383, 0.59617),
        (19, 20, 0.76387, 0.99112),
        (20, 20, 0.83887, 1.0),
    ] {
        let (l, h) = wilson95(k, n);
        assert!((l - lo).abs() < 1e-4 && (h - hi).abs() < 1e-4, "{k}/{n}: [{l}, {h}], expected [{lo}, {hi}]");
        assert!((0.0..=1.0).contains(&l) && (0.0..=1.0).contains(&h));
    }
    // No trials: nothing is known.
    assert_eq!(wilson95(0, 0), (0.0, 1.0));
}

#[test]
fn any_number_of_workers_gives_the_same_records_and_summary() {
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("close_jar").unwrap(), tasks::by_name("push_buttons").unwrap()];
    let mut files = Vec::new();
    let mut summaries = Vec::new();
    for jobs in [1, 3] {
        let out = scratch(&format!("jobs{jobs}"));
        let options = BatchOptions { episodes: 5, jobs, ..Default::default() };
        let mut order = Vec::new();
        let s = run_batch(&tasks, &random, &options, info("random", &tasks, 5), &out, &mut |r| {
            order.push((r.task.clone(), r.index))
        })
        .unwrap();
        // Reported, and written, in episode order.
        let mut sorted = order.clone();
        sorted.sort_by_key(|(t, i)| (t != "close_jar", *i));
        assert_eq!(order, sorted, "{jobs} workers");
        files.push(std::fs::read_to_string(out.join("episodes.jsonl")).unwrap());
        summaries.push(s);
    }
    assert_eq!(files[0].lines().count(), 10);
    assert_eq!(files[0], files[1]);
    assert_eq!(summaries[0], summaries[1]);
}

#[test]
fn a_damaged_record_line_is_an_error_naming_file_and_line() {
    let (tasks, out, path, text) = three_push_buttons_episodes("damaged");
    let lines: Vec<&str> = text.lines().collect();
    let resume = BatchOptions { episodes: 3, resume: true, ..Default::default() };
    for (what, damaged, line) in [
        ("garbled middle line", format!("{}\n{{\"task\": 3\n{}\n", lines[0], lines[2]), 2),
        ("repeated episode", format!("{}\n{}\n{}\n{}\n", lines[0], lines[1], lines[2], lines[1]), 4),
    ] {
        std::fs::write(&path, &damaged).unwrap();
        let e = run_batch(&tasks, &scripted, &resume, info("scripted", &tasks, 3), &out, &mut |_| {}).unwrap_err();
        assert!(e.contains(&format!("episodes.jsonl:{line}:")), "{what}: {e}");
        // Nothing was lost: the file is as it was.
        assert_eq!(std::fs::read_to_string(&path).unwrap(), damaged, "{what}");
    }
}

/// The scripted oracle, asking for the camera images it then ignores: a policy that looks.
#[derive(Default)]
struct LookingOracle(ScriptedPolicy);

impl Policy for LookingOracle {
    fn name(&self) -> String {
        "looking oracle".into()
    }
    fn reset(&mut self, episode: &TaskInstance) {
        self.0.reset(episode);
    }
    fn act(&mut self, observation: &harness::observation::Observation) -> Result<harness::execute::Keyframe, String> {
        assert!(!observation.images.is_empty(), "a policy that needs images got none");
        self.0.act(observation)
    }
}

fn looking(_: &dyn Task) -> Result<Box<dyn Policy>, String> {
    Ok(Box::new(LookingOracle::default()))
}

#[test]
fn run_files_name_the_adapter_that_drew_the_images_and_merges_and_resumes_keep_every_one() {
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap()];
    let adapter =
        harness::render::Renderer::new(32, 32, 4).expect("a wgpu adapter (mesa-vulkan-drivers)").adapter_name();
    let read = |dir: &std::path::Path| -> RunInfo {
        serde_json::from_slice(&std::fs::read(dir.join("run.json")).unwrap()).unwrap()
    };
    let looking_run = |episodes: u64| info("looking oracle", &tasks, episodes);
    let options = |episodes: u64| BatchOptions { episodes, image_size: 32, ..Default::default() };
    // A policy without images names no adapter; one with images names this machine's, once
    // whatever the number of workers and episodes.
    let blind = scratch("blind");
    run(&scripted, &tasks, 1, None, false, &blind);
    assert!(read(&blind).renderers.is_empty(), "{:?}", read(&blind).renderers);
    let seeing = scratch("seeing");
    let s = run_batch(&tasks, &looking, &BatchOptions { jobs: 2, ..options(3) }, looking_run(3), &seeing, &mut |_| {})
        .unwrap();
    assert_eq!(s.tasks[0].successes, 3);
    assert_eq!(read(&seeing).renderers, vec![adapter.clone()]);
    assert_eq!(s.run.renderers, vec![adapter.clone()]);
    let md = std::fs::read_to_string(seeing.join("summary.md")).unwrap();
    assert!(md.contains(&format!("Images drawn by: {adapter}.")), "{md}");
    // Interrupted at its first episode, a run has kept no record and names no adapter yet; the
    // resumed run names it.
    let stopped = scratch("stopped");
    let e = run_batch_until(&tasks, &looking, &options(2), looking_run(2), &stopped, &mut |_| false).unwrap_err();
    assert!(e.contains("stopped after 0 of 2"), "{e}");
    assert!(read(&stopped).renderers.is_empty(), "{:?}", read(&stopped).renderers);
    let resume = BatchOptions { resume: true, ..options(2) };
    run_batch(&tasks, &looking, &resume, looking_run(2), &stopped, &mut |_| {}).unwrap();
    assert_eq!(read(&stopped).renderers, vec![adapter.clone()]);
    // Two of the three episodes (shard 0 of 2) were drawn elsewhere: resuming here keeps that
    // adapter and adds this one. A run.json from before the key counts as unrecorded.
    let elsewhere = "another rasteriser (Vulkan, Cpu)";
    for (old, expected) in [
        (Some(elsewhere), vec![elsewhere.to_string(), adapter.clone()]),
        (None, vec![UNRECORDED_RENDERER.to_string(), adapter.clone()]),
    ] {
        let resumed = scratch("resumed");
        let first = BatchOptions { shard: Some(Shard { index: 0, count: 2 }), ..options(3) };
        run_batch(&tasks, &looking, &first, looking_run(3), &resumed, &mut |_| {}).unwrap();
        let mut json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(resumed.join("run.json")).unwrap()).unwrap();
        match old {
            Some(name) => json["renderers"] = serde_json::json!([name]),
            None => drop(json.as_object_mut().unwrap().remove("renderers")),
        }
        std::fs::write(resumed.join("run.json"), json.to_string()).unwrap();
        let s = run_batch(
            &tasks,
            &looking,
            &BatchOptions { resume: true, ..options(3) },
            looking_run(3),
            &resumed,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(s.tasks[0].episodes, 3);
        assert_eq!(read(&resumed).renderers, expected);
    }
    // Merging two shards drawn by different adapters lists both, in folder order.
    let (a, b) = (scratch("drawn0"), scratch("drawn1"));
    for (k, dir) in [&a, &b].into_iter().enumerate() {
        let shard = BatchOptions { shard: Some(Shard { index: k as u64, count: 2 }), ..options(2) };
        run_batch(&tasks, &looking, &shard, looking_run(2), dir, &mut |_| {}).unwrap();
    }
    let mut other = read(&b);
    other.renderers = vec![elsewhere.to_string()];
    std::fs::write(b.join("run.json"), serde_json::to_string(&other).unwrap()).unwrap();
    let merged = merge(&[&a, &b], &scratch("drawn"), false).unwrap();
    assert_eq!(merged.run.renderers, vec![adapter, elsewhere.to_string()]);
}
