//! Camera images to world-frame points, fusion of several views, and PLY output.

use crate::math::DVec3;
use crate::render::CameraImage;
use std::io::Write;
use std::path::Path;

#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<[f32; 3]>,
    pub colors: Vec<[u8; 3]>,
}

/// The world point at depth `z` along the ray through the centre of pixel (u, v).
fn back_project(img: &CameraImage, u: usize, v: usize, z: f32) -> [f32; 3] {
    let k = img.intrinsics;
    let z = z as f64;
    let p = DVec3::new((u as f64 + 0.5 - k.cx) / k.fx * z, (v as f64 + 0.5 - k.cy) / k.fy * z, z);
    let w = img.pose * p;
    [w.x as f32, w.y as f32, w.z as f32]
}

impl PointCloud {
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Back-projects every pixel that hit something (depth below `far`).
    pub fn from_image(img: &CameraImage) -> Self {
        let mut out = PointCloud::default();
        let far = img.far as f32 * (1.0 - 1e-6);
        for v in 0..img.height as usize {
            for u in 0..img.width as usize {
                let i = v * img.width as usize + u;
                let z = img.depth[i];
                if !(z > 0.0 && z < far) {
                    continue;
                }
                out.points.push(back_project(img, u, v, z));
                out.colors.push([img.rgb[3 * i], img.rgb[3 * i + 1], img.rgb[3 * i + 2]]);
            }
        }
        out
    }

    /// One world-frame point per pixel, row-major (RLBench's organized point cloud): pixels
    /// that hit nothing are back-projected at their depth (`far`) too.
    pub fn organized(img: &CameraImage) -> Vec<[f32; 3]> {
        let w = img.width as usize;
        img.depth.iter().enumerate().map(|(i, &z)| back_project(img, i % w, i / w, z)).collect()
    }

    /// All views in one cloud.
    pub fn fuse(images: &[CameraImage]) -> Self {
        let mut out = PointCloud::default();
        for img in images {
            let c = Self::from_image(img);
            out.points.extend(c.points);
            out.colors.extend(c.colors);
        }
        out
    }

    /// Binary little-endian PLY with float xyz and uchar rgb, written under a temporary name
    /// and renamed so that an interrupted write leaves no partial file.
    pub fn write_ply(&self, path: &Path) -> std::io::Result<()> {
        let tmp = path.with_extension("ply.partial");
        {
            let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
            write!(
                f,
                "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n",
                self.points.len()
            )?;
            for (p, c) in self.points.iter().zip(&self.colors) {
                for v in p {
                    f.write_all(&v.to_le_bytes())?;
                }
                f.write_all(c)?;
            }
            f.flush()?;
        }
        std::fs::rename(tmp, path)
    }
}
