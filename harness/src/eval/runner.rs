//! Running episodes and batches of episodes, with resume and shards.

use super::results::{append_record, read_records, write_atomic, EpisodeRecord, RunInfo, Summary};
use crate::camera::rlbench_cameras;
use crate::demo::{observe, Split};
use crate::execute::Outcome;
use crate::policy::Policy;
use crate::render::Renderer;
use crate::task::{instantiate, Task, MAX_KEYFRAMES};
use std::collections::HashSet;
use std::path::Path;

/// Every `count`-th episode, starting at `index` (0-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// "I/N".
    pub fn parse(s: &str) -> Result<Self, String> {
        let (i, n) = s.split_once('/').ok_or_else(|| format!("--shard \"{s}\" is not I/N"))?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| format!("--shard \"{s}\": I is not a number"))?,
            n.trim().parse().map_err(|_| format!("--shard \"{s}\": N is not a number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("--shard \"{s}\": need 0 <= I < N"));
        }
        Ok(Self { index, count })
    }

    /// From a Slurm job array (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`) or a
    /// Kubernetes indexed Job (`JOB_COMPLETION_INDEX`, with `count` given).
    pub fn from_env(count: Option<u64>) -> Result<Option<Self>, String> {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        if let (Some(i), Some(n)) =
            (var("SLURM_ARRAY_TASK_ID"), var("SLURM_ARRAY_TASK_COUNT").or(count.map(|c| c.to_string())))
        {
            return Self::parse(&format!("{i}/{n}")).map(Some);
        }
        if let Some(i) = var("JOB_COMPLETION_INDEX") {
            let n = count.ok_or("JOB_COMPLETION_INDEX is set: give the number of shards with --shards N")?;
            return Self::parse(&format!("{i}/{n}")).map(Some);
        }
        Ok(None)
    }

    pub fn includes(&self, episode: u64) -> bool {
        episode % self.count == self.index
    }
}

#[derive(Debug, Clone)]
pub struct BatchOptions {
    pub episodes: u64,
    pub base_seed: u64,
    pub shard: Option<Shard>,
    pub resume: bool,
    pub max_keyframes: usize,
    pub image_size: u32,
}

impl Default for BatchOptions {
    fn default() -> Self {
        Self { episodes: 25, base_seed: 0, shard: None, resume: false, max_keyframes: MAX_KEYFRAMES, image_size: 128 }
    }
}

fn outcome_name(o: Outcome) -> &'static str {
    match o {
        Outcome::Reached => "reached",
        Outcome::Stopped => "success_mid_motion",
        Outcome::OutsideWorkspace => "outside_workspace",
        Outcome::NoIkSolution => "no_ik",
        Outcome::PlannerFailure => "planner_failure",
        Outcome::PhysicsInstability => "physics_instability",
    }
}

/// One test episode: reset from `seed`, at most `max_keyframes` actions of `policy`, success
/// checked after every physics step. Policy errors end the episode as failures; panics are
/// left to the caller.
pub fn run_episode(
    task: &dyn Task,
    index: u64,
    seed: u64,
    policy: &mut dyn Policy,
    renderer: Option<&mut Renderer>,
    max_keyframes: usize,
    image_size: u32,
) -> EpisodeRecord {
    let mut record = EpisodeRecord {
        task: task.name().to_string(),
        index,
        seed,
        success: false,
        keyframes: 0,
        outcomes: Vec::new(),
        failure: None,
        detail: String::new(),
    };
    let mut inst = match instantiate(task, seed) {
        Ok(i) => i,
        Err(e) => {
            record.failure = Some("infeasible_scene".into());
            record.detail = e.to_string();
            return record;
        }
    };
    policy.reset(&inst);
    let cameras = rlbench_cameras(image_size, image_size);
    let mut renderer = renderer;
    let mut success = inst.evaluate().success;
    while !success && record.keyframes < max_keyframes {
        let obs = match observe(&inst.world, renderer.as_deref_mut(), &cameras) {
            Ok(o) => o,
            Err(e) => {
                record.failure = Some("crash".into());
                record.detail = e.to_string();
                return record;
            }
        };
        let kf = match policy.act(&obs) {
            Ok(k) => k,
            Err(e) => {
                record.failure = Some("policy_error".into());
                record.detail = e;
                return record;
            }
        };
        let r = inst.run([kf], 1, &mut |_, _| {});
        record.keyframes += 1;
        if let Some(rep) = r.reports.first() {
            record.outcomes.push(outcome_name(rep.outcome).to_string());
            if rep.outcome.is_failure() {
                record.failure = Some(outcome_name(rep.outcome).to_string());
                record.detail = rep.detail.clone();
                return record;
            }
        }
        success = r.success;
    }
    record.success = success;
    if !success {
        record.failure = Some("step_limit".into());
    }
    record
}

/// Runs (or resumes) every episode of `tasks` that belongs to the shard, appending each
/// record to `out/episodes.jsonl` as it finishes, then writes the summaries. An episode that
/// panics is recorded as a crash and the batch goes on.
pub fn run_batch(
    tasks: &[Box<dyn Task>],
    policy: &mut dyn Policy,
    options: &BatchOptions,
    info: RunInfo,
    out: &Path,
    progress: &mut dyn FnMut(&EpisodeRecord),
) -> Result<Summary, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let episodes_path = out.join("episodes.jsonl");
    let run_path = out.join("run.json");
    let existing = read_records(&episodes_path).map_err(|e| format!("{}: {e}", episodes_path.display()))?;
    if run_path.exists() {
        let old: RunInfo = std::fs::read_to_string(&run_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| format!("{}: unreadable", run_path.display()))?;
        if !options.resume && !existing.is_empty() {
            return Err(format!(
                "{} already holds {} episodes: pass --resume to continue that run, or choose another --out",
                out.display(),
                existing.len()
            ));
        }
        if options.resume
            && (old.policy != info.policy
                || old.tasks != info.tasks
                || old.episodes != info.episodes
                || old.base_seed != info.base_seed)
        {
            return Err(format!("{}: --resume of a different run (policy, tasks or seeds differ)", out.display()));
        }
    }
    write_atomic(&run_path, serde_json::to_string_pretty(&info).expect("serializable").as_bytes())
        .map_err(|e| format!("{}: {e}", run_path.display()))?;
    // A line cut off by an interrupted run is rewritten away.
    let mut clean = String::new();
    for r in &existing {
        clean += &serde_json::to_string(r).expect("serializable");
        clean.push('\n');
    }
    write_atomic(&episodes_path, clean.as_bytes()).map_err(|e| format!("{}: {e}", episodes_path.display()))?;
    let done: HashSet<(String, u64)> = existing.iter().map(|r| (r.task.clone(), r.index)).collect();
    let mut records = existing;
    let mut renderer: Option<Renderer> = None;
    for task in tasks {
        for i in 0..options.episodes {
            if options.shard.is_some_and(|s| !s.includes(i)) || done.contains(&(task.name().to_string(), i)) {
                continue;
            }
            let seed = Split::Test.episode_seed(options.base_seed, i);
            if policy.needs_images() && renderer.is_none() {
                renderer = Some(Renderer::new(options.image_size, options.image_size, 4).map_err(|e| e.to_string())?);
            }
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run_episode(
                    task.as_ref(),
                    i,
                    seed,
                    policy,
                    renderer.as_mut(),
                    options.max_keyframes,
                    options.image_size,
                )
            }));
            let record = result.unwrap_or_else(|panic| {
                let msg = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "panic".into());
                EpisodeRecord {
                    task: task.name().to_string(),
                    index: i,
                    seed,
                    success: false,
                    keyframes: 0,
                    outcomes: Vec::new(),
                    failure: Some("crash".into()),
                    detail: msg,
                }
            });
            append_record(&episodes_path, &record).map_err(|e| format!("{}: {e}", episodes_path.display()))?;
            progress(&record);
            records.push(record);
        }
    }
    let summary = Summary::new(info, &records);
    summary.write(out).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(summary)
}
