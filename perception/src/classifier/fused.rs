//! Inference with batch norm folded into the convolutions, each convolution, its shift, ReLU
//! and pooling running as one backend operation (a burn backend extension implemented for
//! flex by [`twinpick_kernels::conv`], or by [`twinpick_kernels::amx`] on the CPU's matrix tiles), and each FC with
//! its ReLU as another ([`twinpick_kernels::dense`] where the CPU has AVX-512; the fusion's batch norm is
//! folded into its first FC). Maps between the operations are channels-last, so the weights
//! are laid out for it once, when folding: the convolutions' as `[(ky, kx, in), out]` (or in
//! the tiles' layout) and the stream FCs' rows in the order `(y, x, channel)` that flattening a
//! channels-last map gives. The folded network is built from a trained [`TwoStream`] and
//! computes what its inference forward computes.

use super::batch::values;
use super::flex::{f32_slice, into_f32};
use super::model::{ConvBlock, FILTERS, Fusion, Stream, TwoStream, final_map_side};
use burn::backend::TensorMetadata;
use burn::backend::flex::{Flex, FlexTensor};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Dispatch, backend_extension};
use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{DType, Device, Tensor, TensorData, bf16, f16};
use twinpick_kernels::amx;
use twinpick_kernels::conv::{ConvShape, conv_shift_relu, dense_relu};
use twinpick_kernels::dense;

#[backend_extension(Flex)]
pub trait FusedConvBackend: burn::backend::Backend {
    /// Valid `kernel x kernel` convolution of the channels-last `x` (`[n, h, w, in]`) by
    /// `weight` (`[kernel * kernel * in, out]`), plus `shift` per output channel, ReLU, and with
    /// `pool` 2x2 max pooling; channels-last out.
    fn conv_shift_relu(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        shift: FloatTensor<Self>,
        kernel: usize,
        pool: bool,
    ) -> FloatTensor<Self>;

    /// [`FusedConvBackend::conv_shift_relu`] on the CPU's matrix tiles, `tiles` the bf16 weights
    /// from [`amx::pack_weights`].
    fn conv_shift_relu_tiles(
        x: FloatTensor<Self>,
        tiles: FloatTensor<Self>,
        shift: FloatTensor<Self>,
        kernel: usize,
        pool: bool,
    ) -> FloatTensor<Self>;

    /// `relu(x · weight + bias)` for `x` `[n, in]` and `weight` `[in, out]`.
    fn dense_relu(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;

    /// [`FusedConvBackend::dense_relu`] from f32 or f16 weights laid out by [`dense::pack`].
    fn dense_relu_blocked(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// The shape of a fused layer taking the channels-last `x`, with `channels_out` filters.
fn conv_shape(x: &FlexTensor, channels_out: usize, kernel: usize, pool: bool) -> ConvShape {
    let dims: Vec<usize> = x.shape().iter().copied().collect();
    let [height, width, channels_in] = [dims[1], dims[2], dims[3]];
    ConvShape {
        channels_in,
        channels_out,
        height,
        width,
        kernel,
        pool,
    }
}

impl FusedConvBackend for Flex {
    fn conv_shift_relu(
        x: FlexTensor,
        weight: FlexTensor,
        shift: FlexTensor,
        kernel: usize,
        pool: bool,
    ) -> FlexTensor {
        let s = conv_shape(&x, weight.shape()[1], kernel, pool);
        let batch = x.shape()[0];
        let (x, weight, shift) = (into_f32(x), into_f32(weight), into_f32(shift));
        let out = conv_shift_relu(
            f32_slice(&x),
            batch,
            f32_slice(&weight),
            f32_slice(&shift),
            &s,
        );
        let (oh, ow) = s.output();
        FlexTensor::from_data(TensorData::new(out, [batch, oh, ow, s.channels_out]))
    }

    fn conv_shift_relu_tiles(
        x: FlexTensor,
        tiles: FlexTensor,
        shift: FlexTensor,
        kernel: usize,
        pool: bool,
    ) -> FlexTensor {
        let s = conv_shape(&x, shift.shape()[0], kernel, pool);
        let batch = x.shape()[0];
        let (x, shift, tiles) = (into_f32(x), into_f32(shift), tiles.to_contiguous());
        // The tiles are packed in bf16 when the model is loaded; the kernel asserts their
        // length, so any other storage would stop there rather than be read wrong.
        let out = amx::conv_shift_relu(
            f32_slice(&x),
            batch,
            tiles.as_slice::<bf16>().unwrap_or_default(),
            f32_slice(&shift),
            &s,
        );
        let (oh, ow) = s.output();
        FlexTensor::from_data(TensorData::new(out, [batch, oh, ow, s.channels_out]))
    }

    fn dense_relu(x: FlexTensor, weight: FlexTensor, bias: FlexTensor) -> FlexTensor {
        let batch = x.shape()[0];
        let (x, weight, bias) = (into_f32(x), into_f32(weight), into_f32(bias));
        let bias = f32_slice(&bias);
        let out = dense_relu(f32_slice(&x), batch, f32_slice(&weight), bias);
        FlexTensor::from_data(TensorData::new(out, [batch, bias.len()]))
    }

    fn dense_relu_blocked(x: FlexTensor, weight: FlexTensor, bias: FlexTensor) -> FlexTensor {
        let batch = x.shape()[0];
        let (x, weight, bias) = (into_f32(x), weight.to_contiguous(), into_f32(bias));
        let (x, bias) = (f32_slice(&x), f32_slice(&bias));
        let out = match weight.as_slice::<f16>() {
            Some(halves) => dense::dense_relu(x, batch, halves, bias),
            None => dense::dense_relu(x, batch, f32_slice(&weight), bias),
        };
        FlexTensor::from_data(TensorData::new(out, [batch, bias.len()]))
    }
}

/// `t` materialised in its logical order, so that the kernels read it without a copy.
fn contiguous<const D: usize>(t: Tensor<D>) -> Tensor<D> {
    let device = t.device();
    Tensor::from_data(t.into_data(), &device)
}

/// A folded convolution's weights: `[(ky, kx, in), out]` f32 for the vector kernel, or bf16
/// in the matrix tiles' layout.
#[derive(Debug, Clone)]
enum ConvWeights {
    Vector(Tensor<2>),
    Tiles(Tensor<1>),
}

/// Which matrix units a folded network's convolutions run on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MatrixUnits {
    /// The vector units, in f32.
    Vector,
    /// The matrix tiles (AMX) for the layers whose shapes suit them, in split bf16 with f32
    /// sums (see [`amx`]); the vector units for the rest. Only where [`amx::available`].
    Tiles,
}

impl MatrixUnits {
    /// The tiles where this machine has them, the vector units otherwise.
    pub fn best() -> Self {
        if amx::available() {
            MatrixUnits::Tiles
        } else {
            MatrixUnits::Vector
        }
    }
}

/// A convolution block with its batch norm folded in: `w' = w * g / sqrt(v + e)` per output
/// channel and `shift = b - m * g / sqrt(v + e)`; `w'` as `[(ky, kx, in), out]`.
#[derive(Debug, Clone)]
pub struct FoldedConv {
    weights: ConvWeights,
    shift: Tensor<1>,
    kernel: usize,
    pool: bool,
}

impl FoldedConv {
    pub fn fold(block: &ConvBlock, pool: bool, units: MatrixUnits) -> Self {
        let w = block.conv.weight.val();
        let [out, input, k, _] = w.dims();
        let n = &block.norm;
        let scale = n.gamma.val() / (n.running_var.value() + n.epsilon).sqrt();
        let shift = n.beta.val() - n.running_mean.value() * scale.clone();
        let weight = (w * scale.reshape([out, 1, 1, 1]))
            .permute([2, 3, 1, 0])
            .reshape([k * k * input, out]);
        let weights = if units == MatrixUnits::Tiles && amx::fits(k, input, out) {
            let device = weight.device();
            let values = values(weight);
            let packed = amx::pack_weights(&values, k, input, out);
            let len = packed.len();
            ConvWeights::Tiles(Tensor::from_data(
                TensorData::new(packed, [len]),
                (&device, DType::BF16),
            ))
        } else {
            ConvWeights::Vector(contiguous(weight))
        };
        FoldedConv {
            weights,
            shift: contiguous(shift),
            kernel: k,
            pool,
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let (x, shift) = (x.into_dispatch(), self.shift.clone().into_dispatch());
        Tensor::from_dispatch(match &self.weights {
            ConvWeights::Vector(w) => <Dispatch as FusedConvBackend>::conv_shift_relu(
                x,
                w.clone().into_dispatch(),
                shift,
                self.kernel,
                self.pool,
            ),
            ConvWeights::Tiles(t) => <Dispatch as FusedConvBackend>::conv_shift_relu_tiles(
                x,
                t.clone().into_dispatch(),
                shift,
                self.kernel,
                self.pool,
            ),
        })
    }
}

/// A stream's FC layer, its weight rows reordered for a flattened channels-last map and, where
/// this CPU runs [`dense`], laid out in its blocks: in f16 when every weight is an f16 value.
#[derive(Debug, Clone)]
pub struct FoldedDense {
    weight: DenseWeights,
    bias: Tensor<1>,
}

#[derive(Debug, Clone)]
enum DenseWeights {
    /// `[in, out]` for the matrix product.
    Rows(Tensor<2>),
    /// [`dense::pack`]'s blocks, f32 or f16.
    Blocks(Tensor<1>),
}

impl FoldedDense {
    /// `map` is the `[channels, height, width]` of the map the FC reads.
    fn fold(fc: &Linear, map: [usize; 3]) -> Self {
        let [channels, height, width] = map;
        let weight = fc.weight.val();
        let [inputs, outputs] = weight.dims();
        let bias = bias_of(fc);
        let weight = contiguous(
            weight
                .reshape([channels, height, width, outputs])
                .permute([1, 2, 0, 3])
                .reshape([inputs, outputs]),
        );
        Self::from_rows(weight, bias)
    }

    /// A layer `relu(x · weight + bias)`, `weight` `[in, out]`.
    fn from_rows(weight: Tensor<2>, bias: Tensor<1>) -> Self {
        let [_, outputs] = weight.dims();
        let device = weight.device();
        let weight = if dense::fits(outputs) {
            let values = values(weight);
            let len = values.len();
            let data = if dense::exact_in_f16(&values) {
                (
                    TensorData::new(dense::pack::<f16>(&values, outputs), [len]),
                    DType::F16,
                )
            } else {
                (
                    TensorData::new(dense::pack::<f32>(&values, outputs), [len]),
                    DType::F32,
                )
            };
            DenseWeights::Blocks(Tensor::from_data(data.0, (&device, data.1)))
        } else {
            DenseWeights::Rows(weight)
        };
        FoldedDense {
            weight,
            bias: contiguous(bias),
        }
    }

    /// Whether the weights are kept in f16.
    pub fn is_f16(&self) -> bool {
        matches!(&self.weight, DenseWeights::Blocks(w) if w.dtype() == DType::F16)
    }

    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let (x, bias) = (x.into_dispatch(), self.bias.clone().into_dispatch());
        Tensor::from_dispatch(match &self.weight {
            DenseWeights::Rows(w) => {
                <Dispatch as FusedConvBackend>::dense_relu(x, w.clone().into_dispatch(), bias)
            }
            DenseWeights::Blocks(w) => <Dispatch as FusedConvBackend>::dense_relu_blocked(
                x,
                w.clone().into_dispatch(),
                bias,
            ),
        })
    }
}

/// A linear layer's bias, zeros when it has none.
fn bias_of(fc: &Linear) -> Tensor<1> {
    match &fc.bias {
        Some(b) => b.val(),
        None => {
            let weight = fc.weight.val();
            Tensor::zeros([weight.dims()[1]], &weight.device())
        }
    }
}

/// The fusion layers for inference: the first FC with the batch norm folded into it
/// (`w' = w * g / sqrt(v + e)` per output, `b' = (b - m) * g / sqrt(v + e) + beta`) and its
/// ReLU as one [`FoldedDense`]; dropout is the identity; then the classes' FC.
#[derive(Debug, Clone)]
pub struct FoldedFusion {
    hidden: FoldedDense,
    classes: Linear,
}

impl FoldedFusion {
    fn fold(fusion: &Fusion) -> Self {
        let n = &fusion.norm;
        let scale = n.gamma.val() / (n.running_var.value() + n.epsilon).sqrt();
        let weight = fusion.fc1.weight.val();
        let [_, outputs] = weight.dims();
        let bias = (bias_of(&fusion.fc1) - n.running_mean.value()) * scale.clone() + n.beta.val();
        let weight = weight * scale.reshape([1, outputs]);
        FoldedFusion {
            hidden: FoldedDense::from_rows(contiguous(weight), contiguous(bias)),
            classes: fusion.fc2.clone(),
        }
    }

    fn forward(&self, features: Tensor<2>) -> Tensor<2> {
        self.classes.forward(self.hidden.forward(features))
    }
}

#[derive(Debug, Clone)]
pub struct FoldedStream {
    convs: [FoldedConv; 3],
    fc: FoldedDense,
}

impl FoldedStream {
    pub fn fold(stream: &Stream, units: MatrixUnits) -> Self {
        let side = final_map_side();
        FoldedStream {
            convs: [
                FoldedConv::fold(&stream.block1, true, units),
                FoldedConv::fold(&stream.block2, true, units),
                FoldedConv::fold(&stream.block3, false, units),
            ],
            fc: FoldedDense::fold(&stream.fc, [FILTERS[2], side, side]),
        }
    }

    /// Dropout is the identity at inference, so the stream is its three fused layers and FC.
    /// `x` is `[n, channels, h, w]`, as the streams take it.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let x = self
            .convs
            .iter()
            .fold(x.permute([0, 2, 3, 1]), |x, c| c.forward(x));
        self.fc.forward(x.flatten(1, 3))
    }
}

/// The two-stream network for inference on flex.
#[derive(Debug, Clone)]
pub struct FoldedTwoStream {
    rgb: FoldedStream,
    depth: FoldedStream,
    fusion: FoldedFusion,
}

impl FoldedTwoStream {
    /// Folded for the best matrix units this machine has ([`MatrixUnits::best`]).
    pub fn fold(model: &TwoStream) -> Self {
        Self::fold_for(model, MatrixUnits::best())
    }

    pub fn fold_for(model: &TwoStream, units: MatrixUnits) -> Self {
        let model = model.valid();
        FoldedTwoStream {
            rgb: FoldedStream::fold(&model.rgb, units),
            depth: FoldedStream::fold(&model.depth, units),
            fusion: FoldedFusion::fold(&model.fusion),
        }
    }

    /// Whether both streams' FC weights are kept in f16 ([`dense`]).
    pub fn fc_in_f16(&self) -> bool {
        self.rgb.fc.is_f16() && self.depth.fc.is_f16()
    }

    /// The two streams run side by side on rayon's threads.
    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> Tensor<2> {
        let (r, d) = rayon::join(|| self.rgb.forward(rgb), || self.depth.forward(depth));
        let features = Tensor::cat(vec![r, d], 1);
        self.fusion.forward(features)
    }
}

/// Whether `device` runs the fused operations (flex without autodiff).
pub fn supports(device: &Device) -> bool {
    *device == Device::flex()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classifier::store::rounded_to_f16;
    use burn::tensor::Distribution;

    #[test]
    fn the_folded_network_computes_the_inference_forward() {
        let train = Device::flex().autodiff();
        let model = TwoStream::new(7, &train);
        // Training-mode passes move batch norm's running statistics off their initial 0 and 1.
        for _ in 0..3 {
            let rgb = Tensor::<4>::random([4, 3, 64, 64], Distribution::Normal(0.5, 2.0), &train);
            let depth =
                Tensor::<4>::random([4, 1, 64, 64], Distribution::Normal(-0.3, 1.5), &train);
            let _ = model.forward(rgb, depth).into_data();
        }
        let device = Device::flex();
        let plain = model.valid();
        let halved = rounded_to_f16(plain.clone());
        for (model, half) in [(plain, false), (halved, true)] {
            for units in [MatrixUnits::Vector, MatrixUnits::best()] {
                let folded = FoldedTwoStream::fold_for(&model, units);
                assert_eq!(folded.fc_in_f16(), half && dense::available());
                for batch in [1, 3] {
                    let rgb = Tensor::<4>::random(
                        [batch, 3, 64, 64],
                        Distribution::Normal(0.0, 1.0),
                        &device,
                    );
                    let depth = Tensor::<4>::random(
                        [batch, 1, 64, 64],
                        Distribution::Normal(0.0, 1.0),
                        &device,
                    );
                    let a: Vec<f32> = model
                        .forward(rgb.clone(), depth.clone())
                        .into_data()
                        .try_to_vec()
                        .expect("f32");
                    let b: Vec<f32> = folded
                        .forward(rgb, depth)
                        .into_data()
                        .try_to_vec()
                        .expect("f32");
                    let scale = a.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                    for (x, y) in a.iter().zip(&b) {
                        assert!(
                            (x - y).abs() <= 1e-4 * scale.max(1.0),
                            "{units:?}, f16 {half}: {x} vs {y}"
                        );
                    }
                }
            }
        }
    }
}
