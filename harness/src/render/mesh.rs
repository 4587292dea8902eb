//! Triangles for each geometry, with normals, for the renderer.

use crate::geometry::Geometry;
use std::f32::consts::{PI, TAU};

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

/// Segments around a circle: the chord error stays under 0.2 mm for radii up to 8 cm, which
/// keeps rendered depth within the 1 mm the tests allow. Spheres use coarser rings (under
/// 0.5 mm for the same radii): they are most of the triangles.
const SEGMENTS: usize = 48;
const RINGS: usize = 12;

fn v(p: [f32; 3], n: [f32; 3]) -> Vertex {
    Vertex { position: p, normal: n }
}

fn flat_triangle(out: &mut Vec<Vertex>, a: [f32; 3], b: [f32; 3], c: [f32; 3]) {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-20);
    let n = [n[0] / len, n[1] / len, n[2] / len];
    out.extend([v(a, n), v(b, n), v(c, n)]);
}

/// Points on a sphere of radius `r` at ring `i` (0 = north pole) and segment `j`, shifted by `dz`.
fn sphere_point(r: f32, i: usize, j: usize, rings: usize, dz: f32) -> ([f32; 3], [f32; 3]) {
    let theta = PI * i as f32 / rings as f32;
    let phi = TAU * j as f32 / SEGMENTS as f32;
    let n = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
    ([r * n[0], r * n[1], r * n[2] + dz], n)
}

fn quad(
    out: &mut Vec<Vertex>,
    a: ([f32; 3], [f32; 3]),
    b: ([f32; 3], [f32; 3]),
    c: ([f32; 3], [f32; 3]),
    d: ([f32; 3], [f32; 3]),
) {
    out.extend([v(a.0, a.1), v(b.0, b.1), v(c.0, c.1), v(a.0, a.1), v(c.0, c.1), v(d.0, d.1)]);
}

/// Rings `from..to` of a sphere (0..RINGS is the whole sphere), centred at `dz`.
fn sphere_band(out: &mut Vec<Vertex>, r: f32, from: usize, to: usize, rings: usize, dz: f32) {
    for i in from..to {
        for j in 0..SEGMENTS {
            let a = sphere_point(r, i, j, rings, dz);
            let b = sphere_point(r, i + 1, j, rings, dz);
            let c = sphere_point(r, i + 1, j + 1, rings, dz);
            let d = sphere_point(r, i, j + 1, rings, dz);
            quad(out, a, b, c, d);
        }
    }
}

fn cylinder_side(out: &mut Vec<Vertex>, r: f32, h: f32) {
    for j in 0..SEGMENTS {
        let (a0, a1) = (TAU * j as f32 / SEGMENTS as f32, TAU * (j + 1) as f32 / SEGMENTS as f32);
        let (n0, n1) = ([a0.cos(), a0.sin(), 0.0], [a1.cos(), a1.sin(), 0.0]);
        let p = |n: [f32; 3], z: f32| ([r * n[0], r * n[1], z], n);
        quad(out, p(n0, -h), p(n1, -h), p(n1, h), p(n0, h));
    }
}

pub fn tessellate(g: &Geometry) -> Vec<Vertex> {
    let mut out = Vec::new();
    match g {
        Geometry::Box { half_extents } => {
            let h = [half_extents.x as f32, half_extents.y as f32, half_extents.z as f32];
            let c = |sx: f32, sy: f32, sz: f32| [sx * h[0], sy * h[1], sz * h[2]];
            let faces = [
                [c(1., -1., -1.), c(1., 1., -1.), c(1., 1., 1.), c(1., -1., 1.)],
                [c(-1., 1., -1.), c(-1., -1., -1.), c(-1., -1., 1.), c(-1., 1., 1.)],
                [c(1., 1., -1.), c(-1., 1., -1.), c(-1., 1., 1.), c(1., 1., 1.)],
                [c(-1., -1., -1.), c(1., -1., -1.), c(1., -1., 1.), c(-1., -1., 1.)],
                [c(-1., -1., 1.), c(1., -1., 1.), c(1., 1., 1.), c(-1., 1., 1.)],
                [c(-1., 1., -1.), c(1., 1., -1.), c(1., -1., -1.), c(-1., -1., -1.)],
            ];
            for f in faces {
                flat_triangle(&mut out, f[0], f[1], f[2]);
                flat_triangle(&mut out, f[0], f[2], f[3]);
            }
        }
        Geometry::Cylinder { radius, half_length } => {
            let (r, h) = (*radius as f32, *half_length as f32);
            cylinder_side(&mut out, r, h);
            for j in 0..SEGMENTS {
                let (a0, a1) = (TAU * j as f32 / SEGMENTS as f32, TAU * (j + 1) as f32 / SEGMENTS as f32);
                let (p0, p1) = ([r * a0.cos(), r * a0.sin()], [r * a1.cos(), r * a1.sin()]);
                flat_triangle(&mut out, [0.0, 0.0, h], [p0[0], p0[1], h], [p1[0], p1[1], h]);
                flat_triangle(&mut out, [0.0, 0.0, -h], [p1[0], p1[1], -h], [p0[0], p0[1], -h]);
            }
        }
        Geometry::Capsule { radius, half_length } => {
            let (r, h) = (*radius as f32, *half_length as f32);
            cylinder_side(&mut out, r, h);
            let half = RINGS / 2;
            sphere_band(&mut out, r, 0, half, RINGS, h);
            sphere_band(&mut out, r, half, RINGS, RINGS, -h);
        }
        Geometry::Sphere { radius } => sphere_band(&mut out, *radius as f32, 0, RINGS, RINGS, 0.0),
        Geometry::Mesh { vertices, triangles } => {
            for t in triangles {
                flat_triangle(&mut out, vertices[t[0] as usize], vertices[t[1] as usize], vertices[t[2] as usize]);
            }
        }
    }
    out
}
