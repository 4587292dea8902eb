//! Rotated copies of a query feature grid, the correlation kernels of every level.
//!
//! Each output voxel of each rotation is a trilinear blend of eight input voxels, read from a
//! [`SampleTable`]. Written with burn's tensor ops this is eight gathers, eight products and
//! seven sums over the whole [C, J * k^3] block, with the index and weight tensors built from
//! the table on every call, and a backward of eight scatters into zeroed buffers, all on one
//! thread on Flex. This module computes it as one tracked Flex autodiff operation instead: the
//! forward pass in parallel over rotations, the backward in parallel over channels (each
//! channel's gradient summed in a fixed order, so runs are reproducible whatever the thread
//! count). Tensors on other backends take the tensor-op form ([`rotate_kernels_with_ops`]),
//! which gives the same values.

use crate::fast_conv::{contiguous, FlexAutodiff};
use crate::sampling::SampleTable;
use burn::tensor::{Device, Int, Tensor, TensorData};
use burn_autodiff::checkpoint::base::Checkpointer;
use burn_autodiff::checkpoint::strategy::NoCheckpointing;
use burn_autodiff::grads::Gradients;
use burn_autodiff::ops::{Backward, Ops, OpsKind};
use burn_backend::TensorMetadata;
use burn_flex::{Flex, FlexTensor};
use rayon::prelude::*;
use std::sync::Arc;

/// Copies of a [C, k, k, k] feature grid rotated by each rotation of `table`, as conv weights
/// [J, C, k, k, k]; gradients flow to the grid.
pub fn rotate_kernels(q: Tensor<4>, table: &Arc<SampleTable>, device: &Device) -> Tensor<5> {
    let [_, k, kh, kw] = q.dims();
    assert!(k == kh && k == kw, "rotate_kernels: a cubic grid, not {k}x{kh}x{kw}");
    assert!(
        table.indices.len().is_multiple_of(k * k * k) && table.indices.len() == table.weights.len(),
        "rotate_kernels: a table of {} entries for a {k}^3 grid",
        table.indices.len()
    );
    match flex_tracked(&q, table).or_else(|| flex_plain(&q, table)) {
        Some(out) => out,
        None => rotate_kernels_with_ops(q, table, device),
    }
}

/// [`rotate_kernels`] as burn tensor ops (gathers, products and sums), for any backend.
pub fn rotate_kernels_with_ops(q: Tensor<4>, table: &SampleTable, device: &Device) -> Tensor<5> {
    let [c, k, _, _] = q.dims();
    let n = k * k * k;
    let j = table.indices.len() / n;
    // Column n is zero: the table points corners outside the grid there.
    let flat = Tensor::cat(vec![q.reshape([c, n]), Tensor::zeros([c, 1], device)], 1);
    let mut acc: Option<Tensor<2>> = None;
    for corner in 0..8 {
        let idx: Vec<i64> = table.indices.iter().map(|i| i[corner] as i64).collect();
        let idx = Tensor::<1, Int>::from_data(TensorData::new(idx, [j * n]), device);
        let w: Vec<f32> = table.weights.iter().map(|w| w[corner]).collect();
        let w = Tensor::<2>::from_data(TensorData::new(w, [1, j * n]), device);
        let term = flat.clone().select(1, idx) * w;
        acc = Some(match acc {
            None => term,
            Some(a) => a + term,
        });
    }
    acc.expect("eight corners").reshape([c, j, k, k, k]).swap_dims(0, 1)
}

fn flex_tracked(q: &Tensor<4>, table: &Arc<SampleTable>) -> Option<Tensor<5>> {
    let q = q.clone().try_into_primitive::<FlexAutodiff>().ok()?;
    let out = match RotateKernels.prepare::<NoCheckpointing>([q.node()]).compute_bound().stateful() {
        OpsKind::Tracked(prep) => {
            let dims = q.primitive().shape().dims::<4>();
            let out = forward(q.primitive(), table);
            prep.finish((table.clone(), dims), out)
        }
        OpsKind::UnTracked(prep) => prep.finish(forward(q.primitive(), table)),
    };
    Some(Tensor::from_primitive::<FlexAutodiff>(out))
}

fn flex_plain(q: &Tensor<4>, table: &SampleTable) -> Option<Tensor<5>> {
    let q = q.clone().try_into_primitive::<Flex>().ok()?;
    Some(Tensor::from_primitive::<Flex>(forward(&q, table)))
}

#[derive(Debug)]
struct RotateKernels;

impl Backward<Flex, 1> for RotateKernels {
    /// The table and the input grid's shape [C, k, k, k].
    type State = (Arc<SampleTable>, [usize; 4]);

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (table, dims) = ops.state;
        if let Some(node) = node {
            grads.register::<Flex>(node.id, backward(&grad, &table, dims));
        }
    }
}

/// out[r, c, m] = sum over the corners of weight * q[c, index], corners in table order (the
/// order the tensor-op form adds them in, so both give the same values).
fn forward(q: &FlexTensor, table: &SampleTable) -> FlexTensor {
    let [c, k, _, _] = q.shape().dims::<4>();
    let n = k * k * k;
    let j = table.indices.len() / n;
    let src = contiguous(q);
    let mut out = vec![0f32; j * c * n];
    if n > 0 {
        out.par_chunks_mut(c * n).enumerate().for_each(|(r, block)| {
            let (idx, w) = (&table.indices[r * n..(r + 1) * n], &table.weights[r * n..(r + 1) * n]);
            for (row, dst) in src.chunks_exact(n).zip(block.chunks_exact_mut(n)) {
                for ((d, i), w) in dst.iter_mut().zip(idx).zip(w) {
                    let mut acc = 0f32;
                    for corner in 0..8 {
                        let at = i[corner] as usize;
                        // An index of n is a corner outside the grid (weight 0).
                        if at < n {
                            acc += row[at] * w[corner];
                        }
                    }
                    *d = acc;
                }
            }
        });
    }
    FlexTensor::from_data(TensorData::new(out, [j, c, k, k, k]))
}

/// d loss / d q[c, i] = sum over rotations, output voxels and corners reading i of weight *
/// grad[r, c, m]; each channel's sum on one thread, in rotation, voxel, corner order.
fn backward(grad: &FlexTensor, table: &SampleTable, dims: [usize; 4]) -> FlexTensor {
    let [c, k, _, _] = dims;
    let n = k * k * k;
    let j = table.indices.len() / n;
    let g = contiguous(grad);
    let mut out = vec![0f32; c * n];
    if n > 0 {
        out.par_chunks_mut(n).enumerate().for_each(|(ci, row)| {
            for r in 0..j {
                let gr = &g[(r * c + ci) * n..(r * c + ci + 1) * n];
                let (idx, w) = (&table.indices[r * n..(r + 1) * n], &table.weights[r * n..(r + 1) * n]);
                for ((gv, i), w) in gr.iter().zip(idx).zip(w) {
                    for corner in 0..8 {
                        let at = i[corner] as usize;
                        if at < n {
                            row[at] += w[corner] * gv;
                        }
                    }
                }
            }
        });
    }
    FlexTensor::from_data(TensorData::new(out, dims))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::rotation_table;
    use crate::so3_grid::So3Grid;
    use rand::{Rng, SeedableRng};

    /// The output, and the grid's gradient under the loss sum(out * r), of the fast operation
    /// or of the tensor-op form.
    fn run(fast: bool, c: usize, k: usize, table: &Arc<SampleTable>, seed: u64) -> (Vec<f32>, Vec<f32>) {
        let device = Device::flex().autodiff();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut values = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0..1.0)).collect() };
        let q: Tensor<4> =
            Tensor::from_data(TensorData::new(values(c * k * k * k), [c, k, k, k]), &device).require_grad();
        if fast {
            assert!(flex_tracked(&q, table).is_some(), "Flex autodiff tensors take the tracked operation");
        }
        let out = if fast {
            rotate_kernels(q.clone(), table, &device)
        } else {
            rotate_kernels_with_ops(q.clone(), table, &device)
        };
        let shape = out.dims();
        let r: Tensor<5> = Tensor::from_data(TensorData::new(values(shape.iter().product()), shape), &device);
        let values_out: Vec<f32> = out.clone().into_data().try_to_vec().unwrap();
        let g = (out * r).sum().backward();
        (values_out, q.grad(&g).expect("a gradient").into_data().try_to_vec().unwrap())
    }

    fn tables(k: usize) -> Vec<Arc<SampleTable>> {
        // Level 0's 72 rotations (many of whose corners fall outside the grid near its
        // border), then one rotation alone.
        let grid = So3Grid::new(0);
        vec![Arc::new(rotation_table(&grid.rotations, k)), Arc::new(rotation_table(&grid.rotations[5..6], k))]
    }

    #[test]
    fn the_tracked_operation_gives_the_tensor_ops_values_and_gradients() {
        // A 1^3 grid (every rotation keeps its one voxel), an even side (the centre between
        // voxels), and odd sides.
        for (i, (c, k)) in [(2, 1), (3, 4), (2, 5), (1, 7)].into_iter().enumerate() {
            for (t, table) in tables(k).iter().enumerate() {
                if k > 1 && t == 0 {
                    let outside = (k * k * k) as u32;
                    assert!(table.indices.iter().any(|i| i.contains(&outside)), "no corner outside the grid");
                }
                let (out_fast, grad_fast) = run(true, c, k, table, 3 + i as u64);
                let (out_ops, grad_ops) = run(false, c, k, table, 3 + i as u64);
                // The same products added in the same order.
                assert_eq!(out_fast, out_ops, "c {c} k {k} table {t}: values");
                let scale = grad_ops.iter().fold(1f32, |m, v| m.max(v.abs()));
                for (j, (a, b)) in grad_fast.iter().zip(&grad_ops).enumerate() {
                    assert!((a - b).abs() <= 1e-5 * scale, "c {c} k {k} table {t}: grad[{j}] {a} against {b}");
                }
            }
        }
    }

    #[test]
    fn without_autodiff_it_gives_the_tensor_ops_values() {
        let device = Device::flex();
        let q: Tensor<4> = Tensor::random([3, 5, 5, 5], burn::tensor::Distribution::Normal(0.0, 1.0), &device);
        let table = &tables(5)[0];
        assert!(flex_tracked(&q, table).is_none(), "plain Flex tensors are not tracked");
        assert!(flex_plain(&q, table).is_some());
        let a: Vec<f32> = rotate_kernels(q.clone(), table, &device).into_data().try_to_vec().unwrap();
        let b: Vec<f32> = rotate_kernels_with_ops(q, table, &device).into_data().try_to_vec().unwrap();
        assert_eq!(a, b);
    }
}
