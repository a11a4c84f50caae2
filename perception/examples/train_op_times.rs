//! Where the training ops' time goes, layer by layer, at batch 64: the convolution's forward
//! pass and its two gradients, and batch norm + ReLU + pooling + dropout forward and backward
//! (best of five each). The first layer of each stream, then the second and third layers of
//! one stream, then its FC 10,368 -> 512 with ReLU (the step runs these twice). `cargo run --release -p twinpick-perception
//! --example train_op_times`; threads: `RAYON_NUM_THREADS`.

use std::time::Instant;
use twinpick_kernels::conv::ConvShape;
use twinpick_kernels::train_conv::{conv_forward, conv_input_grad, conv_weight_grad};
use twinpick_kernels::train_dense::{DenseShape, linear_relu, linear_relu_backward};
use twinpick_kernels::train_norm::{
    Dropout, MapShape, channel_stats, norm_relu_pool_backward, norm_relu_pool_with,
};

fn best_ms<T>(mut f: impl FnMut() -> T) -> f64 {
    (0..5)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn values(n: usize) -> Vec<f32> {
    (0..n)
        .map(|i| ((i * 7919) % 1000) as f32 / 1000.0 - 0.5)
        .collect()
}

fn main() {
    twinpick_kernels::reuse_freed_buffers();
    let batch = 64;
    let layers = [
        ("rgb conv1", 3, 32, 64, true, None),
        ("depth conv1", 1, 32, 64, true, None),
        ("conv2", 32, 64, 30, true, Some(0.8)),
        ("conv3", 64, 128, 13, false, Some(0.6)),
    ];
    for (name, channels_in, channels_out, side, pool, keep) in layers {
        let s = ConvShape {
            channels_in,
            channels_out,
            height: side,
            width: side,
            kernel: 5,
            pool: false,
        };
        let x = values(batch * channels_in * side * side);
        let w = values(channels_out * s.column_rows());
        let (ho, wo) = s.convolved();
        let dz = values(batch * channels_out * ho * wo);
        let forward = best_ms(|| conv_forward(&x, batch, &w, &s));
        let weight_grad = best_ms(|| conv_weight_grad(&x, &dz, batch, &s));
        // The first layer's input is the image, which needs no gradient.
        let input_grad = if channels_in > 3 {
            best_ms(|| conv_input_grad(&w, &dz, batch, &s))
        } else {
            0.0
        };
        let map = MapShape {
            batch,
            channels: channels_out,
            height: ho,
            width: wo,
            pool,
        };
        let gamma = vec![1.0; channels_out];
        let beta = vec![0.0; channels_out];
        let dropout = || keep.map(|keep| Dropout { keep, seed: 3 });
        // The convolution hands batch norm its statistics.
        let stats = channel_stats(&dz, &map, 1e-5);
        let norm =
            best_ms(|| norm_relu_pool_with(&dz, stats.clone(), &gamma, &beta, dropout(), &map));
        let kept = norm_relu_pool_with(&dz, stats.clone(), &gamma, &beta, dropout(), &map);
        let grad_output = values(kept.output.len());
        let norm_back = best_ms(|| {
            norm_relu_pool_backward(&dz, &gamma, &beta, dropout(), &kept, &grad_output, &map)
        });
        println!(
            "{name:<12} conv {forward:6.1} | dW {weight_grad:6.1} | dx {input_grad:6.1} | \
             norm {norm:5.1} | norm backward {norm_back:5.1} ms"
        );
    }
    let s = DenseShape {
        batch,
        inputs: 10_368,
        outputs: 512,
    };
    let x = values(batch * s.inputs);
    let w: Vec<f32> = values(s.inputs * s.outputs)
        .iter()
        .map(|v| v * 0.01)
        .collect();
    let b = values(s.outputs);
    let forward = best_ms(|| linear_relu(&x, &w, &b, &s));
    let y = linear_relu(&x, &w, &b, &s);
    let grad_output = values(y.len());
    let backward = best_ms(|| linear_relu_backward(&x, &w, &y, &grad_output, &s, true));
    println!(
        "{:<12} forward {forward:6.1} | backward {backward:6.1} ms",
        "fc"
    );
}
