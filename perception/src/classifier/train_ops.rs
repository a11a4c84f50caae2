//! Training-mode operations of a convolution block as a burn backend extension with
//! hand-written backward passes: the valid convolution, and batch norm with batch statistics
//! plus ReLU plus optional 2x2 max pooling plus optional dropout as one operation. On flex
//! with autodiff the network's training forward takes these instead of burn's own layers,
//! whose batch norm and pooling are composed of many small passes over the largest
//! activations.

use super::fused::{f32_slice, into_f32};
use super::kernel::ConvShape;
use super::train_conv::{conv_forward, conv_input_grad, conv_weight_grad};
use super::train_kernel::{
    Dropout, MapShape, NormForward, norm_relu_pool, norm_relu_pool_backward,
};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::{Flex, FlexTensor};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Dispatch, TensorMetadata, backend_extension};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use std::sync::Arc;

#[backend_extension(Flex, Autodiff)]
pub trait TrainOpsBackend: burn::backend::Backend {
    /// Valid, stride-1 convolution without bias of the channels-last `x` (`[n, h, w, in]`) by
    /// `weight` (`[out, in, k, k]`); channels-last out (`[n, h', w', out]`).
    fn conv_valid(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self>;

    /// Batch norm of the channels-last `z` (`[n, h, w, c]`) with the batch's statistics, ReLU,
    /// with `pool` 2x2 max pooling, and with `keep < 1` inverted dropout (mask drawn from
    /// `seed`). Returns the channels-last output (`[n, h', w', c]`) and the statistics
    /// (`[2, channels]`: mean, biased variance), which carry no gradient.
    fn norm_relu_pool(
        z: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        pool: bool,
        keep: f64,
        seed: u64,
    ) -> (FloatTensor<Self>, FloatTensor<Self>);
}

fn dims(t: &FlexTensor) -> Vec<usize> {
    t.shape().iter().copied().collect()
}

/// `t` as contiguous f32 storage (shared, not copied, when it is so already).
fn f32s(t: &FlexTensor) -> FlexTensor {
    into_f32(t.clone())
}

fn tensor(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
    FlexTensor::from_data(TensorData::new(values, shape))
}

/// The shape of a convolution of the channels-last `x`.
fn conv_shape(x: &[usize], weight: &[usize]) -> ConvShape {
    ConvShape {
        channels_in: x[3],
        channels_out: weight[0],
        height: x[1],
        width: x[2],
        kernel: weight[2],
        pool: false,
    }
}

/// The shape of the channels-last map `z`.
fn map_shape(z: &[usize], pool: bool) -> MapShape {
    MapShape {
        batch: z[0],
        channels: z[3],
        height: z[1],
        width: z[2],
        pool,
    }
}

fn conv_flex(x: &FlexTensor, weight: &FlexTensor) -> FlexTensor {
    let (xd, wd) = (dims(x), dims(weight));
    let s = conv_shape(&xd, &wd);
    let (ho, wo) = s.convolved();
    let (x, weight) = (f32s(x), f32s(weight));
    let z = conv_forward(f32_slice(&x), xd[0], f32_slice(&weight), &s);
    tensor(z, vec![xd[0], ho, wo, s.channels_out])
}

fn dropout(keep: f64, seed: u64) -> Option<Dropout> {
    (keep < 1.0).then_some(Dropout { keep, seed })
}

/// The forward pass on flex tensors: output, statistics, and what the backward pass needs.
fn norm_flex(
    z: &FlexTensor,
    gamma: &FlexTensor,
    beta: &FlexTensor,
    epsilon: f64,
    pool: bool,
    dropout: Option<Dropout>,
) -> (FlexTensor, FlexTensor, NormState) {
    let zd = dims(z);
    let s = map_shape(&zd, pool);
    let (z, gamma, beta) = (f32s(z), f32s(gamma), f32s(beta));
    let forward = norm_relu_pool(
        f32_slice(&z),
        f32_slice(&gamma),
        f32_slice(&beta),
        epsilon,
        dropout,
        &s,
    );
    let (h, w) = s.output();
    let NormForward {
        output,
        stats,
        argmax,
    } = forward;
    let moments: Vec<f32> = stats
        .iter()
        .map(|st| st.mean)
        .chain(stats.iter().map(|st| st.variance))
        .collect();
    let output = tensor(output, vec![s.batch, h, w, s.channels]);
    let state = NormState {
        z,
        gamma,
        beta,
        shape: s,
        dropout,
        // The backward pass needs the statistics and pooling choices, not the output.
        forward: Arc::new(NormForward {
            output: Vec::new(),
            stats,
            argmax,
        }),
    };
    (output, tensor(moments, vec![2, s.channels]), state)
}

impl TrainOpsBackend for Flex {
    fn conv_valid(x: FlexTensor, weight: FlexTensor) -> FlexTensor {
        conv_flex(&x, &weight)
    }

    fn norm_relu_pool(
        z: FlexTensor,
        gamma: FlexTensor,
        beta: FlexTensor,
        epsilon: f64,
        pool: bool,
        keep: f64,
        seed: u64,
    ) -> (FlexTensor, FlexTensor) {
        let (output, stats, _) = norm_flex(&z, &gamma, &beta, epsilon, pool, dropout(keep, seed));
        (output, stats)
    }
}

#[derive(Debug)]
struct ConvBackward;

impl Backward<Flex, 2> for ConvBackward {
    type State = (FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_weight] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let (x, weight) = ops.state;
        let (xd, wd) = (dims(&x), dims(&weight));
        let s = conv_shape(&xd, &wd);
        let dz = f32s(&grad);
        let dz = f32_slice(&dz);
        if let Some(node) = node_weight {
            let dw = conv_weight_grad(f32_slice(&f32s(&x)), dz, xd[0], &s);
            grads.register::<Flex>(node.id, tensor(dw, wd.clone()));
        }
        if let Some(node) = node_x {
            let dx = conv_input_grad(f32_slice(&f32s(&weight)), dz, xd[0], &s);
            grads.register::<Flex>(node.id, tensor(dx, xd));
        }
    }
}

/// What the normalisation's backward pass reads: its inputs and the forward's statistics and
/// pooling choices.
#[derive(Debug, Clone)]
struct NormState {
    z: FlexTensor,
    gamma: FlexTensor,
    beta: FlexTensor,
    shape: MapShape,
    dropout: Option<Dropout>,
    forward: Arc<NormForward>,
}

#[derive(Debug)]
struct NormBackward;

impl Backward<Flex, 3> for NormBackward {
    type State = NormState;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_z, node_gamma, node_beta] = ops.parents;
        let grad = grads.consume::<Flex>(&ops.node);
        let st = ops.state;
        let s = st.shape;
        let grad = f32s(&grad);
        let g = norm_relu_pool_backward(
            f32_slice(&st.z),
            f32_slice(&st.gamma),
            f32_slice(&st.beta),
            st.dropout,
            &st.forward,
            f32_slice(&grad),
            &s,
        );
        if let Some(node) = node_z {
            let shape = vec![s.batch, s.height, s.width, s.channels];
            grads.register::<Flex>(node.id, tensor(g.z, shape));
        }
        if let Some(node) = node_gamma {
            grads.register::<Flex>(node.id, tensor(g.gamma, vec![s.channels]));
        }
        if let Some(node) = node_beta {
            grads.register::<Flex>(node.id, tensor(g.beta, vec![s.channels]));
        }
    }
}

impl<C: CheckpointStrategy> TrainOpsBackend for Autodiff<Flex, C> {
    fn conv_valid(x: FloatTensor<Self>, weight: FloatTensor<Self>) -> FloatTensor<Self> {
        match ConvBackward
            .prepare::<C>([x.node(), weight.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (x, weight) = (x.primitive().clone(), weight.primitive().clone());
                let z = conv_flex(&x, &weight);
                prep.finish((x, weight), z)
            }
            OpsKind::UnTracked(prep) => prep.finish(conv_flex(x.primitive(), weight.primitive())),
        }
    }

    fn norm_relu_pool(
        z: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        pool: bool,
        keep: f64,
        seed: u64,
    ) -> (FloatTensor<Self>, FloatTensor<Self>) {
        let (output, stats, state) = norm_flex(
            z.primitive(),
            gamma.primitive(),
            beta.primitive(),
            epsilon,
            pool,
            dropout(keep, seed),
        );
        let output = match NormBackward
            .prepare::<C>([z.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish(state, output),
            OpsKind::UnTracked(prep) => prep.finish(output),
        };
        (output, <FloatTensor<Self>>::new(stats))
    }
}

/// Whether `device` runs these operations (flex with autodiff).
pub fn supports(device: &Device) -> bool {
    *device == Device::flex().autodiff()
}

/// [`TrainOpsBackend::conv_valid`] on tensors.
pub fn conv_valid(x: Tensor<4>, weight: Tensor<4>) -> Tensor<4> {
    Tensor::from_dispatch(<Dispatch as TrainOpsBackend>::conv_valid(
        x.into_dispatch(),
        weight.into_dispatch(),
    ))
}

/// [`TrainOpsBackend::norm_relu_pool`] on tensors: the output and the `[2, channels]` batch
/// statistics. The dropout mask's seed comes from the device's generator, so seeding the
/// device fixes the masks as it fixes burn's own dropout.
pub fn norm_relu_pool_train(
    z: Tensor<4>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    epsilon: f64,
    pool: bool,
    drop_probability: f64,
) -> (Tensor<4>, Tensor<2>) {
    // Four 16-bit draws, each exact in f32.
    let seed = if drop_probability > 0.0 {
        let draw = Tensor::<1>::random([4], Distribution::Uniform(0.0, 65536.0), &z.device());
        let words: Vec<f32> = draw
            .into_data()
            .convert::<f32>()
            .try_to_vec()
            .unwrap_or_default();
        words
            .iter()
            .fold(0u64, |acc, &w| acc << 16 | (w as u64).min(0xFFFF))
    } else {
        0
    };
    let (output, stats) = <Dispatch as TrainOpsBackend>::norm_relu_pool(
        z.into_dispatch(),
        gamma.into_dispatch(),
        beta.into_dispatch(),
        epsilon,
        pool,
        1.0 - drop_probability,
        seed,
    );
    (Tensor::from_dispatch(output), Tensor::from_dispatch(stats))
}
