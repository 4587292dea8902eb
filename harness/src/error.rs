//! Errors for loading robot and scene files.

use std::fmt;
use std::path::{Path, PathBuf};

/// A problem with a URDF or mesh file: which file, which element, what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadError {
    pub file: PathBuf,
    /// The element the problem was found in, such as `joint "elbow_joint"` or `line 12`.
    pub element: String,
    pub problem: String,
}

impl LoadError {
    pub fn new(file: &Path, element: impl Into<String>, problem: impl Into<String>) -> Self {
        Self { file: file.to_path_buf(), element: element.into(), problem: problem.into() }
    }
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.element.is_empty() {
            write!(f, "{}: {}", self.file.display(), self.problem)
        } else {
            write!(f, "{}: {}: {}", self.file.display(), self.element, self.problem)
        }
    }
}

impl std::error::Error for LoadError {}
