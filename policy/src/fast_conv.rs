//! Stride-1 3D convolutions whose backward pass is fast on the Flex CPU backend.
//!
//! burn 0.22's default conv3d backward computes the input gradient with `conv_transpose3d` and the
//! weight gradient as a convolution whose kernel is the whole output gradient; on Flex both take
//! several times the forward pass (at 16 channels on 24^3: forward 4.5 ms, input gradient 11 ms,
//! weight gradient 25 ms, measured on this project's 2-core machine). For stride 1 the input
//! gradient is a forward convolution of the output gradient with the flipped, transposed kernel,
//! and the weight gradient is one matrix product of the output gradient with the input's im2col
//! matrix. This module registers that backward pass with burn's autodiff for Flex. Tensors on
//! other backends (wgpu, cuda) or without autodiff take burn's own conv3d, so results and
//! gradients mean the same everywhere; only the time differs.

use burn::tensor::module::conv3d;
use burn::tensor::ops::ConvOptions;
use burn::tensor::{Tensor, TensorData};
use burn_autodiff::checkpoint::base::Checkpointer;
use burn_autodiff::checkpoint::strategy::NoCheckpointing;
use burn_autodiff::grads::Gradients;
use burn_autodiff::ops::{Backward, Ops, OpsKind};
use burn_autodiff::Autodiff;
use burn_backend::ops::ModuleOps;
use burn_backend::TensorMetadata;
use burn_flex::{Flex, FlexTensor};
use rayon::prelude::*;

/// The autodiff backend that `Device::flex().autodiff()` runs (no gradient checkpointing).
type FlexAutodiff = Autodiff<Flex, NoCheckpointing>;

/// Elements of one im2col block: the weight gradient is accumulated over blocks of output
/// cells so that the paper's 96^3 grids do not need their whole im2col matrix (3 GB) at once.
const IM2COL_BLOCK: usize = 1 << 24;

/// `conv3d` with stride 1, dilation 1, one group and `padding` cells of zeros on every side.
pub fn conv3d_stride1(x: Tensor<5>, weight: Tensor<5>, bias: Option<Tensor<1>>, padding: usize) -> Tensor<5> {
    let [_, c, kd, kh, kw] = weight.dims();
    assert_eq!(x.dims()[1], c, "conv3d_stride1: the input has {} channels, the weight {c}", x.dims()[1]);
    assert!(padding < kd.min(kh).min(kw), "padding {padding} for a {kd}x{kh}x{kw} kernel");
    let out = match flex_tracked(&x, &weight, padding) {
        Some(out) => out,
        None => return conv3d(x, weight, bias, options(padding)),
    };
    match bias {
        Some(b) => {
            let o = b.dims()[0];
            out + b.reshape([1, o, 1, 1, 1])
        }
        None => out,
    }
}

fn options(padding: usize) -> ConvOptions<3> {
    ConvOptions::new([1, 1, 1], [padding; 3], [1, 1, 1], 1)
}

/// The convolution (without bias) as one tracked Flex autodiff operation, or `None` when the
/// tensors are not Flex autodiff tensors.
fn flex_tracked(x: &Tensor<5>, weight: &Tensor<5>, padding: usize) -> Option<Tensor<5>> {
    let x = x.clone().try_into_primitive::<FlexAutodiff>().ok()?;
    let w = weight.clone().try_into_primitive::<FlexAutodiff>().ok()?;
    let out = match Conv3dStride1.prepare::<NoCheckpointing>([x.node(), w.node()]).compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let (xp, wp) = (x.primitive().clone(), w.primitive().clone());
            let out = Flex::conv3d(xp.clone(), wp.clone(), None, options(padding));
            prep.finish((xp, wp, padding), out)
        }
        OpsKind::UnTracked(prep) => {
            prep.finish(Flex::conv3d(x.primitive().clone(), w.primitive().clone(), None, options(padding)))
        }
    };
    Some(Tensor::from_primitive::<FlexAutodiff>(out))
}

#[derive(Debug)]
struct Conv3dStride1;

impl Backward<Flex, 2> for Conv3dStride1 {
    /// The input, the weight and the padding.
    type State = (FlexTensor, FlexTensor, usize);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_w] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (x, w, padding) = ops.state;
        if let Some(node) = node_w {
            grads.register::<Flex>(node.id, weight_grad(&x, &grad, &w.shape().dims::<5>(), padding));
        }
        if let Some(node) = node_x {
            grads.register::<Flex>(node.id, input_grad(grad, &w, padding));
        }
    }
}

/// The tensor's values in row-major order: borrowed when it is contiguous already (the usual
/// case on this path), copied only when it is a strided view.
fn contiguous(t: &FlexTensor) -> std::borrow::Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(
            t.to_contiguous().as_slice::<f32>().expect("contiguous f32 after to_contiguous").to_vec(),
        ),
    }
}

/// d loss / d x: the output gradient convolved (stride 1) with the kernel flipped on every axis
/// and its input and output channels swapped, padded by k - 1 - padding.
fn input_grad(grad: FlexTensor, w: &FlexTensor, padding: usize) -> FlexTensor {
    let [o, c, kd, kh, kw] = w.shape().dims::<5>();
    let k = kd * kh * kw;
    let src = contiguous(w);
    let mut flipped = vec![0f32; o * c * k];
    for oi in 0..o {
        for ci in 0..c {
            let from = &src[(oi * c + ci) * k..(oi * c + ci + 1) * k];
            let to = &mut flipped[(ci * o + oi) * k..(ci * o + oi + 1) * k];
            // Flipping all three axes of a row-major kd x kh x kw block reverses its flat index.
            for (t, v) in to.iter_mut().zip(from.iter().rev()) {
                *t = *v;
            }
        }
    }
    let wt = FlexTensor::from_data(TensorData::new(flipped, [c, o, kd, kh, kw]));
    let pads = [kd - 1 - padding, kh - 1 - padding, kw - 1 - padding];
    Flex::conv3d(grad, wt, None, ConvOptions::new([1, 1, 1], pads, [1, 1, 1], 1))
}

/// d loss / d w [O, C, kd, kh, kw]: over every batch item and block of output cells, the
/// im2col matrix [C * kd * kh * kw, cells] times the transposed output gradient [cells, O],
/// accumulated into the transposed weight gradient.
fn weight_grad(x: &FlexTensor, grad: &FlexTensor, w_dims: &[usize; 5], padding: usize) -> FlexTensor {
    let [b, c, d, h, wd] = x.shape().dims::<5>();
    let [_, o, od, oh, ow] = grad.shape().dims::<5>();
    let [_, _, kd, kh, kw] = *w_dims;
    let rows = c * kd * kh * kw;
    let xs = contiguous(x);
    let gs = contiguous(grad);
    let cells = od * oh * ow;
    // Whole output slices (fixed depth) per block, at least one.
    let slices_per_block = (IM2COL_BLOCK / (rows * oh * ow).max(1)).clamp(1, od.max(1));
    let mut dw = vec![0f32; o * rows];
    let mut first = true;
    COLS.with_borrow_mut(|cols| {
        for bi in 0..b {
            let xb = &xs[bi * c * d * h * wd..(bi + 1) * c * d * h * wd];
            let gb = &gs[bi * o * cells..(bi + 1) * o * cells];
            for z0 in (0..od).step_by(slices_per_block) {
                let z1 = (z0 + slices_per_block).min(od);
                let n = (z1 - z0) * oh * ow;
                // Every element is written below, so the buffer is reused as it is.
                cols.resize(rows * n, 0.0);
                im2col_rows(&mut cols[..rows * n], xb, [d, h, wd], [kd, kh, kw], [z0, z1, oh, ow], padding);
                // dw^T [rows, O] (+)= cols [rows, n] x g^T [n, O], where g^T's column j is the
                // output gradient of channel j over this block's cells.
                // SAFETY: dst covers o * rows elements (rows x O with row stride 1 and column
                // stride rows); lhs is the rows x n block just written (row stride n); rhs reads
                // gb[j * cells + z0 * oh * ow + t] for j < O, t < n, inside gb since
                // z0 * oh * ow + n <= cells.
                unsafe {
                    gemm::gemm(
                        rows,
                        o,
                        n,
                        dw.as_mut_ptr(),
                        rows as isize,
                        1,
                        !first,
                        cols.as_ptr(),
                        1,
                        n as isize,
                        gb.as_ptr().add(z0 * oh * ow),
                        cells as isize,
                        1,
                        1.0,
                        1.0,
                        false,
                        false,
                        false,
                        gemm::Parallelism::Rayon(0),
                    );
                }
                first = false;
            }
        }
    });
    FlexTensor::from_data(TensorData::new(dw, *w_dims))
}

thread_local! {
    /// The im2col block of the last weight gradient on this thread, reused (up to
    /// `IM2COL_BLOCK` floats) instead of faulting in fresh pages every backward pass.
    static COLS: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Writes the im2col rows of one batch item for output depths `z0..z1`: row (ci, a, bb, e),
/// column (z - z0, y, xx) holds x[ci, z + a - p, y + bb - p, xx + e - p], zero outside the grid.
/// Each output line is one contiguous copy of an input line, shifted, with zeros at its ends.
fn im2col_rows(
    cols: &mut [f32],
    x: &[f32],
    [d, h, w]: [usize; 3],
    [kd, kh, kw]: [usize; 3],
    [z0, z1, oh, ow]: [usize; 4],
    p: usize,
) {
    let n = (z1 - z0) * oh * ow;
    cols.par_chunks_mut(n).enumerate().for_each(|(r, row)| {
        let e = r % kw;
        let bb = (r / kw) % kh;
        let a = (r / (kw * kh)) % kd;
        let ci = r / (kw * kh * kd);
        // Output columns xx whose input column xx + e - p lies in 0..w.
        let lo = p.saturating_sub(e).min(ow);
        let hi = (w + p).saturating_sub(e).min(ow).max(lo);
        for z in z0..z1 {
            let sz = (z + a) as isize - p as isize;
            for y in 0..oh {
                let sy = (y + bb) as isize - p as isize;
                let line = &mut row[((z - z0) * oh + y) * ow..((z - z0) * oh + y + 1) * ow];
                if sz < 0 || sz >= d as isize || sy < 0 || sy >= h as isize {
                    line.fill(0.0);
                    continue;
                }
                let src = ((ci * d + sz as usize) * h + sy as usize) * w;
                line[..lo].fill(0.0);
                line[hi..].fill(0.0);
                let start = src + lo + e - p;
                line[lo..hi].copy_from_slice(&x[start..start + (hi - lo)]);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, Distribution};

    /// Loss, input, weight and bias gradients of sum(conv * r) for a fixed random r, computed
    /// with this module or with burn's conv3d.
    fn grads(fast: bool, dims: [usize; 5], o: usize, k: usize, padding: usize, seed: u64) -> [Vec<f32>; 4] {
        use rand::{Rng, SeedableRng};
        let device = Device::flex().autodiff();
        // Values from the test's own stream: burn's generator is shared by parallel tests.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut values =
            |n: usize, scale: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(-scale..scale)).collect() };
        let [b, c, d, h, w] = dims;
        let x: Tensor<5> =
            Tensor::from_data(TensorData::new(values(b * c * d * h * w, 1.0), dims), &device).require_grad();
        let wt: Tensor<5> =
            Tensor::from_data(TensorData::new(values(o * c * k * k * k, 0.5), [o, c, k, k, k]), &device).require_grad();
        let bias: Tensor<1> = Tensor::from_data(TensorData::new(values(o, 1.0), [o]), &device).require_grad();
        if fast {
            assert!(flex_tracked(&x, &wt, padding).is_some(), "Flex autodiff tensors take the fast path");
        }
        let out = if fast {
            conv3d_stride1(x.clone(), wt.clone(), Some(bias.clone()), padding)
        } else {
            conv3d(x.clone(), wt.clone(), Some(bias.clone()), options(padding))
        };
        let shape = out.dims();
        let r: Tensor<5> = Tensor::from_data(TensorData::new(values(shape.iter().product(), 1.0), shape), &device);
        let loss = (out * r).sum();
        let value: Vec<f32> = loss.clone().into_data().try_to_vec().unwrap();
        let g = loss.backward();
        let flat = |t: Option<Tensor<5>>| t.expect("a gradient").into_data().try_to_vec::<f32>().unwrap();
        [
            value,
            flat(x.grad(&g)),
            flat(wt.grad(&g)),
            bias.grad(&g).expect("a gradient").into_data().try_to_vec::<f32>().unwrap(),
        ]
    }

    fn assert_close(a: &[f32], b: &[f32], what: &str) {
        assert_eq!(a.len(), b.len(), "{what}");
        let scale = b.iter().fold(1f32, |m, v| m.max(v.abs()));
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!((x - y).abs() <= 1e-4 * scale, "{what}[{i}]: {x} against burn's {y}");
        }
    }

    #[test]
    fn gradients_match_burns_conv3d_for_same_and_valid_padding() {
        // The U-Net's 3^3 "same" convolutions, level 0's 5^3 correlation, a finer level's
        // unpadded one; a batch of 2, a non-cubic grid and grids as small as the kernel, so
        // that every output cell's window reaches a border.
        let cases = [
            ([1, 3, 6, 6, 6], 4, 3, 1),
            ([2, 2, 5, 4, 7], 3, 3, 1),
            ([1, 2, 6, 6, 6], 3, 5, 2),
            ([1, 3, 7, 7, 7], 2, 5, 0),
            ([1, 1, 3, 3, 3], 2, 3, 0),
            ([1, 2, 3, 3, 3], 1, 3, 2),
        ];
        for (i, (dims, o, k, padding)) in cases.into_iter().enumerate() {
            let fast = grads(true, dims, o, k, padding, 10 + i as u64);
            let burn = grads(false, dims, o, k, padding, 10 + i as u64);
            for (what, (a, b)) in ["loss", "x", "weight", "bias"].iter().zip(fast.iter().zip(&burn)) {
                assert_close(a, b, &format!("case {i} {dims:?} k {k} p {padding}: {what}"));
            }
        }
    }

    #[test]
    fn without_autodiff_it_is_burns_conv3d() {
        let device = Device::flex();
        let x: Tensor<5> = Tensor::random([1, 2, 5, 5, 5], Distribution::Normal(0.0, 1.0), &device);
        let w: Tensor<5> = Tensor::random([3, 2, 3, 3, 3], Distribution::Normal(0.0, 1.0), &device);
        assert!(flex_tracked(&x, &w, 1).is_none(), "plain Flex tensors take burn's conv3d");
        let a: Vec<f32> = conv3d_stride1(x.clone(), w.clone(), None, 1).into_data().try_to_vec().unwrap();
        let b: Vec<f32> = conv3d(x, w, None, options(1)).into_data().try_to_vec().unwrap();
        assert_eq!(a, b);
    }
}
