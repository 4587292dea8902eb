//! Recording a batch of scripted demos into a folder, on every core: what `kt demos` and the
//! Python package's `kt.demos` both run, so the two write the same files.

use super::record::{record_episode, write_mcap, DemoConfig};
use super::Split;
use crate::eval::Variations;
use crate::render::Renderer;
use crate::task::Task;
use rayon::prelude::*;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Which demos to record.
#[derive(Debug, Clone)]
pub struct DemoBatch {
    pub episodes: u64,
    pub base_seed: u64,
    pub split: Split,
    pub variations: Variations,
    pub config: DemoConfig,
    /// Written into every file's metadata.
    pub git_commit: String,
}

/// One demo that was not written.
#[derive(Debug, Clone, PartialEq)]
pub struct FailedDemo {
    pub index: u64,
    pub seed: u64,
    pub reason: String,
}

/// What a batch did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DemoBatchReport {
    /// The folder the files are in (`out/<task>`).
    pub dir: PathBuf,
    /// Files written now, with their sizes in bytes.
    pub written: Vec<(PathBuf, u64)>,
    /// Files a previous run had already written (kept as they are).
    pub existing: Vec<PathBuf>,
    pub failed: Vec<FailedDemo>,
    pub wall_seconds: f64,
}

/// The file episode `index` of a batch is kept in.
pub fn demo_file_name(split: Split, index: u64, variation: usize, seed: u64) -> String {
    format!("{}_{:04}_v{variation}_seed_{seed}.mcap", split.name(), index)
}

thread_local! {
    // One renderer per worker thread, made on its first demo.
    static RENDERER: RefCell<Option<Renderer>> = const { RefCell::new(None) };
}

/// Records the batch's demos of `task` under `out/<task>/`, in parallel, keeping the
/// successful ones. Files are written under a temporary name and renamed, so a rerun skips the
/// files that exist and an interrupted run leaves no partial file behind (leftovers are
/// removed first). `progress` is called once per finished demo.
pub fn record_demos(
    task: Arc<dyn Task>,
    batch: &DemoBatch,
    out: &Path,
    progress: &(dyn Fn() + Sync),
) -> Result<DemoBatchReport, String> {
    if batch.episodes == 0 {
        return Err("the number of episodes must be at least 1".into());
    }
    if batch.config.dense_every == 0 || batch.config.image_size == 0 {
        return Err("the dense frame spacing and the image size must be positive".into());
    }
    if let Variations::One(v) = batch.variations {
        if v >= task.variation_count() {
            return Err(format!("{} has variations 0 to {} (got {v})", task.name(), task.variation_count() - 1));
        }
    }
    let dir = out.join(task.name());
    std::fs::create_dir_all(&dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let entries = std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for entry in entries.flatten() {
        if entry.path().to_string_lossy().ends_with(".partial") {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    let jobs: Vec<(u64, u64, usize, PathBuf)> = (0..batch.episodes)
        .map(|i| {
            let seed = batch.split.episode_seed(batch.base_seed, i);
            let v = batch.variations.of_episode(task.as_ref(), i);
            (i, seed, v, dir.join(demo_file_name(batch.split, i, v, seed)))
        })
        .collect();
    let (existing, pending): (Vec<_>, Vec<_>) = jobs.into_iter().partition(|(.., p)| p.exists());
    let start = Instant::now();
    let size = batch.config.image_size;
    let results: Vec<(u64, u64, PathBuf, Result<u64, String>)> = pending
        .into_par_iter()
        .map(|(i, seed, v, path)| {
            let r = RENDERER.with(|cell| -> Result<u64, String> {
                let mut slot = cell.borrow_mut();
                // A renderer made for another image size cannot be reused.
                if slot.as_ref().is_none_or(|r| r.size() != (size, size)) {
                    *slot = Some(Renderer::new(size, size, 4).map_err(|e| e.to_string())?);
                }
                let renderer = slot.as_mut().expect("renderer just made");
                let ep = record_episode(task.clone(), seed, v, batch.split, &batch.config, renderer)
                    .map_err(|e| e.to_string())?;
                if !ep.success {
                    return Err(ep.failure.unwrap_or_else(|| "failed".into()));
                }
                write_mcap(&ep, &batch.git_commit, &path).map_err(|e| format!("writing {}: {e}", path.display()))
            });
            progress();
            (i, seed, path, r)
        })
        .collect();
    let mut report = DemoBatchReport {
        dir,
        existing: existing.into_iter().map(|(.., p)| p).collect(),
        wall_seconds: start.elapsed().as_secs_f64(),
        ..Default::default()
    };
    for (index, seed, path, r) in results {
        match r {
            Ok(bytes) => report.written.push((path, bytes)),
            Err(reason) => report.failed.push(FailedDemo { index, seed, reason }),
        }
    }
    Ok(report)
}
