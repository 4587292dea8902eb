//! The four RLBench cameras (rlbench18.md 1.3): poses, fields of view, clip planes, and the
//! pinhole model shared by the renderer, the ray-cast reference and the point cloud.
//!
//! Camera frames follow the OpenCV convention: x right in the image, y down, z along the
//! optical axis. Depth is the z coordinate in that frame (distance along the optical axis), in
//! metres, as RLBench's `depth_in_meters` gives it.

use crate::math::{DMat3, DPose3, DQuat, DVec3};
use crate::world::World;
use serde::Serialize;

/// Where a camera is attached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mount {
    /// Fixed in the world at this camera-to-world pose.
    World(DPose3),
    /// On the gripper: this pose relative to the tool centre.
    Tool(DPose3),
}

#[derive(Debug, Clone, PartialEq)]
pub struct CameraSpec {
    pub name: String,
    pub mount: Mount,
    /// Field of view across the image width (rad).
    pub fov: f64,
    pub near: f64,
    pub far: f64,
    pub width: u32,
    pub height: u32,
}

/// Pinhole intrinsics in pixels; the principal point is the image centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Intrinsics {
    pub fn matrix(&self) -> [[f64; 3]; 3] {
        [[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]]
    }
}

/// A camera-to-world pose from a position, the optical axis and the direction that is up in
/// the image.
pub fn look_pose(position: DVec3, axis: DVec3, up: DVec3) -> DPose3 {
    let z = axis.normalize();
    let y = (-(up - z * up.dot(z))).normalize();
    let x = y.cross(z);
    DPose3::from_parts(position, DQuat::from_mat3(&DMat3::from_cols(x, y, z)))
}

impl CameraSpec {
    pub fn intrinsics(&self) -> Intrinsics {
        let f = self.width as f64 / 2.0 / (self.fov / 2.0).tan();
        Intrinsics { fx: f, fy: f, cx: self.width as f64 / 2.0, cy: self.height as f64 / 2.0 }
    }

    /// Camera-to-world pose in the current state of `world`.
    pub fn pose(&self, world: &World) -> DPose3 {
        match self.mount {
            Mount::World(p) => p,
            Mount::Tool(p) => world.tcp_pose() * p,
        }
    }

    /// Unit ray direction through the centre of pixel (u, v), in the camera frame, and the
    /// z component of that unit vector.
    pub fn pixel_ray(&self, u: u32, v: u32) -> DVec3 {
        let k = self.intrinsics();
        DVec3::new((u as f64 + 0.5 - k.cx) / k.fx, (v as f64 + 0.5 - k.cy) / k.fy, 1.0).normalize()
    }

    pub fn pixels(&self) -> usize {
        (self.width * self.height) as usize
    }
}

/// RLBench's four cameras at `width` x `height`. Poses are the stored RLBench extrinsics; the
/// wrist camera sits 9.2 cm behind and 5 cm beside the tool centre, looking along the tool
/// axis tilted 5 degrees towards the fingers, with the tool's -x axis (the side the camera
/// sits on) up in the image, as RLBench's `cam_wrist` is mounted.
pub fn rlbench_cameras(width: u32, height: u32) -> Vec<CameraSpec> {
    let deg = std::f64::consts::PI / 180.0;
    let world = |name: &str, p: [f64; 3], axis: [f64; 3], sensor_y: [f64; 3], fov: f64, far: f64| CameraSpec {
        name: name.to_string(),
        mount: Mount::World(look_pose(DVec3::from_array(p), DVec3::from_array(axis), DVec3::from_array(sensor_y))),
        fov: fov * deg,
        near: 0.01,
        far,
        width,
        height,
    };
    let wrist_offset = DVec3::new(-0.05, 0.002, -0.092);
    let wrist_axis = DQuat::from_rotation_y(5.0 * deg) * DVec3::Z;
    let wrist = CameraSpec {
        name: "wrist".into(),
        mount: Mount::Tool(look_pose(wrist_offset, wrist_axis, -DVec3::X)),
        fov: 60.0 * deg,
        near: 0.01,
        far: 3.5,
        width,
        height,
    };
    vec![
        world("front", [1.35, 0.0, 1.58], [-0.906, 0.0, -0.423], [-0.423, 0.0, 0.906], 40.0, 4.5),
        world("left_shoulder", [-0.175, 0.2, 1.98], [0.416, -0.073, -0.906], [0.893, -0.157, 0.423], 40.0, 3.2),
        world("right_shoulder", [-0.175, -0.2, 1.98], [0.416, 0.073, -0.906], [0.893, 0.157, 0.423], 40.0, 3.2),
        wrist,
    ]
}

/// Depth by casting one ray per pixel against every collider of the world with parry (no
/// broad phase, so it is right even before the first physics step): the reference the renderer
/// is tested against. Pixels that hit nothing get `far`.
pub fn raycast_depth(world: &World, cam: &CameraSpec) -> Vec<f32> {
    use parry3d::query::{Ray, RayCast};
    let pose = cam.pose(world);
    let shapes: Vec<_> = world
        .physics
        .colliders
        .iter()
        .map(|(_, c)| (c.compute_aabb(), *c.position(), c.shared_shape().clone()))
        .collect();
    let mut out = Vec::with_capacity(cam.pixels());
    for v in 0..cam.height {
        for u in 0..cam.width {
            let d = cam.pixel_ray(u, v);
            let dir = pose.rotation * d;
            let ray = Ray::new(pose.translation.as_vec3(), dir.as_vec3());
            let max_t = (cam.far / d.z) as f32;
            let mut best = max_t;
            for (aabb, p, shape) in &shapes {
                if aabb.cast_local_ray(&ray, best, true).is_none() {
                    continue;
                }
                if let Some(t) = shape.cast_ray(p, &ray, best, true) {
                    best = best.min(t);
                }
            }
            let depth = if best < max_t { (best as f64 * d.z).max(cam.near) } else { cam.far };
            out.push(depth as f32);
        }
    }
    out
}
