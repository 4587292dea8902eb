//! Result files: `episodes.jsonl` (one line per episode, appended and flushed), `run.json`
//! (what was run), and the summaries (`summary.md`, `.csv`, `.json`, written atomically).

use super::stats::wilson95;
use crate::env::{Failure, Placement, StepLog};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub task: String,
    pub index: u64,
    pub seed: u64,
    #[serde(default)]
    pub variation: usize,
    /// The variation's first language goal.
    #[serde(default)]
    pub description: String,
    /// Where the task landed (none when no scene could be built).
    #[serde(default)]
    pub placement: Option<Placement>,
    pub success: bool,
    pub keyframes: usize,
    /// Every action as executed (pose, gripper, ignore_collisions, motion) and its outcome.
    #[serde(default)]
    pub actions: Vec<StepLog>,
    /// The named success conditions at the last check.
    #[serde(default)]
    pub conditions: Vec<(String, bool)>,
    /// Why a failed episode ended.
    pub failure: Option<Failure>,
    pub detail: String,
}

impl EpisodeRecord {
    pub fn planner_failure(&self) -> bool {
        self.failure == Some(Failure::PlannerFailure)
    }
}

/// What a run was: recorded once per output folder, checked on resume and merge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub policy: String,
    pub tasks: Vec<String>,
    pub episodes: u64,
    pub base_seed: u64,
    pub split: String,
    /// `"0"`, another index, or `"all"` (episode i runs variation i modulo the count).
    #[serde(default = "default_variation")]
    pub variation: String,
    /// Whether ignore_collisions skipped the table too (RLBench's exact rule).
    #[serde(default)]
    pub ignore_collisions_skips_table: bool,
    pub max_keyframes: usize,
    pub git_commit: String,
    pub config: serde_json::Value,
    /// The adapters that drew the policy's images (`Renderer::adapter_name`), in the order first
    /// used: empty when the policy took none. Rasterisers differ in their pixels, so a table
    /// says what its observations came from; a run resumed or merged across machines lists each.
    /// A `run.json` written before this key existed reads as [`UNRECORDED_RENDERER`].
    #[serde(default = "unrecorded_renderers")]
    pub renderers: Vec<String>,
}

/// What [`RunInfo::renderers`] holds for a run whose `run.json` predates the key: whether it
/// drew images, and with what, is unknown.
pub const UNRECORDED_RENDERER: &str = "unrecorded (run.json written before it named adapters)";

fn unrecorded_renderers() -> Vec<String> {
    vec![UNRECORDED_RENDERER.to_string()]
}

impl RunInfo {
    /// Adds `name` to [`RunInfo::renderers`] unless it is there; whether it was new.
    pub fn add_renderer(&mut self, name: &str) -> bool {
        if self.renderers.iter().any(|r| r == name) {
            return false;
        }
        self.renderers.push(name.to_string());
        true
    }
}

fn default_variation() -> String {
    "0".into()
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TaskSummary {
    pub task: String,
    /// The variations its episodes ran, and the first one's language goal.
    #[serde(default)]
    pub variations: Vec<usize>,
    #[serde(default)]
    pub description: String,
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    pub ci95: (f64, f64),
    /// Success rate over the episodes that did not end in a planner failure (the paper's "w/o").
    pub success_rate_without_planner_failures: f64,
    pub planner_failures: usize,
    pub mean_keyframes: f64,
    pub failures: BTreeMap<String, usize>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub run: RunInfo,
    pub tasks: Vec<TaskSummary>,
    pub mean_success_rate: f64,
    pub mean_success_rate_without_planner_failures: f64,
    /// Episodes of the run that none of the merged folders held (`kt results merge
    /// --allow-partial`); a summary of a whole run has none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_episodes: Vec<String>,
}

impl Summary {
    pub fn new(run: RunInfo, records: &[EpisodeRecord]) -> Self {
        let mut tasks = Vec::new();
        for name in &run.tasks {
            let mut eps: Vec<&EpisodeRecord> = records.iter().filter(|r| &r.task == name).collect();
            eps.sort_by_key(|r| r.index);
            let n = eps.len();
            let k = eps.iter().filter(|r| r.success).count();
            let planner = eps.iter().filter(|r| r.planner_failure()).count();
            let mut failures = BTreeMap::new();
            for r in &eps {
                if let Some(f) = r.failure {
                    *failures.entry(f.name().to_string()).or_insert(0) += 1;
                }
            }
            let mut variations: Vec<usize> = eps.iter().map(|r| r.variation).collect();
            variations.sort();
            variations.dedup();
            let rate = |k: usize, n: usize| if n == 0 { 0.0 } else { k as f64 / n as f64 };
            tasks.push(TaskSummary {
                task: name.clone(),
                description: eps.first().map(|r| r.description.clone()).unwrap_or_default(),
                variations,
                episodes: n,
                successes: k,
                success_rate: rate(k, n),
                ci95: wilson95(k, n),
                success_rate_without_planner_failures: rate(k, n - planner),
                planner_failures: planner,
                mean_keyframes: if n == 0 {
                    0.0
                } else {
                    eps.iter().map(|r| r.keyframes as f64).sum::<f64>() / n as f64
                },
                failures,
            });
        }
        let mean = |f: &dyn Fn(&TaskSummary) -> f64| {
            if tasks.is_empty() {
                0.0
            } else {
                tasks.iter().map(f).sum::<f64>() / tasks.len() as f64
            }
        };
        Summary {
            mean_success_rate: mean(&|t| t.success_rate),
            mean_success_rate_without_planner_failures: mean(&|t| t.success_rate_without_planner_failures),
            run,
            tasks,
            missing_episodes: Vec::new(),
        }
    }

    pub fn markdown(&self) -> String {
        let r = &self.run;
        let mut s = format!(
            "# Evaluation: {}\n\n{} test episodes per task (split {}, base seed {}, variation {}), at most {} keyframes each; commit {}.\n\n",
            r.policy, r.episodes, r.split, r.base_seed, r.variation, r.max_keyframes, r.git_commit
        );
        if !r.renderers.is_empty() {
            s += &format!("Images drawn by: {}.\n\n", r.renderers.join("; "));
        }
        if !self.missing_episodes.is_empty() {
            s += &format!(
                "**Partial**: {} of the run's {} episodes are missing (merged with --allow-partial; first: {}).\n\n",
                self.missing_episodes.len(),
                r.tasks.len() as u64 * r.episodes,
                self.missing_episodes.iter().take(5).cloned().collect::<Vec<_>>().join(", ")
            );
        }
        s += "| task | episodes | successes | success % | 95% interval | success % w/o planner failures | mean keyframes | failures |\n";
        s += "|---|---|---|---|---|---|---|---|\n";
        for t in &self.tasks {
            let f: Vec<String> = t.failures.iter().map(|(k, v)| format!("{k} {v}")).collect();
            s += &format!(
                "| {} | {} | {} | {:.1} | {:.1} to {:.1} | {:.1} | {:.2} | {} |\n",
                t.task,
                t.episodes,
                t.successes,
                100.0 * t.success_rate,
                100.0 * t.ci95.0,
                100.0 * t.ci95.1,
                100.0 * t.success_rate_without_planner_failures,
                t.mean_keyframes,
                if f.is_empty() { "none".into() } else { f.join(", ") }
            );
        }
        s += &format!(
            "| **average** | | | **{:.1}** | | **{:.1}** | | |\n\nConfig: `{}`\n",
            100.0 * self.mean_success_rate,
            100.0 * self.mean_success_rate_without_planner_failures,
            r.config
        );
        s
    }

    pub fn csv(&self) -> String {
        let mut s = String::from("task,episodes,successes,success_rate,ci95_low,ci95_high,success_rate_without_planner_failures,planner_failures,mean_keyframes\n");
        for t in &self.tasks {
            s += &format!(
                "{},{},{},{:.6},{:.6},{:.6},{:.6},{},{:.4}\n",
                t.task,
                t.episodes,
                t.successes,
                t.success_rate,
                t.ci95.0,
                t.ci95.1,
                t.success_rate_without_planner_failures,
                t.planner_failures,
                t.mean_keyframes
            );
        }
        s += &format!(
            "average,,,{:.6},,,{:.6},,\n",
            self.mean_success_rate, self.mean_success_rate_without_planner_failures
        );
        s
    }

    /// Writes summary.md, summary.csv, summary.json, success.png and success.svg into `dir`,
    /// each under a temporary name renamed when complete.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        write_atomic(&dir.join("summary.md"), self.markdown().as_bytes())?;
        write_atomic(&dir.join("summary.csv"), self.csv().as_bytes())?;
        write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(self).expect("serializable").as_bytes())?;
        super::plot::success_chart(self, &dir.join("success.svg"), &dir.join("success.png"))
            .map_err(std::io::Error::other)
    }
}

pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!("{}.partial", path.extension().and_then(|e| e.to_str()).unwrap_or("")));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(tmp, path)
}

/// The records of an `episodes.jsonl`. A last line without its newline is what an
/// interrupted run leaves (the write was torn) and is dropped; any other line that does not
/// parse, or that repeats an episode, is an error naming the file and the line.
pub fn read_records(path: &Path) -> Result<Vec<EpisodeRecord>, String> {
    Ok(numbered_records(path)?.into_iter().map(|(_, r)| r).collect())
}

/// [`read_records`], each record also checked against the run it belongs to: a task of the
/// run, an index inside it, and the test seed that index derives from the run's base seed.
pub fn read_run_records(path: &Path, run: &RunInfo) -> Result<Vec<EpisodeRecord>, String> {
    let split = crate::demo::Split::parse(&run.split).unwrap_or(crate::demo::Split::Test);
    let mut out = Vec::new();
    for (line, r) in numbered_records(path)? {
        let at = format!("{}:{line}", path.display());
        if !run.tasks.contains(&r.task) {
            return Err(format!("{at}: task {} is not one of this run's ({})", r.task, run.tasks.join(", ")));
        }
        if r.index >= run.episodes {
            return Err(format!(
                "{at}: episode {} of {} is outside this run's {} episodes",
                r.index, r.task, run.episodes
            ));
        }
        let seed = split.episode_seed(run.base_seed, r.index);
        if r.seed != seed {
            return Err(format!(
                "{at}: episode {} of {} has seed {}, but this run's base seed {} gives it {seed}",
                r.index, r.task, r.seed, run.base_seed
            ));
        }
        out.push(r);
    }
    Ok(out)
}

fn numbered_records(path: &Path) -> Result<Vec<(usize, EpisodeRecord)>, String> {
    let text = match crate::files::read_limited(path, crate::files::MAX_RESULT_BYTES) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(format!("{}: {e}", path.display())),
    };
    let text = String::from_utf8_lossy(&text);
    let torn = !text.is_empty() && !text.ends_with('\n');
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, line) in lines.iter().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        match serde_json::from_str::<EpisodeRecord>(line) {
            Ok(r) => {
                if !seen.insert((r.task.clone(), r.index)) {
                    return Err(format!(
                        "{}:{}: episode {} of {} appears a second time",
                        path.display(),
                        i + 1,
                        r.index,
                        r.task
                    ));
                }
                out.push((i + 1, r))
            }
            Err(_) if torn && i + 1 == lines.len() => {}
            Err(e) => return Err(format!("{}:{}: not an episode record: {e}", path.display(), i + 1)),
        }
    }
    Ok(out)
}

/// Appends one record as a line and flushes it to disk.
pub fn append_record(path: &Path, r: &EpisodeRecord) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new().create(true).append(true).open(path)?;
    let mut line = serde_json::to_string(r).expect("serializable");
    line.push('\n');
    f.write_all(line.as_bytes())?;
    f.sync_data()
}

/// Merges the episode files of result folders into `out` and writes its summary: the shards
/// of one run, or runs of different tasks (as a per-task policy writes, one folder per task),
/// or both. The folders must agree on how they ran (policy, episodes per task, seeds, split,
/// variation, table rule); the merged run holds every task of any folder, in the order they
/// first appear. No episode may come twice, and every episode of every task must be there
/// unless `allow_partial`, which marks the summary partial. Configs that differ between tasks
/// are kept per task (`{"per_task": {task: config}}`).
pub fn merge(dirs: &[&Path], out: &Path, allow_partial: bool) -> Result<Summary, String> {
    let mut run: Option<RunInfo> = None;
    let mut configs: Vec<(String, serde_json::Value)> = Vec::new();
    // Each folder's commit and its tasks, in folder order: shards built from different commits
    // keep every commit, not the first folder's alone.
    let mut commits: Vec<(String, Vec<String>)> = Vec::new();
    let mut records: BTreeMap<(String, u64), EpisodeRecord> = BTreeMap::new();
    for d in dirs {
        let info: RunInfo = crate::files::read_result_text(&d.join("run.json"))
            .map_err(|e| format!("{}: cannot read run.json: {e}", d.display()))
            .and_then(|t| serde_json::from_str(&t).map_err(|e| format!("{}: run.json: {e}", d.display())))?;
        let how = |r: &RunInfo| {
            (
                r.policy.clone(),
                r.episodes,
                r.base_seed,
                r.split.clone(),
                r.variation.clone(),
                r.ignore_collisions_skips_table,
            )
        };
        match &mut run {
            Some(r) if how(r) != how(&info) => {
                return Err(format!(
                    "{}: a different run (policy, episodes, seeds, split or variation differ from the first folder's)",
                    d.display()
                ));
            }
            Some(r) => {
                for t in &info.tasks {
                    if !r.tasks.contains(t) {
                        r.tasks.push(t.clone());
                    }
                }
                for name in &info.renderers {
                    r.add_renderer(name);
                }
            }
            None => run = Some(info.clone()),
        }
        for t in &info.tasks {
            configs.push((t.clone(), info.config.clone()));
        }
        match commits.iter_mut().find(|(c, _)| *c == info.git_commit) {
            Some((_, tasks)) => {
                for t in &info.tasks {
                    if !tasks.contains(t) {
                        tasks.push(t.clone());
                    }
                }
            }
            None => commits.push((info.git_commit.clone(), info.tasks.clone())),
        }
        let path = d.join("episodes.jsonl");
        for r in read_run_records(&path, &info)? {
            let key = (r.task.clone(), r.index);
            if records.contains_key(&key) {
                return Err(format!(
                    "{}: episode {} of {} is in an earlier folder too (a shard given twice?)",
                    path.display(),
                    r.index,
                    r.task
                ));
            }
            records.insert(key, r);
        }
    }
    let mut run = run.ok_or("no folders to merge")?;
    if configs.iter().any(|(_, c)| *c != configs[0].1) {
        let per_task: serde_json::Map<String, serde_json::Value> = configs.into_iter().collect();
        run.config = serde_json::json!({ "per_task": per_task });
    }
    if commits.len() > 1 {
        run.git_commit =
            commits.iter().map(|(c, tasks)| format!("{c} ({})", tasks.join(", "))).collect::<Vec<_>>().join("; ");
    }
    // A merge is the whole run: a summary that promises more episodes than it holds would lie.
    let missing: Vec<String> = run
        .tasks
        .iter()
        .flat_map(|t| (0..run.episodes).map(move |i| (t, i)))
        .filter(|(t, i)| !records.contains_key(&((*t).clone(), *i)))
        .map(|(t, i)| format!("{t} {i}"))
        .collect();
    if !missing.is_empty() && !allow_partial {
        return Err(format!(
            "{} of the run's {} episodes are in none of the folders {} (first: {}): merge every shard, or pass --allow-partial",
            missing.len(),
            run.tasks.len() as u64 * run.episodes,
            dirs.iter().map(|d| d.join("episodes.jsonl").display().to_string()).collect::<Vec<_>>().join(", "),
            missing.iter().take(5).cloned().collect::<Vec<_>>().join(", ")
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let all: Vec<EpisodeRecord> = records.into_values().collect();
    let mut text = String::new();
    for r in &all {
        text += &serde_json::to_string(r).expect("serializable");
        text.push('\n');
    }
    write_atomic(&out.join("episodes.jsonl"), text.as_bytes()).map_err(|e| format!("{}: {e}", out.display()))?;
    write_atomic(&out.join("run.json"), serde_json::to_string_pretty(&run).expect("serializable").as_bytes())
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let mut summary = Summary::new(run, &all);
    summary.missing_episodes = missing;
    summary.write(out).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(summary)
}
