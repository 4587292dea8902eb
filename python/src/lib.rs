//! `kt._native`: the harness as a Python extension module. The Python package `kt` (in
//! `python/kt/`) wraps it in Gymnasium environments; everything that simulates, renders or
//! writes files runs here, in Rust, with the interpreter released.

mod adapter;
mod convert;
mod demos;
mod env;
mod errors;
mod evaluate;
mod random;

use pyo3::prelude::*;

/// Every task: `(name, variation count, description)`.
#[pyfunction]
fn task_list() -> Vec<(&'static str, usize, &'static str)> {
    tasks::all().iter().map(|t| (t.name(), t.variation_count(), t.description())).collect()
}

/// The seed of episode `index` of `split` ("train" or "test") under base seed `base`: the
/// seeds `kt eval` (test) and `kt demos` (train by default) run.
#[pyfunction]
fn episode_seed(split: &str, base: u64, index: u64) -> PyResult<u64> {
    let split = harness::demo::Split::parse(split).ok_or_else(|| {
        pyo3::exceptions::PyValueError::new_err(format!("split must be train or test, not \"{split}\""))
    })?;
    Ok(split.episode_seed(base, index))
}

/// The commit the extension was built from.
#[pyfunction]
fn git_commit() -> &'static str {
    env!("KT_GIT_COMMIT")
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<env::PyEnv>()?;
    m.add_class::<random::PyRandomPolicy>()?;
    m.add_function(wrap_pyfunction!(task_list, m)?)?;
    m.add_function(wrap_pyfunction!(episode_seed, m)?)?;
    m.add_function(wrap_pyfunction!(git_commit, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(demos::demos, m)?)?;
    m.add_function(wrap_pyfunction!(demos::read_demo, m)?)?;
    m.add("InvalidActionError", py.get_type::<errors::InvalidActionError>())?;
    m.add("ResetNeeded", py.get_type::<errors::ResetNeeded>())?;
    m.add("RenderError", py.get_type::<errors::RenderError>())?;
    m.add("SceneError", py.get_type::<errors::SceneError>())?;
    Ok(())
}
