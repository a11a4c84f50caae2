//! The two-stream classifier on the CPU (burn flex): inference at batch 1 and 8 (a frame's
//! objects), and one SGD step of the whole network at batch 64 (the training ops, and burn's
//! own layers), as ../shared/bench/bench_cnn.py times PyTorch and ONNX Runtime. Threads:
//! rayon's pool (`RAYON_NUM_THREADS`). The fused path uses the CPU's matrix tiles where it has
//! them; `TWINPICK_AMX=0` times it on the vector units alone.

use burn::module::Module;
use burn::nn::loss::CrossEntropyLossConfig;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Distribution, Int, Tensor, TensorData};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use twinpick_perception::classifier::TwoStream;
use twinpick_perception::classifier::fused::FoldedTwoStream;
use twinpick_perception::classifier::sgd::{Momentum, Sgd};
use twinpick_perception::classifier::store::rounded_to_f16;

const CLASSES: usize = 51;

fn inputs(batch: usize, device: &Device) -> (Tensor<4>, Tensor<4>) {
    (
        Tensor::random([batch, 3, 64, 64], Distribution::Normal(0.0, 1.0), device),
        Tensor::random([batch, 1, 64, 64], Distribution::Normal(0.0, 1.0), device),
    )
}

fn inference(c: &mut Criterion) {
    twinpick_kernels::reuse_freed_buffers();
    let device = Device::flex();
    let model = TwoStream::new(CLASSES, &device).valid();
    let folded = FoldedTwoStream::fold(&model);
    // The weights as a half-precision model file holds them (the shipped model is one): the
    // FCs then read f16.
    let folded_f16 = FoldedTwoStream::fold(&rounded_to_f16(model.clone()));
    for batch in [1, 8] {
        let (rgb, depth) = inputs(batch, &device);
        // burn's own layers, then the fused path the classifier takes on flex.
        c.bench_function(&format!("classifier/infer_b{batch}"), |b| {
            b.iter(|| {
                let p =
                    burn::tensor::activation::softmax(model.forward(rgb.clone(), depth.clone()), 1);
                black_box(p.into_data())
            })
        });
        c.bench_function(&format!("classifier/infer_fused_b{batch}"), |b| {
            b.iter(|| {
                let p = burn::tensor::activation::softmax(
                    folded.forward(rgb.clone(), depth.clone()),
                    1,
                );
                black_box(p.into_data())
            })
        });
        c.bench_function(&format!("classifier/infer_fused_f16_b{batch}"), |b| {
            b.iter(|| {
                let p = burn::tensor::activation::softmax(
                    folded_f16.forward(rgb.clone(), depth.clone()),
                    1,
                );
                black_box(p.into_data())
            })
        });
    }
}

fn training_step(c: &mut Criterion) {
    twinpick_kernels::reuse_freed_buffers();
    let device = Device::flex().autodiff();
    // Held in an Option so that each step moves the model into the optimizer, as training
    // does: a clone would share the parameters' storage and make the update copy it first.
    let mut model = Some(TwoStream::new(CLASSES, &device));
    let mut optim = ModuleOptimizer::from(Sgd {
        momentum: Some(Momentum {
            momentum: 0.9,
            dampening: 0.0,
        }),
        weight_decay: 0.0,
    });
    let loss_fn = CrossEntropyLossConfig::new().init(&device);
    let (rgb, depth) = inputs(64, &device);
    let labels: Vec<i64> = (0..64).map(|i| i % CLASSES as i64).collect();
    let labels = Tensor::<1, Int>::from_data(TensorData::new(labels, [64]), &device);
    let mut group = c.benchmark_group("classifier");
    group.sample_size(10);
    // The training ops (what `twinpick train` runs on flex), then burn's own layers
    // (`forward_traced` takes them on every device).
    for (name, own_layers) in [("sgd_step_b64", false), ("sgd_step_b64_burn_layers", true)] {
        group.bench_function(name, |b| {
            b.iter(|| {
                let (r, d) = (rgb.clone(), depth.clone());
                let Some(current) = model.take() else {
                    unreachable!("every step puts the model back")
                };
                let logits = if own_layers {
                    current.forward_traced(r, d, &mut |_: &str, _: &[usize], _: usize| {})
                } else {
                    current.forward(r, d)
                };
                let loss = loss_fn.forward(logits, labels.clone());
                let grads = GradientsParams::from_grads(loss.backward(), &current);
                model = Some(optim.step(0.01, current, grads));
                black_box(loss.into_data())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, inference, training_step);
criterion_main!(benches);
