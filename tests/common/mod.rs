//! What the integration test files share: folders for the files a test writes.

// Each test file compiles its own copy and uses only some of it.
#![allow(dead_code)]

use std::ffi::OsStr;
use std::ops::Deref;
use std::path::{Path, PathBuf};

/// A folder for one test's files, inside the target directory's folder for test data, removed
/// with everything in it when the value drops (also when the test fails), so that repeated
/// runs leave nothing behind. Each call gives a new folder: tests running at once, or two runs
/// of the suite, never share one.
pub struct Scratch {
    dir: tempfile::TempDir,
    path: PathBuf,
}

impl Scratch {
    /// A new, empty folder whose name starts with `name`.
    pub fn new(name: &str) -> Self {
        let dir = tempfile::Builder::new()
            .prefix(&format!("{name}-"))
            .tempdir_in(env!("CARGO_TARGET_TMPDIR"))
            .unwrap_or_else(|e| panic!("cannot make a scratch folder in {}: {e}", env!("CARGO_TARGET_TMPDIR")));
        let path = dir.path().to_path_buf();
        Self { dir, path }
    }

    /// A path that does not exist yet, in a new folder: for code that creates its output folder
    /// itself, or refuses one that exists.
    pub fn absent(name: &str) -> Self {
        let mut s = Self::new(name);
        s.path = s.dir.path().join("out");
        s
    }

    /// The folder, kept after this value is gone: for files a whole test process shares (a
    /// static made once). It stays under the target directory.
    pub fn keep(self) -> PathBuf {
        let path = self.path.clone();
        let _ = self.dir.keep();
        path
    }
}

impl Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<Path> for Scratch {
    fn as_ref(&self) -> &Path {
        &self.path
    }
}

impl AsRef<OsStr> for Scratch {
    fn as_ref(&self) -> &OsStr {
        self.path.as_os_str()
    }
}
