//! The U-Net's stride-2 convolutions and their transposes, computed as stride-1 convolutions
//! over the grid's eight phases.
//!
//! On the Flex CPU backend, burn 0.22 differentiates a strided conv3d with a `conv_transpose3d`
//! for the input gradient and a conv3d whose kernel is the whole output gradient for the weight
//! gradient, and a transposed conv3d the same way round; those passes take several times the
//! forward pass. A stride-2 convolution with a kernel of at most 4 cells per axis is exactly a
//! stride-1 convolution with a 2^3 kernel over the input's space-to-depth rearrangement (each
//! coarse cell's 2^3 fine cells as 8 channels), and a stride-2 transposed convolution is a
//! stride-1 2^3 convolution to 8 times the channels followed by depth-to-space. The multiply-adds
//! are the same as the strided operation's (a 3^3 kernel is zero-padded to 4^3); what changes is
//! that the convolution is one [`conv3d_stride1`], whose backward pass is the fast one, and the
//! rearrangements are [`crate::phases`]' parallel copies on Flex (on other backends, reshapes
//! and permutations that burn differentiates itself). The modules keep burn's `Conv3d` /
//! `ConvTranspose3d` parameters, so checkpoints are unchanged.

use crate::fast_conv::conv3d_stride1;
use burn::nn::conv::{Conv3d, ConvTranspose3d};
use burn::nn::PaddingConfig3d;
use burn::tensor::ops::PadMode;
use burn::tensor::Tensor;

/// The phases per axis (the stride) and the kernel side the phases see.
const STRIDE: usize = 2;
const PHASED_KERNEL: usize = 2 * STRIDE;

/// `conv` (stride 2, dilation 1, one group, explicit padding, kernel at most 4 per axis)
/// applied to `x`: the same values and gradients as `conv.forward(x)`.
pub fn down(conv: &Conv3d, x: Tensor<5>) -> Tensor<5> {
    assert_eq!(conv.stride, [STRIDE; 3], "down: a stride-2 convolution");
    assert_eq!((conv.dilation, conv.groups), ([1; 3], 1), "down: no dilation, one group");
    let PaddingConfig3d::Explicit(pd, ph, pw) = conv.padding else {
        panic!("down: explicit padding, not {:?}", conv.padding)
    };
    assert!(pd == ph && ph == pw, "down: the same padding on every axis");
    conv3d_stride2(x, conv.weight.val(), conv.bias.as_ref().map(|b| b.val()), pd)
}

/// `conv` (a stride-2 transposed convolution, dilation 1, one group) applied to `x`: the same
/// values and gradients as `conv.forward(x)`.
pub fn up(conv: &ConvTranspose3d, x: Tensor<5>) -> Tensor<5> {
    assert_eq!(conv.stride, [STRIDE; 3], "up: a stride-2 transposed convolution");
    assert_eq!((conv.dilation, conv.groups), ([1; 3], 1), "up: no dilation, one group");
    let [p, ..] = conv.padding;
    let [e, ..] = conv.padding_out;
    assert!(conv.padding == [p; 3] && conv.padding_out == [e; 3], "up: the same padding on every axis");
    conv_transpose3d_stride2(x, conv.weight.val(), conv.bias.as_ref().map(|b| b.val()), p, e)
}

/// A stride-2 conv3d, weight [O, C, k, k, k] with k <= 4, `padding` cells of zeros per side.
///
/// Along one axis, y[i] = sum_a x[2i - p + a] w[a]. With x' the input shifted by p (zeros in
/// front) and w zero-padded to 4 taps, a = 2t + u gives y[i] = sum_{t,u} x'[2(i + t) + u]
/// w[2t + u]: a 2-tap stride-1 convolution over phase u of x', the phase being a channel.
pub fn conv3d_stride2(x: Tensor<5>, weight: Tensor<5>, bias: Option<Tensor<1>>, padding: usize) -> Tensor<5> {
    let [b, c, d, h, w] = x.dims();
    let [o, wc, k, kh, kw] = weight.dims();
    assert_eq!(wc, c, "conv3d_stride2: the input has {c} channels, the weight {wc}");
    assert!(
        k == kh && kh == kw && k <= PHASED_KERNEL,
        "conv3d_stride2: a cubic kernel of at most 4, not {k}x{kh}x{kw}"
    );
    assert!(d == h && h == w, "conv3d_stride2: a cubic grid, not {d}x{h}x{w}");
    assert!(d + 2 * padding >= k, "conv3d_stride2: {d} cells padded by {padding} are fewer than the kernel's {k}");
    let m = (d + 2 * padding - k) / STRIDE + 1;
    // x' needs 2(m + 1) cells: the output's m cells and the 2-tap kernel's one more. Cells past
    // them are never read (an odd grid without padding has one), so they are cut.
    let n = m + 1;
    let phases = crate::phases::space_to_depth(&x, padding, n).unwrap_or_else(|| {
        let needed = STRIDE * n;
        let xp = if padding + d <= needed {
            x.pad([(padding, needed - padding - d); 3], PadMode::Constant(0.0))
        } else {
            let keep = 0..needed - padding;
            x.slice([0..b, 0..c, keep.clone(), keep.clone(), keep]).pad([(padding, 0); 3], PadMode::Constant(0.0))
        };
        // [B, C, j_z, u_z, j_y, u_y, j_x, u_x] -> [B, C, u_z, u_y, u_x, j_z, j_y, j_x].
        xp.reshape([b, c, n, STRIDE, n, STRIDE, n, STRIDE]).permute([0, 1, 3, 5, 7, 2, 4, 6]).reshape([
            b,
            c * 8,
            n,
            n,
            n,
        ])
    });
    let taps = PHASED_KERNEL - k;
    let wp = weight.pad([(0, taps); 3], PadMode::Constant(0.0));
    // [O, C, t_z, u_z, t_y, u_y, t_x, u_x] -> [O, C, u_z, u_y, u_x, t_z, t_y, t_x]: the
    // channel order of `phases`.
    let wk = wp.reshape([o, c, 2, STRIDE, 2, STRIDE, 2, STRIDE]).permute([0, 1, 3, 5, 7, 2, 4, 6]).reshape([
        o,
        c * 8,
        2,
        2,
        2,
    ]);
    conv3d_stride1(phases, wk, bias, 0)
}

/// A stride-2 transposed conv3d, weight [C, O, k, k, k] with k <= 4, `padding` and
/// `padding_out` as burn's (and PyTorch's).
///
/// Along one axis, y[i] = sum_j x[j] w[a] over i = 2j - p + a. Writing z[q] = y[q - p] and
/// a = 2s + r (w zero-padded to 4 taps), z[2Q + r] = sum_s x[Q - s] w[2s + r]: for each phase r
/// of the output a 2-tap stride-1 convolution of x (padded by one cell) with the taps reversed,
/// all 8 phases as the channels of one convolution, then interleaved.
pub fn conv_transpose3d_stride2(
    x: Tensor<5>,
    weight: Tensor<5>,
    bias: Option<Tensor<1>>,
    padding: usize,
    padding_out: usize,
) -> Tensor<5> {
    let [b, c, m, h, w] = x.dims();
    let [wc, o, k, kh, kw] = weight.dims();
    assert_eq!(wc, c, "conv_transpose3d_stride2: the input has {c} channels, the weight {wc}");
    assert!(
        k == kh && kh == kw && k <= PHASED_KERNEL,
        "conv_transpose3d_stride2: a cubic kernel of at most 4, not {k}x{kh}x{kw}"
    );
    assert!(m == h && h == w, "conv_transpose3d_stride2: a cubic grid, not {m}x{h}x{w}");
    let out = (STRIDE * (m - 1) + k + padding_out)
        .checked_sub(2 * padding)
        .expect("conv_transpose3d_stride2: padding larger than the output");
    // z covers q = 0..2(m + 1); y[i] = z[i + p] must stay inside it.
    assert!(out + padding <= STRIDE * (m + 1), "conv_transpose3d_stride2: padding_out {padding_out} too large");
    let taps = PHASED_KERNEL - k;
    let wp = weight.pad([(0, taps); 3], PadMode::Constant(0.0));
    // [C, O, s_z, r_z, s_y, r_y, s_x, r_x], s flipped to t = 1 - s, then
    // [O, r_z, r_y, r_x, C, t_z, t_y, t_x].
    let wk = wp
        .reshape([c, o, 2, STRIDE, 2, STRIDE, 2, STRIDE])
        .flip([2, 4, 6])
        .permute([1, 3, 5, 7, 0, 2, 4, 6])
        .reshape([o * 8, c, 2, 2, 2]);
    let n = m + 1;
    let phased = conv3d_stride1(x, wk, None, 1);
    let y =
        crate::phases::depth_to_space(&phased, padding, out).unwrap_or_else(|| {
            // [B, O, r_z, r_y, r_x, Q_z, Q_y, Q_x] -> [B, O, Q_z, r_z, Q_y, r_y, Q_x, r_x].
            let z = phased
                .reshape([b, o, STRIDE, STRIDE, STRIDE, n, n, n])
                .permute([0, 1, 5, 2, 6, 3, 7, 4])
                .reshape([b, o, STRIDE * n, STRIDE * n, STRIDE * n]);
            let cells = padding..padding + out;
            z.slice([0..b, 0..o, cells.clone(), cells.clone(), cells])
        });
    match bias {
        Some(bias) => y + bias.reshape([1, o, 1, 1, 1]),
        None => y,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::{downsampling, upsampling};
    use burn::module::Param;
    use burn::tensor::{Device, TensorData};
    use rand::{Rng, SeedableRng};

    fn random(shape: [usize; 5], rng: &mut rand_chacha::ChaCha8Rng, device: &Device) -> Tensor<5> {
        let n = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        Tensor::from_data(TensorData::new(v, shape), device)
    }

    fn flat<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().try_to_vec::<f32>().unwrap()
    }

    fn assert_close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        let scale = b.iter().fold(1f32, |m, v| m.max(v.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-4 * scale, "{what}[{i}]: {x} against burn's {y}");
        }
    }

    /// Output, input gradient, weight gradient and bias gradient of sum(layer(x) * r) for a
    /// fixed random r, through the phases (`phased`) or through burn's module.
    fn pass(
        phased: bool,
        x: &Tensor<5>,
        run: &dyn Fn(bool, Tensor<5>) -> Tensor<5>,
        weight: &Param<Tensor<5>>,
        bias: &Param<Tensor<1>>,
        seed: u64,
    ) -> [Vec<f32>; 4] {
        let device = x.device();
        let x = x.clone().require_grad();
        let out = run(phased, x.clone());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let r = random(out.dims(), &mut rng, &device);
        let g = (out.clone() * r).sum().backward();
        [
            flat(out),
            flat(x.grad(&g).expect("x gradient")),
            flat(weight.val().grad(&g).expect("weight gradient")),
            flat(bias.val().grad(&g).expect("bias gradient")),
        ]
    }

    #[test]
    fn the_phased_downsampling_is_burns_strided_conv3d_in_values_and_gradients() {
        let device = Device::flex().autodiff();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // The key network's cell-centred 4^3 kernels on even grids, the query network's 3^3
        // kernels on odd ones, grids as small as the kernel reaches, and a batch of 2.
        // Last, unpadded kernels: 4^3 on an odd grid, whose last cell no output reads, and 3^3.
        let unpadded = |k: usize| {
            burn::nn::conv::Conv3dConfig::new([3, 4], [k; 3])
                .with_stride([2, 2, 2])
                .with_padding(PaddingConfig3d::Explicit(0, 0, 0))
                .init(&device)
        };
        let cases =
            [(true, 8, 2), (true, 2, 1), (false, 9, 1), (false, 5, 2), (false, 3, 1), (true, 7, 1), (false, 6, 1)];
        for (i, (cell_centred, size, batch)) in cases.into_iter().enumerate() {
            let conv = match i {
                5 => unpadded(4),
                6 => unpadded(3),
                _ => downsampling(3, 4, cell_centred, &device),
            };
            let bias = conv.bias.clone().expect("a bias");
            let x = random([batch, 3, size, size, size], &mut rng, &device);
            let run = |phased: bool, x: Tensor<5>| if phased { down(&conv, x) } else { conv.forward(x) };
            let ours = pass(true, &x, &run, &conv.weight, &bias, 7);
            let burns = pass(false, &x, &run, &conv.weight, &bias, 7);
            for (what, (a, b)) in ["output", "x", "weight", "bias"].iter().zip(ours.iter().zip(&burns)) {
                assert_close(a, b, &format!("cell_centred {cell_centred}, {size}^3, batch {batch}: {what}"));
            }
        }
    }

    #[test]
    fn the_phased_upsampling_is_burns_transposed_conv3d_in_values_and_gradients() {
        let device = Device::flex().autodiff();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        // (cell_centred, fine, coarse): 2m cells, and 2m - 1 or 2m with 3^3 kernels (the
        // query network's odd grids, and an even one, which uses padding_out 1).
        for (cell_centred, fine, coarse, batch) in
            [(true, 8, 4, 2), (true, 2, 1, 1), (false, 9, 5, 1), (false, 5, 3, 2), (false, 8, 4, 1), (false, 1, 1, 1)]
        {
            let conv = upsampling(4, 3, fine, coarse, cell_centred, &device);
            let bias = conv.bias.clone().expect("a bias");
            let x = random([batch, 4, coarse, coarse, coarse], &mut rng, &device);
            let run = |phased: bool, x: Tensor<5>| if phased { up(&conv, x) } else { conv.forward(x) };
            let ours = pass(true, &x, &run, &conv.weight, &bias, 9);
            let burns = pass(false, &x, &run, &conv.weight, &bias, 9);
            assert_eq!(ours[0].len(), batch * 3 * fine * fine * fine, "{fine}^3 cells come out");
            for (what, (a, b)) in ["output", "x", "weight", "bias"].iter().zip(ours.iter().zip(&burns)) {
                assert_close(a, b, &format!("cell_centred {cell_centred}, {coarse}^3 to {fine}^3: {what}"));
            }
        }
    }

    #[test]
    fn without_autodiff_the_phases_give_burns_values() {
        let device = Device::flex();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let conv = downsampling(2, 3, true, &device);
        let x = random([1, 2, 6, 6, 6], &mut rng, &device);
        assert_close(&flat(down(&conv, x.clone())), &flat(conv.forward(x)), "down");
        let conv = upsampling(3, 2, 6, 3, true, &device);
        let x = random([1, 3, 3, 3, 3], &mut rng, &device);
        assert_close(&flat(up(&conv, x.clone())), &flat(conv.forward(x)), "up");
    }
}
