//! Where a training step's time goes: forward, backward and the SGD update of the whole
//! two-stream network at batch 64, five steps after one warm-up.
//! `cargo run --release -p twinpick-perception --example train_step_times`; threads:
//! `RAYON_NUM_THREADS`.

use burn::nn::loss::CrossEntropyLossConfig;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Distribution, Int, Tensor, TensorData};
use std::time::Instant;
use twinpick_perception::classifier::TwoStream;
use twinpick_perception::classifier::sgd::{Momentum, Sgd};

fn main() {
    twinpick_kernels::reuse_freed_buffers();
    let d = Device::flex().autodiff();
    let b = 64;
    let mut model = TwoStream::new(51, &d);
    let mut optim = ModuleOptimizer::from(Sgd {
        momentum: Some(Momentum {
            momentum: 0.9,
            dampening: 0.0,
        }),
        weight_decay: 0.0,
    });
    let rgb = Tensor::<4>::random([b, 3, 64, 64], Distribution::Normal(0.0, 1.0), &d);
    let depth = Tensor::<4>::random([b, 1, 64, 64], Distribution::Normal(0.0, 1.0), &d);
    let labels: Vec<i64> = (0..64).map(|i| i % 51).collect();
    let labels = Tensor::<1, Int>::from_data(TensorData::new(labels, [64]), &d);
    let loss_fn = CrossEntropyLossConfig::new().init(&d);
    for it in 0..6 {
        let t0 = Instant::now();
        let out = model.forward(rgb.clone(), depth.clone());
        let loss = loss_fn.forward(out, labels.clone());
        let _ = loss.clone().into_data();
        let t1 = Instant::now();
        let grads = loss.backward();
        let t2 = Instant::now();
        let grads = GradientsParams::from_grads(grads, &model);
        model = optim.step(0.01, model, grads);
        let _ = model.rgb.fc.weight.val().slice([0..1, 0..1]).into_data();
        let t3 = Instant::now();
        if it > 0 {
            println!(
                "forward {:.1} ms  backward {:.1} ms  step {:.1} ms",
                (t1 - t0).as_secs_f64() * 1e3,
                (t2 - t1).as_secs_f64() * 1e3,
                (t3 - t2).as_secs_f64() * 1e3
            );
        }
    }
}
