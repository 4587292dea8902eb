//! The harness's random policy as a Python policy object: the same actions `kt eval --policy
//! random` draws, handed out through Python (`reset(info)`, `act(observation)`), so a Python
//! evaluation can be checked against the CLI's.

use crate::convert::vec_array;
use harness::eval::RandomPolicy;
use harness::math::DVec3;
use harness::world::Workspace;
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

#[pyclass(name = "RandomPolicy", module = "kt._native")]
#[derive(Default)]
pub struct PyRandomPolicy {
    inner: RandomPolicy,
}

fn point(info: &Bound<'_, PyDict>, key: &str) -> PyResult<DVec3> {
    let w = info.get_item("workspace")?.ok_or_else(|| PyValueError::new_err("info has no \"workspace\""))?;
    let v: Vec<f64> = w.get_item(key)?.extract()?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!("info[\"workspace\"][\"{key}\"] must be 3 finite numbers")));
    }
    Ok(DVec3::new(v[0], v[1], v[2]))
}

#[pymethods]
impl PyRandomPolicy {
    #[new]
    fn new() -> Self {
        Self::default()
    }

    #[getter]
    fn name(&self) -> &'static str {
        "random"
    }

    /// Seeds the episode's draws from `info["seed"]` and bounds them by `info["workspace"]`.
    fn reset(&mut self, info: &Bound<'_, PyDict>) -> PyResult<()> {
        let seed: u64 =
            info.get_item("seed")?.ok_or_else(|| PyValueError::new_err("info has no \"seed\""))?.extract()?;
        let workspace = Workspace { min: point(info, "min")?, max: point(info, "max")? };
        self.inner.start_episode(seed, workspace);
        Ok(())
    }

    /// The next action: RLBench's 9 numbers.
    fn act<'py>(&mut self, py: Python<'py>, _observation: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        // The numbers of the keyframe the CLI executes (its quaternion normalized as the
        // keyframe's pose holds it), so that parsing them back gives the same keyframe bit for
        // bit.
        let k = self.inner.next_action().map_err(PyRuntimeError::new_err)?.keyframe();
        let (t, q) = (k.pose.translation, k.pose.rotation);
        Ok(vec_array(py, vec![t.x, t.y, t.z, q.x, q.y, q.z, q.w, k.gripper_open, k.ignore_collisions as u8 as f64]))
    }
}
