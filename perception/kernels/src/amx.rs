//! The fused convolution on the CPU's matrix tiles (Intel AMX), where the CPU has them and the
//! layer's shape suits them. A tile product multiplies bf16 values and adds in f32. To keep f32
//! accuracy, each f32 value `v` is split into `hi = bf16(v)` and `lo = bf16(v - hi)`, and each
//! product taken as `hi·hi + lo·hi + hi·lo`: every operand becomes a triple along the reduced
//! dimension, activations as `(hi, lo, hi)` and weights as `(hi, hi, lo)`. What the split drops
//! (`lo·lo`, and what `lo` itself misses) is about 2^-16 of each product. A tile product does
//! 512 multiply-adds per cycle against the vector units' 32, five times as many after the
//! tripling; the layers run about twice as fast as on the vector units (`--example
//! fused_layer_times`), the tiles' loads from L2 being what holds them back.
//!
//! No patches are copied. With the input map split, channels-last, the values
//! under output pixel `p` for kernel row `ky` are one contiguous run, starting at input pixel
//! `p + ky * width` when pixels are counted across the map's full width; consecutive pixels'
//! runs lie one pixel apart, a fixed stride, which is what a tile load reads. The pixels of the
//! last `kernel - 1` columns of each row wrap into the next row: they are computed and dropped.

use crate::conv::epilogue;
use crate::memory::{Sink, par_written};
use crate::moments::Moments;
use crate::shape::ConvShape;
use half::bf16;
use rayon::prelude::*;
use std::cell::RefCell;
use std::sync::OnceLock;

/// Rows of a tile, and f32 columns of an accumulator tile.
const TILE_ROWS: usize = 16;
/// bf16 values in a tile row (64 bytes).
const TILE_K: usize = 32;
/// bf16 values one tile of weights holds.
const WEIGHT_TILE: usize = TILE_ROWS * TILE_K;
/// bf16 values per f32 along the reduced dimension.
const SPLIT: usize = 3;
/// Output pixels one block of four accumulator tiles covers (and output channels, likewise).
const BLOCK: usize = 2 * TILE_ROWS;
/// Zero pixels after a split map, for the last block's rows past the map's end.
const PAD_PIXELS: usize = BLOCK + 1;
/// u16 values in a cache line.
const LINE: usize = 32;
/// Pixels a work item aims at: enough blocks to spread one sample over the threads.
const ITEM_PIXELS: usize = 128;

/// Whether the fused convolutions may use the matrix tiles: the CPU has AMX with bf16 and the
/// kernel grants this process their state. `TWINPICK_AMX=0` turns them off.
pub fn available() -> bool {
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE
        .get_or_init(|| std::env::var_os("TWINPICK_AMX").is_none_or(|v| v != "0") && tiles_usable())
}

#[cfg(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code, unused_unsafe)]
fn tiles_usable() -> bool {
    use std::arch::x86_64::{__cpuid_count, __get_cpuid_max};
    // SAFETY: cpuid exists on every x86_64 CPU and only reads identification registers.
    let (max_leaf, _) = unsafe { __get_cpuid_max(0) };
    if max_leaf < 7 {
        return false;
    }
    // SAFETY: as above; leaf 7 exists, checked just now.
    let edx = unsafe { __cpuid_count(7, 0) }.edx;
    let (amx_bf16, amx_tile) = ((edx >> 22) & 1 == 1, (edx >> 24) & 1 == 1);
    // Linux hands a process the tiles' state (8 KiB per thread) only when asked.
    const ARCH_REQ_XCOMP_PERM: libc::c_long = 0x1023;
    const XFEATURE_XTILEDATA: libc::c_long = 18;
    // SAFETY: this arch_prctl request reads and writes no memory of ours; it only asks.
    amx_bf16
        && amx_tile
        && unsafe {
            libc::syscall(
                libc::SYS_arch_prctl,
                ARCH_REQ_XCOMP_PERM,
                XFEATURE_XTILEDATA,
            )
        } == 0
}

#[cfg(not(all(target_arch = "x86_64", target_os = "linux", target_env = "gnu")))]
fn tiles_usable() -> bool {
    false
}

/// Whether a layer suits the tiles: a kernel row's split values fill whole tile rows, and the
/// output channels whole blocks. (The first layers, 3 and 1 channels, do not: with each map
/// pixel widened to its kernel row and padded they ran no faster than on the vector units.)
pub fn fits(kernel: usize, channels_in: usize, channels_out: usize) -> bool {
    (kernel * channels_in * SPLIT).is_multiple_of(TILE_K) && channels_out.is_multiple_of(BLOCK)
}

/// Tiles along the reduced dimension: every kernel row's run of split values.
fn k_tiles(kernel: usize, channels_in: usize) -> usize {
    kernel * kernel * channels_in * SPLIT / TILE_K
}

/// `v` rounded to the nearest bf16, ties to even, as its bits.
fn bf16_bits(v: f32) -> u16 {
    let bits = v.to_bits();
    if v.is_nan() {
        return ((bits >> 16) | 0x40) as u16;
    }
    ((bits + 0x7fff + ((bits >> 16) & 1)) >> 16) as u16
}

/// `v` as `hi + lo`, both bf16 bits: `hi` rounded from `v`, `lo` from what `hi` missed.
fn split(v: f32) -> (u16, u16) {
    let hi = bf16_bits(v);
    (hi, bf16_bits(v - f32::from_bits(u32::from(hi) << 16)))
}

/// Weights `[(ky, kx, in), out]` in the tiles' layout: the reduced dimension ordered as the
/// split map's runs are, and for each 16 output channels and each 32 of its values, one tile
/// of 16 rows of pairs, each row holding the 16 channels' weights for two consecutive values
/// side by side.
pub fn pack_weights(weight: &[f32], kernel: usize, channels_in: usize, out: usize) -> Vec<bf16> {
    let k_tiles = k_tiles(kernel, channels_in);
    let mut packed = vec![bf16::ZERO; out / TILE_ROWS * k_tiles * WEIGHT_TILE];
    for (row, weights) in weight.chunks_exact(out).enumerate() {
        let (tap, channel) = (row / channels_in, row % channels_in);
        for (o, &w) in weights.iter().enumerate() {
            let (hi, lo) = split(w);
            // Value k of the reduced dimension: the tap's pixel, then part, then channel.
            for (part, bits) in [hi, hi, lo].into_iter().enumerate() {
                let k = (tap * SPLIT + part) * channels_in + channel;
                let tile = o / TILE_ROWS * k_tiles + k / TILE_K;
                let at = (tile * TILE_ROWS + k % TILE_K / 2) * TILE_K + o % TILE_ROWS * 2 + k % 2;
                packed[at] = bf16::from_bits(bits);
            }
        }
    }
    packed
}

/// One sample's map (`channels` per pixel) split, each pixel as its channels' `hi`, `lo`, `hi`
/// ([`split_pixel`]), starting on a cache line and followed by [`PAD_PIXELS`] zero pixels: tile
/// rows (64 bytes, with a pixel's values a multiple of 64 bytes apart in the classifier's
/// layers) then never straddle two lines. Returns the buffer and where the map starts in it.
fn split_map(x: &[f32], channels: usize) -> (Vec<u16>, usize) {
    let values = channels * SPLIT;
    let size = (x.len() / channels.max(1) + PAD_PIXELS) * values;
    let mut buffer: Vec<u16> = Vec::with_capacity(size + LINE);
    let start = buffer.as_ptr().align_offset(LINE * 2).min(LINE);
    buffer.resize(start + size, 0);
    for (pixel, d) in x
        .chunks_exact(channels)
        .zip(buffer[start..].chunks_exact_mut(values))
    {
        split_pixel(pixel, d);
    }
    (buffer, start)
}

/// One pixel's channels as their `hi` values, then their `lo` values, then `hi` again: runs of
/// one part, which the compiler turns into vector code.
fn split_pixel(x: &[f32], out: &mut [u16]) {
    let (first_hi, rest) = out.split_at_mut(x.len());
    let (lo, second_hi) = rest.split_at_mut(x.len());
    for (((&v, h), l), h2) in x.iter().zip(first_hi).zip(lo).zip(second_hi) {
        let (hi, low) = split(v);
        (*h, *l, *h2) = (hi, low, hi);
    }
}

#[repr(C, align(64))]
struct TileConfig([u8; 64]);

/// Palette 1, all eight tiles 16 rows of 64 bytes: tmm0-3 accumulate a block, tmm4-5 hold
/// activations, tmm6-7 weights.
static CONFIG: TileConfig = TileConfig({
    let mut bytes = [0u8; 64];
    bytes[0] = 1;
    let mut t = 0;
    while t < 8 {
        bytes[16 + 2 * t] = 64;
        bytes[48 + t] = TILE_ROWS as u8;
        t += 1;
    }
    bytes
});

/// Strides and counts of one block product, in bytes where they are strides.
struct BlockShape {
    /// Between consecutive pixels' runs.
    pixel_stride: usize,
    /// Tile columns per kernel row, and kernel rows.
    per_kernel_row: usize,
    kernel_rows: usize,
    /// From the end of one kernel row's run to the start of the next.
    kernel_row_jump: usize,
    /// Between the weights of consecutive 16-channel groups.
    column_group_stride: usize,
    /// Between rows of the product.
    product_stride: usize,
}

/// A 32 x 32 block of the product: pixels from `a` (32 pixels' runs), channels from `b` (two
/// 16-channel groups of packed weights), into `c` (row-major, `product_stride` apart).
///
/// # Safety
/// The tiles must be available ([`available`]); `a` must be readable for the 32 pixels' runs
/// over every kernel row, `b` for both groups' tiles and `c` writable for 32 rows of 32 f32.
#[allow(unsafe_code)]
unsafe fn block(a: *const u16, b: *const u16, c: *mut f32, shape: &BlockShape) {
    // SAFETY: the caller guarantees the bounds; the block loads its own tile configuration and
    // releases the tiles before it returns, so no tile state outlives it.
    unsafe {
        std::arch::asm!(
            "ldtilecfg [rip + {config}]",
            "tilezero tmm0",
            "tilezero tmm1",
            "tilezero tmm2",
            "tilezero tmm3",
            "2:",
            "mov {count}, {per_row}",
            "3:",
            "tileloadd tmm4, [{a0} + {sa}*1]",
            "tileloadd tmm6, [{b0} + {sb}*1]",
            "tdpbf16ps tmm0, tmm4, tmm6",
            "tileloadd tmm7, [{b1} + {sb}*1]",
            "tdpbf16ps tmm1, tmm4, tmm7",
            "tileloadd tmm5, [{a1} + {sa}*1]",
            "tdpbf16ps tmm2, tmm5, tmm6",
            "tdpbf16ps tmm3, tmm5, tmm7",
            "add {a0}, 64",
            "add {a1}, 64",
            "add {b0}, 1024",
            "add {b1}, 1024",
            "dec {count}",
            "jnz 3b",
            "add {a0}, {jump}",
            "add {a1}, {jump}",
            "dec {rows}",
            "jnz 2b",
            "tilestored [{c} + {sc}*1], tmm0",
            "tilestored [{c} + {sc}*1 + 64], tmm1",
            "lea {a0}, [{c} + {sc}*8]",
            "lea {a0}, [{a0} + {sc}*8]",
            "tilestored [{a0} + {sc}*1], tmm2",
            "tilestored [{a0} + {sc}*1 + 64], tmm3",
            "tilerelease",
            config = sym CONFIG,
            a0 = inout(reg) a => _,
            a1 = inout(reg) a.byte_add(TILE_ROWS * shape.pixel_stride) => _,
            sa = in(reg) shape.pixel_stride,
            b0 = inout(reg) b => _,
            b1 = inout(reg) b.byte_add(shape.column_group_stride) => _,
            sb = in(reg) TILE_K * 2,
            count = out(reg) _,
            per_row = in(reg) shape.per_kernel_row,
            jump = in(reg) shape.kernel_row_jump,
            rows = inout(reg) shape.kernel_rows => _,
            c = in(reg) c,
            sc = in(reg) shape.product_stride,
            options(nostack),
        );
    }
}

/// Convolved rows per work item: even when pooled, balanced so that items are near equal.
fn item_rows(s: &ConvShape) -> usize {
    s.rows_per_part((s.used_rows() * s.width).div_ceil(ITEM_PIXELS))
}

thread_local! {
    /// A thread's product buffer, kept between calls.
    static PRODUCT: RefCell<Vec<f32>> = const { RefCell::new(Vec::new()) };
}

/// One work item: the products of convolved rows from `first` of one split sample, handed to
/// `finish` with the item's row count. The product holds a pixel for every column of the
/// input map (the ones past the convolved width are not outputs).
#[allow(unsafe_code)]
fn item<R>(
    split: &[u16],
    tiles: &[bf16],
    s: &ConvShape,
    first: usize,
    finish: impl FnOnce(&[f32], usize) -> R,
) -> R {
    let (_, wo) = s.convolved();
    let rows = item_rows(s).min(s.used_rows() - first);
    let pixel_values = s.channels_in * SPLIT;
    let run = s.kernel * pixel_values;
    let co = s.channels_out;
    let k_tiles = k_tiles(s.kernel, s.channels_in);
    let pixels = (rows - 1) * s.width + wo;
    let blocks = pixels.div_ceil(BLOCK);
    let start = first * s.width;
    // The last block's last row reads one run from each kernel row below its pixel.
    let read_end = (start + blocks * BLOCK - 1 + (s.kernel - 1) * s.width) * pixel_values + run;
    assert!(
        available()
            && fits(s.kernel, s.channels_in, co)
            && read_end <= split.len()
            && tiles.len() == co / TILE_ROWS * k_tiles * WEIGHT_TILE,
        "tile convolution operands do not match their shapes"
    );
    let shape = BlockShape {
        pixel_stride: pixel_values * 2,
        per_kernel_row: run / TILE_K,
        kernel_rows: s.kernel,
        kernel_row_jump: (s.width * pixel_values - run) * 2,
        column_group_stride: k_tiles * WEIGHT_TILE * 2,
        product_stride: co * 4,
    };
    PRODUCT.with_borrow_mut(|product| {
        if product.len() < blocks * BLOCK * co {
            product.resize(blocks * BLOCK * co, 0.0);
        }
        for group in 0..co / BLOCK {
            let b = tiles[2 * group * k_tiles * WEIGHT_TILE..]
                .as_ptr()
                .cast::<u16>();
            for block_index in 0..blocks {
                let pixel = block_index * BLOCK;
                let a = split[(start + pixel) * pixel_values..].as_ptr();
                let c = product[pixel * co + group * BLOCK..].as_mut_ptr();
                // SAFETY: the tiles are available (asserted); `a` is read through `read_end`,
                // inside `split` (asserted); `b` covers this group's two 16-channel groups of
                // `k_tiles` tiles, inside `tiles` (whose length is asserted); `c` is written for
                // 32 rows of `co` from this block's first pixel, inside `product` (sized above).
                // bf16 is a u16 in memory.
                unsafe { block(a, b, c, &shape) };
            }
        }
        finish(product, rows)
    })
}

/// The fused layer on the tiles over a channels-last batch (`x` is `[batch, h, w, in]`) with
/// weights from [`pack_weights`]; returns `[batch, ho, wo, out]` (halved sides when pooled).
pub fn conv_shift_relu(
    x: &[f32],
    batch: usize,
    tiles: &[bf16],
    shift: &[f32],
    s: &ConvShape,
) -> Vec<f32> {
    assert_eq!(shift.len(), s.channels_out, "one shift per output channel");
    let split: Vec<(Vec<u16>, usize)> = x
        .par_chunks(s.input_len().max(1))
        .map(|xi| split_map(xi, s.channels_in))
        .collect();
    let n_out = s.output_len();
    let mut out = vec![0.0; batch * n_out];
    let rows = item_rows(s);
    out.par_chunks_mut(n_out.max(1))
        .zip(split.par_iter())
        .for_each(|(o, (buffer, start))| {
            let xs = &buffer[*start..];
            o.par_chunks_mut(s.band_output_len(rows).max(1))
                .enumerate()
                .for_each(|(t, ot)| {
                    item(xs, tiles, s, t * rows, |product, rows| {
                        epilogue(product, s.width, shift, s, rows, ot)
                    })
                });
        });
    out
}

/// The convolution alone, for training (`s` unpooled): `[batch, ho, wo, out]` from the
/// channels-last `[batch, h, w, in]`, with the output's per-channel moments, as
/// [`crate::train_conv::conv_forward`] gives them. Samples go across threads, each one's items
/// in order.
pub fn conv(x: &[f32], batch: usize, tiles: &[bf16], s: &ConvShape) -> (Vec<f32>, Moments) {
    assert!(!s.pool, "the training convolution is not pooled");
    let (co, (_, wo)) = (s.channels_out, s.convolved());
    let n_out = s.output_len();
    let rows = item_rows(s);
    let (z, per_sample) = par_written(batch * n_out, n_out, |n, mut sink| {
        let (buffer, start) = split_map(&x[n * s.input_len()..][..s.input_len()], s.channels_in);
        let xs = &buffer[start..];
        let mut moments = Moments::empty(co);
        for first in (0..s.used_rows()).step_by(rows) {
            item(xs, tiles, s, first, |product, rows| {
                let out = sink.write_with(s.band_output_len(rows), |part| {
                    let mut rows_out = Sink::new(part);
                    for r in 0..rows {
                        rows_out.extend(&product[r * s.width * co..][..wo * co]);
                    }
                    rows_out.finish()
                });
                moments.merge(&Moments::of_pixels(out, co));
            });
        }
        (sink.finish(), moments)
    });
    (z, Moments::merged(co, &per_sample))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::conv;

    #[test]
    fn the_split_keeps_about_sixteen_bits() {
        for v in [1.0f32, -2.71, 1e-3, 12345.678, 0.1] {
            let (hi, lo) = split(v);
            let back = bf16::from_bits(hi).to_f32() + bf16::from_bits(lo).to_f32();
            assert!(
                (back - v).abs() <= v.abs() * 2f32.powi(-16),
                "{v} -> {back}"
            );
        }
    }

    #[test]
    fn the_tiles_compute_what_the_vector_kernel_computes() {
        if !available() {
            eprintln!("skipped: this CPU or kernel offers no AMX tiles");
            return;
        }
        let mut rng = twinpick_rng::SplitMix64::new(5);
        // The classifier's second and third layers, and maps that end inside a block.
        for (channels_in, channels_out, height, width, pool) in [
            (32, 64, 30, 30, true),
            (64, 128, 13, 13, false),
            (32, 32, 11, 8, true),
            (32, 64, 9, 14, false),
        ] {
            let s = ConvShape {
                channels_in,
                channels_out,
                height,
                width,
                kernel: 5,
                pool,
            };
            assert!(fits(5, channels_in, channels_out));
            let rows = s.column_rows();
            let batch = 3;
            let x: Vec<f32> = (0..batch * s.input_len())
                .map(|_| rng.between(-1.0, 1.0) as f32)
                .collect();
            let w: Vec<f32> = (0..rows * channels_out)
                .map(|_| rng.between(-0.2, 0.2) as f32)
                .collect();
            let shift: Vec<f32> = (0..channels_out).map(|o| 0.01 * o as f32 - 0.2).collect();
            let expected = conv::conv_shift_relu(&x, batch, &w, &shift, &s);
            let packed = pack_weights(&w, 5, channels_in, channels_out);
            let got = conv_shift_relu(&x, batch, &packed, &shift, &s);
            assert_eq!(got.len(), expected.len());
            let worst = got
                .iter()
                .zip(&expected)
                .map(|(g, e)| (g - e).abs())
                .fold(0.0f32, f32::max);
            assert!(worst < 1e-4, "{s:?}: off by {worst}");
        }
    }
}
