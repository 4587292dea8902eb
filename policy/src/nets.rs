//! The 3D U-Net used for both the key (scene) and the query (in-hand) network.

use burn::module::Module;
use burn::nn::conv::{Conv3d, Conv3dConfig, ConvTranspose3d, ConvTranspose3dConfig};
use burn::nn::{InstanceNorm, InstanceNormConfig, PaddingConfig3d};
use burn::tensor::activation::leaky_relu;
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
        let x = leaky_relu(self.norm1.forward(self.conv1.forward(x)), SLOPE);
        leaky_relu(self.norm2.forward(self.conv2.forward(x)), SLOPE)
    }
}

/// Encoder stages at sizes n, ceil(n/2), ...; decoder back up with skip connections; 1x1x1
/// heads to `features` channels tapped at the requested stages, and optionally a 1-channel
/// head at the finest stage (the in-hand mask).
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
                down.push(
                    Conv3dConfig::new([channels[s], channels[s + 1]], [3, 3, 3])
                        .with_stride([2, 2, 2])
                        .with_padding(PaddingConfig3d::Explicit(1, 1, 1))
                        .init(device),
                );
            }
        }
        let mut up = Vec::new();
        let mut dec = Vec::new();
        for s in 0..stages.saturating_sub(1) {
            // Transposed 3x3x3 stride-2 convolution: 2m - 1 cells, plus one when the finer
            // stage is even.
            let extra = sizes[s] - (2 * sizes[s + 1] - 1);
            up.push(
                ConvTranspose3dConfig::new([channels[s + 1], channels[s]], [3, 3, 3])
                    .with_stride([2, 2, 2])
                    .with_padding([1, 1, 1])
                    .with_padding_out([extra, extra, extra])
                    .init(device),
            );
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
            x = self.enc[s].forward(self.down[s - 1].forward(x));
        }
        let mut outs: Vec<Option<Tensor<5>>> = vec![None; stages];
        outs[stages - 1] = Some(x.clone());
        for s in (0..stages - 1).rev() {
            let upsampled = self.up[s].forward(x);
            x = self.dec[s].forward(Tensor::cat(vec![upsampled, skips[s].clone()], 1));
            outs[s] = Some(x.clone());
        }
        let feats = self
            .taps
            .iter()
            .zip(&self.heads)
            .map(|(&s, h)| h.forward(outs[s].clone().expect("every stage ran")))
            .collect();
        let mask = self.mask.as_ref().map(|m| m.forward(outs[0].clone().expect("finest stage ran")));
        (feats, mask)
    }
}
