//! Instance normalisation followed by a leaky ReLU, the U-Net blocks' activation, as one
//! operation.
//!
//! burn's `InstanceNorm` then `leaky_relu` is about ten whole-tensor element-wise operations
//! forward (mean, subtraction, square, mean, square root, division, scale, shift, comparison,
//! select) and as many backward, each a pass over the activations on one thread on Flex: the
//! largest part of the training step's serial time. This module computes the same function as
//! one tracked Flex autodiff operation, one pass per (sample, channel) in parallel, with the
//! backward in closed form. The statistics are accumulated in f64, so values agree with burn's
//! to rounding, not bit for bit. The parameters stay the `InstanceNorm`'s, so checkpoints are
//! unchanged; tensors on other backends, and a norm without affine parameters, take burn's own
//! operations.

use crate::fast_conv::{contiguous, FlexAutodiff};
use burn::nn::InstanceNorm;
use burn::tensor::activation::leaky_relu;
use burn::tensor::{Tensor, TensorData};
use burn_autodiff::checkpoint::base::Checkpointer;
use burn_autodiff::checkpoint::strategy::NoCheckpointing;
use burn_autodiff::grads::Gradients;
use burn_autodiff::ops::{Backward, Ops, OpsKind};
use burn_backend::TensorMetadata;
use burn_flex::{Flex, FlexTensor};
use rayon::prelude::*;

/// `leaky_relu(norm.forward(x), slope)` for x of [B, C, ...cells].
pub fn norm_leaky_relu(norm: &InstanceNorm, x: Tensor<5>, slope: f64) -> Tensor<5> {
    if let (Some(gamma), Some(beta)) = (&norm.gamma, &norm.beta) {
        let (gamma, beta) = (gamma.val(), beta.val());
        let fused = flex_tracked(&x, &gamma, &beta, norm.epsilon, slope)
            .or_else(|| flex_plain(&x, &gamma, &beta, norm.epsilon, slope));
        if let Some(y) = fused {
            return y;
        }
    }
    leaky_relu(norm.forward(x), slope)
}

/// The constants of one call: the norm's epsilon and the activation's negative slope.
#[derive(Debug, Clone, Copy)]
struct Constants {
    epsilon: f64,
    slope: f64,
}

fn flex_tracked(x: &Tensor<5>, gamma: &Tensor<1>, beta: &Tensor<1>, epsilon: f64, slope: f64) -> Option<Tensor<5>> {
    let x = x.clone().try_into_primitive::<FlexAutodiff>().ok()?;
    let g = gamma.clone().try_into_primitive::<FlexAutodiff>().ok()?;
    let b = beta.clone().try_into_primitive::<FlexAutodiff>().ok()?;
    let k = Constants { epsilon, slope };
    let out = match NormLeakyRelu.prepare::<NoCheckpointing>([x.node(), g.node(), b.node()]).compute_bound().stateful()
    {
        OpsKind::Tracked(prep) => {
            let (xp, gp, bp) = (x.primitive().clone(), g.primitive().clone(), b.primitive().clone());
            let out = forward(&xp, &gp, &bp, k);
            prep.finish((xp, gp, bp, k), out)
        }
        OpsKind::UnTracked(prep) => prep.finish(forward(x.primitive(), g.primitive(), b.primitive(), k)),
    };
    Some(Tensor::from_primitive::<FlexAutodiff>(out))
}

fn flex_plain(x: &Tensor<5>, gamma: &Tensor<1>, beta: &Tensor<1>, epsilon: f64, slope: f64) -> Option<Tensor<5>> {
    let x = x.clone().try_into_primitive::<Flex>().ok()?;
    let g = gamma.clone().try_into_primitive::<Flex>().ok()?;
    let b = beta.clone().try_into_primitive::<Flex>().ok()?;
    Some(Tensor::from_primitive::<Flex>(forward(&x, &g, &b, Constants { epsilon, slope })))
}

/// Mean and 1 / sqrt(variance + epsilon) of one channel of one sample (biased variance, as
/// burn's group norm).
fn statistics(x: &[f32], epsilon: f64) -> (f32, f32) {
    let n = x.len().max(1) as f64;
    let mean = x.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = x.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
    (mean as f32, (1.0 / (var + epsilon).sqrt()) as f32)
}

fn forward(x: &FlexTensor, gamma: &FlexTensor, beta: &FlexTensor, k: Constants) -> FlexTensor {
    let dims = x.shape().dims::<5>();
    let [_, c, ..] = dims;
    let n: usize = dims[2..].iter().product();
    let (src, g, b) = (contiguous(x), contiguous(gamma), contiguous(beta));
    let slope = k.slope as f32;
    let mut out = vec![0f32; src.len()];
    if n > 0 {
        out.par_chunks_mut(n).zip(src.par_chunks(n)).enumerate().for_each(|(i, (dst, xs))| {
            let (mean, inv) = statistics(xs, k.epsilon);
            let (gc, bc) = (g[i % c], b[i % c]);
            for (d, &v) in dst.iter_mut().zip(xs) {
                let z = (v - mean) * inv * gc + bc;
                *d = if z < 0.0 { z * slope } else { z };
            }
        });
    }
    FlexTensor::from_data(TensorData::new(out, dims))
}

#[derive(Debug)]
struct NormLeakyRelu;

impl Backward<Flex, 3> for NormLeakyRelu {
    /// The input, gamma, beta and the constants.
    type State = (FlexTensor, FlexTensor, FlexTensor, Constants);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_g, node_b] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (x, gamma, beta, k) = ops.state;
        let (gx, gg, gb) = backward(&x, &gamma, &beta, &grad, k);
        if let Some(node) = node_x {
            grads.register::<Flex>(node.id, gx);
        }
        if let Some(node) = node_g {
            grads.register::<Flex>(node.id, gg);
        }
        if let Some(node) = node_b {
            grads.register::<Flex>(node.id, gb);
        }
    }
}

/// The gradients of x, gamma and beta. Per (sample, channel), with x^ the normalised input,
/// z = gamma x^ + beta and dz the output gradient through the activation: d beta = sum dz,
/// d gamma = sum dz x^, dx = inv (gamma dz - mean(gamma dz) - x^ mean(gamma dz x^)). The
/// per-sample sums of gamma and beta are added in sample order, so runs are reproducible.
fn backward(
    x: &FlexTensor,
    gamma: &FlexTensor,
    beta: &FlexTensor,
    grad: &FlexTensor,
    k: Constants,
) -> (FlexTensor, FlexTensor, FlexTensor) {
    let dims = x.shape().dims::<5>();
    let [batch, c, ..] = dims;
    let n: usize = dims[2..].iter().product();
    let (src, g, b, dy) = (contiguous(x), contiguous(gamma), contiguous(beta), contiguous(grad));
    let slope = k.slope as f32;
    let mut dx = vec![0f32; src.len()];
    // Per (sample, channel): the sums of dz and of dz x^.
    let mut sums = vec![(0f64, 0f64); batch * c];
    if n > 0 {
        dx.par_chunks_mut(n).zip(sums.par_iter_mut()).enumerate().for_each(|(i, (dxs, sum))| {
            let xs = &src[i * n..(i + 1) * n];
            let dys = &dy[i * n..(i + 1) * n];
            let (mean, inv) = statistics(xs, k.epsilon);
            let (gc, bc) = (g[i % c], b[i % c]);
            let (mut s_dz, mut s_dz_xhat) = (0f64, 0f64);
            // dx holds dz first; the second pass turns it into the input gradient.
            for ((d, &v), &gy) in dxs.iter_mut().zip(xs).zip(dys) {
                let xhat = (v - mean) * inv;
                let z = xhat * gc + bc;
                let dz = if z < 0.0 { gy * slope } else { gy };
                s_dz += dz as f64;
                s_dz_xhat += (dz * xhat) as f64;
                *d = dz;
            }
            *sum = (s_dz, s_dz_xhat);
            let nf = n as f64;
            let (m1, m2) = ((gc as f64 * s_dz / nf) as f32, (gc as f64 * s_dz_xhat / nf) as f32);
            for (d, &v) in dxs.iter_mut().zip(xs) {
                let xhat = (v - mean) * inv;
                *d = inv * (gc * *d - m1 - xhat * m2);
            }
        });
    }
    let (mut dg, mut db) = (vec![0f32; c], vec![0f32; c]);
    for ch in 0..c {
        let (s_b, s_g) =
            (0..batch).fold((0f64, 0f64), |(sb, sg), s| (sb + sums[s * c + ch].0, sg + sums[s * c + ch].1));
        db[ch] = s_b as f32;
        dg[ch] = s_g as f32;
    }
    (
        FlexTensor::from_data(TensorData::new(dx, dims)),
        FlexTensor::from_data(TensorData::new(dg, [c])),
        FlexTensor::from_data(TensorData::new(db, [c])),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Param;
    use burn::nn::InstanceNormConfig;
    use burn::tensor::Device;
    use rand::{Rng, SeedableRng};

    /// Output and the gradients of x, gamma and beta under sum(out * r), fused or burn's.
    fn run(fused: bool, dims: [usize; 5], constant_channel: bool, seed: u64) -> [Vec<f32>; 4] {
        let device = Device::flex().autodiff();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut values =
            |n: usize, lo: f32, hi: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(lo..hi)).collect() };
        let [_, c, ..] = dims;
        let total: usize = dims.iter().product();
        let mut xv = values(total, -2.0, 3.0);
        if constant_channel {
            // Channel 0 of sample 0 constant: variance 0, every x^ 0.
            let n: usize = dims[2..].iter().product();
            xv[..n].iter_mut().for_each(|v| *v = 1.5);
        }
        let x: Tensor<5> = Tensor::from_data(TensorData::new(xv, dims), &device).require_grad();
        let mut norm = InstanceNormConfig::new(c).init(&device);
        // Gammas of both signs and betas that leave a share of each channel below zero.
        norm.gamma = Some(Param::from_tensor(
            Tensor::from_data(TensorData::new(values(c, -1.5, 1.5), [c]), &device).require_grad(),
        ));
        norm.beta = Some(Param::from_tensor(
            Tensor::from_data(TensorData::new(values(c, -0.5, 0.5), [c]), &device).require_grad(),
        ));
        if fused {
            let (g, b) = (norm.gamma.as_ref().unwrap().val(), norm.beta.as_ref().unwrap().val());
            assert!(flex_tracked(&x, &g, &b, norm.epsilon, 0.01).is_some(), "Flex autodiff tensors take the fused op");
        }
        let out =
            if fused { norm_leaky_relu(&norm, x.clone(), 0.01) } else { leaky_relu(norm.forward(x.clone()), 0.01) };
        let r: Tensor<5> = Tensor::from_data(TensorData::new(values(total, -1.0, 1.0), dims), &device);
        let out_values: Vec<f32> = out.clone().into_data().try_to_vec().unwrap();
        let grads = (out * r).sum().backward();
        let flat1 = |t: Option<Tensor<1>>| t.expect("a gradient").into_data().try_to_vec::<f32>().unwrap();
        [
            out_values,
            x.grad(&grads).expect("a gradient").into_data().try_to_vec::<f32>().unwrap(),
            flat1(norm.gamma.as_ref().unwrap().val().grad(&grads)),
            flat1(norm.beta.as_ref().unwrap().val().grad(&grads)),
        ]
    }

    #[test]
    fn the_fused_operation_gives_burns_values_and_gradients() {
        // A batch of 2, a non-cubic grid, a grid of one cell (variance 0: the output is beta's
        // activation and x gets no gradient; burn refuses tensors of two elements or fewer), and
        // a constant channel beside varying ones.
        let cases =
            [([2, 3, 4, 5, 6], false), ([1, 3, 1, 1, 1], false), ([2, 4, 3, 3, 3], true), ([1, 1, 7, 7, 7], false)];
        for (i, (dims, constant)) in cases.into_iter().enumerate() {
            let fused = run(true, dims, constant, 20 + i as u64);
            let burn = run(false, dims, constant, 20 + i as u64);
            for (what, (a, b)) in ["output", "x", "gamma", "beta"].iter().zip(fused.iter().zip(&burn)) {
                assert_eq!(a.len(), b.len(), "{what}");
                let scale = b.iter().fold(1f32, |m, v| m.max(v.abs()));
                for (j, (p, q)) in a.iter().zip(b).enumerate() {
                    assert!((p - q).abs() <= 2e-4 * scale, "case {i} {dims:?} {what}[{j}]: {p} against burn's {q}");
                }
            }
        }
    }

    #[test]
    fn without_autodiff_it_gives_burns_values() {
        let device = Device::flex();
        let x: Tensor<5> = Tensor::random([2, 3, 4, 4, 4], burn::tensor::Distribution::Normal(0.5, 2.0), &device);
        let mut norm = InstanceNormConfig::new(3).init(&device);
        norm.beta = Some(Param::from_tensor(Tensor::from_data(TensorData::new(vec![0.3f32, -0.2, 0.0], [3]), &device)));
        let (g, b) = (norm.gamma.as_ref().unwrap().val(), norm.beta.as_ref().unwrap().val());
        assert!(flex_tracked(&x, &g, &b, norm.epsilon, 0.01).is_none(), "plain Flex tensors are not tracked");
        let a: Vec<f32> = norm_leaky_relu(&norm, x.clone(), 0.01).into_data().try_to_vec().unwrap();
        let r: Vec<f32> = leaky_relu(norm.forward(x), 0.01).into_data().try_to_vec().unwrap();
        for (p, q) in a.iter().zip(&r) {
            assert!((p - q).abs() <= 1e-4, "{p} against burn's {q}");
        }
    }
}
