//! The convolutions' product counters (`fast_conv::product_work`), which `kt bench policy`
//! divides by the step time. Alone in this file: the counters are process-wide, so no other
//! test may run convolutions beside these.

use burn::tensor::{Device, Tensor, TensorData};
use policy::fast_conv::{conv3d_stride1, product_work};

fn ramp<const D: usize>(shape: [usize; D], device: &Device) -> Tensor<D> {
    let n: usize = shape.iter().product();
    let values: Vec<f32> = (0..n).map(|i| ((i * 7) % 11) as f32 * 0.1 - 0.5).collect();
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// Multiply-adds added to the counters while `f` runs.
fn counted(f: impl FnOnce()) -> u64 {
    let before = product_work();
    f();
    let added = product_work().since(before);
    assert!(added.multiply_adds == 0 || added.thread_seconds > 0.0, "products counted without their time");
    added.multiply_adds
}

#[test]
fn the_counters_hold_each_pass_multiply_adds() {
    let plain = Device::flex();
    // 2 input channels, 3 output channels, 3^3 taps: 54 multiply-adds per output value.
    // "Same" padding on a 4^3 grid: 64 cells x 3 channels x 54 = 10,368.
    let macs = counted(|| {
        let _ = conv3d_stride1(ramp([1, 2, 4, 4, 4], &plain), ramp([3, 2, 3, 3, 3], &plain), None, 1);
    });
    assert_eq!(macs, 10_368, "forward, same padding");
    // No padding on 5^3: 3^3 cells x 3 channels x 54 = 4,374; a batch of two doubles it.
    let macs = counted(|| {
        let _ = conv3d_stride1(ramp([2, 2, 5, 5, 5], &plain), ramp([3, 2, 3, 3, 3], &plain), None, 0);
    });
    assert_eq!(macs, 2 * 4_374, "forward, valid padding, batch of two");
    // An empty grid (zero cells) does no products at all.
    let macs = counted(|| {
        let out = conv3d_stride1(ramp([1, 2, 0, 4, 4], &plain), ramp([3, 2, 1, 1, 1], &plain), None, 0);
        assert_eq!(out.dims(), [1, 3, 0, 4, 4]);
    });
    assert_eq!(macs, 0, "an empty grid");

    // Training: the forward pass, then the weight gradient (54 rows x 3 channels x 64 cells) and
    // the input gradient (the flipped kernel: 64 cells x 2 channels x 81) = 3 x 10,368; with an
    // input that needs no gradient, the input gradient is skipped: 2 x 10,368.
    let tracked = Device::flex().autodiff();
    for (input_grad, expected) in [(true, 3 * 10_368), (false, 2 * 10_368)] {
        let macs = counted(|| {
            let x = ramp([1, 2, 4, 4, 4], &tracked);
            let x = if input_grad { x.require_grad() } else { x };
            let w = ramp([3, 2, 3, 3, 3], &tracked).require_grad();
            let grads = conv3d_stride1(x.clone(), w.clone(), None, 1).sum().backward();
            assert!(w.grad(&grads).is_some());
            assert_eq!(x.grad(&grads).is_some(), input_grad);
        });
        assert_eq!(macs, expected, "forward and backward, input gradient {input_grad}");
    }
}
