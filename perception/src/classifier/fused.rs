//! Inference with batch norm folded into the convolutions, each convolution, its shift, ReLU
//! and pooling running as one backend operation (a burn backend extension implemented for
//! flex by [`super::kernel`]). The folded network is built from a trained [`TwoStream`] and
//! computes what its inference forward computes; training keeps burn's own layers.

use super::kernel::{ConvShape, conv_shift_relu};
use super::model::{ConvBlock, Fusion, Stream, TwoStream};
use burn::backend::TensorMetadata;
use burn::backend::flex::{Flex, FlexTensor};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Dispatch, backend_extension};
use burn::module::Module;
use burn::nn::Linear;
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor, TensorData};

#[backend_extension(Flex)]
pub trait FusedConvBackend: burn::backend::Backend {
    /// Valid `kernel x kernel` convolution of `x` (`[n, in, h, w]`) by `weight`
    /// (`[out, in * kernel * kernel]`), plus `shift` per output channel, ReLU, and with `pool`
    /// 2x2 max pooling.
    fn conv_shift_relu(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        shift: FloatTensor<Self>,
        kernel: usize,
        pool: bool,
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
        let [batch, channels_in, height, width] = [dims[0], dims[1], dims[2], dims[3]];
        let channels_out = weight.shape()[0];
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
        FlexTensor::from_data(TensorData::new(out, [batch, channels_out, oh, ow]))
    }
}

/// A convolution block with its batch norm folded in: `w' = w * g / sqrt(v + e)` per output
/// channel and `shift = b - m * g / sqrt(v + e)`.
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
        let weight = (w * scale.reshape([out, 1, 1, 1])).reshape([out, input * k * k]);
        FoldedConv {
            weight,
            shift,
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

#[derive(Debug, Clone)]
pub struct FoldedStream {
    convs: [FoldedConv; 3],
    fc: Linear,
}

impl FoldedStream {
    pub fn fold(stream: &Stream) -> Self {
        FoldedStream {
            convs: [
                FoldedConv::fold(&stream.block1, true),
                FoldedConv::fold(&stream.block2, true),
                FoldedConv::fold(&stream.block3, false),
            ],
            fc: stream.fc.clone(),
        }
    }

    /// Dropout is the identity at inference, so the stream is its three fused layers and FC.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let x = self.convs.iter().fold(x, |x, c| c.forward(x));
        relu(self.fc.forward(x.flatten(1, 3)))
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
