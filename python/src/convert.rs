//! Harness values as Python values: observations as dicts of NumPy arrays (each built from one
//! Rust buffer, no per-element Python work), info and episode facts as plain dicts.

use harness::conditions::Evaluation;
use harness::env::Info;
use harness::execute::{Keyframe, Motion};
use harness::math::DPose3;
use harness::observation::Observation;
use harness::pointcloud::PointCloud;
use harness::render::CameraImage;
use harness::task::TaskInstance;
use harness::world::Workspace;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// `[x, y, z, qx, qy, qz, qw]` of a pose.
pub fn pose7(p: &DPose3) -> [f64; 7] {
    let q = p.rotation.normalize();
    let t = p.translation;
    [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
}

/// A 4x4 homogeneous matrix of a pose (row-major).
pub fn matrix4(p: &DPose3) -> [[f64; 4]; 4] {
    let m = p.rotation.normalize();
    let r = harness::math::DMat3::from_quat(m);
    let t = p.translation;
    let c = [r.x_axis, r.y_axis, r.z_axis];
    [[c[0].x, c[1].x, c[2].x, t.x], [c[0].y, c[1].y, c[2].y, t.y], [c[0].z, c[1].z, c[2].z, t.z], [0.0, 0.0, 0.0, 1.0]]
}

pub fn vec_array<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

fn matrix_array<'py, const R: usize, const C: usize>(py: Python<'py>, m: [[f64; C]; R]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = m.iter().flatten().copied().collect();
    Ok(Array2::from_shape_vec((R, C), flat).expect("R x C values").into_pyarray(py).into_any())
}

/// One camera's arrays, computed without the interpreter: `rgb` (H, W, 3) uint8, `depth`
/// (H, W) float32 metres along the optical axis, `point_cloud` (H, W, 3) float32 world frame,
/// `intrinsics` (3, 3), `extrinsics` (4, 4) camera-to-world (OpenCV axes: x right, y down,
/// z forward).
pub struct CameraArrays {
    name: String,
    shape: (usize, usize),
    rgb: Vec<u8>,
    depth: Vec<f32>,
    points: Vec<f32>,
    intrinsics: [[f64; 3]; 3],
    extrinsics: [[f64; 4]; 4],
}

impl CameraArrays {
    pub fn of(img: CameraImage) -> Self {
        let points = PointCloud::organized(&img).into_iter().flatten().collect();
        Self {
            shape: (img.height as usize, img.width as usize),
            intrinsics: img.intrinsics.matrix(),
            extrinsics: matrix4(&img.pose),
            name: img.name,
            rgb: img.rgb,
            depth: img.depth,
            points,
        }
    }

    /// The dict of NumPy arrays; the buffers move into NumPy without a copy.
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let (h, w) = self.shape;
        let d = PyDict::new(py);
        d.set_item("rgb", Array3::from_shape_vec((h, w, 3), self.rgb).expect("H x W x 3 bytes").into_pyarray(py))?;
        d.set_item("depth", Array2::from_shape_vec((h, w), self.depth).expect("H x W depths").into_pyarray(py))?;
        d.set_item(
            "point_cloud",
            Array3::from_shape_vec((h, w, 3), self.points).expect("H x W points").into_pyarray(py),
        )?;
        d.set_item("intrinsics", matrix_array(py, self.intrinsics)?)?;
        d.set_item("extrinsics", matrix_array(py, self.extrinsics)?)?;
        Ok(d)
    }
}

/// An observation's arrays, prepared while the interpreter is released.
pub struct ObservationArrays {
    cameras: Vec<CameraArrays>,
    joint_positions: Vec<f64>,
    gripper_pose: [f64; 7],
    gripper_open: bool,
    step: usize,
}

impl ObservationArrays {
    pub fn of(obs: Observation) -> Self {
        Self {
            gripper_pose: pose7(&obs.tcp),
            gripper_open: obs.gripper_open,
            step: obs.step,
            joint_positions: obs.joint_positions,
            cameras: obs.images.into_iter().map(CameraArrays::of).collect(),
        }
    }

    /// The observation dict of the Gymnasium environments (see `kt/envs.py` for its space).
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let d = PyDict::new(py);
        for cam in self.cameras {
            let name = cam.name.clone();
            d.set_item(name, cam.into_dict(py)?)?;
        }
        d.set_item("joint_positions", vec_array(py, self.joint_positions))?;
        d.set_item("gripper_pose", vec_array(py, self.gripper_pose.to_vec()))?;
        d.set_item("gripper_open", vec_array(py, vec![if self.gripper_open { 1.0 } else { 0.0 }]))?;
        d.set_item("step", self.step)?;
        Ok(d)
    }
}

pub fn motion_name(m: Motion) -> &'static str {
    match m {
        Motion::Planned => "planned",
        Motion::Linear => "linear",
        Motion::LinearOrPlanned => "linear_or_planned",
    }
}

pub fn parse_motion(s: &str) -> Result<Motion, String> {
    match s {
        "planned" => Ok(Motion::Planned),
        "linear" => Ok(Motion::Linear),
        "linear_or_planned" => Ok(Motion::LinearOrPlanned),
        other => Err(format!("motion \"{other}\": expected planned, linear or linear_or_planned")),
    }
}

/// A scripted keyframe: `action` (RLBench's 9 numbers), and what the script adds to them:
/// `motion` and the exact `gripper_open` fraction (a partial closure).
pub fn keyframe_dict<'py>(py: Python<'py>, name: &str, k: &Keyframe) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let p = pose7(&k.pose);
    let mut action = p.to_vec();
    action.push(if k.gripper_open > 0.5 { 1.0 } else { 0.0 });
    action.push(if k.ignore_collisions { 1.0 } else { 0.0 });
    d.set_item("name", name)?;
    d.set_item("action", vec_array(py, action))?;
    d.set_item("motion", motion_name(k.motion))?;
    d.set_item("gripper_open", k.gripper_open)?;
    Ok(d)
}

pub fn workspace_dict<'py>(py: Python<'py>, w: &Workspace) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("min", vec_array(py, w.min.to_array().to_vec()))?;
    d.set_item("max", vec_array(py, w.max.to_array().to_vec()))?;
    Ok(d)
}

fn object_poses_dict<'py>(py: Python<'py>, poses: &[(String, DPose3)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, pose) in poses {
        d.set_item(name, vec_array(py, pose7(pose).to_vec()))?;
    }
    Ok(d)
}

fn conditions_dict<'py>(py: Python<'py>, e: &Evaluation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, ok) in &e.conditions {
        d.set_item(name, *ok)?;
    }
    Ok(d)
}

/// What an episode is, known at reset (privileged beyond seed, variation and goals): the
/// scripted demonstration's keyframes, the workspace box, every object's pose.
pub fn episode_dict<'py>(py: Python<'py>, inst: &TaskInstance) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("task", &inst.task)?;
    d.set_item("seed", inst.seed)?;
    d.set_item("variation", inst.variation)?;
    d.set_item("descriptions", PyList::new(py, &inst.descriptions)?)?;
    d.set_item("workspace", workspace_dict(py, &inst.world.config.workspace)?)?;
    let demo = PyList::empty(py);
    for s in &inst.demo {
        demo.append(keyframe_dict(py, &s.name, &s.keyframe)?)?;
    }
    d.set_item("demo", demo)?;
    d.set_item("object_poses", object_poses_dict(py, &harness::observation::object_poses(&inst.world))?)?;
    Ok(d)
}

/// The info dict of a reset or step: the episode's facts, then the step's verdict (the named
/// sub-conditions, the step outcome, the failure and why).
pub fn info_dict<'py>(py: Python<'py>, info: &Info, inst: Option<&TaskInstance>) -> PyResult<Bound<'py, PyDict>> {
    let d = match inst {
        Some(i) => episode_dict(py, i)?,
        None => PyDict::new(py),
    };
    d.set_item("task", &info.task)?;
    d.set_item("seed", info.seed)?;
    d.set_item("variation", info.variation)?;
    d.set_item("descriptions", PyList::new(py, &info.descriptions)?)?;
    let placement = PyDict::new(py);
    placement.set_item("x", info.placement.x)?;
    placement.set_item("y", info.placement.y)?;
    placement.set_item("yaw", info.placement.yaw)?;
    d.set_item("placement", placement)?;
    d.set_item("step", info.step)?;
    d.set_item("success", info.evaluation.success && info.failure.is_none())?;
    d.set_item("conditions", conditions_dict(py, &info.evaluation)?)?;
    match &info.report {
        Some(r) => {
            let outcome = serde_json::to_value(r.outcome).ok().and_then(|v| v.as_str().map(String::from));
            d.set_item("outcome", outcome)?;
            // Simulated seconds (wall times are left out: info is deterministic).
            d.set_item("motion_seconds", r.motion_seconds)?;
            d.set_item("attached", PyList::new(py, &r.attached)?)?;
        }
        None => d.set_item("outcome", py.None())?,
    }
    d.set_item("failure", info.failure.map(|f| f.name()))?;
    d.set_item("detail", &info.detail)?;
    d.set_item("object_poses", object_poses_dict(py, &info.object_poses)?)?;
    Ok(d)
}
