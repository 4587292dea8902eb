//! Batch evaluation of a policy written in Python: the same episodes, `episodes.jsonl` and
//! summaries as `kt eval`, from the same runner.

use crate::convert::{episode_dict, ObservationArrays};
use crate::env::parse_action;
use harness::eval::{
    run_batch_until, BatchOptions, EpisodeRecord, PolicyFactory, RandomPolicy, ReplayPolicy, RunInfo, ScriptedPolicy,
    Shard, Variations,
};
use harness::execute::Keyframe;
use harness::observation::Observation;
use harness::policy::Policy;
use harness::task::{Task, TaskInstance};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// A Python policy: an object with `act(observation)` (and optionally `reset(info)`), or a
/// callable `policy(observation)`. It answers with RLBench's 9 numbers or a keyframe dict.
struct PythonPolicy {
    object: Py<PyAny>,
    name: String,
    images: bool,
    /// Why the last `reset` failed: the episode's first action reports it.
    reset_error: Option<String>,
    /// Set when the policy raised KeyboardInterrupt: the batch stops.
    interrupted: Arc<AtomicBool>,
}

impl PythonPolicy {
    fn describe(&self, py: Python<'_>, e: PyErr) -> String {
        if e.is_instance_of::<PyKeyboardInterrupt>(py) {
            self.interrupted.store(true, Ordering::SeqCst);
        }
        let kind = e.get_type(py).name().map(|n| n.to_string()).unwrap_or_else(|_| "exception".into());
        format!("{kind}: {}", e.value(py))
    }
}

impl Policy for PythonPolicy {
    fn name(&self) -> String {
        self.name.clone()
    }

    fn reset(&mut self, episode: &TaskInstance) {
        self.reset_error = Python::attach(|py| {
            let object = self.object.bind(py);
            if !object.hasattr("reset").unwrap_or(false) {
                return None;
            }
            let result = episode_dict(py, episode).and_then(|info| object.call_method1("reset", (info,)));
            result.err().map(|e| format!("reset: {}", self.describe(py, e)))
        });
    }

    fn needs_images(&self) -> bool {
        self.images
    }

    fn act(&mut self, observation: &Observation) -> Result<Keyframe, String> {
        if let Some(e) = self.reset_error.take() {
            return Err(e);
        }
        // The arrays are made before the interpreter is taken.
        let arrays = ObservationArrays::of(observation.clone());
        Python::attach(|py| {
            let object = self.object.bind(py);
            let obs = arrays.into_dict(py).map_err(|e| self.describe(py, e))?;
            let answer = if object.hasattr("act").unwrap_or(false) {
                object.call_method1("act", (obs,))
            } else {
                object.call1((obs,))
            };
            let answer = answer.map_err(|e| self.describe(py, e))?;
            parse_action(&answer)
        })
    }
}

/// The task list: one name, a list of names, or None for every task.
fn task_list(tasks: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Arc<dyn Task>>> {
    let names: Vec<String> = match tasks {
        None => return Ok(tasks::all()),
        Some(t) => match t.extract::<String>() {
            Ok(one) => vec![one],
            Err(_) => t.extract().map_err(|_| PyValueError::new_err("tasks must be a task name or a list of names"))?,
        },
    };
    if names.is_empty() {
        return Err(PyValueError::new_err("tasks is empty: give at least one task name (or None for all)"));
    }
    for (i, n) in names.iter().enumerate() {
        if names[..i].contains(n) {
            return Err(PyValueError::new_err(format!("tasks names {n} twice; each task runs once per episode seed")));
        }
    }
    names.iter().map(|n| tasks::by_name(n).map_err(|e| PyValueError::new_err(e.to_string()))).collect()
}

/// A short name for a Python policy: its `name` attribute, else its class (or function) name.
fn python_policy_name(policy: &Bound<'_, PyAny>) -> String {
    if let Ok(n) = policy.getattr("name").and_then(|n| n.extract::<String>()) {
        return n;
    }
    let named =
        if policy.hasattr("__qualname__").unwrap_or(false) { policy.clone() } else { policy.get_type().into_any() };
    named.getattr("__qualname__").and_then(|n| n.extract::<String>()).unwrap_or_else(|_| "policy".into())
}

/// The policy's `config` attribute as JSON (for the run file), if it has one.
fn python_policy_config(py: Python<'_>, policy: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let Ok(config) = policy.getattr("config") else { return Ok(serde_json::json!({})) };
    let text: String = py.import("json")?.call_method1("dumps", (config,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| PyValueError::new_err(format!("policy.config is not JSON: {e}")))
}

/// Runs `episodes` test episodes of `policy` on `tasks` and writes `episodes.jsonl`, `run.json`
/// and the summaries to `out`, as `kt eval` does; returns the summary as a dict.
///
/// `policy` is "scripted", "random", "replay:DEMOS", or a Python policy. Python policies run
/// on one worker (their calls hold the interpreter; physics and rendering do not); built-in
/// ones on `jobs` workers (default: every core).
#[pyfunction]
#[pyo3(signature = (policy, tasks = None, episodes = 25, seed = 0, out = None, *, variation = "0", resume = false, shard = None, image_size = 128, render_cameras = true, max_keyframes = 25, ignore_collisions_skips_table = false, jobs = None, progress = true))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    py: Python<'_>,
    policy: &Bound<'_, PyAny>,
    tasks: Option<&Bound<'_, PyAny>>,
    episodes: u64,
    seed: u64,
    out: Option<PathBuf>,
    variation: &str,
    resume: bool,
    shard: Option<&str>,
    image_size: u32,
    render_cameras: bool,
    max_keyframes: usize,
    ignore_collisions_skips_table: bool,
    jobs: Option<usize>,
    progress: bool,
) -> PyResult<Py<PyAny>> {
    let value_error = |e: String| PyValueError::new_err(e);
    let task_list = task_list(tasks)?;
    if episodes == 0 {
        return Err(value_error("episodes must be at least 1".into()));
    }
    if max_keyframes == 0 {
        return Err(value_error("max_keyframes must be at least 1".into()));
    }
    if image_size == 0 || image_size > crate::env::MAX_IMAGE_SIZE {
        return Err(value_error(format!("image_size {image_size}: expected 1 to {}", crate::env::MAX_IMAGE_SIZE)));
    }
    let variations = Variations::parse(variation).map_err(value_error)?;
    if let Variations::One(v) = variations {
        if let Some(t) = task_list.iter().find(|t| v >= t.variation_count()) {
            return Err(value_error(format!("{} has variations 0 to {} (got {v})", t.name(), t.variation_count() - 1)));
        }
    }
    let shard = shard.map(Shard::parse).transpose().map_err(value_error)?;
    let interrupted = Arc::new(AtomicBool::new(false));
    type Factory<'a> = Box<PolicyFactory<'a>>;
    let builtin: Option<String> = policy.extract().ok();
    let (factory, name, config, workers): (Factory, String, serde_json::Value, usize) = match builtin.as_deref() {
        Some("scripted") => (
            Box::new(|_: &dyn Task| Ok(Box::new(ScriptedPolicy::default()) as Box<dyn Policy>)),
            "scripted".into(),
            serde_json::json!({}),
            jobs.unwrap_or_else(harness::eval::available_cores),
        ),
        Some("random") => (
            Box::new(|_: &dyn Task| Ok(Box::new(RandomPolicy::default()) as Box<dyn Policy>)),
            "random".into(),
            serde_json::json!({}),
            jobs.unwrap_or_else(harness::eval::available_cores),
        ),
        Some(spec) if spec.starts_with("replay:") => {
            let dir = PathBuf::from(&spec["replay:".len()..]);
            if !dir.is_dir() {
                return Err(value_error(format!("{spec}: not a folder of demo files")));
            }
            let name = ReplayPolicy::new(dir.clone()).name();
            (
                Box::new(move |_: &dyn Task| Ok(Box::new(ReplayPolicy::new(dir.clone())) as Box<dyn Policy>)),
                name,
                serde_json::json!({}),
                jobs.unwrap_or_else(harness::eval::available_cores),
            )
        }
        Some(other) => {
            return Err(value_error(format!(
                "unknown policy \"{other}\": use scripted, random, replay:DEMOS, or a Python policy object"
            )))
        }
        None => {
            if !policy.hasattr("act")? && !policy.is_callable() {
                return Err(value_error(
                    "a policy is a callable policy(observation) or an object with act(observation)".into(),
                ));
            }
            if jobs.is_some_and(|j| j != 1) {
                return Err(value_error("a Python policy runs on one worker: leave jobs unset or give 1".into()));
            }
            if render_cameras {
                crate::adapter::warn_if_unrequested_gl(py, 1)?;
            }
            let object = policy.clone().unbind();
            let interrupted = interrupted.clone();
            let name = format!("python:{}", python_policy_name(policy));
            let label = name.clone();
            let factory: Factory = Box::new(move |_: &dyn Task| {
                let object = Python::attach(|py| object.clone_ref(py));
                Ok(Box::new(PythonPolicy {
                    object,
                    name: label.clone(),
                    images: render_cameras,
                    reset_error: None,
                    interrupted: interrupted.clone(),
                }) as Box<dyn Policy>)
            });
            (factory, name, python_policy_config(py, policy)?, 1)
        }
    };
    let out = out.unwrap_or_else(|| {
        let safe: String = name.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
        let v = if variation == "0" { String::new() } else { format!("_v{variation}") };
        PathBuf::from("eval-results").join(format!("{safe}_seed{seed}_{episodes}ep{v}"))
    });
    let options = BatchOptions {
        episodes,
        base_seed: seed,
        variations,
        shard,
        resume,
        max_keyframes,
        image_size,
        ignore_collisions_skips_table,
        jobs: workers.max(1),
    };
    let info = RunInfo {
        policy: name,
        tasks: task_list.iter().map(|t| t.name().to_string()).collect(),
        episodes,
        base_seed: seed,
        split: "test".into(),
        variation: variations.name(),
        ignore_collisions_skips_table,
        max_keyframes,
        git_commit: env!("KT_GIT_COMMIT").to_string(),
        config,
        renderers: Vec::new(),
    };
    let total = task_list.len() as u64 * episodes.div_ceil(shard.map_or(1, |s| s.count));
    let bar = if progress { indicatif::ProgressBar::new(total) } else { indicatif::ProgressBar::hidden() };
    bar.set_style(
        indicatif::ProgressStyle::with_template("[{bar:30}] {pos}/{len} episodes {elapsed_precise} eta {eta} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    let mut successes = 0usize;
    let mut stopped_by = None;
    let mut on_record = |r: &EpisodeRecord| {
        successes += r.success as usize;
        bar.inc(1);
        bar.set_message(format!("{} {successes} ok", r.task));
        // Ctrl-C while the world steps reaches Python here, between episodes.
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            stopped_by = Some(e);
            return false;
        }
        !interrupted.load(Ordering::SeqCst)
    };
    let tasks_ref = &task_list;
    let out_ref = &out;
    let result = py.detach(|| run_batch_until(tasks_ref, factory.as_ref(), &options, info, out_ref, &mut on_record));
    bar.finish_and_clear();
    if let Some(e) = stopped_by {
        return Err(e);
    }
    if interrupted.load(Ordering::SeqCst) {
        return Err(PyKeyboardInterrupt::new_err(result.err().unwrap_or_default()));
    }
    let summary = result.map_err(PyRuntimeError::new_err)?;
    let text = serde_json::to_string(&summary).expect("a summary serializes");
    let d: Bound<'_, PyDict> = py.import("json")?.call_method1("loads", (text,))?.cast_into()?;
    d.set_item("out", out.display().to_string())?;
    Ok(d.into_any().unbind())
}
