//! HEALPix SO(3) grids (policy.md section d) and the lists linking consecutive levels.
//!
//! Recursion level r: the 12 * 4^r NESTED HEALPix pixels of depth r give the approach
//! direction, 6 * 2^r cell-centred rolls give the rotation about it; R = Rz(phi) Ry(theta)
//! Rz(psi). That is 72 * 8^r rotations, about 60 / 2^r degrees apart. Rotation (p, k) has index
//! p * 6 * 2^r + k.
//!
//! Nested index children are not always close to their parent near the poles, so the finer
//! candidates of a coarse rotation are all finer rotations within one coarse spacing of it: that
//! set always holds the nearest fine rotation of anything whose nearest coarse rotation it is.

use std::f64::consts::PI;

/// A unit quaternion [x, y, z, w].
pub type Quat = [f64; 4];

pub fn quat_mul(a: Quat, b: Quat) -> Quat {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

pub fn quat_conj(q: Quat) -> Quat {
    [-q[0], -q[1], -q[2], q[3]]
}

fn axis_angle(axis: [f64; 3], angle: f64) -> Quat {
    let (s, c) = (angle / 2.0).sin_cos();
    [axis[0] * s, axis[1] * s, axis[2] * s, c]
}

/// Angle (rad) of the rotation between two unit quaternions.
pub fn angle_between(a: Quat, b: Quat) -> f64 {
    let d = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]).abs().min(1.0);
    2.0 * d.acos()
}

/// Rotation matrix, row-major.
pub fn quat_to_matrix(q: Quat) -> [[f64; 3]; 3] {
    let [x, y, z, w] = q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// The rotations of HEALPix recursion level `r`.
#[derive(Debug, Clone, PartialEq)]
pub struct So3Grid {
    pub recursion: u8,
    pub rotations: Vec<Quat>,
}

impl So3Grid {
    pub fn new(recursion: u8) -> Self {
        let rolls = 6u64 << recursion;
        let pixels = cdshealpix::nested::n_hash(recursion);
        let mut rotations = Vec::with_capacity((pixels * rolls) as usize);
        for p in 0..pixels {
            let swing = Self::swing(recursion, p);
            rotations.extend((0..rolls).map(|k| quat_mul(swing, Self::roll(recursion, k))));
        }
        Self { recursion, rotations }
    }

    /// Rz(phi) Ry(theta): the tool axis to pixel `p`'s centre (theta, phi).
    fn swing(recursion: u8, p: u64) -> Quat {
        let (lon, lat) = cdshealpix::nested::center(recursion, p);
        quat_mul(axis_angle([0.0, 0.0, 1.0], lon), axis_angle([0.0, 1.0, 0.0], PI / 2.0 - lat))
    }

    /// Rz(psi) at the centre of roll cell `k`.
    fn roll(recursion: u8, k: u64) -> Quat {
        let rolls = 6u64 << recursion;
        axis_angle([0.0, 0.0, 1.0], (k as f64 + 0.5) * 2.0 * PI / rolls as f64)
    }

    /// The grid left-multiplied by `g`: an isometry of SO(3), so spacings and the lists
    /// linking levels stay as they were.
    pub fn rotated(mut self, g: Quat) -> Self {
        for r in &mut self.rotations {
            *r = quat_mul(g, *r);
        }
        self
    }

    /// The rotation that, applied on the left of every level's grid, puts rotation (pixel
    /// nearest the south pole, roll 0) of recursion `finest` exactly on the top-down tool
    /// pose (tool z pointing down, tool x along world x). HEALPix has no pixel centre at the
    /// poles, so the unaligned grid's nearest rotation to the most common grasp is up to half a
    /// pixel away (24 to 28 degrees at recursion 1). Aligned, the same pixel's rolls are
    /// top-down poses 60 / 2^finest degrees of yaw apart.
    pub fn top_down_alignment(finest: u8) -> Quat {
        let lat = |p| cdshealpix::nested::center(finest, p).1;
        let south = (0..cdshealpix::nested::n_hash(finest))
            .min_by(|&a, &b| lat(a).total_cmp(&lat(b)))
            .expect("a grid has pixels");
        let r = quat_mul(Self::swing(finest, south), Self::roll(finest, 0));
        let top_down = [0.0, 1.0, 0.0, 0.0];
        quat_mul(top_down, quat_conj(r))
    }

    pub fn len(&self) -> usize {
        self.rotations.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rotations.is_empty()
    }

    /// Nominal spacing (rad): 60 degrees halved per recursion level.
    pub fn spacing(&self) -> f64 {
        PI / 3.0 / (1u64 << self.recursion) as f64
    }

    /// The grid rotation closest to `q` (the training label).
    pub fn nearest(&self, q: Quat) -> usize {
        let mut best = (0, f64::NEG_INFINITY);
        for (i, r) in self.rotations.iter().enumerate() {
            let d = (r[0] * q[0] + r[1] * q[1] + r[2] * q[2] + r[3] * q[3]).abs();
            if d > best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    /// For every rotation of `self`, the indices of `finer`'s rotations within one spacing of
    /// `self`.
    pub fn children_within_spacing(&self, finer: &So3Grid) -> Vec<Vec<u32>> {
        let cos_half = (self.spacing() / 2.0).cos();
        self.rotations
            .iter()
            .map(|c| {
                finer
                    .rotations
                    .iter()
                    .enumerate()
                    .filter(|(_, f)| (c[0] * f[0] + c[1] * f[1] + c[2] * f[2] + c[3] * f[3]).abs() >= cos_half)
                    .map(|(i, _)| i as u32)
                    .collect()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The top-down tool rotation with the closing axis at `yaw`: Rz(yaw) Ry(pi).
    fn top_down(yaw: f64) -> Quat {
        quat_mul(axis_angle([0.0, 0.0, 1.0], yaw), [0.0, 1.0, 0.0, 0.0])
    }

    #[test]
    fn aligned_a_top_down_pose_of_any_yaw_is_within_half_a_spacing() {
        for finest in [1u8, 2, 3] {
            let g = So3Grid::top_down_alignment(finest);
            let grid = So3Grid::new(finest).rotated(g);
            let unaligned = So3Grid::new(finest);
            let mut worst_unaligned: f64 = 0.0;
            for k in 0..=720 {
                let q = top_down(k as f64 / 720.0 * 2.0 * PI);
                let d = angle_between(grid.rotations[grid.nearest(q)], q);
                assert!(
                    d <= grid.spacing() / 2.0 + 1e-9,
                    "rec {finest}, yaw {}: {:.2} deg",
                    k as f64 / 2.0,
                    d.to_degrees()
                );
                worst_unaligned = worst_unaligned.max(angle_between(unaligned.rotations[unaligned.nearest(q)], q));
            }
            // Without the alignment the pole is between pixels.
            assert!(worst_unaligned > 0.6 * grid.spacing(), "rec {finest}: {:.1} deg", worst_unaligned.to_degrees());
            // Exactly on it at yaw 0.
            assert!(angle_between(grid.rotations[grid.nearest(top_down(0.0))], top_down(0.0)) < 1e-6);
        }
    }

    #[test]
    fn alignment_keeps_the_spacing() {
        let g = So3Grid::top_down_alignment(2);
        let a = So3Grid::new(1);
        let b = So3Grid::new(1).rotated(g);
        for i in [0, 17, 300] {
            for j in [1, 42, 575] {
                let before = angle_between(a.rotations[i], a.rotations[j]);
                let after = angle_between(b.rotations[i], b.rotations[j]);
                assert!((before - after).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn sizes_and_unit_quaternions() {
        for (r, n) in [(0u8, 72usize), (1, 576), (2, 4608)] {
            let g = So3Grid::new(r);
            assert_eq!(g.len(), n);
            for q in &g.rotations {
                let norm = (q.iter().map(|v| v * v).sum::<f64>()).sqrt();
                assert!((norm - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn measured_spacing_halves_per_level() {
        for r in [0u8, 1] {
            let g = So3Grid::new(r);
            let mut nn: Vec<f64> = g
                .rotations
                .iter()
                .enumerate()
                .map(|(i, a)| {
                    g.rotations
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, b)| angle_between(*a, *b))
                        .fold(f64::INFINITY, f64::min)
                })
                .collect();
            nn.sort_by(f64::total_cmp);
            let median = nn[nn.len() / 2].to_degrees();
            let nominal = g.spacing().to_degrees();
            // The spec measured 29.7 deg median at recursion 1 (30 nominal).
            assert!(
                median > 0.85 * nominal && median < 1.05 * nominal,
                "rec {r}: median spacing {median:.1} deg, nominal {nominal:.1}"
            );
            assert!(nn[0] > 0.2 * g.spacing(), "rec {r}: two rotations nearly coincide");
        }
    }

    #[test]
    fn every_fine_rotation_is_a_candidate_of_its_nearest_coarse_rotation() {
        // Every consecutive pair of the presets' grids: cpu-medium's 72 -> 576 -> 4,608 and the
        // paper's 576 -> 4,608 -> 36,864.
        for r in [0u8, 1, 2] {
            // Aligned as the model aligns them (the finer grid's alignment for both).
            let g = So3Grid::top_down_alignment(r + 1);
            let coarse = So3Grid::new(r).rotated(g);
            let fine = So3Grid::new(r + 1).rotated(g);
            let lists = coarse.children_within_spacing(&fine);
            for (i, f) in fine.rotations.iter().enumerate() {
                let c = coarse.nearest(*f);
                assert!(
                    lists[c].contains(&(i as u32)),
                    "rec {r}: fine rotation {i} missing from the list of coarse {c}"
                );
            }
            let mean = lists.iter().map(|l| l.len()).sum::<usize>() as f64 / lists.len() as f64;
            assert!(mean > 25.0 && mean < 50.0, "rec {r}: {mean:.1} candidates per coarse rotation");
        }
    }
}
