//! Demos for Python: recording a batch as `kt demos` does, and reading one file back as NumPy
//! arrays stacked over its dense frames.

use crate::convert::{matrix4, pose7};
use harness::demo::{read_episode, record_demos, DemoBatch, DemoConfig, Episode, Split};
use harness::eval::baselines::keyframe_actions;
use harness::eval::Variations;
use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::IntoPyArray;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::PathBuf;

/// Records `episodes` scripted demos of `task` into `out/<task>/` (every core), keeping the
/// successful ones; files that exist are kept. Returns the files written, those already
/// there, and the failures with their reasons.
#[pyfunction]
#[pyo3(signature = (task, episodes, seed = 0, out = PathBuf::from("demos"), *, split = "train", variation = "0", image_size = 128, dense_every = 24, progress = true))]
#[allow(clippy::too_many_arguments)]
pub fn demos(
    py: Python<'_>,
    task: &str,
    episodes: u64,
    seed: u64,
    out: PathBuf,
    split: &str,
    variation: &str,
    image_size: u32,
    dense_every: usize,
    progress: bool,
) -> PyResult<Py<PyAny>> {
    let task = tasks::by_name(task).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let split = Split::parse(split)
        .ok_or_else(|| PyValueError::new_err(format!("split must be train or test, not \"{split}\"")))?;
    let variations = Variations::parse(variation).map_err(PyValueError::new_err)?;
    if image_size == 0 || image_size > crate::env::MAX_IMAGE_SIZE {
        return Err(PyValueError::new_err(format!(
            "image_size {image_size}: expected 1 to {}",
            crate::env::MAX_IMAGE_SIZE
        )));
    }
    crate::adapter::warn_if_unrequested_gl(py, 1)?;
    let batch = DemoBatch {
        episodes,
        base_seed: seed,
        split,
        variations,
        config: DemoConfig { image_size, dense_every },
        git_commit: env!("KT_GIT_COMMIT").to_string(),
    };
    let bar = if progress { indicatif::ProgressBar::new(episodes) } else { indicatif::ProgressBar::hidden() };
    bar.set_prefix(task.name().to_string());
    let report = py.detach(|| record_demos(task, &batch, &out, &|| bar.inc(1)));
    bar.finish_and_clear();
    let report = report.map_err(PyValueError::new_err)?;
    let d = PyDict::new(py);
    d.set_item("dir", report.dir.display().to_string())?;
    let written: Vec<String> = report.written.iter().map(|(p, _)| p.display().to_string()).collect();
    d.set_item("written", written)?;
    d.set_item("existing", report.existing.iter().map(|p| p.display().to_string()).collect::<Vec<_>>())?;
    let failed = PyList::empty(py);
    for f in &report.failed {
        let e = PyDict::new(py);
        e.set_item("index", f.index)?;
        e.set_item("seed", f.seed)?;
        e.set_item("reason", &f.reason)?;
        failed.append(e)?;
    }
    d.set_item("failed", failed)?;
    d.set_item("wall_seconds", report.wall_seconds)?;
    Ok(d.into_any().unbind())
}

/// Stacks one value per frame into a (frames, ...) array.
fn stack<'py, const N: usize>(py: Python<'py>, rows: Vec<[f64; N]>) -> Bound<'py, PyAny> {
    let n = rows.len();
    Array2::from_shape_vec((n, N), rows.into_iter().flatten().collect()).expect("n x N").into_pyarray(py).into_any()
}

fn episode_to_py<'py>(py: Python<'py>, ep: &Episode) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = ep.frames.len();
    let meta = PyDict::new(py);
    for (k, v) in &ep.metadata {
        // JSON-valued entries (descriptions, config) arrive parsed.
        match serde_json::from_str::<serde_json::Value>(v) {
            Ok(j) if j.is_array() || j.is_object() => {
                meta.set_item(k, py.import("json")?.call_method1("loads", (v,))?)?;
            }
            _ => meta.set_item(k, v)?,
        }
    }
    d.set_item("path", ep.path.display().to_string())?;
    d.set_item("metadata", meta)?;
    let cameras = PyDict::new(py);
    if let Some(first) = ep.frames.first() {
        for (c, img) in first.observation.images.iter().enumerate() {
            let (h, w) = (img.height as usize, img.width as usize);
            let frames = ep.frames.iter().map(|f| f.observation.images.get(c));
            if frames.clone().any(|i| i.is_none_or(|i| (i.height as usize, i.width as usize) != (h, w))) {
                return Err(PyValueError::new_err(format!(
                    "{}: camera {} changes size or is missing in some frames",
                    ep.path.display(),
                    img.name
                )));
            }
            let imgs: Vec<_> = frames.flatten().collect();
            let cam = PyDict::new(py);
            let rgb: Vec<u8> = imgs.iter().flat_map(|i| i.rgb.iter().copied()).collect();
            cam.set_item("rgb", Array4::from_shape_vec((n, h, w, 3), rgb).expect("n x H x W x 3").into_pyarray(py))?;
            let depth: Vec<f32> = imgs.iter().flat_map(|i| i.depth.iter().copied()).collect();
            cam.set_item("depth", Array3::from_shape_vec((n, h, w), depth).expect("n x H x W").into_pyarray(py))?;
            let points: Vec<f32> =
                imgs.iter().flat_map(|i| harness::pointcloud::PointCloud::organized(i).into_iter().flatten()).collect();
            cam.set_item(
                "point_cloud",
                Array4::from_shape_vec((n, h, w, 3), points).expect("n x H x W x 3").into_pyarray(py),
            )?;
            let k: Vec<f64> = imgs.iter().flat_map(|i| i.intrinsics.matrix().into_iter().flatten()).collect();
            cam.set_item("intrinsics", Array3::from_shape_vec((n, 3, 3), k).expect("n x 3 x 3").into_pyarray(py))?;
            let e: Vec<f64> = imgs.iter().flat_map(|i| matrix4(&i.pose).into_iter().flatten()).collect();
            cam.set_item("extrinsics", Array3::from_shape_vec((n, 4, 4), e).expect("n x 4 x 4").into_pyarray(py))?;
            cameras.set_item(&img.name, cam)?;
        }
    }
    d.set_item("cameras", cameras)?;
    let q: Vec<f64> = ep.frames.iter().flat_map(|f| f.observation.joint_positions.iter().copied()).collect();
    let dof = ep.frames.first().map_or(0, |f| f.observation.joint_positions.len());
    if q.len() != n * dof {
        return Err(PyValueError::new_err(format!("{}: frames disagree on the joint count", ep.path.display())));
    }
    d.set_item("joint_positions", Array2::from_shape_vec((n, dof), q).expect("n x dof").into_pyarray(py))?;
    let qd: Vec<f64> = ep.frames.iter().flat_map(|f| f.observation.joint_velocities.iter().copied()).collect();
    if qd.len() == n * dof {
        d.set_item("joint_velocities", Array2::from_shape_vec((n, dof), qd).expect("n x dof").into_pyarray(py))?;
    }
    d.set_item("gripper_pose", stack(py, ep.frames.iter().map(|f| pose7(&f.observation.tcp)).collect()))?;
    let open: Vec<f64> = ep.frames.iter().map(|f| if f.observation.gripper_open { 1.0 } else { 0.0 }).collect();
    d.set_item("gripper_open", Array1::from_vec(open).into_pyarray(py))?;
    let time: Vec<f64> = ep.frames.iter().map(|f| f.observation.time).collect();
    d.set_item("time", Array1::from_vec(time).into_pyarray(py))?;
    let ic: Vec<bool> = ep.frames.iter().map(|f| f.ignore_collisions).collect();
    d.set_item("ignore_collisions", Array1::from_vec(ic).into_pyarray(py))?;
    let keyframes: Vec<i64> = ep.discovered_keyframes().into_iter().map(|k| k as i64).collect();
    d.set_item("keyframes", Array1::from_vec(keyframes).into_pyarray(py))?;
    let actions: Vec<[f64; 9]> = keyframe_actions(ep).iter().map(|a| a.to_array()).collect();
    d.set_item("actions", stack(py, actions))?;
    let scripted = PyList::empty(py);
    for a in &ep.actions {
        let s = PyDict::new(py);
        s.set_item("name", &a.name)?;
        let mut v = a.position.to_vec();
        v.extend(a.quaternion_xyzw);
        v.push(if a.gripper_open > 0.5 { 1.0 } else { 0.0 });
        v.push(if a.ignore_collisions { 1.0 } else { 0.0 });
        s.set_item("action", Array1::from_vec(v).into_pyarray(py))?;
        s.set_item("gripper_open", a.gripper_open)?;
        s.set_item("motion", &a.motion)?;
        s.set_item("outcome", &a.outcome)?;
        s.set_item("frame", a.frame)?;
        scripted.append(s)?;
    }
    d.set_item("scripted_actions", scripted)?;
    Ok(d)
}

/// Reads one demo file: its dense frames stacked per camera (`rgb`, `depth`, `point_cloud`,
/// `intrinsics`, `extrinsics`) and per robot state, the keyframe indices PerAct's heuristic
/// finds, the actions at those keyframes (RLBench's 9 numbers), the scripted keyframes as
/// commanded, and the file's metadata. A truncated or corrupted file raises ValueError naming
/// it.
#[pyfunction]
pub fn read_demo(py: Python<'_>, path: PathBuf) -> PyResult<Py<PyAny>> {
    let ep = py.detach(|| read_episode(&path)).map_err(|e| PyValueError::new_err(e.to_string()))?;
    if ep.frames.is_empty() {
        return Err(PyRuntimeError::new_err(format!("{}: the recording has no frames", path.display())));
    }
    Ok(episode_to_py(py, &ep)?.into_any().unbind())
}
