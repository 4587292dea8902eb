//! The rearrangements of [`crate::strided`]: a grid's eight stride-2 phases as channels
//! (space-to-depth) and back (depth-to-space), each with a shift of `padding` cells.
//!
//! As burn tensor ops these are a pad or slice, an 8-axis permutation and reshapes, each pass
//! (and each of their backward passes) a copy on one thread on Flex; the permutation's copy
//! walks the tensor with a strided iterator. Here each is one tracked Flex autodiff operation
//! whose forward and backward passes are parallel copies, one (sample, channel) per task. The
//! two are each other's adjoints: the backward of one is the forward of the other. Tensors on
//! other backends take the tensor-op form in `strided`.

use crate::fast_conv::{contiguous, FlexAutodiff};
use burn::tensor::{Tensor, TensorData};
use burn_autodiff::checkpoint::base::Checkpointer;
use burn_autodiff::checkpoint::strategy::NoCheckpointing;
use burn_autodiff::grads::Gradients;
use burn_autodiff::ops::{Backward, Ops, OpsKind};
use burn_backend::TensorMetadata;
use burn_flex::{Flex, FlexTensor};
use rayon::prelude::*;

/// Where grid cell 2j + u - shift lies along one axis of a grid of `side` cells, for phase u
/// and phase cell j (None outside the grid).
fn source(j: usize, u: usize, shift: usize, side: usize) -> Option<usize> {
    (2 * j + u).checked_sub(shift).filter(|&i| i < side)
}

/// The eight phase blocks [8, n, n, n] of a grid [side^3] shifted by `shift`: block u (index
/// uz * 4 + uy * 2 + ux) at j holds the grid at 2j + u - shift on every axis, zero outside.
fn gather(grid: &[f32], side: usize, shift: usize, n: usize, blocks: &mut [f32]) {
    let n3 = n * n * n;
    for (u, block) in blocks.chunks_exact_mut(n3).enumerate() {
        let [uz, uy, ux] = [u >> 2, (u >> 1) & 1, u & 1];
        for jz in 0..n {
            for jy in 0..n {
                let row = &mut block[(jz * n + jy) * n..(jz * n + jy + 1) * n];
                match (source(jz, uz, shift, side), source(jy, uy, shift, side)) {
                    (Some(z), Some(y)) => {
                        let line = &grid[(z * side + y) * side..(z * side + y + 1) * side];
                        for (jx, v) in row.iter_mut().enumerate() {
                            *v = source(jx, ux, shift, side).map_or(0.0, |x| line[x]);
                        }
                    }
                    _ => row.fill(0.0),
                }
            }
        }
    }
}

/// The adjoint of [`gather`]: each grid cell [side^3] takes the one phase-block value that
/// reads it, or zero when no phase cell reads it (a cell past 2n - shift, which a stride-2
/// convolution without padding on an odd grid never reads).
fn scatter(blocks: &[f32], n: usize, shift: usize, side: usize, grid: &mut [f32]) {
    let phase = |i: usize| ((i + shift) / 2, (i + shift) % 2);
    for z in 0..side {
        let (jz, uz) = phase(z);
        for y in 0..side {
            let (jy, uy) = phase(y);
            let line = &mut grid[(z * side + y) * side..(z * side + y + 1) * side];
            if jz >= n || jy >= n {
                line.fill(0.0);
                continue;
            }
            for (x, v) in line.iter_mut().enumerate() {
                let (jx, ux) = phase(x);
                let u = uz * 4 + uy * 2 + ux;
                *v = if jx < n { blocks[((u * n + jz) * n + jy) * n + jx] } else { 0.0 };
            }
        }
    }
}

/// Which way an operation goes: grid to phases, or phases to grid.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Direction {
    ToPhases,
    ToGrid,
}

/// One rearrangement: the grid's side, the shift, and the phase blocks' side.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    side: usize,
    shift: usize,
    n: usize,
}

fn run(t: &FlexTensor, g: Geometry, direction: Direction) -> FlexTensor {
    let dims = t.shape().dims::<5>();
    let (n3, s3) = (g.n.pow(3), g.side.pow(3));
    let src = contiguous(t);
    let (per_in, per_out, out_dims) = match direction {
        Direction::ToPhases => (s3, 8 * n3, [dims[0], dims[1] * 8, g.n, g.n, g.n]),
        Direction::ToGrid => (8 * n3, s3, [dims[0], dims[1] / 8, g.side, g.side, g.side]),
    };
    let groups = dims[0] * dims[1] * dims[2] * dims[3] * dims[4] / per_in.max(1);
    let mut out = vec![0f32; groups * per_out];
    if per_in > 0 && per_out > 0 {
        out.par_chunks_mut(per_out).zip(src.par_chunks(per_in)).for_each(|(dst, from)| match direction {
            Direction::ToPhases => gather(from, g.side, g.shift, g.n, dst),
            Direction::ToGrid => scatter(from, g.n, g.shift, g.side, dst),
        });
    }
    FlexTensor::from_data(TensorData::new(out, out_dims))
}

#[derive(Debug)]
struct Rearrange;

impl Backward<Flex, 1> for Rearrange {
    type State = (Geometry, Direction);

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (g, direction) = ops.state;
        let back = if direction == Direction::ToPhases { Direction::ToGrid } else { Direction::ToPhases };
        if let Some(node) = node {
            grads.register::<Flex>(node.id, run(&grad, g, back));
        }
    }
}

fn rearrange(x: &Tensor<5>, g: Geometry, direction: Direction) -> Option<Tensor<5>> {
    if let Ok(x) = x.clone().try_into_primitive::<FlexAutodiff>() {
        let out = match Rearrange.prepare::<NoCheckpointing>([x.node()]).compute_bound().stateful() {
            OpsKind::Tracked(prep) => {
                let out = run(x.primitive(), g, direction);
                prep.finish((g, direction), out)
            }
            OpsKind::UnTracked(prep) => prep.finish(run(x.primitive(), g, direction)),
        };
        return Some(Tensor::from_primitive::<FlexAutodiff>(out));
    }
    let x = x.clone().try_into_primitive::<Flex>().ok()?;
    Some(Tensor::from_primitive::<Flex>(run(&x, g, direction)))
}

/// x [B, C, d, d, d] as its phases [B, 8C, n, n, n]: channel c * 8 + (uz * 4 + uy * 2 + ux) at
/// (jz, jy, jx) is x at (2jz + uz - shift, ...), zero outside; cells of x past 2n - shift are
/// not read. None when x is not a Flex tensor.
pub fn space_to_depth(x: &Tensor<5>, shift: usize, n: usize) -> Option<Tensor<5>> {
    let [_, _, d, h, w] = x.dims();
    assert!(d == h && h == w, "space_to_depth: a cubic grid, not {d}x{h}x{w}");
    rearrange(x, Geometry { side: d, shift, n }, Direction::ToPhases)
}

/// The inverse arrangement: phases [B, 8O, n, n, n] to the grid [B, O, side^3] whose cell i
/// (per axis) is phase (i + shift) % 2 at (i + shift) / 2. None when not a Flex tensor.
pub fn depth_to_space(phases: &Tensor<5>, shift: usize, side: usize) -> Option<Tensor<5>> {
    let [_, c8, n, h, w] = phases.dims();
    assert!(
        c8.is_multiple_of(8) && n == h && h == w && 2 * n >= side + shift,
        "depth_to_space: {c8} channels of {n}x{h}x{w} into {side}^3 shifted by {shift}"
    );
    rearrange(phases, Geometry { side, shift, n }, Direction::ToGrid)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gather_and_scatter_are_adjoint_and_scatter_inverts_gather() {
        // <gather(a), b> = <a, scatter(b)> for every shift and side the strided convs use:
        // phases reaching past the grid (2n > side + shift), odd sides, and a grid whose last
        // cell no phase reads (side 7, no shift, n 3).
        let mut seed = 1u32;
        let mut next = move || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        for (side, shift, n) in [(4, 1, 3), (5, 1, 3), (1, 0, 1), (7, 0, 4), (6, 2, 4), (3, 1, 2), (7, 0, 3)] {
            let a: Vec<f32> = (0..side * side * side).map(|_| next()).collect();
            let b: Vec<f32> = (0..8 * n * n * n).map(|_| next()).collect();
            let mut ga = vec![f32::NAN; 8 * n * n * n];
            gather(&a, side, shift, n, &mut ga);
            let mut sb = vec![f32::NAN; side * side * side];
            scatter(&b, n, shift, side, &mut sb);
            let left: f64 = ga.iter().zip(&b).map(|(x, y)| (x * y) as f64).sum();
            let right: f64 = a.iter().zip(&sb).map(|(x, y)| (x * y) as f64).sum();
            assert!((left - right).abs() < 1e-4, "side {side} shift {shift} n {n}: {left} against {right}");
            let mut back = vec![f32::NAN; side * side * side];
            scatter(&ga, n, shift, side, &mut back);
            // The grid back from its phases, zero where no phase reads it.
            let read = |i: usize| i + shift < 2 * n;
            let expected: Vec<f32> = (0..side * side * side)
                .map(|i| {
                    let (z, y, x) = (i / (side * side), i / side % side, i % side);
                    if read(z) && read(y) && read(x) {
                        a[i]
                    } else {
                        0.0
                    }
                })
                .collect();
            assert_eq!(back, expected, "side {side} shift {shift} n {n}: the grid back from its phases");
        }
    }
}
