//! One task's episode environment for Python: the harness's [`Env`] with RLBench's action
//! semantics, stepped with the interpreter released.

use crate::convert::{info_dict, parse_motion, workspace_dict, ObservationArrays};
use crate::errors::{env_error, InvalidActionError};
use harness::env::{Action, Env, EnvConfig, StepResult};
use harness::execute::Keyframe;
use harness::world::WorldConfig;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::sync::Arc;

/// The largest camera image side the environment accepts (a 4-view atlas must fit the
/// renderer's texture limit).
pub const MAX_IMAGE_SIZE: u32 = 2048;

/// A policy's answer, checked: RLBench's 9 numbers (any sequence or array), or a scripted
/// keyframe dict (`action`, and optionally `motion` and the exact `gripper_open` fraction) as
/// the episode info's `demo` lists them.
pub fn parse_action(value: &Bound<'_, PyAny>) -> Result<Keyframe, String> {
    if let Ok(d) = value.cast::<PyDict>() {
        let numbers = d
            .get_item("action")
            .map_err(|e| e.to_string())?
            .ok_or("a keyframe dict needs an \"action\" entry (9 numbers)")?;
        let mut k = parse_numbers(&numbers)?.keyframe();
        if let Some(m) = d.get_item("motion").map_err(|e| e.to_string())? {
            let m: String = m.extract().map_err(|_| "keyframe \"motion\" must be a string".to_string())?;
            k.motion = parse_motion(&m)?;
        }
        if let Some(g) = d.get_item("gripper_open").map_err(|e| e.to_string())? {
            let g: f64 = g.extract().map_err(|_| "keyframe \"gripper_open\" must be a number".to_string())?;
            if !(0.0..=1.0).contains(&g) {
                return Err(format!("keyframe \"gripper_open\" is {g}, outside [0, 1]"));
            }
            k.gripper_open = g;
        }
        return Ok(k);
    }
    Ok(parse_numbers(value)?.keyframe())
}

fn parse_numbers(value: &Bound<'_, PyAny>) -> Result<Action, String> {
    let numbers: Vec<f64> = value.extract().map_err(|_| {
        let kind = value.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "?".into());
        format!("an action is 9 numbers (x, y, z, qx, qy, qz, qw, gripper_open, ignore_collisions), got a {kind}")
    })?;
    Action::from_slice(&numbers)
}

#[pyclass(name = "Env", module = "kt._native")]
pub struct PyEnv {
    env: Env,
}

impl PyEnv {
    fn check_in_workspace(&self, k: &Keyframe) -> PyResult<()> {
        let Some(world) = self.env.world() else { return Ok(()) };
        let w = world.config.workspace;
        let p = k.pose.translation;
        if !w.contains(p) {
            return Err(InvalidActionError::new_err(format!(
                "action position [{:.4}, {:.4}, {:.4}] is outside the workspace box [{:.3}, {:.3}, {:.3}] to [{:.3}, {:.3}, {:.3}]; the episode is unchanged",
                p.x, p.y, p.z, w.min.x, w.min.y, w.min.z, w.max.x, w.max.y, w.max.z
            )));
        }
        Ok(())
    }

    fn check_running(&self) -> PyResult<()> {
        if self.env.episode().is_none() {
            return Err(crate::errors::ResetNeeded::new_err("step called before reset"));
        }
        if self.env.is_over() {
            return Err(crate::errors::ResetNeeded::new_err("step called after the episode ended: call reset"));
        }
        Ok(())
    }

    fn run_step<'py>(&mut self, py: Python<'py>, k: Keyframe) -> PyResult<Bound<'py, PyTuple>> {
        self.check_running()?;
        self.check_in_workspace(&k)?;
        let env = &mut self.env;
        let r = py
            .detach(|| {
                env.step_keyframe(&k).map(|r| {
                    let StepResult { observation, reward, terminated, truncated, info } = r;
                    (ObservationArrays::of(observation), reward, terminated, truncated, info)
                })
            })
            .map_err(env_error)?;
        let (obs, reward, terminated, truncated, info) = r;
        let obs = obs.into_dict(py)?;
        let info = info_dict(py, &info, None)?;
        let reward = reward.into_pyobject(py)?.into_any();
        PyTuple::new(py, [obs.into_any(), reward, pybool(py, terminated), pybool(py, truncated), info.into_any()])
    }
}

fn pybool(py: Python<'_>, b: bool) -> Bound<'_, PyAny> {
    pyo3::types::PyBool::new(py, b).to_owned().into_any()
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (task, image_size = 128, render_cameras = true, max_steps = None, ignore_collisions_skips_table = false))]
    fn new(
        py: Python<'_>,
        task: &str,
        image_size: u32,
        render_cameras: bool,
        max_steps: Option<usize>,
        ignore_collisions_skips_table: bool,
    ) -> PyResult<Self> {
        let task = tasks::by_name(task).map_err(|e| PyValueError::new_err(e.to_string()))?;
        if image_size == 0 || image_size > MAX_IMAGE_SIZE {
            return Err(PyValueError::new_err(format!("image_size {image_size}: expected 1 to {MAX_IMAGE_SIZE}")));
        }
        if max_steps == Some(0) {
            return Err(PyValueError::new_err("max_steps must be at least 1"));
        }
        if render_cameras {
            // `KtEnv.__init__` makes this object: the user's line is the one above it.
            crate::adapter::warn_if_unrequested_gl(py, 2)?;
        }
        let config = EnvConfig {
            render: render_cameras,
            image_size,
            max_steps,
            world: WorldConfig { ignore_collisions_skips_table, ..Default::default() },
            stop_at_success: true,
        };
        Ok(Self { env: Env::new(Arc::clone(&task), config) })
    }

    #[getter]
    fn task(&self) -> &'static str {
        self.env.task().name()
    }

    #[getter]
    fn description(&self) -> &'static str {
        self.env.task().description()
    }

    #[getter]
    fn variation_count(&self) -> usize {
        self.env.task().variation_count()
    }

    #[getter]
    fn max_steps(&self) -> usize {
        self.env.max_steps()
    }

    #[getter]
    fn image_size(&self) -> u32 {
        self.env.config().image_size
    }

    #[getter]
    fn render_cameras(&self) -> bool {
        self.env.config().render
    }

    /// The cameras' names, in observation order.
    #[getter]
    fn camera_names(&self) -> Vec<String> {
        harness::camera::rlbench_cameras(1, 1).into_iter().map(|c| c.name.to_string()).collect()
    }

    /// The box an action's position must lie in: `{"min": [x, y, z], "max": [x, y, z]}`.
    #[getter]
    fn workspace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        workspace_dict(py, &self.env.config().world.workspace)
    }

    /// Starts the episode of `variation` for `seed`: `(observation, info)`.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64, variation: usize) -> PyResult<Bound<'py, PyTuple>> {
        let count = self.env.task().variation_count();
        if variation >= count {
            return Err(PyValueError::new_err(format!(
                "{} has variations 0 to {} (got {variation})",
                self.env.task().name(),
                count - 1
            )));
        }
        let env = &mut self.env;
        let (obs, info) =
            py.detach(|| env.reset(seed, variation).map(|(o, i)| (ObservationArrays::of(o), i))).map_err(env_error)?;
        let obs = obs.into_dict(py)?;
        let info = info_dict(py, &info, self.env.episode())?;
        PyTuple::new(py, [obs.into_any(), info.into_any()])
    }

    /// One action with RLBench's semantics: `(observation, reward, terminated, truncated,
    /// info)`. A malformed action, or one outside the workspace, raises `InvalidActionError`
    /// and leaves the episode as it was.
    fn step<'py>(&mut self, py: Python<'py>, action: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        self.check_running()?;
        let k = parse_action(action).map_err(InvalidActionError::new_err)?;
        self.run_step(py, k)
    }
}
