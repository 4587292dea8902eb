//! A Python warning when images would be drawn through wgpu's GL backend unasked, as `kt` warns
//! on stderr: GL's pixels differ from lavapipe's, so demos or a table made so should not pass
//! unnoticed.

use pyo3::exceptions::PyUserWarning;
use pyo3::prelude::*;
use pyo3::PyTypeInfo;
use std::ffi::CString;
use std::sync::OnceLock;

/// Issues a `UserWarning` when [`harness::render::unrequested_gl_adapter`] finds GL. The adapter
/// is looked up once per process (an enumeration costs tens of milliseconds), so a
/// `WGPU_BACKEND` set later in the process does not change the answer; Python's filters then
/// decide how often it is shown. `stacklevel` is Python's: 1 names the line that called into
/// the extension, 2 the one above it (the user's, for a call through the `kt` package's own
/// Python code). Errs only where the filters turn warnings into errors.
pub fn warn_if_unrequested_gl(py: Python<'_>, stacklevel: i32) -> PyResult<()> {
    static GL_ADAPTER: OnceLock<Option<String>> = OnceLock::new();
    let adapter = py.detach(|| GL_ADAPTER.get_or_init(harness::render::unrequested_gl_adapter).clone());
    if let Some(adapter) = adapter {
        let text = harness::render::unrequested_gl_warning(&adapter);
        let message = CString::new(text).expect("the warning has no NUL byte");
        PyErr::warn(py, PyUserWarning::type_object(py).as_any(), &message, stacklevel)?;
    }
    Ok(())
}
