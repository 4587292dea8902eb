//! The voxel grid the policy reads: points inside the scene bounds binned into a cube.
//!
//! Channels (policy.md step 2): mean RGB scaled to [-1, 1], occupancy (1 where any point fell),
//! and the mean point's offset from the voxel centre in voxel units ([-0.5, 0.5] per axis).
//! Empty voxels are all zero. No absolute position channels, which would break the
//! translation equivariance the policy relies on.

use crate::pointcloud::PointCloud;

/// The policy's input grid: `channels` x `res` x `res` x `res`, stored channel-major, then
/// x, y, z (z fastest): index = ((c * res + ix) * res + iy) * res + iz.
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    pub res: usize,
    /// Lower and upper corners of the cube in the world frame (m).
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub data: Vec<f32>,
}

pub const CH_RGB: usize = 0;
pub const CH_OCCUPANCY: usize = 3;
pub const CH_OFFSET: usize = 4;
pub const CHANNELS: usize = 7;

/// PerAct's scene bounds: a 1 m cube over the table (rlbench18.md 1.4).
pub const SCENE_MIN: [f32; 3] = [-0.3, -0.5, 0.6];
pub const SCENE_MAX: [f32; 3] = [0.7, 0.5, 1.6];

impl VoxelGrid {
    pub fn empty(res: usize, min: [f32; 3], max: [f32; 3]) -> Self {
        Self { res, min, max, data: vec![0.0; CHANNELS * res * res * res] }
    }

    pub fn index(&self, c: usize, ix: usize, iy: usize, iz: usize) -> usize {
        ((c * self.res + ix) * self.res + iy) * self.res + iz
    }

    pub fn get(&self, c: usize, ix: usize, iy: usize, iz: usize) -> f32 {
        self.data[self.index(c, ix, iy, iz)]
    }

    pub fn voxel_size(&self) -> [f32; 3] {
        [0, 1, 2].map(|a| (self.max[a] - self.min[a]) / self.res as f32)
    }

    /// The voxel holding a world point, if it is inside the bounds.
    pub fn cell_of(&self, p: [f32; 3]) -> Option<[usize; 3]> {
        let s = self.voxel_size();
        let mut cell = [0usize; 3];
        for a in 0..3 {
            let f = (p[a] - self.min[a]) / s[a];
            if !(f >= 0.0 && f < self.res as f32) {
                return None;
            }
            cell[a] = (f as usize).min(self.res - 1);
        }
        Some(cell)
    }

    pub fn occupied(&self, ix: usize, iy: usize, iz: usize) -> bool {
        self.get(CH_OCCUPANCY, ix, iy, iz) > 0.0
    }

    pub fn occupied_count(&self) -> usize {
        let n = self.res * self.res * self.res;
        self.data[CH_OCCUPANCY * n..(CH_OCCUPANCY + 1) * n].iter().filter(|&&v| v > 0.0).count()
    }

    /// Bins `cloud` into a grid of `res` cells per side over [min, max]; points outside are
    /// dropped. Work is proportional to the number of points, not of cells: points are sorted
    /// by cell and each run is averaged.
    pub fn from_points(cloud: &PointCloud, res: usize, min: [f32; 3], max: [f32; 3]) -> Self {
        let mut grid = Self::empty(res, min, max);
        let n = res * res * res;
        let s = grid.voxel_size();
        let mut binned: Vec<(u32, u32)> = Vec::with_capacity(cloud.points.len());
        for (i, p) in cloud.points.iter().enumerate() {
            if let Some([ix, iy, iz]) = grid.cell_of(*p) {
                binned.push((((ix * res + iy) * res + iz) as u32, i as u32));
            }
        }
        binned.sort_unstable();
        for run in binned.chunk_by(|a, b| a.0 == b.0) {
            let cell = run[0].0 as usize;
            let (ix, iy, iz) = (cell / (res * res), (cell / res) % res, cell % res);
            let centre = [ix, iy, iz].map(|c| c as f32 + 0.5);
            let mut acc = [0f32; 6];
            for &(_, i) in run {
                let (p, c) = (cloud.points[i as usize], cloud.colors[i as usize]);
                for a in 0..3 {
                    acc[a] += c[a] as f32 / 255.0 * 2.0 - 1.0;
                    acc[3 + a] += (p[a] - min[a]) / s[a] - centre[a];
                }
            }
            let k = run.len() as f32;
            for a in 0..3 {
                grid.data[(CH_RGB + a) * n + cell] = acc[a] / k;
                grid.data[(CH_OFFSET + a) * n + cell] = acc[3 + a] / k;
            }
            grid.data[CH_OCCUPANCY * n + cell] = 1.0;
        }
        grid
    }
}
