//! Trilinear resampling tables: the in-hand crop of the scene grid in the gripper frame, and
//! rotated copies of query feature grids about their centre.

use crate::so3_grid::{quat_to_matrix, Quat};
use harness::math::DPose3;
use harness::voxel::{VoxelGrid, CHANNELS};

/// For each output voxel, the 8 corner indices into a flattened `k^3` grid and their weights.
/// Corners outside the grid point at index `k^3`, a zero entry the caller appends.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleTable {
    pub indices: Vec<[u32; 8]>,
    pub weights: Vec<[f32; 8]>,
}

fn trilinear(u: [f64; 3], k: usize, out_idx: &mut [u32; 8], out_w: &mut [f32; 8]) {
    let base = u.map(|v| v.floor());
    let frac = [u[0] - base[0], u[1] - base[1], u[2] - base[2]];
    let outside = (k * k * k) as u32;
    for corner in 0..8 {
        let d = [(corner >> 2) & 1, (corner >> 1) & 1, corner & 1];
        let c = [0, 1, 2].map(|a| base[a] as i64 + d[a] as i64);
        let w: f64 = (0..3).map(|a| if d[a] == 1 { frac[a] } else { 1.0 - frac[a] }).product();
        let inside = c.iter().all(|&v| v >= 0 && v < k as i64);
        out_idx[corner] =
            if inside { ((c[0] as usize * k + c[1] as usize) * k + c[2] as usize) as u32 } else { outside };
        out_w[corner] = if inside { w as f32 } else { 0.0 };
    }
}

/// Sampling of a `k^3` grid rotated by each of `rotations` about its centre: output voxel y
/// takes the input at R^T y (so features move with the rotation), zero outside.
pub fn rotation_table(rotations: &[Quat], k: usize) -> SampleTable {
    let c = (k as f64 - 1.0) / 2.0;
    let n = k * k * k;
    let mut indices = vec![[0u32; 8]; rotations.len() * n];
    let mut weights = vec![[0f32; 8]; rotations.len() * n];
    for (j, q) in rotations.iter().enumerate() {
        let m = quat_to_matrix(*q);
        for x in 0..k {
            for y in 0..k {
                for z in 0..k {
                    let v = [x as f64 - c, y as f64 - c, z as f64 - c];
                    // R^T v: the transpose's rows are the matrix's columns.
                    let src = [0, 1, 2].map(|a| m[0][a] * v[0] + m[1][a] * v[1] + m[2][a] * v[2] + c);
                    let o = j * n + (x * k + y) * k + z;
                    trilinear(src, k, &mut indices[o], &mut weights[o]);
                }
            }
        }
    }
    SampleTable { indices, weights }
}

/// The in-hand observation: the scene grid resampled (trilinear, zero outside) at the centres
/// of a `q`^3 cube of `voxel`-sized cells centred at the tool centre `tool`, axes along the
/// gripper frame, the offset channels turned into the gripper frame too. Channel-major, like
/// `VoxelGrid`.
pub fn inhand_crop(grid: &VoxelGrid, tool: &DPose3, q: usize, voxel: f64) -> Vec<f32> {
    let res = grid.res;
    let s = grid.voxel_size();
    let n = res * res * res;
    let c = (q as f64 - 1.0) / 2.0;
    let mut out = vec![0f32; CHANNELS * q * q * q];
    let mut idx = [0u32; 8];
    let mut w = [0f32; 8];
    for x in 0..q {
        for y in 0..q {
            for z in 0..q {
                let local =
                    harness::math::DVec3::new((x as f64 - c) * voxel, (y as f64 - c) * voxel, (z as f64 - c) * voxel);
                let p = *tool * local;
                let u = [0, 1, 2].map(|a| (p[a] - grid.min[a] as f64) / s[a] as f64 - 0.5);
                trilinear(u, res, &mut idx, &mut w);
                let o = (x * q + y) * q + z;
                for ch in 0..CHANNELS {
                    let mut v = 0.0;
                    for corner in 0..8 {
                        if w[corner] != 0.0 {
                            v += w[corner] * grid.data[ch * n + idx[corner] as usize];
                        }
                    }
                    out[ch * q * q * q + o] = v;
                }
            }
        }
    }
    // The offsets, world vectors, in the gripper frame like the cells they describe.
    crate::augment::rotate_offsets(&mut out, CHANNELS, q * q * q, tool.rotation.inverse());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_identity_rotation_samples_exactly() {
        let t = rotation_table(&[[0.0, 0.0, 0.0, 1.0]], 5);
        for (o, (i, w)) in t.indices.iter().zip(&t.weights).enumerate() {
            let total: f32 = w.iter().sum();
            assert!((total - 1.0).abs() < 1e-6);
            let max = w.iter().cloned().fold(0.0, f32::max);
            let at = i[w.iter().position(|&v| v == max).unwrap()];
            assert_eq!(at as usize, o);
        }
    }

    #[test]
    fn a_quarter_turn_moves_voxels_like_the_rotation() {
        // 90 deg about z: the voxel at +x from the centre lands at +y.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let t = rotation_table(&[[0.0, 0.0, s, s]], 3);
        let plus_x = (2 * 3 + 1) * 3 + 1;
        let plus_y = (3 + 2) * 3 + 1;
        let w = t.weights[plus_y];
        let i = t.indices[plus_y];
        let k = w.iter().position(|&v| (v - 1.0).abs() < 1e-5).expect("an exact sample");
        assert_eq!(i[k] as usize, plus_x);
    }
}
