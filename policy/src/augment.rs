//! Bi-equivariant augmentation (policy.md (a)): g1 moves the scene and the action, g2 moves the
//! in-hand crop and the action's inverse side, a -> g1 a g2^-1.

use harness::math::{DPose3, DQuat, DVec3};
use rand::Rng;

/// Turns the offset vectors of a channel-major grid (`channels` x n3, the three offset channels
/// from `harness::voxel::CH_OFFSET` on, when the grid has them) by `rotation`: a grid resampled
/// under a rotation holds its points' offsets in the old axes until they are turned too.
pub fn rotate_offsets(data: &mut [f32], channels: usize, n3: usize, rotation: DQuat) {
    use harness::voxel::CH_OFFSET;
    if channels < CH_OFFSET + 3 {
        return;
    }
    let (_, tail) = data.split_at_mut(CH_OFFSET * n3);
    let (ox, rest) = tail.split_at_mut(n3);
    let (oy, rest) = rest.split_at_mut(n3);
    let oz = &mut rest[..n3];
    for i in 0..n3 {
        let v = rotation * DVec3::new(ox[i] as f64, oy[i] as f64, oz[i] as f64);
        ox[i] = v.x as f32;
        oy[i] = v.y as f32;
        oz[i] = v.z as f32;
    }
}

/// Trilinear resampling of a channel-major grid (`channels` x n^3) whose cell centres sit at
/// `origin + (i + 0.5) * cell` (per axis): the new grid at point x takes the old one at
/// `new_to_old * x`, zero outside.
pub fn resample_grid(
    src: &[f32],
    channels: usize,
    n: usize,
    origin: [f64; 3],
    cell: f64,
    new_to_old: &DPose3,
) -> Vec<f32> {
    let mut out = vec![0f32; src.len()];
    let n3 = n * n * n;
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                let p = DVec3::new(
                    origin[0] + (x as f64 + 0.5) * cell,
                    origin[1] + (y as f64 + 0.5) * cell,
                    origin[2] + (z as f64 + 0.5) * cell,
                );
                let q = *new_to_old * p;
                let u = [0, 1, 2].map(|a| (q[a] - origin[a]) / cell - 0.5);
                let base = u.map(|v| v.floor());
                let o = (x * n + y) * n + z;
                for corner in 0..8usize {
                    let d = [(corner >> 2) & 1, (corner >> 1) & 1, corner & 1];
                    let c = [0, 1, 2].map(|a| base[a] as i64 + d[a] as i64);
                    if c.iter().any(|&v| v < 0 || v >= n as i64) {
                        continue;
                    }
                    let w: f64 =
                        (0..3).map(|a| if d[a] == 1 { u[a] - base[a] } else { 1.0 - (u[a] - base[a]) }).product();
                    if w == 0.0 {
                        continue;
                    }
                    let i = (c[0] as usize * n + c[1] as usize) * n + c[2] as usize;
                    for ch in 0..channels {
                        out[ch * n3 + o] += w as f32 * src[ch * n3 + i];
                    }
                }
            }
        }
    }
    out
}

/// PerAct's scene augmentation about the keyframe position: a yaw within +-45 degrees and a
/// shift within +-0.125 m per axis.
pub fn sample_g1(rng: &mut impl Rng, about: DVec3) -> DPose3 {
    let yaw = rng.random_range(-45f64..45.0).to_radians();
    let shift =
        DVec3::new(rng.random_range(-0.125..0.125), rng.random_range(-0.125..0.125), rng.random_range(-0.125..0.125));
    DPose3::from_translation(about + shift)
        * DPose3::from_rotation(DQuat::from_rotation_z(yaw))
        * DPose3::from_translation(-about)
}

/// The in-hand augmentation: a rotation of at most 30 degrees about a random axis through the
/// tool centre and at most 2 cm of translation.
pub fn sample_g2(rng: &mut impl Rng) -> DPose3 {
    let axis = loop {
        let v = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.length() > 0.1 && v.length() <= 1.0 {
            break v.normalize();
        }
    };
    let angle = rng.random_range(0f64..30.0).to_radians();
    let dir = loop {
        let v = DVec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.length() <= 1.0 {
            break v;
        }
    };
    DPose3::from_parts(dir * 0.02, DQuat::from_axis_angle(axis, angle))
}
