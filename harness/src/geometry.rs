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

    /// A right prism: the convex `outline` (x, y in metres, counter-clockwise) extruded along
    /// z from -`half_height` to +`half_height`. It collides as the convex hull of its corners,
    /// which is the prism itself; concave solids are built from several.
    pub fn prism(outline: &[[f64; 2]], half_height: f64) -> Geometry {
        let n = outline.len() as u32;
        let mut vertices: Vec<[f32; 3]> = Vec::with_capacity(2 * outline.len());
        for z in [-half_height, half_height] {
            vertices.extend(outline.iter().map(|p| [p[0] as f32, p[1] as f32, z as f32]));
        }
        let mut triangles = Vec::new();
        for i in 1..n.saturating_sub(1) {
            triangles.push([n, n + i, n + i + 1]); // top, facing +z
            triangles.push([0, i + 1, i]); // bottom, facing -z
        }
        for i in 0..n {
            let j = (i + 1) % n;
            triangles.push([i, j, n + j]);
            triangles.push([i, n + j, n + i]);
        }
        Geometry::Mesh { vertices, triangles }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_prism_has_its_outlines_area_times_its_height_and_faces_outward() {
        // A right triangle with legs 0.03 and 0.04 (area 6e-4), 0.02 tall.
        let g = Geometry::prism(&[[0.0, 0.0], [0.03, 0.0], [0.0, 0.04]], 0.01);
        assert!((g.volume() - 6e-4 * 0.02).abs() < 1e-9, "volume {}", g.volume());
        let Geometry::Mesh { vertices, triangles } = &g else { panic!("a prism is a mesh") };
        assert_eq!(triangles.len(), 2 + 2 * 3);
        let centroid = [0.01f32, 0.04 / 3.0, 0.0];
        for t in triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            let out = [a[0] - centroid[0], a[1] - centroid[1], a[2] - centroid[2]];
            assert!(n[0] * out[0] + n[1] * out[1] + n[2] * out[2] > 0.0, "triangle {t:?} faces inward");
        }
    }

    #[test]
    fn centimetre_shapes_millimetres_apart_are_not_reported_touching() {
        // A 2 cm triangular prism and a thin box 3.2 mm below its lowest corner (parry's GJK,
        // with absolute tolerances, called these intersecting: third_party/README.md).
        let (prism, _) =
            Geometry::prism(&[[-0.0103, -0.0012], [0.0001, -0.009], [-0.0163, -0.020]], 0.0175).to_shape().unwrap();
        let (bar, _) = Geometry::Box { half_extents: DVec3::new(0.0005, 0.0333, 0.006) }.to_shape().unwrap();
        let at = |y: f32| Pose::from_translation(Vec3::new(-0.0135, y, 0.0));
        let apart =
            rapier3d::parry::query::intersection_test(&Pose::IDENTITY, prism.as_ref(), &at(-0.0556), bar.as_ref());
        assert!(!apart.unwrap().intersecting, "3 mm apart reported intersecting");
        let d = rapier3d::parry::query::distance(&Pose::IDENTITY, prism.as_ref(), &at(-0.0556), bar.as_ref()).unwrap();
        assert!((d.distance - 0.00319).abs() < 1e-4, "distance {}", d.distance);
        // 1 cm higher, the bar's top is above the corner: they do overlap.
        let overlapping =
            rapier3d::parry::query::intersection_test(&Pose::IDENTITY, prism.as_ref(), &at(-0.0456), bar.as_ref());
        assert!(overlapping.unwrap().intersecting);
    }
}
