//! Where the fused inference path's time goes: each of its operations at the network's shapes
//! (both streams' convolutions, their FCs), on the vector units and, where this machine has
//! them, the matrix tiles; the FC from f32 and from f16 weights; best of 50 after 10 warm-ups.
//! `cargo run --release -p twinpick-perception --example fused_layer_times -- [BATCH]`
//! (default 1; `-- BATCH tiles` times the tiles alone, for a profiler); threads:
//! `RAYON_NUM_THREADS`.

use std::time::Instant;
use twinpick_kernels::conv::{ConvShape, conv_shift_relu, dense_relu};
use twinpick_kernels::{amx, dense};
use twinpick_perception::classifier::model::{FEATURES, FLATTENED};

fn best_ms(mut f: impl FnMut()) -> f64 {
    for _ in 0..10 {
        f();
    }
    (0..50)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64() * 1e3
        })
        .fold(f64::INFINITY, f64::min)
}

fn values(n: usize, seed: u32) -> Vec<f32> {
    (0..n)
        .map(|i| ((i as u32).wrapping_mul(2_654_435_761) ^ seed) as f32 / u32::MAX as f32 - 0.5)
        .collect()
}

fn main() {
    twinpick_kernels::reuse_freed_buffers();
    let batch: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let only_tiles = std::env::args().nth(2).is_some_and(|a| a == "tiles");
    let layer = |name: &'static str, channels_in, channels_out, side, pool| {
        let s = ConvShape {
            channels_in,
            channels_out,
            height: side,
            width: side,
            kernel: 5,
            pool,
        };
        (name, s)
    };
    let layers = [
        layer("rgb conv1", 3, 32, 64, true),
        layer("depth conv1", 1, 32, 64, true),
        layer("conv2 (each stream)", 32, 64, 30, true),
        layer("conv3 (each stream)", 64, 128, 13, false),
    ];
    println!("batch {batch}                 vector    tiles");
    for (name, s) in layers {
        let x = values(batch * s.channels_in * s.height * s.width, 1);
        let w = values(s.column_rows() * s.channels_out, 2);
        let shift = values(s.channels_out, 3);
        let vector = if only_tiles {
            f64::NAN
        } else {
            best_ms(|| {
                std::hint::black_box(conv_shift_relu(&x, batch, &w, &shift, &s));
            })
        };
        let tiles = if amx::available() && amx::fits(s.kernel, s.channels_in, s.channels_out) {
            let packed = amx::pack_weights(&w, s.kernel, s.channels_in, s.channels_out);
            let ms = best_ms(|| {
                std::hint::black_box(amx::conv_shift_relu(&x, batch, &packed, &shift, &s));
            });
            format!("{ms:8.3} ms")
        } else {
            "       —".to_string()
        };
        println!("{name:<22} {vector:8.3} ms {tiles}");
    }
    if only_tiles {
        return;
    }
    let x = values(batch * FLATTENED, 4);
    let w = values(FLATTENED * FEATURES, 5);
    let bias = values(FEATURES, 6);
    let fc = best_ms(|| {
        std::hint::black_box(dense_relu(&x, batch, &w, &bias));
    });
    println!("{:<22} {fc:8.3} ms", "fc (each stream)");
    if dense::fits(FEATURES) {
        let singles = dense::pack::<f32>(&w, FEATURES);
        let blocked = best_ms(|| {
            std::hint::black_box(dense::dense_relu(&x, batch, &singles, &bias));
        });
        println!("{:<22} {blocked:8.3} ms", "fc, blocked f32");
        let halves = dense::pack::<burn::tensor::f16>(&w, FEATURES);
        let blocked = best_ms(|| {
            std::hint::black_box(dense::dense_relu(&x, batch, &halves, &bias));
        });
        println!("{:<22} {blocked:8.3} ms", "fc, blocked f16");
    }
}
