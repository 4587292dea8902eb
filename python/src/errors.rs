//! The exceptions the package raises, and the harness's errors mapped onto them.

use harness::env::EnvError;
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

create_exception!(
    _native,
    InvalidActionError,
    PyValueError,
    "An action that is malformed (length, non-finite, no rotation) or outside the workspace. The episode is left as it was."
);
create_exception!(_native, ResetNeeded, PyRuntimeError, "step before reset, or after the episode ended.");
create_exception!(
    _native,
    RenderError,
    PyRuntimeError,
    "No renderer could be made (on a machine without a GPU, install Mesa's software Vulkan driver)."
);
create_exception!(_native, SceneError, PyRuntimeError, "The task's scene could not be built for this seed.");

pub fn env_error(e: EnvError) -> PyErr {
    match e {
        EnvError::NotReset | EnvError::EpisodeOver => ResetNeeded::new_err(e.to_string()),
        EnvError::Render(_) => RenderError::new_err(e.to_string()),
        EnvError::Task(_) => SceneError::new_err(e.to_string()),
    }
}
