//! PNG output of camera images: RGB as is, depth through a colour map.

use crate::render::CameraImage;
use std::path::Path;

fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("png.partial");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        let mut enc = png::Encoder::new(file, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(rgb).map_err(std::io::Error::other)?;
        w.finish().map_err(std::io::Error::other)?;
    }
    std::fs::rename(tmp, path)
}

pub fn write_rgb_png(path: &Path, img: &CameraImage) -> std::io::Result<()> {
    write_png(path, img.width, img.height, &img.rgb)
}

/// A perceptual blue-to-yellow ramp (viridis-like); `t` in [0, 1].
fn colormap(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.229, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ];
    let t = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (t as usize).min(STOPS.len() - 2);
    let f = t - i as f32;
    let c = [0, 1, 2].map(|k| STOPS[i][k] + (STOPS[i + 1][k] - STOPS[i][k]) * f);
    c.map(|v| (v * 255.0).round() as u8)
}

/// Depth mapped from the nearest to the farthest hit in the image; pixels with no hit are black.
pub fn write_depth_png(path: &Path, img: &CameraImage) -> std::io::Result<()> {
    let far = img.far as f32 * (1.0 - 1e-6);
    let hits = img.depth.iter().copied().filter(|&d| d < far);
    let (lo, hi) = hits.fold((f32::INFINITY, 0.0f32), |(lo, hi), d| (lo.min(d), hi.max(d)));
    let span = (hi - lo).max(1e-6);
    let rgb: Vec<u8> =
        img.depth.iter().flat_map(|&d| if d < far { colormap((d - lo) / span) } else { [0, 0, 0] }).collect();
    write_png(path, img.width, img.height, &rgb)
}
