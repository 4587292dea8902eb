//! Shape descriptions shared by robot links, props and free objects, and their parry shapes.

use crate::math::{to_pose, DPose3, DQuat, DVec3};
use rapier3d::math::{Pose, Vec3};
use rapier3d::prelude::SharedShape;

/// A geometric primitive or mesh in its own frame. Cylinders and capsules run along z, as in URDF.
#[derive(Debug, Clone, PartialEq)]
pub enum Geometry {
    Box {
        half_extents: DVec3,
    },
    Cylinder {
        radius: f64,
        half_length: f64,
    },
    Capsule {
        radius: f64,
        half_length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// Triangles already scaled into metres.
    Mesh {
        vertices: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
    },
}

impl Geometry {
    /// The parry shape and the pose of that shape in this geometry's frame.
    ///
    /// parry's cylinders run along y, so a quarter turn about x maps them onto URDF's z axis.
    /// Meshes collide as their convex hull: parry cannot test two triangle meshes for
    /// intersection, and links and props are close to convex anyway.
    pub fn to_shape(&self) -> Option<(SharedShape, Pose)> {
        let y_to_z = to_pose(&DPose3::from_rotation(DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2)));
        match self {
            Geometry::Box { half_extents: h } => {
                Some((SharedShape::cuboid(h.x as f32, h.y as f32, h.z as f32), Pose::IDENTITY))
            }
            Geometry::Cylinder { radius, half_length } => {
                Some((SharedShape::cylinder(*half_length as f32, *radius as f32), y_to_z))
            }
            Geometry::Capsule { radius, half_length } => {
                Some((SharedShape::capsule_z(*half_length as f32, *radius as f32), Pose::IDENTITY))
            }
            Geometry::Sphere { radius } => Some((SharedShape::ball(*radius as f32), Pose::IDENTITY)),
            Geometry::Mesh { vertices, .. } => {
                let points: Vec<Vec3> = vertices.iter().map(|v| Vec3::new(v[0], v[1], v[2])).collect();
                SharedShape::convex_hull(&points).map(|s| (s, Pose::IDENTITY))
            }
        }
    }

    /// Volume in cubic metres (meshes: of the convex hull).
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match self {
            Geometry::Box { half_extents: h } => 8.0 * h.x * h.y * h.z,
            Geometry::Cylinder { radius, half_length } => PI * radius * radius * 2.0 * half_length,
            Geometry::Capsule { radius, half_length } => {
                PI * radius * radius * 2.0 * half_length + 4.0 / 3.0 * PI * radius.powi(3)
            }
            Geometry::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            Geometry::Mesh { .. } => self.to_shape().map(|(s, _)| s.mass_properties(1.0).mass() as f64).unwrap_or(0.0),
        }
    }
}
