//! Gripper poses and object poses given in a task frame T, as the spec gives them.

use harness::execute::{Keyframe, Motion};
use harness::math::{DMat3, DPose3, DQuat, DVec3};

/// How far the 2F-85 pads reach below the tool centre along the approach (their lower ends).
pub const PAD_BELOW_TCP: f64 = 0.02;
/// Half the pads' width across the closing axis.
pub const PAD_HALF_WIDTH: f64 = 0.011;

/// A world pose for a point and rotation given in T.
pub fn in_t(t: &DPose3, p: [f64; 3], rotation: DQuat) -> DPose3 {
    *t * DPose3::from_parts(DVec3::from_array(p), rotation)
}

/// The gripper rotation whose approach axis (tool z) is `approach` and closing axis (tool y)
/// is `closing`, both in T; `closing` is made perpendicular to `approach`.
pub fn gripper_rotation(approach: DVec3, closing: DVec3) -> DQuat {
    let z = approach.normalize();
    let y = (closing - z * closing.dot(z)).normalize();
    DQuat::from_mat3(&DMat3::from_cols(y.cross(z), y, z))
}

/// Top-down in T with the closing axis at `yaw` from T's x axis.
pub fn top_down(yaw: f64) -> DQuat {
    gripper_rotation(-DVec3::Z, DVec3::new(yaw.cos(), yaw.sin(), 0.0))
}

/// A gripper pose at `p` in T with the given rotation in T.
pub fn grip(t: &DPose3, p: [f64; 3], rotation: DQuat) -> DPose3 {
    in_t(t, p, rotation)
}

/// A straight line, collision-checked, else a plan (PyRep's `get_path`, as a policy's action
/// moves), for a scripted move that usually is a straight line but in some scenes starts near
/// one of the arm's singular configurations, where the line cannot be followed although a plan
/// exists.
pub fn straight_else_planned(pose: DPose3, gripper_open: f64) -> Keyframe {
    Keyframe { pose, gripper_open, ignore_collisions: false, motion: Motion::LinearOrPlanned }
}

/// How far the open pads, `reach` either side of `grasp` along the closing direction at yaw
/// `closing` (in T), stay from the discs (centre, radius) of the objects around: negative
/// where a pad would land on one.
pub fn open_pad_clearance(grasp: [f64; 2], closing: f64, reach: f64, discs: &[([f64; 2], f64)]) -> f64 {
    let (s, c) = closing.sin_cos();
    let mut room = f64::INFINITY;
    for side in [-1.0, 1.0] {
        let pad = [grasp[0] + side * reach * c, grasp[1] + side * reach * s];
        for (p, r) in discs {
            room = room.min((pad[0] - p[0]).hypot(pad[1] - p[1]) - r);
        }
    }
    room
}
