//! What a policy sees: the four camera images with their calibration and poses, and the
//! robot's own state. Nothing here is privileged (no object poses, no success state): a policy
//! on a real robot would see the same.

use crate::camera::CameraSpec;
use crate::math::DPose3;
use crate::render::{CameraImage, RenderError, Renderer};
use crate::world::World;

/// The gripper counts as open above this open fraction (RLBench's peract branch).
pub const GRIPPER_OPEN_THRESHOLD: f64 = 0.95;

#[derive(Debug, Clone, PartialEq)]
pub struct Observation {
    /// Policy actions taken so far in the episode.
    pub step: usize,
    /// Simulated time (s).
    pub time: f64,
    /// front, left_shoulder, right_shoulder, wrist, with intrinsics and camera poses; empty when
    /// the episode renders no images.
    pub images: Vec<CameraImage>,
    /// Tool-centre pose in the world frame.
    pub tcp: DPose3,
    pub gripper_open: bool,
    pub gripper_open_fraction: f64,
    pub joint_positions: Vec<f64>,
    pub joint_velocities: Vec<f64>,
}

/// Observes `world` now: the cameras rendered by `renderer` (none without one), the robot's
/// state.
pub fn capture(
    world: &World,
    renderer: Option<&mut Renderer>,
    cameras: &[CameraSpec],
    step: usize,
) -> Result<Observation, RenderError> {
    let images = match renderer {
        Some(r) => r.render(world, cameras)?,
        None => Vec::new(),
    };
    let fraction = world.gripper_open_fraction();
    Ok(Observation {
        step,
        time: world.time(),
        images,
        tcp: world.tcp_pose(),
        gripper_open: fraction > GRIPPER_OPEN_THRESHOLD,
        gripper_open_fraction: fraction,
        joint_positions: world.arm_q().to_vec(),
        joint_velocities: world.arm_qdot().to_vec(),
    })
}

/// Every scene object's world pose, by name: privileged state for `Info` and demo files.
pub fn object_poses(world: &World) -> Vec<(String, DPose3)> {
    world.objects().iter().enumerate().map(|(i, o)| (o.name.clone(), world.object_pose(i))).collect()
}
