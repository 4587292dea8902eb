//! Pose types and the one conversion boundary between f64 kinematics and f32 physics.
//!
//! Kinematics, IK and planning work in f64 (the IK round trip is checked to 1e-6 m, FK to
//! 1e-9 m); rapier and parry store f32 poses.

pub use glamx::{DMat3, DPose3, DQuat, DVec3, EulerRot};
use rapier3d::math::Pose;

pub fn to_pose(p: &DPose3) -> Pose {
    Pose::from(*p)
}

pub fn from_pose(p: &Pose) -> DPose3 {
    DPose3::from(*p)
}

/// URDF's roll-pitch-yaw: fixed axes x, then y, then z.
pub fn quat_from_rpy(r: f64, p: f64, y: f64) -> DQuat {
    DQuat::from_rotation_z(y) * DQuat::from_rotation_y(p) * DQuat::from_rotation_x(r)
}

pub fn pose_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> DPose3 {
    DPose3::from_parts(DVec3::from_array(xyz), quat_from_rpy(rpy[0], rpy[1], rpy[2]))
}

/// Angle of the rotation taking `a` to `b`, in [0, pi].
pub fn rotation_angle_between(a: DQuat, b: DQuat) -> f64 {
    let d = (a.conjugate() * b).normalize();
    2.0 * d.w.abs().min(1.0).acos()
}

/// Wraps an angle into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut x = a.rem_euclid(TAU);
    if x > PI {
        x -= TAU;
    }
    x
}

/// `{"position":[x,y,z],"quaternion_xyzw":[x,y,z,w]}`, the pose format of the command line.
pub fn pose_json(p: &DPose3) -> serde_json::Value {
    let q = p.rotation.normalize();
    serde_json::json!({
        "position": [p.translation.x, p.translation.y, p.translation.z],
        "quaternion_xyzw": [q.x, q.y, q.z, q.w],
    })
}
