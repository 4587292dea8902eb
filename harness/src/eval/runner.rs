//! Running episodes and batches of episodes, with resume and shards.

use super::results::{append_record, read_records, write_atomic, EpisodeRecord, RunInfo, Summary};
use crate::demo::Split;
use crate::env::{rollout, Env, EnvConfig, Failure, NoRolloutHooks, Rollout};
use crate::policy::Policy;
use crate::task::{Task, MAX_KEYFRAMES};
use crate::world::WorldConfig;
use std::collections::HashSet;
use std::path::Path;
use std::sync::Arc;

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

/// Which variations a batch runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variations {
    One(usize),
    /// Episode i runs variation i modulo the task's count.
    All,
}

impl Variations {
    /// `N` or `all`.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s.trim() {
            "all" => Ok(Variations::All),
            v => v.parse().map(Variations::One).map_err(|_| format!("--variation \"{s}\": expected a number or \"all\"")),
        }
    }

    pub fn name(self) -> String {
        match self {
            Variations::One(v) => v.to_string(),
            Variations::All => "all".into(),
        }
    }

    /// The variation of episode `i` of `task`.
    pub fn of_episode(self, task: &dyn Task, i: u64) -> usize {
        match self {
            Variations::One(v) => v,
            Variations::All => (i % task.variation_count().max(1) as u64) as usize,
        }
    }
}

#[derive(Debug, Clone)]
pub struct BatchOptions {
    pub episodes: u64,
    pub base_seed: u64,
    pub variations: Variations,
    pub shard: Option<Shard>,
    pub resume: bool,
    pub max_keyframes: usize,
    pub image_size: u32,
    /// RLBench's ignore_collisions exactly: the table skipped too.
    pub ignore_collisions_skips_table: bool,
}

impl Default for BatchOptions {
    fn default() -> Self {
        Self {
            episodes: 25,
            base_seed: 0,
            variations: Variations::One(0),
            shard: None,
            resume: false,
            max_keyframes: MAX_KEYFRAMES,
            image_size: 128,
            ignore_collisions_skips_table: false,
        }
    }
}

/// The record of one finished rollout.
pub fn record_of(index: u64, rollout: &Rollout) -> EpisodeRecord {
    let info = &rollout.info;
    EpisodeRecord {
        task: info.task.clone(),
        index,
        seed: info.seed,
        variation: info.variation,
        description: info.descriptions.first().cloned().unwrap_or_default(),
        placement: (info.failure != Some(Failure::InfeasibleScene)).then_some(info.placement),
        success: rollout.success,
        keyframes: rollout.steps.len(),
        actions: rollout.steps.clone(),
        conditions: info.evaluation.conditions.clone(),
        failure: if rollout.success { None } else { info.failure.or(Some(Failure::StepLimit)) },
        detail: if rollout.success { String::new() } else { info.detail.clone() },
    }
}

/// One test episode of `policy` in `env` (see [`rollout`]). Panics are left to the caller.
pub fn run_episode(env: &mut Env, index: u64, seed: u64, variation: usize, policy: &mut dyn Policy) -> EpisodeRecord {
    record_of(index, &rollout(env, policy, seed, variation, &mut NoRolloutHooks))
}

/// Runs (or resumes) every episode of `tasks` that belongs to the shard, appending each
/// record to `out/episodes.jsonl` as it finishes, then writes the summaries. An episode that
/// panics is recorded as a crash and the batch goes on.
pub fn run_batch(
    tasks: &[Arc<dyn Task>],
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
                || old.base_seed != info.base_seed
                || old.variation != info.variation
                || old.ignore_collisions_skips_table != info.ignore_collisions_skips_table)
        {
            return Err(format!(
                "{}: --resume of a different run (policy, tasks, seeds or variations differ)",
                out.display()
            ));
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
    let config = EnvConfig {
        render: policy.needs_images(),
        image_size: options.image_size,
        max_steps: Some(options.max_keyframes),
        world: WorldConfig { ignore_collisions_skips_table: options.ignore_collisions_skips_table, ..Default::default() },
    };
    let mut env: Option<Env> = None;
    for task in tasks {
        match env.as_mut() {
            Some(e) => e.set_task(task.clone()),
            None => env = Some(Env::new(task.clone(), config.clone())),
        }
        let env = env.as_mut().expect("just set");
        for i in 0..options.episodes {
            if options.shard.is_some_and(|s| !s.includes(i)) || done.contains(&(task.name().to_string(), i)) {
                continue;
            }
            let seed = Split::Test.episode_seed(options.base_seed, i);
            let variation = options.variations.of_episode(task.as_ref(), i);
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                run_episode(env, i, seed, variation, policy)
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
                    variation,
                    description: String::new(),
                    placement: None,
                    success: false,
                    keyframes: 0,
                    actions: Vec::new(),
                    conditions: Vec::new(),
                    failure: Some(Failure::Crash),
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
