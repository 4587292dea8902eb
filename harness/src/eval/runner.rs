//! Running episodes and batches of episodes, with resume and shards.

use super::results::{append_record, read_records, read_run_records, write_atomic, EpisodeRecord, RunInfo, Summary};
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

    /// From a Slurm job array (`SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_COUNT`, and the
    /// array's first index and step, `SLURM_ARRAY_TASK_MIN` / `_STEP`, so `--array=1-8` or
    /// `--array=0-14:2` number their shards from 0) or a Kubernetes indexed Job
    /// (`JOB_COMPLETION_INDEX`, with `count` given). An index without a count is refused: the
    /// run would otherwise do every episode in every array task.
    pub fn from_env(count: Option<u64>) -> Result<Option<Self>, String> {
        let var = |k: &str| std::env::var(k).ok().filter(|v| !v.is_empty());
        if let Some(id) = var("SLURM_ARRAY_TASK_ID") {
            let n = var("SLURM_ARRAY_TASK_COUNT").or(count.map(|c| c.to_string())).ok_or(
                "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: give the number of shards with --shards N",
            )?;
            let number = |key: &str, v: &str| {
                v.trim().parse::<u64>().map_err(|_| format!("{key}=\"{v}\" is not a whole number"))
            };
            let id = number("SLURM_ARRAY_TASK_ID", &id)?;
            let min = var("SLURM_ARRAY_TASK_MIN").map_or(Ok(0), |v| number("SLURM_ARRAY_TASK_MIN", &v))?;
            let step = var("SLURM_ARRAY_TASK_STEP").map_or(Ok(1), |v| number("SLURM_ARRAY_TASK_STEP", &v))?;
            if id < min || step == 0 || (id - min) % step != 0 {
                return Err(format!(
                    "SLURM_ARRAY_TASK_ID {id} is not on the array's grid (first index {min}, step {step})"
                ));
            }
            return Self::parse(&format!("{}/{n}", (id - min) / step)).map(Some);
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
            v => {
                v.parse().map(Variations::One).map_err(|_| format!("--variation \"{s}\": expected a number or \"all\""))
            }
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
    /// Episodes run at once, each worker with its own environment, renderer and policy.
    pub jobs: usize,
}

/// The cores this process may use.
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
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
            jobs: available_cores(),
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

/// Makes a policy for a task: one per worker, so workers never share one.
pub type PolicyFactory<'a> = dyn Fn(&dyn Task) -> Result<Box<dyn Policy>, String> + Sync + 'a;

/// One pending episode of a batch.
#[derive(Debug, Clone, Copy)]
struct Job {
    task: usize,
    index: u64,
    seed: u64,
    variation: usize,
}

/// The record of an episode that panicked.
fn crash_record(task: &dyn Task, job: &Job, panic: Box<dyn std::any::Any + Send>) -> EpisodeRecord {
    let msg = panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "panic".into());
    EpisodeRecord {
        task: task.name().to_string(),
        index: job.index,
        seed: job.seed,
        variation: job.variation,
        description: String::new(),
        placement: None,
        success: false,
        keyframes: 0,
        actions: Vec::new(),
        conditions: Vec::new(),
        failure: Some(Failure::Crash),
        detail: msg,
    }
}

/// Runs (or resumes) every episode of `tasks` that belongs to the shard on `options.jobs`
/// workers, each with its own [`Env`] (and renderer) and its own policy from `make_policy`,
/// then writes the summaries. Records are appended to `out/episodes.jsonl` in episode order
/// as soon as every earlier episode has finished too, so the file, like the summary, is the
/// same whatever the number of workers. An episode that panics is recorded as a crash and the
/// batch goes on.
pub fn run_batch(
    tasks: &[Arc<dyn Task>],
    make_policy: &PolicyFactory,
    options: &BatchOptions,
    info: RunInfo,
    out: &Path,
    progress: &mut dyn FnMut(&EpisodeRecord),
) -> Result<Summary, String> {
    run_batch_until(tasks, make_policy, options, info, out, &mut |r| {
        progress(r);
        true
    })
}

/// [`run_batch`] that stops when `progress` returns false for a finished episode (an
/// interrupt): that episode is not recorded, the ones before it stay in `episodes.jsonl` for
/// `--resume`, and no summary is written.
pub fn run_batch_until(
    tasks: &[Arc<dyn Task>],
    make_policy: &PolicyFactory,
    options: &BatchOptions,
    info: RunInfo,
    out: &Path,
    progress: &mut dyn FnMut(&EpisodeRecord) -> bool,
) -> Result<Summary, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let episodes_path = out.join("episodes.jsonl");
    let run_path = out.join("run.json");
    let mut info = info;
    let existing = read_records(&episodes_path)?;
    if run_path.exists() {
        let old: RunInfo = crate::files::read_result_text(&run_path)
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
        if options.resume && !existing.is_empty() {
            // The episodes kept were drawn by these.
            for name in &old.renderers {
                info.add_renderer(name);
            }
        }
    }
    // The records kept must belong to this run (task, index, seed).
    let existing = read_run_records(&episodes_path, &info)?;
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
    let mut jobs = Vec::new();
    for (t, task) in tasks.iter().enumerate() {
        for i in 0..options.episodes {
            if options.shard.is_some_and(|s| !s.includes(i)) || done.contains(&(task.name().to_string(), i)) {
                continue;
            }
            let seed = Split::Test.episode_seed(options.base_seed, i);
            jobs.push(Job { task: t, index: i, seed, variation: options.variations.of_episode(task.as_ref(), i) });
        }
    }
    let config = EnvConfig {
        render: false,
        image_size: options.image_size,
        max_steps: Some(options.max_keyframes),
        world: WorldConfig {
            ignore_collisions_skips_table: options.ignore_collisions_skips_table,
            ..Default::default()
        },
        stop_at_success: true,
    };
    let workers = options.jobs.max(1).min(jobs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    // Each record comes with the adapter its worker's renderer runs on (`None`: no images).
    let (send, receive) = std::sync::mpsc::channel::<(usize, Result<(EpisodeRecord, Option<String>), String>)>();
    let mut write_error = None;
    std::thread::scope(|scope| {
        for _ in 0..workers {
            let send = send.clone();
            let (jobs, next, config) = (&jobs, &next, &config);
            scope.spawn(move || {
                let mut env: Option<Env> = None;
                let mut policy: Option<(usize, Box<dyn Policy>)> = None;
                loop {
                    let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let task = &tasks[job.task];
                    if policy.as_ref().is_none_or(|(t, _)| *t != job.task) {
                        match make_policy(task.as_ref()) {
                            Ok(p) => policy = Some((job.task, p)),
                            Err(e) => {
                                let _ = send.send((k, Err(format!("{}: {e}", task.name()))));
                                break;
                            }
                        }
                    }
                    let p = &mut policy.as_mut().expect("just made").1;
                    let env = match env.as_mut() {
                        Some(e) => {
                            if e.task().name() != task.name() {
                                e.set_task(task.clone());
                            }
                            e
                        }
                        None => {
                            env.insert(Env::new(task.clone(), EnvConfig { render: p.needs_images(), ..config.clone() }))
                        }
                    };
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        run_episode(env, job.index, job.seed, job.variation, p.as_mut())
                    }));
                    let record = result.unwrap_or_else(|panic| crash_record(task.as_ref(), job, panic));
                    if send.send((k, Ok((record, env.renderer_name())))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(send);
        // Records in job order: an early finisher waits in `pending` for the ones before it.
        let mut pending = std::collections::BTreeMap::new();
        let mut written = 0usize;
        for (k, record) in receive {
            match record {
                Ok(r) => {
                    pending.insert(k, r);
                }
                Err(e) => {
                    write_error.get_or_insert(e);
                    next.store(jobs.len(), std::sync::atomic::Ordering::Relaxed);
                }
            }
            while let Some((r, renderer)) = pending.remove(&written) {
                written += 1;
                if write_error.is_some() {
                    continue;
                }
                // Asked first: the episode an interrupt ended is not kept as a finished one.
                if !progress(&r) {
                    write_error = Some(format!(
                        "stopped after {} of {} episodes; the finished ones are in {} (resume the run to go on)",
                        written - 1,
                        jobs.len(),
                        episodes_path.display()
                    ));
                    next.store(jobs.len(), std::sync::atomic::Ordering::Relaxed);
                    continue;
                }
                // run.json names an adapter before the first record it drew is on disk.
                if renderer.is_some_and(|name| info.add_renderer(&name)) {
                    let text = serde_json::to_string_pretty(&info).expect("serializable");
                    if let Err(e) = write_atomic(&run_path, text.as_bytes()) {
                        write_error = Some(format!("{}: {e}", run_path.display()));
                        next.store(jobs.len(), std::sync::atomic::Ordering::Relaxed);
                        continue;
                    }
                }
                if let Err(e) = append_record(&episodes_path, &r) {
                    write_error = Some(format!("{}: {e}", episodes_path.display()));
                    next.store(jobs.len(), std::sync::atomic::Ordering::Relaxed);
                    continue;
                }
                records.push(r);
            }
        }
    });
    if let Some(e) = write_error {
        return Err(e);
    }
    let summary = Summary::new(info, &records);
    summary.write(out).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(summary)
}
