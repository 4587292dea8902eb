//! Triangles for each geometry, with normals, for the renderer.

use crate::geometry::Geometry;
use std::f32::consts::{PI, TAU};

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
}

/// How far (m) any point of a facet may lie from the round surface it stands for, inside or
/// outside: it bounds the rendered depth's error from tessellation (for radii whose segment
/// count is not clamped at [`MAX_SEGMENTS`]: spheres up to about 0.93 m, cylinders up to about
/// 1.87 m). The camera tests allow 1 mm per pixel; with facets only inside the surface, at
/// 0.75 mm the agreement fell to 99.4% on one view, at 0.5 mm it stayed at 99.8% or more.
pub const SURFACE_TOLERANCE: f64 = 0.0005;
/// Bounds on the segments around a circle: small radii still look round, large ones stay cheap.
const MIN_SEGMENTS: usize = 12;
const MAX_SEGMENTS: usize = 96;

/// A facet's angle around the centre over the half-angle of the chord through its deepest
/// point: 2 for a cylinder's side facet (that chord joins its two boundaries), sqrt(2) for a
/// sphere's (the diagonal of a facet as high as it is wide). See [`sphere_segments`].
const CYLINDER_SPAN: f64 = 2.0;
const SPHERE_SPAN: f64 = std::f64::consts::SQRT_2;

/// Segments around a cylinder of `radius`: the fewest whose flat side facets stay within
/// [`SURFACE_TOLERANCE`] of it. Triangles are what a software rasteriser spends its time on: a
/// fixed 48 segments gave each of the robot's 3.75 to 7.5 cm cylinders 192, where 16 to 20
/// segments (64 to 80 triangles) stay within the bound.
pub fn cylinder_segments(radius: f64) -> usize {
    round_segments(radius, CYLINDER_SPAN)
}

/// Segments around (and twice the rings from pole to pole of) a sphere of `radius`. A facet
/// spans as many degrees of latitude as of longitude, so at the equator it is a square of side
/// a whose corners are a / sqrt(2) from its middle: its middle lies deeper than a cylinder
/// facet of the same a.
pub fn sphere_segments(radius: f64) -> usize {
    round_segments(radius, SPHERE_SPAN)
}

/// The radius the vertices of `segments` facets around a circle of `radius` lie on: a little
/// outside it, so that the facets' deepest points lie as far inside it as the vertices lie
/// outside. A chord of half-angle h through circumradius R reaches R cos h from the centre, so
/// R = 2 r / (1 + cos h) gives R - r = r - R cos h = r (1 - cos h) / (1 + cos h): for the same
/// error, the facets may be sqrt(2) times as wide as chords on the circle itself, and a
/// sphere needs half the triangles.
fn vertex_radius(radius: f64, segments: usize, span: f64) -> f32 {
    let half = std::f64::consts::TAU / segments as f64 / span;
    (2.0 * radius / (1.0 + half.cos())) as f32
}

/// The fewest segments whose facets, with [`vertex_radius`], stay within the tolerance:
/// (1 - cos h) / (1 + cos h) <= t for h the chord's half-angle and t the tolerance over the
/// radius. Rounded up to a multiple of 4 (so the outline is symmetric about both axes and a
/// sphere has a whole number of rings per hemisphere).
fn round_segments(radius: f64, span: f64) -> usize {
    if !(radius > SURFACE_TOLERANCE) {
        return MIN_SEGMENTS;
    }
    let t = SURFACE_TOLERANCE / radius;
    let widest = span * ((1.0 - t) / (1.0 + t)).acos();
    let n = (std::f64::consts::TAU / widest).ceil() as usize;
    (n.div_ceil(4) * 4).clamp(MIN_SEGMENTS, MAX_SEGMENTS)
}

/// Whether every triangle [`tessellate`] gives for `g` winds counter-clockwise seen from
/// outside, so back faces may be culled. True for the primitives, which are built that way;
/// a mesh file's winding is whatever its author left, so meshes are drawn two-sided.
pub fn outward_wound(g: &Geometry) -> bool {
    !matches!(g, Geometry::Mesh { .. })
}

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

/// Cosine and sine of boundary `j` of `segments` around a circle. Boundary `segments` is
/// boundary 0 again, with the same bits, so the last facet meets the first without a crack
/// (back faces are culled: a crack would show what lies behind).
fn around(j: usize, segments: usize) -> (f32, f32) {
    let a = TAU * (j % segments) as f32 / segments as f32;
    (a.cos(), a.sin())
}

/// Sine and cosine of ring `i` of `rings`' angle from the north pole: exact at the poles and at
/// the equator, where a capsule's ends meet its side.
fn polar(i: usize, rings: usize) -> (f32, f32) {
    if i == 0 {
        (0.0, 1.0)
    } else if i == rings {
        (0.0, -1.0)
    } else if 2 * i == rings {
        (1.0, 0.0)
    } else {
        let theta = PI * i as f32 / rings as f32;
        (theta.sin(), theta.cos())
    }
}

/// Points on a sphere of radius `r` at ring `i` of `rings` (0 = north pole) and segment `j` of
/// `segments`, shifted by `dz`.
fn sphere_point(r: f32, i: usize, j: usize, rings: usize, segments: usize, dz: f32) -> ([f32; 3], [f32; 3]) {
    let ((s, c), (cos, sin)) = (polar(i, rings), around(j, segments));
    let n = [s * cos, s * sin, c];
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

/// Rings `from..to` of a sphere with `segments` around and `segments / 2` rings from pole to
/// pole (rings as far apart as segments), centred at `dz`. At a pole a quad has two corners in
/// one point: only its other triangle is kept.
fn sphere_band(out: &mut Vec<Vertex>, r: f32, from: usize, to: usize, segments: usize, dz: f32) {
    let rings = segments / 2;
    for i in from..to {
        for j in 0..segments {
            let p = |i, j| sphere_point(r, i, j, rings, segments, dz);
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            if i == 0 {
                out.extend([v(a.0, a.1), v(b.0, b.1), v(c.0, c.1)]);
            } else if i + 1 == rings {
                out.extend([v(a.0, a.1), v(c.0, c.1), v(d.0, d.1)]);
            } else {
                quad(out, a, b, c, d);
            }
        }
    }
}

fn cylinder_side(out: &mut Vec<Vertex>, r: f32, h: f32, segments: usize) {
    for j in 0..segments {
        let ((c0, s0), (c1, s1)) = (around(j, segments), around(j + 1, segments));
        let (n0, n1) = ([c0, s0, 0.0], [c1, s1, 0.0]);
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
            let n = cylinder_segments(*radius);
            let (r, h) = (vertex_radius(*radius, n, CYLINDER_SPAN), *half_length as f32);
            cylinder_side(&mut out, r, h, n);
            for j in 0..n {
                let ((c0, s0), (c1, s1)) = (around(j, n), around(j + 1, n));
                let (p0, p1) = ([r * c0, r * s0], [r * c1, r * s1]);
                flat_triangle(&mut out, [0.0, 0.0, h], [p0[0], p0[1], h], [p1[0], p1[1], h]);
                flat_triangle(&mut out, [0.0, 0.0, -h], [p1[0], p1[1], -h], [p0[0], p0[1], -h]);
            }
        }
        Geometry::Capsule { radius, half_length } => {
            // The side shares the ends' segments, so their rims meet.
            let n = sphere_segments(*radius);
            let (r, h) = (vertex_radius(*radius, n, SPHERE_SPAN), *half_length as f32);
            cylinder_side(&mut out, r, h, n);
            sphere_band(&mut out, r, 0, n / 4, n, h);
            sphere_band(&mut out, r, n / 4, n / 2, n, -h);
        }
        Geometry::Sphere { radius } => {
            let n = sphere_segments(*radius);
            sphere_band(&mut out, vertex_radius(*radius, n, SPHERE_SPAN), 0, n / 2, n, 0.0)
        }
        Geometry::Mesh { vertices, triangles } => {
            for t in triangles {
                flat_triangle(&mut out, vertices[t[0] as usize], vertices[t[1] as usize], vertices[t[2] as usize]);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DVec3;

    fn primitives() -> Vec<Geometry> {
        let mut out = vec![Geometry::Box { half_extents: DVec3::new(0.3, 0.02, 0.1) }];
        // From a pad's radius to a drum's, across the bounds on the segment count.
        for r in [0.0004, 0.003, 0.02, 0.054, 0.075, 0.3, 2.0] {
            out.push(Geometry::Sphere { radius: r });
            out.push(Geometry::Cylinder { radius: r, half_length: 0.07 });
            out.push(Geometry::Capsule { radius: r, half_length: 0.2 });
        }
        out
    }

    fn cross(u: [f64; 3], w: [f64; 3]) -> [f64; 3] {
        [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
    }

    fn triangles(g: &Geometry) -> Vec<[[f64; 3]; 3]> {
        let p = |v: &Vertex| v.position.map(|x| x as f64);
        tessellate(g).chunks_exact(3).map(|t| [p(&t[0]), p(&t[1]), p(&t[2])]).collect()
    }

    /// How deep `p` lies inside the primitive (negative outside), from its own formula.
    fn depth_inside(g: &Geometry, p: [f64; 3]) -> f64 {
        let radial = (p[0] * p[0] + p[1] * p[1]).sqrt();
        match g {
            Geometry::Box { half_extents: h } => (h.x - p[0].abs()).min(h.y - p[1].abs()).min(h.z - p[2].abs()),
            Geometry::Sphere { radius } => radius - (radial * radial + p[2] * p[2]).sqrt(),
            Geometry::Cylinder { radius, half_length } => (radius - radial).min(half_length - p[2].abs()),
            Geometry::Capsule { radius, half_length } => {
                let dz = (p[2].abs() - half_length).max(0.0);
                radius - (radial * radial + dz * dz).sqrt()
            }
            Geometry::Mesh { .. } => unreachable!("primitives only"),
        }
    }

    #[test]
    fn every_primitive_triangle_faces_outward_and_none_is_degenerate() {
        // The renderer culls back faces of these: one inward triangle would be a hole.
        for g in primitives() {
            assert!(outward_wound(&g));
            for [a, b, c] in triangles(&g) {
                let n = cross([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
                let area2 = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                assert!(area2 > 1e-14, "{g:?}: a degenerate triangle {a:?} {b:?} {c:?}");
                // Every primitive is convex around its origin: outward is away from it.
                let centroid = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0, (a[2] + b[2] + c[2]) / 3.0];
                let out = n[0] * centroid[0] + n[1] * centroid[1] + n[2] * centroid[2];
                assert!(out > 0.0, "{g:?}: triangle {a:?} {b:?} {c:?} winds inward");
            }
        }
        let mesh =
            Geometry::Mesh { vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], triangles: vec![[0, 1, 2]] };
        assert!(!outward_wound(&mesh), "a mesh file's winding is not known");
    }

    #[test]
    fn every_facet_point_lies_within_the_tolerance_of_the_surface_on_either_side() {
        for g in primitives() {
            let (mut deepest, mut farthest_out): (f64, f64) = (0.0, 0.0);
            for [a, b, c] in triangles(&g) {
                // A grid of points over the triangle, corners, edge middles and centre included.
                for i in 0..=6 {
                    for j in 0..=6 - i {
                        let (u, v) = (i as f64 / 6.0, j as f64 / 6.0);
                        let p = [0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]) + v * (c[k] - a[k]));
                        let d = depth_inside(&g, p);
                        deepest = deepest.max(d);
                        farthest_out = farthest_out.max(-d);
                    }
                }
            }
            let (r, n, span) = match g {
                Geometry::Sphere { radius } | Geometry::Capsule { radius, .. } => {
                    (radius, sphere_segments(radius), SPHERE_SPAN)
                }
                Geometry::Cylinder { radius, .. } => (radius, cylinder_segments(radius), CYLINDER_SPAN),
                Geometry::Box { .. } => {
                    assert!(deepest < 1e-6 && farthest_out < 1e-6, "{g:?}: a box's faces are its surface");
                    continue;
                }
                Geometry::Mesh { .. } => unreachable!("primitives only"),
            };
            // Either side's error for chords of half-angle h: r tan^2(h / 2), from the vertices'
            // radius 2 r / (1 + cos h), computed here from the segment count alone. It is within
            // the tolerance wherever the count is not clamped at its maximum (the 2 m radius).
            let h = std::f64::consts::TAU / n as f64 / span;
            let bound = r * (h / 2.0).tan().powi(2);
            if n < MAX_SEGMENTS {
                assert!(bound <= SURFACE_TOLERANCE, "{g:?}: {n} segments err {:.3} mm", bound * 1e3);
            }
            let mm = |x: f64| x * 1e3;
            assert!(deepest <= bound + 1e-6, "{g:?}: a facet point {:.3} mm inside", mm(deepest));
            assert!(farthest_out <= bound + 1e-6, "{g:?}: a facet point {:.3} mm outside", mm(farthest_out));
            // The vertices lie outside and the facets' middles inside: the error spans both sides
            // (facets only inside would need twice the triangles for a sphere).
            if r > 0.01 {
                assert!(
                    deepest > 0.2 * bound && farthest_out > 0.2 * bound,
                    "{g:?}: {:.3} mm inside, {:.3} mm outside at most",
                    mm(deepest),
                    mm(farthest_out)
                );
            }
        }
    }

    #[test]
    fn every_primitive_is_closed_every_edge_met_once_in_each_direction() {
        // Back faces are culled, so a missing triangle or a seam whose two sides do not share
        // their corners exactly would show the background through the surface.
        use std::collections::HashMap;
        let key = |p: [f32; 3]| p.map(|x| (x + 0.0).to_bits());
        for g in primitives() {
            let mut edges: HashMap<([u32; 3], [u32; 3]), usize> = HashMap::new();
            for t in tessellate(&g).chunks_exact(3) {
                for k in 0..3 {
                    *edges.entry((key(t[k].position), key(t[(k + 1) % 3].position))).or_default() += 1;
                }
            }
            for (&(a, b), &n) in &edges {
                assert_eq!(n, 1, "{g:?}: edge {a:?} -> {b:?} used {n} times");
                assert_eq!(edges.get(&(b, a)), Some(&1), "{g:?}: edge {a:?} -> {b:?} has no opposite");
            }
        }
    }

    #[test]
    fn segment_counts_grow_with_the_radius_within_their_bounds() {
        assert_eq!(cylinder_segments(0.0), MIN_SEGMENTS);
        assert_eq!(cylinder_segments(f64::NAN), MIN_SEGMENTS);
        assert_eq!(sphere_segments(1e3), MAX_SEGMENTS);
        let mut last = 0;
        for i in 1..400 {
            let n = cylinder_segments(i as f64 * 0.001);
            assert!(n >= last && n % 4 == 0 && (MIN_SEGMENTS..=MAX_SEGMENTS).contains(&n));
            assert!(sphere_segments(i as f64 * 0.001) >= n, "a sphere needs at least a cylinder's segments");
            last = n;
        }
        // A UR5 link's 6 cm: far fewer than the 48 segments it had, and than the 28 of facets
        // inside the surface only; its 5.4 cm capsule links 24 (36 before).
        assert_eq!(cylinder_segments(0.06), 20);
        assert_eq!(sphere_segments(0.054), 24);
    }
}
