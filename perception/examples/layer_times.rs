//! Where inference time goes: each layer of burn's own forward pass (mean of 20 runs after 10
//! warm-ups), then the fused path's best of 30. `cargo run --release -p twinpick-perception
//! --example layer_times -- [BATCH]` (default 1); threads: `RAYON_NUM_THREADS`.

use burn::module::Module;
use burn::tensor::{Device, Distribution, Tensor};
use std::time::Instant;
use twinpick_perception::classifier::TwoStream;
use twinpick_perception::classifier::fused::FoldedTwoStream;

fn main() {
    twinpick_kernels::reuse_freed_buffers();
    let batch: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let device = Device::flex();
    let model = TwoStream::new(51, &device).valid();
    let rgb = Tensor::<4>::random([batch, 3, 64, 64], Distribution::Normal(0.0, 1.0), &device);
    let depth = Tensor::<4>::random([batch, 1, 64, 64], Distribution::Normal(0.0, 1.0), &device);
    let mut layers: Vec<(String, f64)> = Vec::new();
    for run in 0..30 {
        let mut since = Instant::now();
        let mut k = 0;
        let out = model.forward_traced(
            rgb.clone(),
            depth.clone(),
            &mut |name: &str, _: &[usize], _: usize| {
                let ms = since.elapsed().as_secs_f64() * 1e3;
                if run >= 10 {
                    if layers.len() <= k {
                        layers.push((name.to_string(), 0.0));
                    }
                    layers[k].1 += ms / 20.0;
                }
                k += 1;
                since = Instant::now();
            },
        );
        let _ = out.into_data();
    }
    for (name, ms) in layers.iter().filter(|(_, ms)| *ms >= 0.05) {
        println!("{name:<24} {ms:8.3} ms");
    }
    println!(
        "burn layers, total   {:8.3} ms",
        layers.iter().map(|l| l.1).sum::<f64>()
    );
    let folded = FoldedTwoStream::fold(&model);
    let best = (0..30)
        .map(|_| {
            let t = Instant::now();
            let _ = folded.forward(rgb.clone(), depth.clone()).into_data();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min);
    println!("fused, best of 30    {best:8.3} ms");
}
