//! Direct stride-1 3D convolutions on AVX2 + FMA, and on AVX-512 where the CPU has it: the
//! kernels read a zero-padded, channels-last copy of the input grid itself, with no im2col block
//! and no packing.
//!
//! Why: in the cpu-small SGD step the matrix products were half the thread time and most of the
//! other half was copying: im2col blocks (27 times the input for a 3^3 kernel) and gemm's own
//! packing of them (results/speed_policy_products; a three times smaller im2col block only moved
//! the copying into gemm's packing). Here the input is copied once, to channels-last with its
//! padding (about the input's size), and each output block of 6 cells x 16 channels (5 or 4
//! cells on lines that 6 would pad by more; or 12 x 8) keeps its sums in 12 (10, 8) AVX
//! registers while the loop runs over taps and input channels,
//! broadcasting one input value per cell. The weight gradient has two kernels (see
//! `WeightGradOrder`): for the U-Nets' layers on large grids, output channels in vectors and
//! sums per output line; for the correlations (125 or 729 taps, 36 or 72 rotations), input
//! channels in vectors and sums over whole planes, one task per tap, with no partial gradients.
//! On cpu-small's correlations `kt bench policy` measured the second kernel 1.4 (level 0) and
//! 4.6 (level 1) times faster than im2col (results/speed_policy_products).
//!
//! `fast_conv` takes them for the forward pass of a layer, for its input gradient where that is
//! the forward convolution of the output gradient with the flipped kernel (so the layer's input
//! channels must be a multiple of 8), and for its weight gradient where the input channels,
//! padded to a multiple of 8, waste at most a quarter of the work.
//!
//! Where the CPU has AVX-512F, the forward kernel for 16 output channels and the weight
//! gradient's kernels with 16 channels in a vector take 16-lane registers instead (`Lanes`):
//! twice the lanes per instruction and twice the registers, so longer blocks. They sum every
//! value in the AVX2 kernels' order, so the two give the same bits (tested), and a checkpoint
//! trained on either machine is the same.
//!
//! Every sum runs in an order fixed by the shapes alone (the weight gradient's partial sums in
//! fixed groups of planes, added in group order), so results are reproducible to the bit
//! whatever the thread count. Where the CPU lacks AVX2 or FMA, or the shape does not suit (output
//! channels not a multiple of 8, lines so short that whole blocks would waste a quarter of the
//! work), the functions return `None` and the caller takes its im2col path.

use crate::fast_conv::{count_products, SendPtr};
use rayon::prelude::*;
use std::time::Instant;

/// Channels of the channels-last copy are padded to a multiple of this (the weight gradient's
/// channel blocks are 4 or 8 wide).
const CHANNEL_ALIGN: usize = 8;
/// Most partial weight gradients summed at the end: bounds their memory at the paper's widths.
const MAX_GROUPS: usize = 16;

/// Output channels per block (8 or 16). The 16-channel block loads 8 values for 12
/// multiply-adds where the 8-channel one loads 13, and ran twice as fast: it is taken also where
/// o is an odd multiple of 8 from 40 up (level 0's 72 rotations), its last block half zero
/// weights (at most a fifth of the work), which are not written. Level 1's 36 rotations stay on
/// im2col: padded to 48 here, its 9^3 kernels' weights (0.7 MB a block, read once per output
/// line) measured no faster.
fn block_of(o: usize) -> Option<usize> {
    if o % 16 == 0 || (o % 8 == 0 && o >= 40) {
        Some(16)
    } else if o % 8 == 0 {
        Some(8)
    } else {
        None
    }
}

/// Cells per block of 16 output channels, by preference: 6 keeps 12 accumulators; 5 and 4 (10
/// and 8, still enough to hide the FMA latency) fit lines of 13 or 9 cells (the down- and
/// up-sampling layers' 13^3 grids, the query network's 9^3) that 6 would pad by a third or more.
const CELLS_16: [usize; 3] = [6, 5, 4];

/// The cells per block for `ob` output channels along lines of `ow` cells: for 16, the entry of
/// [`CELLS_16`] that pads the line least (the first among equals); for 8, 12.
fn cells_of(ob: usize, ow: usize) -> usize {
    if ob == 8 {
        return 12;
    }
    CELLS_16.into_iter().min_by_key(|n| ow.div_ceil(*n) * n).expect("CELLS_16 is not empty")
}

/// Cells per block of 16 output channels in the AVX-512 kernel, by preference: one 16-lane
/// register per cell, so up to 13 sums fit beside the weights (32 registers). 12 fills lines of
/// 24 and 48, 13 and 9 the 13^3 and 9^3 grids whole.
const CELLS_512: [usize; 8] = [12, 13, 9, 8, 7, 6, 5, 4];

/// Which registers the forward kernel keeps a 16-channel block's sums in. Both sum every output
/// value in the same order (taps, then input channels, one fused multiply-add each, from zero),
/// so they give the same bits; only the cells per block differ.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Lanes {
    /// Two 8-lane AVX2 registers per cell, 4 to 6 cells per block (16 registers in all).
    Avx2,
    /// One 16-lane AVX-512 register per cell, 4 to 13 cells per block (32 registers): half the
    /// instructions, and on a CPU with 512-bit multipliers (AMD Zen 5, Intel since Skylake-SP)
    /// up to twice the multiply-adds per cycle.
    Avx512,
}

impl Lanes {
    /// The widest this CPU runs (AVX2 where it lacks AVX-512F; only called where `available`).
    fn widest() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Lanes::Avx512;
        }
        Lanes::Avx2
    }

    /// Whether this CPU runs these lanes' kernel.
    fn available(self) -> bool {
        match self {
            Lanes::Avx2 => available(),
            #[cfg(target_arch = "x86_64")]
            Lanes::Avx512 => available() && std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            Lanes::Avx512 => false,
        }
    }

    /// The cells per block of `ob` output channels along lines of `ow` cells: the AVX2 choice
    /// ([`cells_of`]) except for 16-channel blocks in AVX-512, the entry of [`CELLS_512`] that
    /// pads the line least (the first among equals). [`CELLS_512`] holds [`CELLS_16`], so it
    /// never pads more than AVX2 does, and [`Shape::new`]'s check holds for both.
    fn cells(self, ob: usize, ow: usize) -> usize {
        match (self, ob) {
            (Lanes::Avx512, 16) => {
                CELLS_512.into_iter().min_by_key(|n| ow.div_ceil(*n) * n).expect("CELLS_512 is not empty")
            }
            _ => cells_of(ob, ow),
        }
    }
}

/// Whether this CPU runs the kernels.
fn available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One convolution's sizes: input [b, c, d, h, w], weight [o, c, kd, kh, kw], `p` zeros of
/// padding on every side, output [b, o, od, oh, ow]; the channels-last copy is [b, dp, hp, wp,
/// cp].
#[derive(Debug, Clone, Copy)]
struct Shape {
    b: usize,
    c: usize,
    d: usize,
    h: usize,
    w: usize,
    o: usize,
    k: [usize; 3],
    p: usize,
    out: [usize; 3],
    cp: usize,
    wp: usize,
}

impl Shape {
    /// The sizes, or `None` where the kernels do not apply (see the module doc). `cells` is the
    /// forward kernel's cells per block, whose multiple the padded lines reach.
    fn new(x: [usize; 5], wt: [usize; 5], p: usize) -> Option<(Self, usize, usize)> {
        let ob = block_of(wt[0])?;
        let mut s = Self::unblocked(x, wt, p)?;
        let cells = cells_of(ob, s.out[2]);
        let blocks = s.out[2].div_ceil(cells) * cells;
        // Whole blocks along a line: at most a quarter of the work wasted past its end.
        if 4 * blocks > 5 * s.out[2] {
            return None;
        }
        s.wp = blocks + s.k[2] - 1;
        Some((s, ob, cells))
    }

    /// The sizes for the weight gradient, whose kernel computes no blocks along a line: lines
    /// padded by `p` only. `None` where the grid is empty or the kernel exceeds the padded grid.
    fn unblocked(x: [usize; 5], wt: [usize; 5], p: usize) -> Option<Self> {
        let [b, c, d, h, w] = x;
        let [o, _, kd, kh, kw] = wt;
        if b * c * d * h * w * o == 0 || !available() {
            return None;
        }
        let padded = [d + 2 * p, h + 2 * p, w + 2 * p];
        if padded[0] < kd || padded[1] < kh || padded[2] < kw {
            return None;
        }
        let out = [padded[0] + 1 - kd, padded[1] + 1 - kh, padded[2] + 1 - kw];
        let cp = c.div_ceil(CHANNEL_ALIGN) * CHANNEL_ALIGN;
        Some(Self { b, c, d, h, w, o, k: [kd, kh, kw], p, out, cp, wp: padded[2] })
    }

    fn dp(&self) -> usize {
        self.d + 2 * self.p
    }

    fn hp(&self) -> usize {
        self.h + 2 * self.p
    }

    /// Floats per plane and per line of the channels-last copy.
    fn strides(&self) -> [usize; 2] {
        [self.hp() * self.wp * self.cp, self.wp * self.cp]
    }

    fn taps(&self) -> usize {
        self.k.iter().product()
    }
}

/// x [b, c, d, h, w] as [b, d + 2p, h + 2p, wp, cp]: x[bi, ci, z, y, xx] at (bi, z + p, y + p,
/// xx + p, ci), zero elsewhere. Planes in parallel.
fn channels_last_padded(x: &[f32], s: &Shape) -> Vec<f32> {
    let [plane, line] = s.strides();
    let (dp, p) = (s.dp(), s.p);
    let mut out = vec![0f32; s.b * dp * plane];
    out.par_chunks_mut(plane).enumerate().for_each(|(bz, dst)| {
        let (bi, zp) = (bz / dp, bz % dp);
        if zp >= p && zp < p + s.d {
            pad_plane(x, s, bi, zp - p, line, dst);
        }
    });
    out
}

/// Input plane z of item bi into its padded channels-last plane `dst`. Out of line so that a
/// profile names it (results/speed_policy_products counts its share).
#[inline(never)]
fn pad_plane(x: &[f32], s: &Shape, bi: usize, z: usize, line: usize, dst: &mut [f32]) {
    let (p, volume) = (s.p, s.d * s.h * s.w);
    let first = (bi * s.c * s.d + z) * s.h * s.w;
    for y in 0..s.h {
        let row = &mut dst[(y + p) * line..(y + p + 1) * line];
        // Cell by cell, so the writes run in order; the reads walk the C channel lines.
        let src = first + y * s.w;
        for (xx, cell) in row[p * s.cp..].chunks_mut(s.cp).take(s.w).enumerate() {
            for (ci, v) in cell[..s.c].iter_mut().enumerate() {
                *v = x[src + ci * volume + xx];
            }
        }
    }
}

/// w [o, c, kd, kh, kw] as [o / ob (rounded up)][kd][kh][kw][c][ob]: one block's weights in
/// the order its kernel reads them, zero for the channels past o.
fn pack_weights(w: &[f32], s: &Shape, ob: usize) -> Vec<f32> {
    let taps = s.taps();
    let blocks = s.o.div_ceil(ob);
    let mut out = vec![0f32; blocks * ob * s.c * taps];
    for blk in 0..blocks {
        for t in 0..taps {
            for ci in 0..s.c {
                for j in 0..ob.min(s.o - blk * ob) {
                    out[((blk * taps + t) * s.c + ci) * ob + j] = w[((blk * ob + j) * s.c + ci) * taps + t];
                }
            }
        }
    }
    out
}

/// `dst` [cells, padded] from channel j's `cells` values at src[j * stride..] for j < channels;
/// the padded channels' values are left as they are. Out of line so that a profile names it.
#[inline(never)]
fn channels_last_plane(src: &[f32], stride: usize, channels: usize, padded: usize, cells: usize, dst: &mut [f32]) {
    for j in 0..channels {
        for (t, v) in src[j * stride..j * stride + cells].iter().enumerate() {
            dst[t * padded + j] = *v;
        }
    }
}

/// Whether [`forward`] computes this convolution (rather than returning `None`).
pub(crate) fn forward_applies(x_dims: [usize; 5], w_dims: [usize; 5], padding: usize) -> bool {
    Shape::new(x_dims, w_dims, padding).is_some()
}

/// The convolution of x [B, C, D, H, W] with w [O, C, kd, kh, kw] (stride 1, `padding` zeros on
/// every side) as [B, O, od, oh, ow] values, or `None` where the kernels do not apply.
pub(crate) fn forward(
    x: &[f32],
    x_dims: [usize; 5],
    w: &[f32],
    w_dims: [usize; 5],
    padding: usize,
) -> Option<Vec<f32>> {
    forward_in(Lanes::widest(), x, x_dims, w, w_dims, padding)
}

/// [`forward`] in the given lanes, which the CPU must run.
fn forward_in(
    lanes: Lanes,
    x: &[f32],
    x_dims: [usize; 5],
    w: &[f32],
    w_dims: [usize; 5],
    padding: usize,
) -> Option<Vec<f32>> {
    let (mut s, ob, _) = Shape::new(x_dims, w_dims, padding)?;
    assert!(lanes.available(), "this CPU does not run the {lanes:?} kernel");
    // Shape::new pads the lines to AVX2's blocks; these lanes' blocks may be longer.
    let cells = lanes.cells(ob, s.out[2]);
    s.wp = s.out[2].div_ceil(cells) * cells + s.k[2] - 1;
    let xp = channels_last_padded(x, &s);
    let wk = pack_weights(w, &s, ob);
    let [od, oh, ow] = s.out;
    let total = s.b * s.o * od * oh * ow;
    let mut out: Vec<f32> = Vec::with_capacity(total);
    let dst = SendPtr(out.as_mut_ptr());
    let blocks = s.o.div_ceil(ob);
    // One task per (batch item, output depth, channel block): it writes that block's channels
    // of that plane, which no other task touches.
    (0..s.b * od * blocks).into_par_iter().for_each(|item| {
        let (bz, blk) = (item / blocks, item % blocks);
        let (bi, z) = (bz / od, bz % od);
        let weights = &wk[blk * s.taps() * s.c * ob..(blk + 1) * s.taps() * s.c * ob];
        let start = Instant::now();
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `available` checked AVX2 and FMA (Shape::new), and the assert above these
        // lanes' own features; the plane's reads stay inside
        // xp (the padded lines reach a whole number of blocks plus the kernel's width), and its
        // writes are channels blk * ob.. of plane z of item bi, this task's alone.
        unsafe {
            match (lanes, ob, cells) {
                (Lanes::Avx512, 16, 12) => {
                    kernels::forward_plane_512::<12>(&xp, &s, bi, z, weights, dst.get(), blk * ob)
                }
                (Lanes::Avx512, 16, 13) => {
                    kernels::forward_plane_512::<13>(&xp, &s, bi, z, weights, dst.get(), blk * ob)
                }
                (Lanes::Avx512, 16, 9) => kernels::forward_plane_512::<9>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (Lanes::Avx512, 16, 8) => kernels::forward_plane_512::<8>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (Lanes::Avx512, 16, 7) => kernels::forward_plane_512::<7>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (Lanes::Avx512, 16, 6) => kernels::forward_plane_512::<6>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (Lanes::Avx512, 16, 5) => kernels::forward_plane_512::<5>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (Lanes::Avx512, 16, 4) => kernels::forward_plane_512::<4>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (_, 16, 6) => kernels::forward_plane::<2, 6>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (_, 16, 5) => kernels::forward_plane::<2, 5>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (_, 16, 4) => kernels::forward_plane::<2, 4>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                (_, 8, 12) => kernels::forward_plane::<1, 12>(&xp, &s, bi, z, weights, dst.get(), blk * ob),
                _ => unreachable!("Lanes::cells gives CELLS_512 or CELLS_16 for 16 channels, 12 for 8"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (bi, z, weights, dst, cells, lanes);
        // The blocks' multiply-adds, the cells past a line's end included.
        count_products((oh * ow.div_ceil(cells) * cells * ob * s.c * s.taps()) as u64, start.elapsed());
    });
    // SAFETY: the tasks cover every (item, plane, channel block), and each wrote all its lines'
    // cells, so all `total` values are initialised.
    unsafe { out.set_len(total) };
    Some(out)
}

/// Register blocks of the weight gradient: (input-channel vectors of 8, output channels) per
/// block, each keeping CV x NO sums. 12 sums hide the FMA latency best; 8 fit channel counts
/// that 12 would pad by more.
const WEIGHT_GRAD_BLOCKS: [(usize, usize); 4] = [(2, 6), (2, 4), (1, 12), (1, 8)];

/// The weight gradient's register block for cp padded input channels and o output channels:
/// among the blocks whose channel vectors divide cp, the one that pads o least (the most sums
/// among equals), with o padded to a multiple of its output channels. `None` where padding o
/// would waste over a quarter of the work.
fn weight_grad_block(cp: usize, o: usize) -> Option<(usize, usize, usize)> {
    let (cv, no) = WEIGHT_GRAD_BLOCKS
        .into_iter()
        .filter(|(cv, _)| cp % (8 * cv) == 0)
        .min_by_key(|(cv, no)| (o.div_ceil(*no) * no, usize::MAX - cv * no))?;
    let op = o.div_ceil(no) * no;
    (4 * op <= 5 * o).then_some((cv, no, op))
}

/// Whether the weight gradient sums tap by tap over all planes (see [`weight_grad`]): where the
/// plane groups' partial gradients would hold more floats than the padded input and the output
/// gradient it would otherwise read once.
fn sums_by_tap(s: &Shape, op: usize) -> bool {
    let planes = s.b * s.out[0];
    let partials = planes.min(MAX_GROUPS) * s.taps() * op * s.cp;
    let inputs = s.b * s.dp() * s.strides()[0] + planes * s.out[1] * s.out[2] * op;
    partials > inputs
}

/// The output gradient [B, O, od, oh, ow] channels-last, [B, od, oh, ow, padded], plane by
/// plane, the channels past O zero.
fn channels_last_grad(grad: &[f32], s: &Shape, padded: usize) -> Vec<f32> {
    let [od, oh, ow] = s.out;
    let cells = oh * ow;
    let mut gl = vec![0f32; s.b * od * cells * padded];
    gl.par_chunks_mut(cells * padded).enumerate().for_each(|(bz, dst)| {
        let (bi, z) = (bz / od, bz % od);
        channels_last_plane(&grad[(bi * s.o * od + z) * cells..], od * cells, s.o, padded, cells, dst);
    });
    gl
}

/// The sums of `size` floats over the shape's planes in fixed groups: group g adds planes
/// g * planes / groups .. (g + 1) * planes / groups, in order, into a partial of its own
/// (`add_plane(plane, partial)`, `macs_per_plane` multiply-adds each), and the partials are
/// added in group order, whatever the thread count.
fn sum_plane_groups(
    s: &Shape,
    size: usize,
    macs_per_plane: usize,
    add_plane: impl Fn(usize, &mut [f32]) + Sync,
) -> Vec<f32> {
    let planes = s.b * s.out[0];
    let groups = planes.min(MAX_GROUPS);
    let partials: Vec<Vec<f32>> = (0..groups)
        .into_par_iter()
        .map(|g| {
            let mut acc = vec![0f32; size];
            let start = Instant::now();
            let (first, end) = (g * planes / groups, (g + 1) * planes / groups);
            for plane in first..end {
                add_plane(plane, &mut acc);
            }
            count_products(((end - first) * macs_per_plane) as u64, start.elapsed());
            acc
        })
        .collect();
    let mut sum = vec![0f32; size];
    for part in &partials {
        sum.iter_mut().zip(part).for_each(|(a, v)| *a += v);
    }
    sum
}

/// How [`weight_grad`] sums, chosen by the shapes alone (so the result never depends on the
/// machine).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum WeightGradOrder {
    /// Output channels in vectors, sums per output line, plane groups' partials added in group
    /// order ([`weight_grad_by_lines`]): the U-Nets' layers on large grids.
    Lines,
    /// Input channels in vectors, sums per plane, plane groups' partials added in group order.
    PlaneGroups,
    /// Input channels in vectors, one task per tap summing over all planes in order, no
    /// partials: where the partials would outweigh the inputs (the correlations).
    Taps,
}

/// The order and, for the input-channel kernels, the register block (channel vectors, output
/// channels, output channels padded), or `None` where no kernel applies.
fn weight_grad_plan(
    x_dims: [usize; 5],
    w_dims: [usize; 5],
    padding: usize,
) -> Option<(WeightGradOrder, Shape, (usize, usize, usize))> {
    let s = Shape::unblocked(x_dims, w_dims, padding)?;
    // The kernels sum the padded channels too: at most a quarter of the work wasted (the first
    // layer's 4 input channels would double it).
    if 4 * s.cp > 5 * s.c {
        return None;
    }
    let block = weight_grad_block(s.cp, s.o)?;
    if sums_by_tap(&s, block.2) {
        return Some((WeightGradOrder::Taps, s, block));
    }
    match Shape::new(x_dims, w_dims, padding) {
        Some((blocked, ob, _)) if blocked.o % ob == 0 => Some((WeightGradOrder::Lines, blocked, block)),
        _ => Some((WeightGradOrder::PlaneGroups, s, block)),
    }
}

/// d loss / d w [O, C, kd, kh, kw] of the convolution of x [B, C, D, H, W] (stride 1, `padding`)
/// whose output gradient is `grad` [B, O, od, oh, ow], or `None` where the kernels do not apply.
///
/// Outside [`WeightGradOrder::Lines`], per plane (or all planes), tap and register block of
/// input channels x output channels, the sums run over all the plane's output cells in
/// registers: one vector of input channels loaded per cell and channel vector, one output
/// gradient broadcast per cell and output channel. Any output channel count and line length fit
/// (the output channels padded with zero gradients).
pub(crate) fn weight_grad(
    x: &[f32],
    x_dims: [usize; 5],
    grad: &[f32],
    w_dims: [usize; 5],
    padding: usize,
) -> Option<Vec<f32>> {
    weight_grad_in(Lanes::widest(), x, x_dims, grad, w_dims, padding)
}

/// Output channels per AVX-512 register block of the input-channel weight gradient (16 input
/// channels in one register): the entry that pads o least, the most sums among equals.
const WEIGHT_GRAD_OUTPUTS_512: [usize; 6] = [16, 12, 10, 9, 8, 6];

/// The entry of [`WEIGHT_GRAD_OUTPUTS_512`] for o output channels.
fn weight_grad_outputs_512(o: usize) -> usize {
    WEIGHT_GRAD_OUTPUTS_512
        .into_iter()
        .min_by_key(|n| (o.div_ceil(*n) * n, usize::MAX - n))
        .expect("WEIGHT_GRAD_OUTPUTS_512 is not empty")
}

/// [`weight_grad`] in the given lanes, which the CPU must run. The plan (the order of the sums)
/// is AVX2's either way; AVX-512 only takes its own register blocks, so the bits are the same.
fn weight_grad_in(
    lanes: Lanes,
    x: &[f32],
    x_dims: [usize; 5],
    grad: &[f32],
    w_dims: [usize; 5],
    padding: usize,
) -> Option<Vec<f32>> {
    let (order, s, (cv, no, op)) = weight_grad_plan(x_dims, w_dims, padding)?;
    assert!(lanes.available(), "this CPU does not run the {lanes:?} kernel");
    if order == WeightGradOrder::Lines {
        let ob = block_of(s.o).expect("Lines is planned only for blocked shapes");
        return Some(weight_grad_by_lines(lanes, x, grad, &s, ob));
    }
    // AVX-512 keeps 16 input channels in one register (where they come in sixteens), with its
    // own block of output channels, the output gradient padded to it.
    let (wide, no, op) = if lanes == Lanes::Avx512 && s.cp % 16 == 0 {
        let no = weight_grad_outputs_512(s.o);
        (true, no, s.o.div_ceil(no) * no)
    } else {
        (false, no, op)
    };
    let xp = channels_last_padded(x, &s);
    let [od, oh, ow] = s.out;
    let cells = oh * ow;
    let gl = channels_last_grad(grad, &s, op);
    let planes = s.b * od;
    let per_tap = op * s.cp;
    let size = s.taps() * per_tap;
    // The sums, [taps][op][cp]: by tap, one task per tap over all planes in order (the
    // correlations: 125 or 729 taps times 36 to 72 rotations, where the small inputs are
    // re-read rather than partials kept); or group g sums planes g * planes / groups .. (g +
    // 1) * planes / groups, in order, into a partial gradient of all taps, and the partials
    // are added in group order.
    let run = |bi: usize, z: usize, t: usize, acc: &mut [f32]| {
        let gp = &gl[(bi * od + z) * cells * op..(bi * od + z + 1) * cells * op];
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `available` checked AVX2 and FMA; the reads stay inside xp's plane bi, z..
        // z + kd and gp; the writes inside acc, one tap's op x cp sums.
        unsafe {
            match (wide, cv, no) {
                (true, _, 16) => kernels::weight_grad_tap_512::<16>(&xp, &s, bi, z, t, gp, op, acc),
                (true, _, 12) => kernels::weight_grad_tap_512::<12>(&xp, &s, bi, z, t, gp, op, acc),
                (true, _, 10) => kernels::weight_grad_tap_512::<10>(&xp, &s, bi, z, t, gp, op, acc),
                (true, _, 9) => kernels::weight_grad_tap_512::<9>(&xp, &s, bi, z, t, gp, op, acc),
                (true, _, 8) => kernels::weight_grad_tap_512::<8>(&xp, &s, bi, z, t, gp, op, acc),
                (true, _, 6) => kernels::weight_grad_tap_512::<6>(&xp, &s, bi, z, t, gp, op, acc),
                (false, 2, 6) => kernels::weight_grad_tap::<2, 6>(&xp, &s, bi, z, t, gp, op, acc),
                (false, 2, 4) => kernels::weight_grad_tap::<2, 4>(&xp, &s, bi, z, t, gp, op, acc),
                (false, 1, 12) => kernels::weight_grad_tap::<1, 12>(&xp, &s, bi, z, t, gp, op, acc),
                (false, 1, 8) => kernels::weight_grad_tap::<1, 8>(&xp, &s, bi, z, t, gp, op, acc),
                _ => unreachable!("WEIGHT_GRAD_BLOCKS lists these four, WEIGHT_GRAD_OUTPUTS_512 those six"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (bi, z, t, gp, acc, wide);
    };
    // The counted multiply-adds include the padded channels'.
    let sum = if order == WeightGradOrder::Taps {
        let mut sum = vec![0f32; size];
        sum.par_chunks_mut(per_tap).enumerate().for_each(|(t, acc)| {
            let start = Instant::now();
            for plane in 0..planes {
                run(plane / od, plane % od, t, acc);
            }
            count_products((planes * cells * per_tap) as u64, start.elapsed());
        });
        sum
    } else {
        sum_plane_groups(&s, size, cells * size, |plane, acc| {
            for (t, part) in acc.chunks_mut(per_tap).enumerate() {
                run(plane / od, plane % od, t, part);
            }
        })
    };
    let taps = s.taps();
    let mut dw = vec![0f32; s.o * s.c * taps];
    for t in 0..taps {
        for j in 0..s.o {
            let from = &sum[(t * op + j) * s.cp..(t * op + j) * s.cp + s.c];
            for (ci, v) in from.iter().enumerate() {
                dw[(j * s.c + ci) * taps + t] = *v;
            }
        }
    }
    Some(dw)
}

/// [`weight_grad`] with the output channels in vectors: per output line, tap and block of CB
/// input channels x ob output channels, the line's cells summed in registers, then added to a
/// partial gradient of the plane group. For the U-Nets' layers on large grids, where it measured
/// faster than the per-plane sums (twice as fast with 7 or 128 input channels).
fn weight_grad_by_lines(lanes: Lanes, x: &[f32], grad: &[f32], s: &Shape, ob: usize) -> Vec<f32> {
    let xp = channels_last_padded(x, s);
    let [od, oh, ow] = s.out;
    let cells = oh * ow;
    let gl = channels_last_grad(grad, s, s.o);
    // AVX-512 holds 16 output channels in one register, so 8 input channels' sums fit.
    let wide = lanes == Lanes::Avx512 && ob == 16;
    let cb = if ob == 16 && !wide { 4 } else { 8 };
    let size = s.taps() * s.cp * s.o;
    // Each plane group's partial gradient is [taps][cp / cb][o / ob][cb][ob]; the padded
    // channels' multiply-adds are counted.
    let sum = sum_plane_groups(s, size, cells * size, |plane, acc| {
        let (bi, z) = (plane / od, plane % od);
        let gp = &gl[plane * cells * s.o..(plane + 1) * cells * s.o];
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `available` checked AVX2 and FMA; the reads stay inside xp's plane bi, z..
        // z + kd and gp; the writes inside acc.
        unsafe {
            match (wide, ob) {
                (true, _) => kernels::weight_grad_lines_512::<8>(&xp, s, bi, z, gp, acc),
                (false, 16) => kernels::weight_grad_lines::<2, 4>(&xp, s, bi, z, gp, acc),
                (false, 8) => kernels::weight_grad_lines::<1, 8>(&xp, s, bi, z, gp, acc),
                _ => unreachable!("block_of gives 16 or 8"),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (bi, z, gp, acc, wide);
    });
    let taps = s.taps();
    let mut dw = vec![0f32; s.o * s.c * taps];
    for t in 0..taps {
        for ci in 0..s.c {
            for j in 0..s.o {
                let at = (((t * (s.cp / cb) + ci / cb) * (s.o / ob) + j / ob) * cb + ci % cb) * ob + j % ob;
                dw[(j * s.c + ci) * taps + t] = sum[at];
            }
        }
    }
    dw
}

#[cfg(target_arch = "x86_64")]
mod kernels {
    use super::Shape;
    use std::arch::x86_64::*;

    /// Plane z of batch item `bi`, output channels o0.. o0 + 8 NB: every line's blocks of NC
    /// cells, each summed over taps and input channels in NB x NC registers (8 to 12), then written
    /// to out [B, O, od, oh, ow] for the cells inside the line.
    ///
    /// # Safety
    /// AVX2 and FMA; xp is the channels-last copy for `s`, `w` this block's packed weights, and
    /// `out` has room for [B, O, od, oh, ow] with these channels of this plane for the caller
    /// alone.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn forward_plane<const NB: usize, const NC: usize>(
        xp: &[f32],
        s: &Shape,
        bi: usize,
        z: usize,
        w: &[f32],
        out: *mut f32,
        o0: usize,
    ) {
        let [od, oh, ow] = s.out;
        let [kd, kh, kw] = s.k;
        let [plane, line] = s.strides();
        let cp = s.cp;
        let base = xp.as_ptr().add((bi * s.dp() + z) * plane);
        for y in 0..oh {
            for x0 in (0..ow).step_by(NC) {
                let mut acc = [[_mm256_setzero_ps(); NB]; NC];
                let mut wi = w.as_ptr();
                for a in 0..kd {
                    for bb in 0..kh {
                        let row = base.add(a * plane + (y + bb) * line + x0 * cp);
                        for e in 0..kw {
                            let cell = row.add(e * cp);
                            for ci in 0..s.c {
                                let mut wv = [_mm256_setzero_ps(); NB];
                                for (r, v) in wv.iter_mut().enumerate() {
                                    *v = _mm256_loadu_ps(wi.add(8 * r));
                                }
                                wi = wi.add(8 * NB);
                                for (i, sums) in acc.iter_mut().enumerate() {
                                    let xv = _mm256_broadcast_ss(&*cell.add(i * cp + ci));
                                    for (sum, wr) in sums.iter_mut().zip(&wv) {
                                        *sum = _mm256_fmadd_ps(xv, *wr, *sum);
                                    }
                                }
                            }
                        }
                    }
                }
                // The sums leave the registers whole first: writing them out lane by lane up to
                // the block's real channel count made the U-Net layer's forward 1.4 to 1.6
                // times slower in a test build.
                let mut tile = [[0f32; 8]; 12];
                for (i, sums) in acc.iter().enumerate() {
                    for (r, sum) in sums.iter().enumerate() {
                        _mm256_storeu_ps(tile[i * NB + r].as_mut_ptr(), *sum);
                    }
                }
                let channels = (s.o - o0).min(8 * NB);
                for i in 0..NC.min(ow - x0) {
                    // A last block's zero-weight half (block_of) is not written.
                    for j in 0..channels {
                        let o = o0 + j;
                        *out.add((((bi * s.o + o) * od + z) * oh + y) * ow + x0 + i) = tile[i * NB + j / 8][j % 8];
                    }
                }
            }
        }
    }

    /// [`forward_plane`] for 16 output channels o0.. o0 + 16 in AVX-512: each block of NC cells
    /// keeps one 16-lane register of sums per cell, and each input value is broadcast into its
    /// multiply-add. The sums run in `forward_plane`'s order, so the values are its bits.
    ///
    /// # Safety
    /// AVX-512F; otherwise as [`forward_plane`], the lines padded to whole blocks of NC cells.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn forward_plane_512<const NC: usize>(
        xp: &[f32],
        s: &Shape,
        bi: usize,
        z: usize,
        w: &[f32],
        out: *mut f32,
        o0: usize,
    ) {
        let [od, oh, ow] = s.out;
        let [kd, kh, kw] = s.k;
        let [plane, line] = s.strides();
        let cp = s.cp;
        let base = xp.as_ptr().add((bi * s.dp() + z) * plane);
        let channels = (s.o - o0).min(16);
        for y in 0..oh {
            for x0 in (0..ow).step_by(NC) {
                let mut acc = [_mm512_setzero_ps(); NC];
                let mut wi = w.as_ptr();
                for a in 0..kd {
                    for bb in 0..kh {
                        let row = base.add(a * plane + (y + bb) * line + x0 * cp);
                        for e in 0..kw {
                            let cell = row.add(e * cp);
                            for ci in 0..s.c {
                                let wv = _mm512_loadu_ps(wi);
                                wi = wi.add(16);
                                for (i, sum) in acc.iter_mut().enumerate() {
                                    *sum = _mm512_fmadd_ps(_mm512_set1_ps(*cell.add(i * cp + ci)), wv, *sum);
                                }
                            }
                        }
                    }
                }
                // Whole registers out first, as in forward_plane; then each channel's run of
                // cells, contiguous in out.
                let mut tile = [[0f32; 16]; NC];
                for (t, sum) in tile.iter_mut().zip(&acc) {
                    _mm512_storeu_ps(t.as_mut_ptr(), *sum);
                }
                let cells = NC.min(ow - x0);
                for j in 0..channels {
                    let dst = out.add((((bi * s.o + o0 + j) * od + z) * oh + y) * ow + x0);
                    for (i, t) in tile[..cells].iter().enumerate() {
                        *dst.add(i) = t[j];
                    }
                }
            }
        }
    }

    /// Adds plane z of batch item `bi` to the partial weight gradient `acc` [taps][cp / CB][o /
    /// ob][CB][ob] (ob = 8 NB): per output line, tap and block of CB input channels x ob output
    /// channels, the line's cells summed in NB x CB registers, then added to `acc`.
    ///
    /// # Safety
    /// AVX2 and FMA; xp is the channels-last copy for `s`, `g` this plane's output gradient
    /// channels-last [oh, ow, O], and `acc` [taps * cp * O].
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn weight_grad_lines<const NB: usize, const CB: usize>(
        xp: &[f32],
        s: &Shape,
        bi: usize,
        z: usize,
        g: &[f32],
        acc: &mut [f32],
    ) {
        let [_, oh, ow] = s.out;
        let [kd, kh, kw] = s.k;
        let [plane, line] = s.strides();
        let (cp, o, ob) = (s.cp, s.o, 8 * NB);
        let base = xp.as_ptr().add((bi * s.dp() + z) * plane);
        let acc = acc.as_mut_ptr();
        for y in 0..oh {
            let gline = g.as_ptr().add(y * ow * o);
            for a in 0..kd {
                for bb in 0..kh {
                    let row = base.add(a * plane + (y + bb) * line);
                    for e in 0..kw {
                        let t = (a * kh + bb) * kw + e;
                        for c0 in (0..cp).step_by(CB) {
                            for blk in 0..o / ob {
                                let at = acc.add(((t * (cp / CB) + c0 / CB) * (o / ob) + blk) * CB * ob);
                                let mut sums = [[_mm256_setzero_ps(); NB]; CB];
                                for xx in 0..ow {
                                    let gp = gline.add(xx * o + blk * ob);
                                    let mut gv = [_mm256_setzero_ps(); NB];
                                    for (r, v) in gv.iter_mut().enumerate() {
                                        *v = _mm256_loadu_ps(gp.add(8 * r));
                                    }
                                    let cell = row.add((xx + e) * cp + c0);
                                    for (ci, sum) in sums.iter_mut().enumerate() {
                                        let xv = _mm256_broadcast_ss(&*cell.add(ci));
                                        for (acc_r, gr) in sum.iter_mut().zip(&gv) {
                                            *acc_r = _mm256_fmadd_ps(xv, *gr, *acc_r);
                                        }
                                    }
                                }
                                for (ci, sum) in sums.iter().enumerate() {
                                    for (r, v) in sum.iter().enumerate() {
                                        let p = at.add(ci * ob + 8 * r);
                                        _mm256_storeu_ps(p, _mm256_add_ps(_mm256_loadu_ps(p), *v));
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// Adds plane z of batch item `bi` at tap t to that tap's sums `acc` [op][cp]: per block of
    /// NO output channels and block of 8 CV input channels, the sums over all the plane's
    /// output cells kept in CV x NO registers, then added to `acc` once.
    ///
    /// # Safety
    /// AVX2 and FMA; xp is the channels-last copy for `s`, `g` this plane's output gradient
    /// channels-last [oh, ow, op] with op a multiple of NO, cp a multiple of 8 CV, t < taps,
    /// and `acc` [op * cp].
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn weight_grad_tap<const CV: usize, const NO: usize>(
        xp: &[f32],
        s: &Shape,
        bi: usize,
        z: usize,
        t: usize,
        g: &[f32],
        op: usize,
        acc: &mut [f32],
    ) {
        let [_, oh, ow] = s.out;
        let [_, kh, kw] = s.k;
        let (a, bb, e) = (t / (kh * kw), (t / kw) % kh, t % kw);
        let [plane, line] = s.strides();
        let cp = s.cp;
        let tap = xp.as_ptr().add((bi * s.dp() + z + a) * plane + bb * line + e * cp);
        let acc = acc.as_mut_ptr();
        let g = g.as_ptr();
        for o0 in (0..op).step_by(NO) {
            for c0 in (0..cp).step_by(8 * CV) {
                let mut sums = [[_mm256_setzero_ps(); CV]; NO];
                for y in 0..oh {
                    let row = tap.add(y * line + c0);
                    let gy = g.add(y * ow * op + o0);
                    for xx in 0..ow {
                        let cell = row.add(xx * cp);
                        let mut xv = [_mm256_setzero_ps(); CV];
                        for (r, v) in xv.iter_mut().enumerate() {
                            *v = _mm256_loadu_ps(cell.add(8 * r));
                        }
                        let gc = gy.add(xx * op);
                        for (j, sum) in sums.iter_mut().enumerate() {
                            let gv = _mm256_broadcast_ss(&*gc.add(j));
                            for (acc_r, xr) in sum.iter_mut().zip(&xv) {
                                *acc_r = _mm256_fmadd_ps(gv, *xr, *acc_r);
                            }
                        }
                    }
                }
                for (j, sum) in sums.iter().enumerate() {
                    for (r, v) in sum.iter().enumerate() {
                        let p = acc.add((o0 + j) * cp + c0 + 8 * r);
                        _mm256_storeu_ps(p, _mm256_add_ps(_mm256_loadu_ps(p), *v));
                    }
                }
            }
        }
    }

    /// [`weight_grad_lines`] for 16 output channels in AVX-512: one 16-lane register of output
    /// gradients per cell, CB input channels' sums. The sums run in `weight_grad_lines`' order.
    ///
    /// # Safety
    /// AVX-512F; otherwise as [`weight_grad_lines`] with ob = 16 and cp a multiple of CB.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn weight_grad_lines_512<const CB: usize>(
        xp: &[f32],
        s: &Shape,
        bi: usize,
        z: usize,
        g: &[f32],
        acc: &mut [f32],
    ) {
        let [_, oh, ow] = s.out;
        let [kd, kh, kw] = s.k;
        let [plane, line] = s.strides();
        let (cp, o) = (s.cp, s.o);
        let base = xp.as_ptr().add((bi * s.dp() + z) * plane);
        let acc = acc.as_mut_ptr();
        for y in 0..oh {
            let gline = g.as_ptr().add(y * ow * o);
            for a in 0..kd {
                for bb in 0..kh {
                    let row = base.add(a * plane + (y + bb) * line);
                    for e in 0..kw {
                        let t = (a * kh + bb) * kw + e;
                        for c0 in (0..cp).step_by(CB) {
                            for blk in 0..o / 16 {
                                let at = acc.add(((t * (cp / CB) + c0 / CB) * (o / 16) + blk) * CB * 16);
                                let mut sums = [_mm512_setzero_ps(); CB];
                                for xx in 0..ow {
                                    let gv = _mm512_loadu_ps(gline.add(xx * o + blk * 16));
                                    let cell = row.add((xx + e) * cp + c0);
                                    for (ci, sum) in sums.iter_mut().enumerate() {
                                        *sum = _mm512_fmadd_ps(_mm512_set1_ps(*cell.add(ci)), gv, *sum);
                                    }
                                }
                                for (ci, sum) in sums.iter().enumerate() {
                                    let p = at.add(ci * 16);
                                    _mm512_storeu_ps(p, _mm512_add_ps(_mm512_loadu_ps(p), *sum));
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// [`weight_grad_tap`] with 16 input channels in one AVX-512 register and NO output
    /// channels' sums. The sums run in `weight_grad_tap`'s order.
    ///
    /// # Safety
    /// AVX-512F; otherwise as [`weight_grad_tap`] with cp a multiple of 16.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn weight_grad_tap_512<const NO: usize>(
        xp: &[f32],
        s: &Shape,
        bi: usize,
        z: usize,
        t: usize,
        g: &[f32],
        op: usize,
        acc: &mut [f32],
    ) {
        let [_, oh, ow] = s.out;
        let [_, kh, kw] = s.k;
        let (a, bb, e) = (t / (kh * kw), (t / kw) % kh, t % kw);
        let [plane, line] = s.strides();
        let cp = s.cp;
        let tap = xp.as_ptr().add((bi * s.dp() + z + a) * plane + bb * line + e * cp);
        let acc = acc.as_mut_ptr();
        let g = g.as_ptr();
        for o0 in (0..op).step_by(NO) {
            for c0 in (0..cp).step_by(16) {
                let mut sums = [_mm512_setzero_ps(); NO];
                for y in 0..oh {
                    let row = tap.add(y * line + c0);
                    let gy = g.add(y * ow * op + o0);
                    for xx in 0..ow {
                        let xv = _mm512_loadu_ps(row.add(xx * cp));
                        let gc = gy.add(xx * op);
                        for (j, sum) in sums.iter_mut().enumerate() {
                            *sum = _mm512_fmadd_ps(_mm512_set1_ps(*gc.add(j)), xv, *sum);
                        }
                    }
                }
                for (j, sum) in sums.iter().enumerate() {
                    let p = acc.add((o0 + j) * cp + c0);
                    _mm512_storeu_ps(p, _mm512_add_ps(_mm512_loadu_ps(p), *sum));
                }
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Shapes fast_conv's gradient test gives burn's conv3d and these kernels alike (input,
    /// output channels, kernel side, padding): blocks of 12 cells x 8 channels and of 6, 5 and 4
    /// cells x 16 (lines of 13 and 9 cells in blocks of 5, the last one short; of 8 in blocks
    /// of 4), a last 16-channel block half zero weights (40 channels) (and the weight
    /// gradient's blocks of 8 x 8 and 4 x 16), a line ending mid-block, input channels padded to
    /// the channel block, a batch of 2, 3^3 and 5^3 "same", unpadded and pointwise kernels,
    /// three output channel blocks, and twice as many output as input channels with a 5^3
    /// kernel (level 0's correlation), whose input gradient is the flipped kernel's direct
    /// forward. They must take the kernels where the CPU has them, or that test would not be
    /// testing them.
    pub(crate) const DIRECT_SHAPES: [([usize; 5], usize, usize, usize); 12] = [
        ([1, 8, 4, 5, 12], 40, 3, 1),
        ([2, 8, 5, 4, 12], 8, 3, 1),
        ([1, 16, 6, 5, 6], 16, 3, 1),
        ([1, 5, 4, 7, 11], 16, 3, 1),
        ([1, 8, 6, 6, 12], 8, 5, 2),
        ([2, 7, 5, 6, 14], 8, 3, 0),
        ([1, 16, 3, 3, 12], 16, 1, 0),
        ([1, 8, 4, 4, 12], 24, 3, 1),
        ([1, 16, 4, 3, 13], 16, 3, 1),
        ([2, 8, 3, 4, 9], 32, 3, 1),
        ([1, 8, 3, 5, 8], 16, 3, 1),
        ([1, 16, 4, 4, 12], 32, 5, 2),
    ];
    /// Their forward blocks: output channels and cells.
    const DIRECT_BLOCKS: [(usize, usize); 12] =
        [(16, 6), (8, 12), (16, 6), (16, 6), (8, 12), (8, 12), (16, 6), (8, 12), (16, 5), (16, 5), (16, 4), (16, 6)];
    /// Which of them take the direct weight gradient: not where padding the input channels to 8
    /// would waste over a quarter of its work (5 channels).
    const DIRECT_WEIGHT_GRADIENTS: [bool; 12] =
        [true, true, true, false, true, true, true, true, true, true, true, true];
    /// Shapes only the weight gradient's kernel takes (the forward kernels refuse them), one per
    /// register block: the finer levels' 36 rotations over lines of 6 cells, unpadded (2 x 6);
    /// 20 output channels (2 x 4); 10 output channels padded to 12 with zero gradients (1 x 12);
    /// lines of 3 cells in a batch of 2 (1 x 8). The first four sum tap by tap; a larger grid of
    /// few channels by plane groups; and one more, whose output channels the forward blocks fit,
    /// by lines (a U-Net layer's case).
    pub(crate) const WEIGHT_GRAD_SHAPES: [([usize; 5], usize, usize, usize); 6] = [
        ([1, 16, 8, 8, 8], 36, 3, 0),
        ([1, 16, 5, 4, 6], 20, 3, 1),
        ([1, 8, 5, 5, 7], 10, 3, 1),
        ([2, 8, 4, 5, 3], 8, 3, 1),
        ([2, 8, 6, 12, 12], 10, 3, 1),
        ([1, 8, 4, 16, 24], 8, 3, 1),
    ];

    /// n values uniform in [-1, 1).
    fn uniform(rng: &mut rand_chacha::ChaCha8Rng, n: usize) -> Vec<f32> {
        use rand::Rng;
        (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect()
    }

    /// How many values of `a` and `b` differ in their bits (the lengths must agree).
    fn differing_bits(a: &[f32], b: &[f32]) -> usize {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).filter(|(x, y)| x.to_bits() != y.to_bits()).count()
    }

    /// The AVX-512 kernel against the AVX2 one, bit for bit, on lines of every length from 1 to
    /// 30 cells (each of CELLS_512's blocks, lines ending mid-block and in whole blocks), with
    /// 16 and 40 output channels (a last block half zero weights), 3^3 "same" and 1^3 kernels,
    /// and a batch of 2.
    #[test]
    fn the_avx512_kernel_gives_the_avx2_kernels_bits() {
        if !Lanes::Avx512.available() {
            eprintln!("this CPU lacks AVX-512F: only the AVX2 kernel runs here");
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut random = |n: usize| uniform(&mut rng, n);
        let mut compared = std::collections::BTreeSet::new();
        for ow in 1..=30 {
            for (b, c, o, k, p) in [(1, 16, 16, 3, 1), (2, 5, 40, 3, 1), (1, 16, 32, 1, 0)] {
                let x_dims = [b, c, 3, 2, ow];
                let w_dims = [o, c, k, k, k];
                let x = random(x_dims.iter().product());
                let w = random(w_dims.iter().product());
                let Some(avx2) = forward_in(Lanes::Avx2, &x, x_dims, &w, w_dims, p) else {
                    continue;
                };
                let avx512 = forward_in(Lanes::Avx512, &x, x_dims, &w, w_dims, p).expect("AVX-512 takes AVX2's shapes");
                assert_eq!(avx2.len(), avx512.len());
                let differ = differing_bits(&avx2, &avx512);
                assert_eq!(differ, 0, "line of {ow} cells, {c} -> {o} channels, kernel {k}: {differ} values differ");
                compared.insert(Lanes::Avx512.cells(16, ow));
            }
        }
        assert_eq!(compared.len(), CELLS_512.len(), "every block size compared: {compared:?}");
    }

    /// The AVX-512 weight gradients against the AVX2 ones, bit for bit: every shape the tests
    /// give the weight-gradient kernels, in each of the three orders, and output channel counts
    /// that take each of WEIGHT_GRAD_OUTPUTS_512's blocks.
    #[test]
    fn the_avx512_weight_gradients_give_the_avx2_ones_bits() {
        if !Lanes::Avx512.available() {
            eprintln!("this CPU lacks AVX-512F: only the AVX2 kernels run here");
            return;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut random = |n: usize| uniform(&mut rng, n);
        // (block, output channels): 36 pads none with 12, 9 or 6 and takes the most sums; 40 and
        // 30 would take 10.
        let blocks = [(16, 16), (12, 36), (10, 20), (9, 27), (8, 8), (6, 6)];
        let extra = blocks.map(|(_, o)| ([1, 16, 5, 4, 6], o, 3, 0));
        let mut orders = std::collections::BTreeSet::new();
        for (x_dims, o, k, p) in DIRECT_SHAPES.into_iter().chain(WEIGHT_GRAD_SHAPES).chain(extra) {
            let w_dims = [o, x_dims[1], k, k, k];
            let Some((order, s, _)) = weight_grad_plan(x_dims, w_dims, p) else {
                continue;
            };
            orders.insert(format!("{order:?}"));
            let x = random(x_dims.iter().product());
            let g = random(x_dims[0] * o * s.out.iter().product::<usize>());
            let avx2 = weight_grad_in(Lanes::Avx2, &x, x_dims, &g, w_dims, p).unwrap();
            let avx512 = weight_grad_in(Lanes::Avx512, &x, x_dims, &g, w_dims, p).unwrap();
            let differ = differing_bits(&avx2, &avx512);
            assert_eq!(differ, 0, "{x_dims:?} o {o} k {k} p {p} ({order:?}): {differ} values differ");
        }
        assert_eq!(orders.len(), 3, "every order compared: {orders:?}");
        for (no, o) in blocks.into_iter().chain([(10, 40), (10, 30), (12, 72)]) {
            assert_eq!(weight_grad_outputs_512(o), no, "{o} output channels");
            assert!(weight_grad_plan([1, 16, 5, 4, 6], [o, 16, 3, 3, 3], 0).is_some(), "{o} output channels planned");
        }
    }

    #[test]
    fn the_tested_shapes_take_the_kernels_and_unsuited_ones_do_not() {
        if !available() {
            eprintln!("this CPU lacks AVX2 or FMA: the kernels are never taken here");
            return;
        }
        for (((x, o, k, p), weight_grad_taken), block) in
            DIRECT_SHAPES.into_iter().zip(DIRECT_WEIGHT_GRADIENTS).zip(DIRECT_BLOCKS)
        {
            let w = [o, x[1], k, k, k];
            assert!(Shape::new(x, w, p).is_some(), "{x:?} o {o} k {k} p {p}");
            let (s, ob, cells) = Shape::new(x, w, p).unwrap();
            assert_eq!((ob, cells), block, "{x:?} o {o} k {k} p {p}: the forward block");
            let zeros = |n: usize| vec![0f32; n];
            let g = zeros(x[0] * o * s.out.iter().product::<usize>());
            let taken = weight_grad(&zeros(x.iter().product()), x, &g, w, p).is_some();
            assert_eq!(taken, weight_grad_taken, "{x:?} o {o} k {k} p {p}: the direct weight gradient");
        }
        use WeightGradOrder::*;
        let plans =
            [(Taps, (2, 6)), (Taps, (2, 4)), (Taps, (1, 12)), (Taps, (1, 8)), (PlaneGroups, (1, 12)), (Lines, (1, 8))];
        for ((x, o, k, p), plan) in WEIGHT_GRAD_SHAPES.into_iter().zip(plans) {
            let w = [o, x[1], k, k, k];
            let (order, s, (cv, no, _)) = weight_grad_plan(x, w, p).unwrap();
            assert_eq!((order, (cv, no)), plan, "{x:?} o {o}: the order and register block");
            let g = vec![0f32; x[0] * o * s.out.iter().product::<usize>()];
            assert!(weight_grad(&vec![0f32; x.iter().product()], x, &g, w, p).is_some(), "{x:?} o {o} k {k} p {p}");
        }
        // One output channel (the mask head) would be padded to 8: the im2col path.
        let x = [1, 8, 4, 4, 4];
        let g = vec![0f32; 64];
        assert!(weight_grad(&vec![0f32; 512], x, &g, [1, 8, 3, 3, 3], 1).is_none(), "one output channel");
        let refused = [
            // Output channels not a multiple of 8 (the finer levels' 36 rotations).
            ([1, 16, 6, 6, 12], 36, 3, 1),
            // A line of 13 cells in blocks of 12: 24 cells computed for 13.
            ([1, 4, 4, 4, 13], 8, 3, 1),
            // No cells.
            ([1, 4, 0, 4, 12], 8, 3, 1),
            // A kernel larger than the padded grid.
            ([1, 4, 2, 4, 12], 8, 5, 1),
        ];
        for (x, o, k, p) in refused {
            assert!(Shape::new(x, [o, x[1], k, k, k], p).is_none(), "{x:?} o {o} k {k} p {p}");
        }
        // The last shape's input gradient: its output gradient [1, 32, 4, 4, 12] convolved with
        // the flipped kernel [16, 32, 5, 5, 5], padded by 2, in the direct kernels.
        assert!(forward_applies([1, 32, 4, 4, 12], [16, 32, 5, 5, 5], 2), "the flipped kernel's forward");
    }
}
