//! Stride-1 3D convolutions whose forward and backward passes are fast on the Flex CPU backend.
//!
//! burn 0.22's default conv3d backward computes the input gradient with `conv_transpose3d` and the
//! weight gradient as a convolution whose kernel is the whole output gradient; on Flex both take
//! several times the forward pass (at 16 channels on 24^3: forward 4.5 ms, input gradient 11 ms,
//! weight gradient 25 ms, measured on this project's 2-core machine). For stride 1 the input
//! gradient is a forward convolution of the output gradient with the flipped, transposed kernel,
//! and the weight gradient is one matrix product of the output gradient with the input's im2col
//! matrix. This module registers that backward pass with burn's autodiff for Flex, and computes
//! the forward convolutions (the layer's, and the input gradient's) in cache-sized tiles of its
//! own ([`forward`]), for inference too. Tensors on other backends (wgpu, cuda) take burn's own
//! conv3d, so results and gradients mean the same everywhere; only the time differs.

use crate::direct_conv;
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
use harness::bench::{repeat_times, Timings};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The autodiff backend that `Device::flex().autodiff()` runs (no gradient checkpointing).
pub(crate) type FlexAutodiff = Autodiff<Flex, NoCheckpointing>;

/// `conv3d` with stride 1, dilation 1, one group and `padding` cells of zeros on every side.
pub fn conv3d_stride1(x: Tensor<5>, weight: Tensor<5>, bias: Option<Tensor<1>>, padding: usize) -> Tensor<5> {
    let [_, c, kd, kh, kw] = weight.dims();
    assert_eq!(x.dims()[1], c, "conv3d_stride1: the input has {} channels, the weight {c}", x.dims()[1]);
    assert!(padding < kd.min(kh).min(kw), "padding {padding} for a {kd}x{kh}x{kw} kernel");
    let out = match flex_tracked(&x, &weight, padding).or_else(|| flex_plain(&x, &weight, padding)) {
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
            let out = forward(&xp, &wp, padding);
            prep.finish((xp, wp, padding), out)
        }
        OpsKind::UnTracked(prep) => prep.finish(forward(x.primitive(), w.primitive(), padding)),
    };
    Some(Tensor::from_primitive::<FlexAutodiff>(out))
}

/// The convolution (without bias) of plain Flex tensors (inference), or `None` for others.
fn flex_plain(x: &Tensor<5>, weight: &Tensor<5>, padding: usize) -> Option<Tensor<5>> {
    let x = x.clone().try_into_primitive::<Flex>().ok()?;
    let w = weight.clone().try_into_primitive::<Flex>().ok()?;
    Some(Tensor::from_primitive::<Flex>(forward(&x, &w, padding)))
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
            grads.register::<Flex>(node.id, input_grad(grad, &w, padding, x.shape().dims::<5>()));
        }
    }
}

/// The tensor's values in row-major order: borrowed when it is contiguous already (the usual
/// case on this path), copied only when it is a strided view.
pub(crate) fn contiguous(t: &FlexTensor) -> std::borrow::Cow<'_, [f32]> {
    match t.as_slice::<f32>() {
        Some(s) => std::borrow::Cow::Borrowed(s),
        None => std::borrow::Cow::Owned(
            t.to_contiguous().as_slice::<f32>().expect("contiguous f32 after to_contiguous").to_vec(),
        ),
    }
}

/// d loss / d x: the output gradient convolved (stride 1) with the kernel flipped on every axis
/// and its input and output channels swapped, padded by k - 1 - padding.
fn input_grad(grad: FlexTensor, w: &FlexTensor, padding: usize, x_dims: [usize; 5]) -> FlexTensor {
    let [o, c, kd, kh, kw] = w.shape().dims::<5>();
    let [_, _, od, oh, ow] = grad.shape().dims::<5>();
    let [b, _, d, h, wd] = x_dims;
    if b * c * d * h * wd == 0 {
        return FlexTensor::from_data(TensorData::new(Vec::<f32>::new(), x_dims));
    }
    // A valid convolution with a large kernel (the finer levels' window correlations: 6^3
    // scores from a 22^3 region) has far fewer output cells than input cells; there the flipped
    // kernel would slide over a gradient that is mostly padding, and scattering each output
    // cell's contribution (col2im) does the same arithmetic as the forward pass instead.
    let k = kd * kh * kw;
    // Level 0's correlation (72 rotations from 16 features) has far more output channels than
    // input channels: the flipped kernel's im2col block would hold O x taps rows per cell where
    // scattering computes C x taps, and its product would have only C rows. The direct kernels
    // read no im2col block: where they take the flipped convolution, it is the faster (5.6 ms
    // scattered against about 4 for level 0 in the cpu-small step).
    let cubic = kd == kh && kh == kw && padding < kd;
    let direct = cubic && direct_conv::forward_applies([b, o, od, oh, ow], [c, o, kd, kh, kw], kd - 1 - padding);
    if d * h * wd > 2 * od * oh * ow || (o >= 2 * c && k >= 64 && !direct) {
        return input_grad_scattered(&grad, w, padding, x_dims);
    }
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
    if kd == kh && kh == kw {
        forward(&grad, &wt, kd - 1 - padding)
    } else {
        let pads = [kd - 1 - padding, kh - 1 - padding, kw - 1 - padding];
        Flex::conv3d(grad, wt, None, ConvOptions::new([1, 1, 1], pads, [1, 1, 1], 1))
    }
}

/// d loss / d x by scattering: per batch item and input channel c, the columns
/// [kd * kh * kw, cells] = w[:, c]^T [taps, O] x grad [O, cells], each column added back onto
/// the input cells its output cell read (col2im). Channels run in parallel: each owns its part
/// of the result.
fn input_grad_scattered(grad: &FlexTensor, w: &FlexTensor, padding: usize, x_dims: [usize; 5]) -> FlexTensor {
    let [b, c, d, h, wd] = x_dims;
    let [o, _, kd, kh, kw] = w.shape().dims::<5>();
    let [_, _, od, oh, ow] = grad.shape().dims::<5>();
    let taps = kd * kh * kw;
    let cells = od * oh * ow;
    let volume = d * h * wd;
    let gs = contiguous(grad);
    let ws = contiguous(w);
    let mut dx = vec![0f32; b * c * volume];
    dx.par_chunks_mut(volume).enumerate().for_each(|(bc, out)| {
        let (bi, ci) = (bc / c, bc % c);
        let g = &gs[bi * o * cells..(bi + 1) * o * cells];
        TILE.with_borrow_mut(|cols| {
            cols.resize(taps * cells, 0.0);
            // cols [taps, cells] = W_c^T [taps, O] x g [O, cells], where W_c^T (t, j) is
            // w[j, ci, t] at j * c * taps + ci * taps + t.
            // SAFETY: cols holds taps x cells floats (row stride cells); lhs reads
            // ws[ci * taps + t + j * c * taps] for t < taps, j < O, inside w; rhs is g, O x
            // cells with row stride cells.
            unsafe {
                matmul(
                    [taps, cells, o],
                    View::new(cols.as_mut_ptr(), 1, cells),
                    false,
                    View::new(ws.as_ptr().add(ci * taps), c * taps, 1),
                    View::new(g.as_ptr(), 1, cells),
                );
            }
            for (t, row) in cols[..taps * cells].chunks(cells).enumerate() {
                let (a, bb, e) = (t / (kh * kw), (t / kw) % kh, t % kw);
                // Output columns xx whose input column xx + e - p lies in 0..wd.
                let lo = padding.saturating_sub(e).min(ow);
                let hi = (wd + padding).saturating_sub(e).min(ow).max(lo);
                for z in 0..od {
                    let sz = (z + a) as isize - padding as isize;
                    if sz < 0 || sz >= d as isize {
                        continue;
                    }
                    for y in 0..oh {
                        let sy = (y + bb) as isize - padding as isize;
                        if sy < 0 || sy >= h as isize {
                            continue;
                        }
                        let line = &row[(z * oh + y) * ow..(z * oh + y + 1) * ow];
                        let start = (sz as usize * h + sy as usize) * wd + lo + e - padding;
                        for (acc, v) in out[start..start + (hi - lo)].iter_mut().zip(&line[lo..hi]) {
                            *acc += v;
                        }
                    }
                }
            }
        });
    });
    FlexTensor::from_data(TensorData::new(dx, [b, c, d, h, wd]))
}

/// Tiles whose weight-gradient products one rayon task sums before the tasks' sums are added.
const TILES_PER_GROUP: usize = 4;
/// Fewest tiles (and weight-gradient groups) one convolution is cut into where it has lines
/// enough: a constant, not the thread count, so that the sums' order never depends on the
/// machine.
const MIN_TILES: usize = 8;

/// Output cells per tile of the forward convolution: the tile's im2col block (kernel taps x
/// cells) and its output stay in a core's cache, where one block for a whole grid would not.
const TILE_CELLS: usize = 512;
/// Most floats in one tile's im2col block, for wide layers (27 x 256 channels at the paper's
/// scale), so a tile never needs more than 4 MB.
const TILE_FLOATS: usize = 1 << 20;

/// The stride-1 convolution of x [B, C, D, H, W] with w [O, C, kd, kh, kw] and `padding` zeros
/// on every side, computed in tiles of whole output lines: each tile writes its im2col block
/// into a buffer its thread reuses, and one matrix product puts its outputs straight into the
/// result, channel-major. Flex's own conv3d converts the whole input to channels-last on one
/// thread, allocates every tile's block and product, and scatters each product into place;
/// at this project's sizes those copies took as long as the arithmetic.
fn forward(x: &FlexTensor, w: &FlexTensor, padding: usize) -> FlexTensor {
    let [b, c, d, h, wd] = x.shape().dims::<5>();
    let [o, wc, kd, kh, kw] = w.shape().dims::<5>();
    assert_eq!(wc, c, "conv3d: the input has {c} channels, the weight {wc}");
    let [d2, h2, w2] = [d, h, wd].map(|n| n + 2 * padding);
    // An input without cells gives zeros (burn's shape: the padding's cells, if the kernel fits
    // them); otherwise the kernel must fit the padded grid.
    let empty = d * h * wd == 0;
    assert!(
        empty || (d2 >= kd && h2 >= kh && w2 >= kw),
        "conv3d: a {kd}x{kh}x{kw} kernel over {d2}x{h2}x{w2} padded cells"
    );
    let [od, oh, ow] = [(d2, kd), (h2, kh), (w2, kw)].map(|(n, k)| (n + 1).saturating_sub(k));
    if empty || od * oh * ow == 0 || o == 0 || c == 0 {
        return FlexTensor::from_data(TensorData::new(vec![0f32; b * o * od * oh * ow], [b, o, od, oh, ow]));
    }
    let xs = contiguous(x);
    let ws = contiguous(w);
    let values = direct_conv::forward(&xs, [b, c, d, h, wd], &ws, [o, c, kd, kh, kw], padding)
        .unwrap_or_else(|| forward_im2col(&xs, [b, c, d, h, wd], &ws, [o, c, kd, kh, kw], padding));
    FlexTensor::from_data(TensorData::new(values, [b, o, od, oh, ow]))
}

/// [`forward`]'s values through im2col blocks and matrix products, for any shape whose output
/// has cells.
fn forward_im2col(
    xs: &[f32],
    [b, c, d, h, wd]: [usize; 5],
    ws: &[f32],
    [o, _, kd, kh, kw]: [usize; 5],
    padding: usize,
) -> Vec<f32> {
    let [od, oh, ow] = [(d, kd), (h, kh), (wd, kw)].map(|(n, k)| n + 2 * padding + 1 - k);
    let (cells, rows) = (od * oh * ow, c * kd * kh * kw);
    let total = b * o * cells;
    let tiles = LineTiles::new(rows, [od, oh, ow]);
    // Not zeroed first: the tiles overwrite every value (a memset of the whole output on the
    // calling thread took a tenth of its serial time in a profile of the training step).
    let mut out: Vec<f32> = Vec::with_capacity(total);
    let dst = SendPtr(out.as_mut_ptr());
    (0..b * tiles.per_item).into_par_iter().for_each(|tile| {
        let (bi, l0, n) = tiles.get(tile);
        let xb = &xs[bi * c * d * h * wd..(bi + 1) * c * d * h * wd];
        tiles.with_columns(tile, xb, [d, h, wd], [kd, kh, kw], padding, |cols| {
            // out[bi, :, l0 * ow .. l1 * ow] = w [O, rows] x cols [rows, n].
            // SAFETY: the destination block, o rows of n floats at a stride of `cells` from
            // bi * o * cells + l0 * ow, lies inside `out` and is this tile's alone (tiles cover
            // disjoint line ranges of one batch item); lhs is the O x rows weight (row stride
            // rows) and rhs the rows x n block just written (row stride n).
            unsafe {
                matmul(
                    [o, n, rows],
                    View::new(dst.get().add(bi * o * cells + l0 * ow), 1, cells),
                    false,
                    View::new(ws.as_ptr(), 1, rows),
                    View::new(cols.as_ptr(), 1, n),
                );
            }
        });
    });
    // SAFETY: the tiles cover every output line of every batch item, and each tile's product
    // wrote all o channels of its lines (`matmul` without `accumulate` never reads dst), so
    // all `total` values are initialised.
    unsafe { out.set_len(total) };
    out
}

/// One U-Net layer's forward convolution, timed through the direct kernels and through im2col
/// blocks: 3^3, 16 to 16 channels, "same", a batch of 4 on 24^3 (cpu-small's key network at its
/// finest stage). The timings and the layer's multiply-adds, or `None` where the direct kernels
/// do not run on this CPU.
pub fn layer_timings(repeats: usize) -> Option<(Timings, Timings, f64)> {
    let x_dims = [4, 16, 24, 24, 24];
    let w_dims = [16, 16, 3, 3, 3];
    let n: usize = x_dims.iter().product();
    let x: Vec<f32> = (0..n).map(|i| (i % 7) as f32 * 0.1 - 0.3).collect();
    let w: Vec<f32> = (0..w_dims.iter().product::<usize>()).map(|i| (i % 5) as f32 * 0.1 - 0.2).collect();
    direct_conv::forward(&x, x_dims, &w, w_dims, 1)?;
    let direct = repeat_times(repeats, |_| {
        std::hint::black_box(direct_conv::forward(&x, x_dims, &w, w_dims, 1));
    });
    forward_im2col(&x, x_dims, &w, w_dims, 1);
    let im2col = repeat_times(repeats, |_| {
        std::hint::black_box(forward_im2col(&x, x_dims, &w, w_dims, 1));
    });
    Some((direct, im2col, (n * 16 * 27) as f64))
}

/// The weight gradients of cpu-small's two correlations for one sample, through the direct
/// kernels and through im2col: level 0 (72 rotations of 5^3 kernels over a 12^3 grid, "same")
/// and level 1 (36 rotations of 9^3 kernels over a 14^3 window, 6^3 scores). Each: a label,
/// both timings and the multiply-adds. `None` where the CPU lacks the kernels.
pub fn correlation_grad_timings(repeats: usize) -> Option<Vec<(&'static str, Timings, Timings, f64)>> {
    let shapes = [
        ("level 0, 72 x 16 x 5^3 over 12^3", [1, 16, 12, 12, 12], [72, 16, 5, 5, 5], 2),
        ("level 1, 36 x 16 x 9^3 over 14^3", [1, 16, 14, 14, 14], [36, 16, 9, 9, 9], 0),
    ];
    let mut rows = Vec::new();
    for (label, x_dims, w_dims, padding) in shapes {
        let [b, c, d, h, wd] = x_dims;
        let [o, _, k, _, _] = w_dims;
        let out = d + 2 * padding + 1 - k;
        let x: Vec<f32> = (0..b * c * d * h * wd).map(|i| (i % 7) as f32 * 0.1 - 0.3).collect();
        let g: Vec<f32> = (0..b * o * out * out * out).map(|i| (i % 5) as f32 * 0.1 - 0.2).collect();
        // The untimed first call also says whether the CPU has the kernels.
        direct_conv::weight_grad(&x, x_dims, &g, w_dims, padding)?;
        let direct = repeat_times(repeats, |_| {
            std::hint::black_box(direct_conv::weight_grad(&x, x_dims, &g, w_dims, padding));
        });
        // Untimed first, as the direct kernels were.
        weight_grad_im2col(&x, x_dims, &g, [o, out, out, out], w_dims, padding);
        let im2col = repeat_times(repeats, |_| {
            std::hint::black_box(weight_grad_im2col(&x, x_dims, &g, [o, out, out, out], w_dims, padding));
        });
        rows.push((label, direct, im2col, (b * o * out * out * out * c * k * k * k) as f64));
    }
    Some(rows)
}

/// How [`forward`] and [`weight_grad`] cut each batch item's output into tiles of whole
/// output lines (line l is output depth l / oh, row l % oh), about `TILE_CELLS` cells each.
struct LineTiles {
    /// Output lines per tile, and tiles per batch item.
    lines_per_tile: usize,
    per_item: usize,
    /// Output cells per side (depth, rows, columns).
    out: [usize; 3],
    /// im2col rows: input channels times kernel taps.
    rows: usize,
}

impl LineTiles {
    fn new(rows: usize, out: [usize; 3]) -> Self {
        let [od, oh, ow] = out;
        let cells_per_tile = TILE_CELLS.min(TILE_FLOATS / rows.max(1)).max(ow);
        // At least MIN_TILES tiles where there are lines enough, so that a correlation of one
        // sample's small grid (6^3 or 12^3 scores from thousands of im2col rows) keeps every
        // core busy.
        let lines_per_tile = (cells_per_tile / ow.max(1)).min((od * oh).div_ceil(MIN_TILES)).max(1);
        Self { lines_per_tile, per_item: (od * oh).div_ceil(lines_per_tile), out, rows }
    }

    /// Tile `tile`'s lines: (first, end).
    fn lines(&self, tile: usize) -> (usize, usize) {
        let l0 = (tile % self.per_item) * self.lines_per_tile;
        (l0, (l0 + self.lines_per_tile).min(self.out[0] * self.out[1]))
    }

    /// Tile `tile`'s batch item, first line and number of cells.
    fn get(&self, tile: usize) -> (usize, usize, usize) {
        let (l0, l1) = self.lines(tile);
        (tile / self.per_item, l0, (l1 - l0) * self.out[2])
    }

    /// `f` on tile `tile`'s im2col block [rows, cells] of batch item `xb` (its input
    /// [C, D, H, W]), written into this thread's reused buffer.
    fn with_columns<R>(
        &self,
        tile: usize,
        xb: &[f32],
        dims: [usize; 3],
        kernel: [usize; 3],
        padding: usize,
        f: impl FnOnce(&[f32]) -> R,
    ) -> R {
        let (l0, l1) = self.lines(tile);
        let [_, oh, ow] = self.out;
        let len = self.rows * (l1 - l0) * ow;
        TILE.with_borrow_mut(|cols| {
            // Every element is written by im2col_lines.
            cols.resize(len, 0.0);
            im2col_lines(&mut cols[..len], xb, dims, kernel, [l0, l1, oh, ow], padding);
            f(&cols[..len])
        })
    }
}

/// A matrix for [`matmul`]: its first element, and the steps between neighbours along a row
/// (column stride) and down a column (row stride), in elements.
#[derive(Clone, Copy)]
struct View<P> {
    ptr: P,
    col_stride: isize,
    row_stride: isize,
}

impl<P> View<P> {
    fn new(ptr: P, col_stride: usize, row_stride: usize) -> Self {
        Self { ptr, col_stride: col_stride as isize, row_stride: row_stride as isize }
    }
}

/// Multiply-adds of every [`matmul`] since the process started, and the time the calling
/// threads spent in them (summed over threads): `kt bench policy` reads what one SGD step adds,
/// to tell the products' own rate from the time the rest of the step takes.
static PRODUCT_MACS: AtomicU64 = AtomicU64::new(0);
static PRODUCT_NANOS: AtomicU64 = AtomicU64::new(0);

/// The convolutions' matrix products so far: multiply-adds, and thread-seconds spent in them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProductWork {
    pub multiply_adds: u64,
    pub thread_seconds: f64,
}

impl ProductWork {
    /// What was added between `earlier` and `self`.
    pub fn since(self, earlier: ProductWork) -> ProductWork {
        ProductWork {
            multiply_adds: self.multiply_adds - earlier.multiply_adds,
            thread_seconds: self.thread_seconds - earlier.thread_seconds,
        }
    }
}

/// The running totals of this module's matrix products (forward convolutions, both gradients,
/// the correlations: every Flex convolution of the model goes through them).
pub fn product_work() -> ProductWork {
    ProductWork {
        multiply_adds: PRODUCT_MACS.load(Ordering::Relaxed),
        thread_seconds: PRODUCT_NANOS.load(Ordering::Relaxed) as f64 * 1e-9,
    }
}

/// Adds `multiply_adds` done in `elapsed` on the calling thread to the running totals.
pub(crate) fn count_products(multiply_adds: u64, elapsed: std::time::Duration) {
    PRODUCT_NANOS.fetch_add(elapsed.as_nanos() as u64, Ordering::Relaxed);
    PRODUCT_MACS.fetch_add(multiply_adds, Ordering::Relaxed);
}

/// dst [m, n] = lhs [m, k] x rhs [k, n], added to dst's values when `accumulate`; on the calling
/// thread alone (every caller already runs one rayon task per tile or channel).
///
/// # Safety
/// Each view must address its whole matrix inside one live allocation, and dst must overlap
/// neither operand.
unsafe fn matmul(
    [m, n, k]: [usize; 3],
    dst: View<*mut f32>,
    accumulate: bool,
    lhs: View<*const f32>,
    rhs: View<*const f32>,
) {
    // A product here is a tile of hundreds of cells (microseconds or more): two relaxed
    // atomic adds and a clock read beside it cost nothing measurable.
    let start = Instant::now();
    gemm::gemm(
        m,
        n,
        k,
        dst.ptr,
        dst.col_stride,
        dst.row_stride,
        accumulate,
        lhs.ptr,
        lhs.col_stride,
        lhs.row_stride,
        rhs.ptr,
        rhs.col_stride,
        rhs.row_stride,
        1.0,
        1.0,
        false,
        false,
        false,
        gemm::Parallelism::None,
    );
    count_products((m * n * k) as u64, start.elapsed());
}

/// A pointer shared by parallel tasks (the tiles of [`forward`], the direct kernels' planes),
/// which write disjoint parts of one buffer.
#[derive(Clone, Copy)]
pub(crate) struct SendPtr(pub(crate) *mut f32);
// SAFETY: only used for writes to disjoint regions, each by one task, while the buffer lives.
unsafe impl Send for SendPtr {}
unsafe impl Sync for SendPtr {}

impl SendPtr {
    pub(crate) fn get(self) -> *mut f32 {
        self.0
    }
}

/// The im2col rows of output lines l0..l1 (line l is output depth l / oh, row l % oh) of one
/// batch item: row (ci, a, bb, e), column (l - l0, xx) holds x[ci, z + a - p, y + bb - p,
/// xx + e - p], zero outside the grid.
///
/// With "same" padding (kw = 2p + 1) an output line is as long as an input line, so the
/// lines of one depth that read inside the grid are one contiguous run of the input, shifted
/// by e - p: one copy per run, then the (at most p) cells at each line's ends that fell off
/// the line are zeroed. Other paddings copy line by line.
fn im2col_lines(
    cols: &mut [f32],
    x: &[f32],
    [d, h, w]: [usize; 3],
    [kd, kh, kw]: [usize; 3],
    [l0, l1, oh, ow]: [usize; 4],
    p: usize,
) {
    let n = (l1 - l0) * ow;
    let same = kw == 2 * p + 1;
    // The tile's lines grouped by output depth: (first line, end line, depth).
    let mut depths = Vec::with_capacity(4);
    let mut l = l0;
    while l < l1 {
        let z = l / oh;
        let end = ((z + 1) * oh).min(l1);
        depths.push((l, end, z));
        l = end;
    }
    let mut rows = cols.chunks_mut(n);
    for ci in 0..x.len() / (d * h * w) {
        for a in 0..kd {
            for bb in 0..kh {
                for e in 0..kw {
                    let row = rows.next().expect("one row per channel and tap");
                    // Output columns xx whose input column xx + e - p lies in 0..w.
                    let lo = p.saturating_sub(e).min(ow);
                    let hi = (w + p).saturating_sub(e).min(ow).max(lo);
                    for &(l, end, z) in &depths {
                        let block = &mut row[(l - l0) * ow..(end - l0) * ow];
                        let sz = (z + a) as isize - p as isize;
                        if sz < 0 || sz >= d as isize {
                            block.fill(0.0);
                            continue;
                        }
                        // Lines y whose input row y + bb - p lies in 0..h.
                        let (y0, y1) = (l - z * oh, end - z * oh);
                        let v0 = p.saturating_sub(bb).clamp(y0, y1);
                        let v1 = (h + p).saturating_sub(bb).clamp(v0, y1);
                        block[..(v0 - y0) * ow].fill(0.0);
                        block[(v1 - y0) * ow..].fill(0.0);
                        let valid = &mut block[(v0 - y0) * ow..(v1 - y0) * ow];
                        if valid.is_empty() {
                            continue;
                        }
                        let plane = (ci * d + sz as usize) * h;
                        if same {
                            // valid[i] = x[first + i + e - p] for the whole run; the copy is
                            // clipped to the data, and what it clipped is a line end, zeroed
                            // below.
                            let first = ((plane + v0 + bb - p) * w) as isize + e as isize - p as isize;
                            let from = first.max(0) as usize;
                            let skip = (from as isize - first) as usize;
                            // Saturating: on a grid narrower than the padding the shifted run
                            // can start past the block or end before it begins.
                            let len = valid.len().saturating_sub(skip).min(x.len().saturating_sub(from));
                            if len > 0 {
                                valid[skip..skip + len].copy_from_slice(&x[from..from + len]);
                            }
                            if lo > 0 || hi < ow {
                                for line in valid.chunks_mut(ow) {
                                    line[..lo].fill(0.0);
                                    line[hi..].fill(0.0);
                                }
                            }
                        } else {
                            for (i, line) in valid.chunks_mut(ow).enumerate() {
                                let src = (plane + v0 + i + bb - p) * w;
                                line[..lo].fill(0.0);
                                line[hi..].fill(0.0);
                                let start = src + lo + e - p;
                                line[lo..hi].copy_from_slice(&x[start..start + (hi - lo)]);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// d loss / d w [O, C, kd, kh, kw]: over every batch item and tile of output lines (as in
/// [`forward`]), the tile's im2col block [C * kd * kh * kw, cells] times the transposed output
/// gradient [cells, O], accumulated into the transposed weight gradient. Each rayon task sums
/// its tiles into a partial gradient of its own; the partials are added at the end.
fn weight_grad(x: &FlexTensor, grad: &FlexTensor, w_dims: &[usize; 5], padding: usize) -> FlexTensor {
    let [b, c, d, h, wd] = x.shape().dims::<5>();
    let [_, o, od, oh, ow] = grad.shape().dims::<5>();
    let [_, _, kd, kh, kw] = *w_dims;
    let rows = c * kd * kh * kw;
    let cells = od * oh * ow;
    // An input without cells reads only padding: a zero gradient.
    if cells == 0 || rows == 0 || o == 0 || b * d * h * wd == 0 {
        return FlexTensor::from_data(TensorData::new(vec![0f32; o * rows], *w_dims));
    }
    let xs = contiguous(x);
    let gs = contiguous(grad);
    let dw = direct_conv::weight_grad(&xs, [b, c, d, h, wd], &gs, *w_dims, padding)
        .unwrap_or_else(|| weight_grad_im2col(&xs, [b, c, d, h, wd], &gs, [o, od, oh, ow], *w_dims, padding));
    FlexTensor::from_data(TensorData::new(dw, *w_dims))
}

/// [`weight_grad`]'s values through im2col blocks and matrix products, for any shape whose
/// output and input have cells: x [b, c, d, h, wd], the output gradient [b, o, od, oh, ow].
fn weight_grad_im2col(
    xs: &[f32],
    [b, c, d, h, wd]: [usize; 5],
    gs: &[f32],
    [o, od, oh, ow]: [usize; 4],
    w_dims: [usize; 5],
    padding: usize,
) -> Vec<f32> {
    let [_, _, kd, kh, kw] = w_dims;
    let rows = c * kd * kh * kw;
    let cells = od * oh * ow;
    let tiles = LineTiles::new(rows, [od, oh, ow]);
    // dw^T [rows, O], column j holding output channel j's gradient. The tiles are summed in
    // fixed groups, each in tile order, and the groups' sums in group order: the additions
    // happen in the same order whatever the thread count and however rayon splits the work, so
    // a run is reproducible to the bit (a resumed run equals one that never stopped).
    let total = b * tiles.per_item;
    // Fewer tiles per group when there are few tiles, so there are groups for every core; the
    // group size depends on the shapes alone.
    let per_group = (total / MIN_TILES).clamp(1, TILES_PER_GROUP);
    let groups: Vec<Vec<f32>> = (0..total.div_ceil(per_group))
        .into_par_iter()
        .map(|g| {
            let mut acc = vec![0f32; rows * o];
            for tile in g * per_group..((g + 1) * per_group).min(total) {
                let (bi, l0, n) = tiles.get(tile);
                let xb = &xs[bi * c * d * h * wd..(bi + 1) * c * d * h * wd];
                let gb = &gs[bi * o * cells..(bi + 1) * o * cells];
                tiles.with_columns(tile, xb, [d, h, wd], [kd, kh, kw], padding, |cols| {
                    // acc [rows, O] += cols [rows, n] x g^T [n, O], where g^T's column j is the
                    // output gradient of channel j over this tile's cells.
                    // SAFETY: acc is rows x O (row stride 1, column stride rows); lhs is the
                    // rows x n block just written (row stride n); rhs reads gb[j * cells +
                    // l0 * ow + t] for j < O, t < n, inside gb since l0 * ow + n <= cells.
                    unsafe {
                        matmul(
                            [rows, o, n],
                            View::new(acc.as_mut_ptr(), rows, 1),
                            true,
                            View::new(cols.as_ptr(), 1, n),
                            View::new(gb.as_ptr().add(l0 * ow), cells, 1),
                        );
                    }
                });
            }
            acc
        })
        .collect();
    let mut dw_t = vec![0f32; rows * o];
    for group in &groups {
        dw_t.iter_mut().zip(group).for_each(|(x, y)| *x += y);
    }
    // Stored [rows, O] with the row index fastest: element (r, j) at j * rows + r, which is
    // w's own layout [O, C, kd, kh, kw].
    dw_t
}

thread_local! {
    /// The im2col block of the last tile (forward or weight gradient) on this thread, reused.
    static TILE: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::{Device, Distribution};

    /// Loss, input, weight and bias gradients of sum(conv * r) for a fixed random r, computed
    /// with this module or with burn's conv3d.
    fn grads(fast: bool, dims: [usize; 5], o: usize, k: usize, padding: usize, seed: u64) -> [Vec<f32>; 5] {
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
        let out_values = out.clone();
        let r: Tensor<5> = Tensor::from_data(TensorData::new(values(shape.iter().product(), 1.0), shape), &device);
        let loss = (out * r).sum();
        let value: Vec<f32> = loss.clone().into_data().try_to_vec().unwrap();
        let g = loss.backward();
        let flat = |t: Option<Tensor<5>>| t.expect("a gradient").into_data().try_to_vec::<f32>().unwrap();
        [
            flat(Some(out_values)),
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
            // Tiles of whole output lines: a grid of more lines than one tile holds (so tiles
            // end mid-slice, and in the second batch item), and the pointwise 1^3 heads.
            ([2, 3, 9, 40, 30], 2, 3, 1),
            ([2, 4, 5, 6, 7], 3, 1, 0),
            // The input gradient by scattering (far fewer output cells than input cells), with
            // padding on a non-cubic grid and a batch of 2.
            ([2, 3, 10, 9, 8], 2, 5, 1),
            // ... and with "same" padding where there are more output channels than input
            // channels (level 0's correlation), on one batch item of few lines, so that the
            // forward and weight-gradient tiles are cut to MIN_TILES short ones.
            ([1, 2, 6, 5, 7], 5, 5, 2),
            // Long lines with 3^3 and 5^3 kernels, a batch of 2 and tiles ending mid-slice.
            ([2, 3, 4, 30, 17], 4, 3, 1),
            ([1, 2, 3, 5, 33], 3, 5, 2),
        ];
        // ... and the shapes that take the direct kernels (on a CPU with AVX2 and FMA), the
        // weight gradient's alone among them.
        let direct = crate::direct_conv::tests::DIRECT_SHAPES;
        let weight_grad_only = crate::direct_conv::tests::WEIGHT_GRAD_SHAPES;
        for (i, (dims, o, k, padding)) in cases.into_iter().chain(direct).chain(weight_grad_only).enumerate() {
            let fast = grads(true, dims, o, k, padding, 10 + i as u64);
            let burn = grads(false, dims, o, k, padding, 10 + i as u64);
            for (what, (a, b)) in ["output", "loss", "x", "weight", "bias"].iter().zip(fast.iter().zip(&burn)) {
                assert_close(a, b, &format!("case {i} {dims:?} k {k} p {padding}: {what}"));
            }
        }
    }

    #[test]
    fn an_input_without_cells_gives_burns_shape_and_a_zero_weight_gradient() {
        // Padding 2 around a grid of depth 0, a 3^3 kernel: burn's output has 2 planes of the
        // padding's cells, the bias alone.
        let [fast, burn] = [true, false].map(|fast| grads(fast, [1, 2, 0, 4, 4], 8, 3, 2, 3));
        assert_eq!(fast[0].len(), 8 * 2 * 6 * 6, "output values");
        for (what, (a, b)) in ["output", "loss", "x", "weight", "bias"].iter().zip(fast.iter().zip(&burn)) {
            assert_close(a, b, what);
        }
        assert!(fast[2].is_empty(), "no input cells, no input gradient");
        assert!(fast[3].iter().all(|v| *v == 0.0), "only padding was read: a zero weight gradient");
    }

    #[test]
    fn without_autodiff_it_gives_burns_conv3d() {
        let device = Device::flex();
        let x: Tensor<5> = Tensor::random([2, 2, 5, 6, 5], Distribution::Normal(0.0, 1.0), &device);
        let w: Tensor<5> = Tensor::random([3, 2, 3, 3, 3], Distribution::Normal(0.0, 1.0), &device);
        assert!(flex_tracked(&x, &w, 1).is_none(), "plain Flex tensors are not tracked");
        assert!(flex_plain(&x, &w, 1).is_some(), "plain Flex tensors take the tiled forward pass");
        for padding in [0, 1, 2] {
            let a: Vec<f32> = conv3d_stride1(x.clone(), w.clone(), None, padding).into_data().try_to_vec().unwrap();
            let b: Vec<f32> = conv3d(x.clone(), w.clone(), None, options(padding)).into_data().try_to_vec().unwrap();
            assert_close(&a, &b, &format!("padding {padding}"));
        }
    }
}
