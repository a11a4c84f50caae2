//! Inference with batch norm folded into the convolutions, each convolution, its shift, ReLU
//! and pooling running as one backend operation (a burn backend extension implemented for
//! flex by [`super::kernel`]), and each stream's FC with its ReLU as another. Maps between the
//! operations are channels-last, so the weights are laid out for it once, when folding: the
//! convolutions' as `[(ky, kx, in), out]` and the FC's rows in the order `(y, x, channel)` that
//! flattening a channels-last map gives. The folded network is built from a trained
//! [`TwoStream`] and computes what its inference forward computes.

use super::kernel::{ConvShape, conv_shift_relu, dense_relu};
use super::model::{ConvBlock, FILTERS, Fusion, Stream, TwoStream, final_map_side};
use burn::backend::TensorMetadata;
use burn::backend::flex::{Flex, FlexTensor};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Dispatch, backend_extension};
use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};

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

    /// `relu(x · weight + bias)` for `x` `[n, in]` and `weight` `[in, out]`.
    fn dense_relu(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// `t` as contiguous f32 storage, copied or converted only when it is not so already.
pub(super) fn into_f32(t: FlexTensor) -> FlexTensor {
    let t = t.to_contiguous();
    if t.as_slice::<f32>().is_some() {
        t
    } else {
        FlexTensor::from_data(t.into_data().convert::<f32>())
    }
}

pub(super) fn f32_slice(t: &FlexTensor) -> &[f32] {
    t.as_slice::<f32>().unwrap_or_default()
}

impl FusedConvBackend for Flex {
    fn conv_shift_relu(
        x: FlexTensor,
        weight: FlexTensor,
        shift: FlexTensor,
        kernel: usize,
        pool: bool,
    ) -> FlexTensor {
        let dims: Vec<usize> = x.shape().iter().copied().collect();
        let [batch, height, width, channels_in] = [dims[0], dims[1], dims[2], dims[3]];
        let channels_out = weight.shape()[1];
        let s = ConvShape {
            channels_in,
            channels_out,
            height,
            width,
            kernel,
            pool,
        };
        let (x, weight, shift) = (into_f32(x), into_f32(weight), into_f32(shift));
        let out = conv_shift_relu(
            f32_slice(&x),
            batch,
            f32_slice(&weight),
            f32_slice(&shift),
            &s,
        );
        let (oh, ow) = s.output();
        FlexTensor::from_data(TensorData::new(out, [batch, oh, ow, channels_out]))
    }

    fn dense_relu(x: FlexTensor, weight: FlexTensor, bias: FlexTensor) -> FlexTensor {
        let batch = x.shape()[0];
        let (x, weight, bias) = (into_f32(x), into_f32(weight), into_f32(bias));
        let bias = f32_slice(&bias);
        let out = dense_relu(f32_slice(&x), batch, f32_slice(&weight), bias);
        FlexTensor::from_data(TensorData::new(out, [batch, bias.len()]))
    }
}

/// `t` materialised in its logical order, so that the kernels read it without a copy.
fn contiguous<const D: usize>(t: Tensor<D>) -> Tensor<D> {
    let device = t.device();
    Tensor::from_data(t.into_data(), &device)
}

/// A convolution block with its batch norm folded in: `w' = w * g / sqrt(v + e)` per output
/// channel and `shift = b - m * g / sqrt(v + e)`; `w'` as `[(ky, kx, in), out]`.
#[derive(Debug, Clone)]
pub struct FoldedConv {
    weight: Tensor<2>,
    shift: Tensor<1>,
    kernel: usize,
    pool: bool,
}

impl FoldedConv {
    pub fn fold(block: &ConvBlock, pool: bool) -> Self {
        let w = block.conv.weight.val();
        let [out, input, k, _] = w.dims();
        let n = &block.norm;
        let scale = n.gamma.val() / (n.running_var.value() + n.epsilon).sqrt();
        let shift = n.beta.val() - n.running_mean.value() * scale.clone();
        let weight = (w * scale.reshape([out, 1, 1, 1]))
            .permute([2, 3, 1, 0])
            .reshape([k * k * input, out]);
        FoldedConv {
            weight: contiguous(weight),
            shift: contiguous(shift),
            kernel: k,
            pool,
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        Tensor::from_dispatch(<Dispatch as FusedConvBackend>::conv_shift_relu(
            x.into_dispatch(),
            self.weight.clone().into_dispatch(),
            self.shift.clone().into_dispatch(),
            self.kernel,
            self.pool,
        ))
    }
}

/// A stream's FC layer, its weight rows reordered for a flattened channels-last map.
#[derive(Debug, Clone)]
pub struct FoldedDense {
    weight: Tensor<2>,
    bias: Tensor<1>,
}

impl FoldedDense {
    /// `map` is the `[channels, height, width]` of the map the FC reads.
    fn fold(fc: &Linear, map: [usize; 3]) -> Self {
        let [channels, height, width] = map;
        let weight = fc.weight.val();
        let [inputs, outputs] = weight.dims();
        let bias = match &fc.bias {
            Some(b) => b.val(),
            None => Tensor::zeros([outputs], &weight.device()),
        };
        let weight = weight
            .reshape([channels, height, width, outputs])
            .permute([1, 2, 0, 3])
            .reshape([inputs, outputs]);
        FoldedDense {
            weight: contiguous(weight),
            bias: contiguous(bias),
        }
    }

    fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        Tensor::from_dispatch(<Dispatch as FusedConvBackend>::dense_relu(
            x.into_dispatch(),
            self.weight.clone().into_dispatch(),
            self.bias.clone().into_dispatch(),
        ))
    }
}

#[derive(Debug, Clone)]
pub struct FoldedStream {
    convs: [FoldedConv; 3],
    fc: FoldedDense,
}

impl FoldedStream {
    pub fn fold(stream: &Stream) -> Self {
        let side = final_map_side();
        FoldedStream {
            convs: [
                FoldedConv::fold(&stream.block1, true),
                FoldedConv::fold(&stream.block2, true),
                FoldedConv::fold(&stream.block3, false),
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
    fusion: Fusion,
}

impl FoldedTwoStream {
    pub fn fold(model: &TwoStream) -> Self {
        let model = model.valid();
        FoldedTwoStream {
            rgb: FoldedStream::fold(&model.rgb),
            depth: FoldedStream::fold(&model.depth),
            fusion: model.fusion,
        }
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
        let folded = FoldedTwoStream::fold(&plain);
        for batch in [1, 3] {
            let rgb =
                Tensor::<4>::random([batch, 3, 64, 64], Distribution::Normal(0.0, 1.0), &device);
            let depth =
                Tensor::<4>::random([batch, 1, 64, 64], Distribution::Normal(0.0, 1.0), &device);
            let a: Vec<f32> = plain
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
                assert!((x - y).abs() <= 1e-4 * scale.max(1.0), "{x} vs {y}");
            }
        }
    }
}
