//! The 3D U-Net used for both the key (scene) and the query (in-hand) network.

use crate::fast_conv::conv3d_stride1;
use crate::norm_act::norm_leaky_relu;
use crate::strided;
use burn::module::Module;
use burn::nn::conv::{Conv3d, Conv3dConfig, ConvTranspose3d, ConvTranspose3dConfig};
use burn::nn::{InstanceNorm, InstanceNormConfig, PaddingConfig3d};
use burn::tensor::{Device, Tensor};

const SLOPE: f64 = 0.01;

#[derive(Module, Debug)]
pub struct ConvBlock {
    conv1: Conv3d,
    norm1: InstanceNorm,
    conv2: Conv3d,
    norm2: InstanceNorm,
}

impl ConvBlock {
    fn new(inputs: usize, outputs: usize, device: &Device) -> Self {
        let conv =
            |i, o| Conv3dConfig::new([i, o], [3, 3, 3]).with_padding(PaddingConfig3d::Explicit(1, 1, 1)).init(device);
        Self {
            conv1: conv(inputs, outputs),
            norm1: InstanceNormConfig::new(outputs).init(device),
            conv2: conv(outputs, outputs),
            norm2: InstanceNormConfig::new(outputs).init(device),
        }
    }

    fn forward(&self, x: Tensor<5>) -> Tensor<5> {
        let x = norm_leaky_relu(&self.norm1, same(&self.conv1, x), SLOPE);
        norm_leaky_relu(&self.norm2, same(&self.conv2, x), SLOPE)
    }
}

/// `conv` (3^3, stride 1, padding 1) through [`conv3d_stride1`], whose backward pass is the fast one.
fn same(conv: &Conv3d, x: Tensor<5>) -> Tensor<5> {
    conv3d_stride1(x, conv.weight.val(), conv.bias.as_ref().map(|b| b.val()), 1)
}

/// A 1^3 `conv` (a per-cell linear map) through [`conv3d_stride1`].
fn pointwise(conv: &Conv3d, x: Tensor<5>) -> Tensor<5> {
    conv3d_stride1(x, conv.weight.val(), conv.bias.as_ref().map(|b| b.val()), 0)
}

/// The stride-2 convolution from one stage to the next coarser one: 4^3 kernels when
/// `cell_centred` (see [`UNet3d`]), else 3^3; padding 1.
pub fn downsampling(inputs: usize, outputs: usize, cell_centred: bool, device: &Device) -> Conv3d {
    let kernel = if cell_centred { 4 } else { 3 };
    Conv3dConfig::new([inputs, outputs], [kernel; 3])
        .with_stride([2, 2, 2])
        .with_padding(PaddingConfig3d::Explicit(1, 1, 1))
        .init(device)
}

/// The transposed stride-2 convolution from a stage of `coarse` cells per side back to one of
/// `fine`, the inverse geometry of [`downsampling`].
pub fn upsampling(
    inputs: usize,
    outputs: usize,
    fine: usize,
    coarse: usize,
    cell_centred: bool,
    device: &Device,
) -> ConvTranspose3d {
    // A transposed 3^3 stride-2 convolution gives 2m - 1 cells, plus one when the finer stage
    // is even; a transposed 4^3 one gives 2m.
    let (kernel, extra) = if cell_centred {
        assert!(
            fine == 2 * coarse,
            "a cell-centred U-Net stage of {fine} cells per side over {coarse} is not twice as fine"
        );
        (4, 0)
    } else {
        (3, fine - (2 * coarse - 1))
    };
    ConvTranspose3dConfig::new([inputs, outputs], [kernel; 3])
        .with_stride([2, 2, 2])
        .with_padding([1, 1, 1])
        .with_padding_out([extra; 3])
        .init(device)
}

/// Encoder stages at sizes n, ceil(n/2), ...; decoder back up with skip connections; 1x1x1
/// heads to `features` channels tapped at the requested stages, and optionally a 1-channel
/// head at the finest stage (the in-hand mask).
///
/// Where a coarse cell sits on the fine grid depends on the resampling kernels. With 3^3 kernels
/// (stride 2, padding 1) coarse cell i is centred on fine cell 2i: right for the query network,
/// whose odd grids share their centre cell (the tool centre) at every stage. With
/// `cell_centred`, 4^3 kernels (stride 2, padding 1) centre coarse cell i on the middle of fine
/// cells 2i and 2i + 1, the cells it covers: right for the key network, whose coarse cells are
/// translation bins. Cell-centred stages need even sizes (the key grid's side is a multiple
/// of its total stride).
#[derive(Module, Debug)]
pub struct UNet3d {
    enc: Vec<ConvBlock>,
    down: Vec<Conv3d>,
    up: Vec<ConvTranspose3d>,
    dec: Vec<ConvBlock>,
    heads: Vec<Conv3d>,
    mask: Option<Conv3d>,
    taps: Vec<usize>,
}

impl UNet3d {
    /// `size` is the input's cells per side; `taps[i]` is the stage output i comes from
    /// (0 = finest).
    pub fn new(
        in_channels: usize,
        channels: &[usize],
        size: usize,
        features: usize,
        taps: &[usize],
        mask: bool,
        cell_centred: bool,
        device: &Device,
    ) -> Self {
        let stages = channels.len();
        let mut sizes = vec![size];
        for _ in 1..stages {
            sizes.push(sizes.last().unwrap().div_ceil(2));
        }
        let mut enc = Vec::new();
        let mut down = Vec::new();
        for s in 0..stages {
            let inputs = if s == 0 { in_channels } else { channels[s] };
            enc.push(ConvBlock::new(inputs, channels[s], device));
            if s + 1 < stages {
                down.push(downsampling(channels[s], channels[s + 1], cell_centred, device));
            }
        }
        let mut up = Vec::new();
        let mut dec = Vec::new();
        for s in 0..stages.saturating_sub(1) {
            up.push(upsampling(channels[s + 1], channels[s], sizes[s], sizes[s + 1], cell_centred, device));
            dec.push(ConvBlock::new(2 * channels[s], channels[s], device));
        }
        let heads = taps.iter().map(|&s| Conv3dConfig::new([channels[s], features], [1, 1, 1]).init(device)).collect();
        let mask = mask.then(|| Conv3dConfig::new([channels[0], 1], [1, 1, 1]).init(device));
        Self { enc, down, up, dec, heads, mask, taps: taps.to_vec() }
    }

    /// The tapped feature grids (in `taps` order) and the mask logits, if any.
    pub fn forward(&self, x: Tensor<5>) -> (Vec<Tensor<5>>, Option<Tensor<5>>) {
        let stages = self.enc.len();
        let mut skips = Vec::with_capacity(stages);
        let mut x = self.enc[0].forward(x);
        for s in 1..stages {
            skips.push(x.clone());
            x = self.enc[s].forward(strided::down(&self.down[s - 1], x));
        }
        let mut outs: Vec<Option<Tensor<5>>> = vec![None; stages];
        outs[stages - 1] = Some(x.clone());
        for s in (0..stages - 1).rev() {
            let upsampled = strided::up(&self.up[s], x);
            x = self.dec[s].forward(Tensor::cat(vec![upsampled, skips[s].clone()], 1));
            outs[s] = Some(x.clone());
        }
        let feats = self
            .taps
            .iter()
            .zip(&self.heads)
            .map(|(&s, h)| pointwise(h, outs[s].clone().expect("every stage ran")))
            .collect();
        let mask = self.mask.as_ref().map(|m| pointwise(m, outs[0].clone().expect("finest stage ran")));
        (feats, mask)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fine cells (along x) whose value reaches coarse cell `i` through `layer`, found by
    /// putting one fine cell at a time to 1: `respond(fine)` is the layer's output.
    fn support(cells: usize, respond: impl Fn(usize) -> Vec<f32>, zero: &[f32]) -> Vec<usize> {
        (0..cells).filter(|&f| respond(f).iter().zip(zero).any(|(a, b)| (a - b).abs() > 1e-7)).collect()
    }

    fn impulse(n: usize, at: usize, device: &Device) -> Tensor<5> {
        let mut v = vec![0f32; n * n * n];
        // Along x, in the middle of y and z.
        v[(at * n + n / 2) * n + n / 2] = 1.0;
        Tensor::from_data(burn::tensor::TensorData::new(v, [1, 1, n, n, n]), device)
    }

    /// Coarse cell `i` of the output, as a flat vector over channels, at the middle of y and z.
    fn cell(t: Tensor<5>, i: usize) -> Vec<f32> {
        let [_, c, _, m, _] = t.dims();
        t.slice([0..1, 0..c, i..i + 1, m / 2..m / 2 + 1, m / 2..m / 2 + 1]).into_data().try_to_vec::<f32>().unwrap()
    }

    fn centre(cells: &[usize]) -> f64 {
        (cells[0] + cells[cells.len() - 1]) as f64 / 2.0
    }

    #[test]
    fn a_cell_centred_downsampling_centres_coarse_cell_i_between_fine_cells_2i_and_2i_plus_1() {
        let device = Device::flex();
        let n = 16;
        for (cell_centred, expected) in [(true, 0.5), (false, 0.0)] {
            let down = downsampling(1, 3, cell_centred, &device);
            let zero = down.forward(Tensor::zeros([1, 1, n, n, n], &device));
            assert_eq!(zero.dims()[2], n / 2, "the stride halves the grid");
            // Interior cells and both borders: the border's support is cut by the padding.
            for i in [0usize, 3, 4, n / 2 - 1] {
                let s = support(n, |f| cell(down.forward(impulse(n, f, &device)), i), &cell(zero.clone(), i));
                if i == 0 || i == n / 2 - 1 {
                    assert!(s.contains(&(2 * i)) && s.contains(&(2 * i + 1)), "cell {i}: {s:?}");
                    continue;
                }
                assert_eq!(centre(&s), 2.0 * i as f64 + expected, "cell_centred {cell_centred}, cell {i}: {s:?}");
                assert_eq!(s.len(), if cell_centred { 4 } else { 3 });
            }
        }
    }

    #[test]
    fn a_cell_centred_upsampling_spreads_coarse_cell_i_symmetrically_over_its_fine_cells() {
        let device = Device::flex();
        let m = 8;
        for (cell_centred, fine, expected) in [(true, 16, 0.5), (false, 16, 0.0), (false, 15, 0.0)] {
            let up = upsampling(1, 2, fine, m, cell_centred, &device);
            let zero = up.forward(Tensor::zeros([1, 1, m, m, m], &device));
            assert_eq!(zero.dims()[2], fine);
            let i = 3;
            // Which fine cells along x (at the middle of y and z, fine cell 2 * (m / 2)) see
            // coarse cell i.
            let mid = |t: Tensor<5>, f: usize| {
                let [_, c, _, _, _] = t.dims();
                let y = 2 * (m / 2);
                t.slice([0..1, 0..c, f..f + 1, y..y + 1, y..y + 1]).into_data().try_to_vec::<f32>().unwrap()
            };
            let out = up.forward(impulse(m, i, &device));
            let s: Vec<usize> = (0..fine)
                .filter(|&f| mid(out.clone(), f).iter().zip(mid(zero.clone(), f)).any(|(a, b)| (a - b).abs() > 1e-7))
                .collect();
            assert_eq!(centre(&s), 2.0 * i as f64 + expected, "cell_centred {cell_centred}, fine {fine}: {s:?}");
        }
    }
}
