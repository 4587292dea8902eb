//! The checkpoint manifest: which folder holds which task's checkpoint, so that one evaluation
//! runs a per-task policy (one checkpoint per task, as the paper trains) over many tasks.
//!
//! `kt train --out ckpt/close_jar` records `close_jar -> close_jar` in `ckpt/checkpoints.json`;
//! `kt eval --policy transporter:ckpt` then finds each task's checkpoint through it. A
//! checkpoint written at the top of a path (`--out ckpt`) has no folder to be listed in and is
//! recorded nowhere: `transporter:ckpt` loads it directly.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The manifest's file name, in the folder that holds the per-task checkpoint folders.
pub const MANIFEST: &str = "checkpoints.json";

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Task name to checkpoint folder, relative to the manifest's folder.
    pub checkpoints: BTreeMap<String, String>,
}

impl Manifest {
    /// Reads `dir`'s manifest; `None` when it has none.
    pub fn read(dir: &Path) -> Result<Option<Self>, String> {
        let path = dir.join(MANIFEST);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(format!("{}: {e}", path.display())),
        };
        let m: Manifest =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a checkpoint manifest: {e}", path.display()))?;
        for (task, folder) in &m.checkpoints {
            // A manifest names folders beside it, never paths out of its folder.
            if folder.is_empty() || Path::new(folder).components().count() != 1 || folder == ".." || folder == "." {
                return Err(format!("{}: task {task}: \"{folder}\" is not a folder name", path.display()));
            }
        }
        Ok(Some(m))
    }
}

/// Records `checkpoint` as `task`'s in the manifest of the folder above it, and returns the
/// manifest's path (`None` for a checkpoint with no folder above it). The manifest is read,
/// updated and replaced under an exclusive lock, so trainings of several tasks into one folder
/// at once each keep their entry; a manifest that does not parse is left as it is, and refused.
pub fn record(checkpoint: &Path, task: &str) -> Result<Option<PathBuf>, String> {
    let (Some(parent), Some(name)) = (checkpoint.parent(), checkpoint.file_name()) else {
        return Ok(None);
    };
    if parent.as_os_str().is_empty() {
        return Ok(None);
    }
    let name = name.to_str().ok_or_else(|| format!("{}: the folder name is not UTF-8", checkpoint.display()))?;
    let lock_path = parent.join(format!("{MANIFEST}.lock"));
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&lock_path)
        .map_err(|e| format!("{}: {e}", lock_path.display()))?;
    lock.lock().map_err(|e| format!("{}: cannot lock: {e}", lock_path.display()))?;
    let mut manifest = Manifest::read(parent)?.unwrap_or_default();
    manifest.checkpoints.insert(task.to_string(), name.to_string());
    let path = parent.join(MANIFEST);
    let tmp = parent.join(format!("{MANIFEST}.tmp"));
    let text = serde_json::to_string_pretty(&manifest).expect("serializable") + "\n";
    std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(text.as_bytes()).and_then(|_| f.sync_all()))
        .and_then(|_| std::fs::rename(&tmp, &path))
        .map_err(|e| format!("{}: {e}", path.display()))?;
    drop(lock);
    Ok(Some(path))
}

/// The checkpoint folder for `task` under `root`: the one `root`'s manifest names; without a
/// manifest, `root/TASK/` if it holds a checkpoint, else `root` itself.
pub fn resolve(root: &Path, task: &str) -> Result<PathBuf, String> {
    if let Some(m) = Manifest::read(root)? {
        return match m.checkpoints.get(task) {
            Some(folder) => Ok(root.join(folder)),
            None => Err(format!(
                "{}: no checkpoint for task {task} (it lists {})",
                root.join(MANIFEST).display(),
                if m.checkpoints.is_empty() {
                    "none".to_string()
                } else {
                    m.checkpoints.keys().cloned().collect::<Vec<_>>().join(", ")
                }
            )),
        };
    }
    let per_task = root.join(task);
    Ok(if per_task.join("config.json").is_file() { per_task } else { root.to_path_buf() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A new empty folder, and the guard that removes it when the test ends.
    fn scratch(name: &str) -> (tempfile::TempDir, PathBuf) {
        let d = tempfile::Builder::new().prefix(&format!("kt-manifest-{name}-")).tempdir().unwrap();
        let path = d.path().to_path_buf();
        (d, path)
    }

    #[test]
    fn recording_two_tasks_keeps_both_and_resolves_each() {
        let (_tmp, root) = scratch("two");
        assert_eq!(record(&root.join("a_run"), "open_drawer").unwrap(), Some(root.join(MANIFEST)));
        record(&root.join("b_run"), "close_jar").unwrap();
        // Retraining a task into another folder moves its entry.
        record(&root.join("c_run"), "open_drawer").unwrap();
        let m = Manifest::read(&root).unwrap().unwrap();
        assert_eq!(m.checkpoints.len(), 2);
        assert_eq!(resolve(&root, "open_drawer").unwrap(), root.join("c_run"));
        assert_eq!(resolve(&root, "close_jar").unwrap(), root.join("b_run"));
        let e = resolve(&root, "stack_blocks").unwrap_err();
        assert!(e.contains("no checkpoint for task stack_blocks") && e.contains("close_jar, open_drawer"), "{e}");
    }

    #[test]
    fn concurrent_recordings_lose_no_entry() {
        let (_tmp, root) = scratch("concurrent");
        let tasks: Vec<String> = (0..16).map(|i| format!("task{i}")).collect();
        std::thread::scope(|s| {
            for t in &tasks {
                let root = root.clone();
                s.spawn(move || record(&root.join(t), t).unwrap());
            }
        });
        let m = Manifest::read(&root).unwrap().unwrap();
        assert_eq!(m.checkpoints.len(), 16);
    }

    #[test]
    fn without_a_manifest_the_task_folder_or_the_root_is_used() {
        let (_tmp, root) = scratch("none");
        assert_eq!(resolve(&root, "open_drawer").unwrap(), root);
        std::fs::create_dir_all(root.join("open_drawer")).unwrap();
        std::fs::write(root.join("open_drawer/config.json"), "{}").unwrap();
        assert_eq!(resolve(&root, "open_drawer").unwrap(), root.join("open_drawer"));
        // A checkpoint at the top of a relative path has no folder to be listed in.
        assert_eq!(record(Path::new("ckpt"), "open_drawer").unwrap(), None);
    }

    #[test]
    fn a_bad_manifest_is_refused_and_kept() {
        let (_tmp, root) = scratch("bad");
        std::fs::write(root.join(MANIFEST), "{\"checkpoints\": {\"open_drawer\": 3}}").unwrap();
        let e = record(&root.join("x"), "close_jar").unwrap_err();
        assert!(e.contains(MANIFEST) && e.contains("not a checkpoint manifest"), "{e}");
        assert!(std::fs::read_to_string(root.join(MANIFEST)).unwrap().contains("\"open_drawer\": 3"));
        std::fs::write(root.join(MANIFEST), "{\"checkpoints\": {\"open_drawer\": \"../elsewhere\"}}").unwrap();
        let e = resolve(&root, "open_drawer").unwrap_err();
        assert!(e.contains("not a folder name"), "{e}");
    }
}
