//! Evaluation: the oracle and random baselines, shards, crashes, and resuming.

use harness::eval::{
    merge, run_batch, BatchOptions, PolicyFactory, RandomPolicy, RunInfo, ScriptedPolicy, Shard, Summary,
};
use harness::policy::Policy;
use harness::task::{Task, TaskInstance};
use std::path::PathBuf;
use std::sync::Arc;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kt-eval-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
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
        assert!(t.ci95.0 <= t.success_rate && t.success_rate <= t.ci95.1);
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
    let merged = merge(&[&a, &b], &scratch("merged")).unwrap();
    assert_eq!(merged, whole);
    // One shard alone, or one shard twice, is not the run: refused, and nothing is written.
    let alone = scratch("alone");
    let e = merge(&[&a], &alone).unwrap_err();
    assert!(e.contains("6 of the run's 12 episodes") && e.contains("merge every shard"), "{e}");
    assert!(!alone.join("summary.json").exists());
    let e = merge(&[&a, &b, &a], &scratch("twice")).unwrap_err();
    assert!(e.contains("in an earlier folder too"), "{e}");
}

#[test]
fn records_that_do_not_belong_to_the_run_are_refused_naming_the_line() {
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap()];
    let out = scratch("foreign");
    run(&scripted, &tasks, 3, None, false, &out);
    let path = out.join("episodes.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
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

#[test]
fn shards_come_from_slurm_or_kubernetes() {
    assert_eq!(Shard::parse("1/4").unwrap(), Shard { index: 1, count: 4 });
    assert!(Shard::parse("4/4").is_err() && Shard::parse("x").is_err());
    let s = Shard { index: 1, count: 3 };
    assert_eq!((0..9).filter(|&i| s.includes(i)).collect::<Vec<_>>(), vec![1, 4, 7]);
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
    let tasks: Vec<Arc<dyn Task>> = vec![tasks::by_name("push_buttons").unwrap()];
    let out = scratch("damaged");
    run(&scripted, &tasks, 3, None, false, &out);
    let path = out.join("episodes.jsonl");
    let text = std::fs::read_to_string(&path).unwrap();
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
