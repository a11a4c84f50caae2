//! Training-mode operations of a stream as a burn backend extension with hand-written
//! backward passes: the valid convolution; batch norm with batch statistics plus ReLU plus
//! optional 2x2 max pooling plus optional dropout as one operation; the fully connected layer
//! with its ReLU. On flex with autodiff the network's training forward takes these instead of
//! burn's own layers, whose batch norm and pooling are composed of many small passes over the
//! largest activations.

use super::batch::values;
use super::flex::{f32_slice, into_f32};
use burn::backend::autodiff::checkpoint::base::Checkpointer;
use burn::backend::autodiff::checkpoint::strategy::CheckpointStrategy;
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::flex::{Flex, FlexTensor};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Dispatch, TensorMetadata, backend_extension};
use burn::tensor::{Device, Distribution, Tensor, TensorData};
use std::sync::Arc;
use twinpick_kernels::conv::ConvShape;
use twinpick_kernels::train_conv::{conv_forward, conv_input_grad, conv_weight_grad};
use twinpick_kernels::train_dense::{DenseShape, linear_relu, linear_relu_backward};
use twinpick_kernels::train_norm::{
    Dropout, MapShape, NormForward, norm_relu_pool_backward, norm_relu_pool_with, stats_of,
};

#[backend_extension(Flex, Autodiff)]
pub trait TrainOpsBackend: burn::backend::Backend {
    /// Valid, stride-1 convolution without bias of the channels-last `x` (`[n, h, w, in]`) by
    /// `weight` (`[out, in, k, k]`); channels-last out (`[n, h', w', out]`), with the output's
    /// batch statistics (`[2, out]`: mean, biased variance), which carry no gradient.
    fn conv_valid(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>);

    /// Batch norm of the channels-last `z` (`[n, h, w, c]`) with the batch's statistics
    /// `moments` (as [`TrainOpsBackend::conv_valid`] gives them), ReLU, with `pool` 2x2 max
    /// pooling, and with `keep < 1` inverted dropout (mask drawn from `seed`). Returns the
    /// channels-last output (`[n, h', w', c]`). The gradient flows to `z` through the
    /// statistics too; `moments` itself takes none.
    #[allow(clippy::too_many_arguments)]
    fn norm_relu_pool(
        z: FloatTensor<Self>,
        moments: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        pool: bool,
        keep: f64,
        seed: u64,
    ) -> FloatTensor<Self>;

    /// `relu(x · weight + bias)`: `x` `[batch, in]`, `weight` `[in, out]` (burn's `Linear`
    /// layout), `bias` `[out]`.
    fn linear_relu(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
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

fn conv_flex(x: &FlexTensor, weight: &FlexTensor) -> (FlexTensor, FlexTensor) {
    let (xd, wd) = (dims(x), dims(weight));
    let s = conv_shape(&xd, &wd);
    let (ho, wo) = s.convolved();
    let (x, weight) = (f32s(x), f32s(weight));
    let (z, moments) = conv_forward(f32_slice(&x), xd[0], f32_slice(&weight), &s);
    let rows: Vec<f32> = moments
        .mean()
        .iter()
        .chain(&moments.variance())
        .map(|&v| v as f32)
        .collect();
    (
        tensor(z, vec![xd[0], ho, wo, s.channels_out]),
        tensor(rows, vec![2, s.channels_out]),
    )
}

fn dropout(keep: f64, seed: u64) -> Option<Dropout> {
    (keep < 1.0).then_some(Dropout { keep, seed })
}

/// The forward pass on flex tensors: the output and what the backward pass needs.
fn norm_flex(
    z: &FlexTensor,
    moments: &FlexTensor,
    gamma: &FlexTensor,
    beta: &FlexTensor,
    epsilon: f64,
    pool: bool,
    dropout: Option<Dropout>,
) -> (FlexTensor, NormState) {
    let zd = dims(z);
    let s = map_shape(&zd, pool);
    let (z, gamma, beta) = (f32s(z), f32s(gamma), f32s(beta));
    let moments = f32s(moments);
    let (mean, variance) = f32_slice(&moments).split_at(s.channels);
    let forward = norm_relu_pool_with(
        f32_slice(&z),
        stats_of(mean, variance, epsilon),
        f32_slice(&gamma),
        f32_slice(&beta),
        dropout,
        &s,
    );
    let (h, w) = s.output();
    let NormForward {
        output,
        stats,
        argmax,
        chosen,
    } = forward;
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
            chosen,
        }),
    };
    (output, state)
}

impl TrainOpsBackend for Flex {
    fn conv_valid(x: FlexTensor, weight: FlexTensor) -> (FlexTensor, FlexTensor) {
        conv_flex(&x, &weight)
    }

    fn norm_relu_pool(
        z: FlexTensor,
        moments: FlexTensor,
        gamma: FlexTensor,
        beta: FlexTensor,
        epsilon: f64,
        pool: bool,
        keep: f64,
        seed: u64,
    ) -> FlexTensor {
        let dropout = dropout(keep, seed);
        norm_flex(&z, &moments, &gamma, &beta, epsilon, pool, dropout).0
    }

    fn linear_relu(x: FlexTensor, weight: FlexTensor, bias: FlexTensor) -> FlexTensor {
        linear_flex(&x, &weight, &bias)
    }
}

fn dense_shape(x: &[usize], weight: &[usize]) -> DenseShape {
    DenseShape {
        batch: x[0],
        inputs: weight[0],
        outputs: weight[1],
    }
}

fn linear_flex(x: &FlexTensor, weight: &FlexTensor, bias: &FlexTensor) -> FlexTensor {
    let s = dense_shape(&dims(x), &dims(weight));
    let (x, weight, bias) = (f32s(x), f32s(weight), f32s(bias));
    let y = linear_relu(f32_slice(&x), f32_slice(&weight), f32_slice(&bias), &s);
    tensor(y, vec![s.batch, s.outputs])
}

#[derive(Debug)]
struct LinearBackward;

impl Backward<Flex, 3> for LinearBackward {
    /// The input, the weight and the output.
    type State = (FlexTensor, FlexTensor, FlexTensor);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let [node_x, node_weight, node_bias] = ops.parents;
        let grad = f32s(&grads.consume::<Flex>(&ops.node));
        let (x, weight, y) = ops.state;
        let (xd, wd) = (dims(&x), dims(&weight));
        let s = dense_shape(&xd, &wd);
        let (x, weight, y) = (f32s(&x), f32s(&weight), f32s(&y));
        let g = linear_relu_backward(
            f32_slice(&x),
            f32_slice(&weight),
            f32_slice(&y),
            f32_slice(&grad),
            &s,
            node_x.is_some(),
        );
        if let (Some(node), Some(dx)) = (node_x, g.x) {
            grads.register::<Flex>(node.id, tensor(dx, xd));
        }
        if let Some(node) = node_weight {
            grads.register::<Flex>(node.id, tensor(g.weight, wd));
        }
        if let Some(node) = node_bias {
            grads.register::<Flex>(node.id, tensor(g.bias, vec![s.outputs]));
        }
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
    fn conv_valid(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
    ) -> (FloatTensor<Self>, FloatTensor<Self>) {
        let (xp, wp) = (x.primitive().clone(), weight.primitive().clone());
        let (z, moments) = conv_flex(&xp, &wp);
        let z = match ConvBackward
            .prepare::<C>([x.node(), weight.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish((xp, wp), z),
            OpsKind::UnTracked(prep) => prep.finish(z),
        };
        (z, <FloatTensor<Self>>::new(moments))
    }

    fn norm_relu_pool(
        z: FloatTensor<Self>,
        moments: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        pool: bool,
        keep: f64,
        seed: u64,
    ) -> FloatTensor<Self> {
        let (output, state) = norm_flex(
            z.primitive(),
            moments.primitive(),
            gamma.primitive(),
            beta.primitive(),
            epsilon,
            pool,
            dropout(keep, seed),
        );
        match NormBackward
            .prepare::<C>([z.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish(state, output),
            OpsKind::UnTracked(prep) => prep.finish(output),
        }
    }

    fn linear_relu(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let (xp, wp) = (x.primitive().clone(), weight.primitive().clone());
        let y = linear_flex(&xp, &wp, bias.primitive());
        match LinearBackward
            .prepare::<C>([x.node(), weight.node(), bias.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish((xp, wp, y.clone()), y),
            OpsKind::UnTracked(prep) => prep.finish(y),
        }
    }
}

/// Whether `device` runs these operations (flex with autodiff).
pub fn supports(device: &Device) -> bool {
    *device == Device::flex().autodiff()
}

/// [`TrainOpsBackend::conv_valid`] on tensors: the output and its `[2, channels]` batch
/// statistics.
pub fn conv_valid(x: Tensor<4>, weight: Tensor<4>) -> (Tensor<4>, Tensor<2>) {
    let (z, moments) =
        <Dispatch as TrainOpsBackend>::conv_valid(x.into_dispatch(), weight.into_dispatch());
    (Tensor::from_dispatch(z), Tensor::from_dispatch(moments))
}

/// [`TrainOpsBackend::linear_relu`] on tensors.
pub fn linear_relu_train(x: Tensor<2>, weight: Tensor<2>, bias: Tensor<1>) -> Tensor<2> {
    Tensor::from_dispatch(<Dispatch as TrainOpsBackend>::linear_relu(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
    ))
}

/// [`TrainOpsBackend::norm_relu_pool`] on tensors. The dropout mask's seed comes from the
/// device's generator, so seeding the device fixes the masks as it fixes burn's own dropout.
pub fn norm_relu_pool_train(
    z: Tensor<4>,
    moments: Tensor<2>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    epsilon: f64,
    pool: bool,
    drop_probability: f64,
) -> Tensor<4> {
    // Four 16-bit draws, each exact in f32.
    let seed = if drop_probability > 0.0 {
        let draw = Tensor::<1>::random([4], Distribution::Uniform(0.0, 65536.0), &z.device());
        values(draw)
            .iter()
            .fold(0u64, |acc, &w| acc << 16 | (w as u64).min(0xFFFF))
    } else {
        0
    };
    Tensor::from_dispatch(<Dispatch as TrainOpsBackend>::norm_relu_pool(
        z.into_dispatch(),
        moments.into_dispatch(),
        gamma.into_dispatch(),
        beta.into_dispatch(),
        epsilon,
        pool,
        1.0 - drop_probability,
        seed,
    ))
}
