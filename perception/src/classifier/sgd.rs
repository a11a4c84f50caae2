//! SGD with momentum and weight decay, as burn's `Sgd` computes it, with the update of each
//! parameter as one pass on flex. burn's `Sgd` composes the update from five tensor
//! operations, each a single-threaded pass over every parameter: about 35 ms of a 0.45 s
//! training step for this network's 11.7 M parameters. Here the weight decay, the velocity
//! and the parameter are updated together, in place where the buffers are not shared, across
//! rayon's threads. Other devices keep burn's tensor operations. The state is recorded under
//! the names burn's `Sgd` uses (`momentum.velocity`), so checkpoints of either resume in the
//! other.

use super::flex::f32_slice;
use burn::backend::flex::{Flex, FlexTensor};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Dispatch, backend_extension};
use burn::optim::{LearningRate, Optimizer, RecordState, StateSink, StateSource, join_path};
use burn::tensor::{DType, Device, Tensor};
use rayon::prelude::*;

/// Heavy-ball momentum: `v ← momentum * v + (1 - dampening) * g`, the first step `v ← g`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Momentum {
    pub momentum: f64,
    pub dampening: f64,
}

/// The optimizer: `g ← g + weight_decay * p`, then the momentum (if any), then `p ← p - lr * v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sgd {
    pub momentum: Option<Momentum>,
    pub weight_decay: f64,
}

/// A parameter's velocity.
#[derive(Debug, Clone)]
pub struct SgdState<const D: usize> {
    velocity: Tensor<D>,
}

impl<const D: usize> RecordState for SgdState<D> {
    fn state_flatten(&self, prefix: &str, out: &mut StateSink) {
        out.push_tensor(
            &join_path(prefix, "momentum"),
            "velocity",
            self.velocity.to_data(),
        );
    }

    fn state_unflatten(prefix: &str, src: &mut StateSource, device: &Device) -> Option<Self> {
        let data = src.take_tensor(&join_path(prefix, "momentum"), "velocity")?;
        Some(SgdState {
            velocity: Tensor::from_data(data, device),
        })
    }
}

#[backend_extension(Flex)]
pub trait SgdBackend: burn::backend::Backend {
    /// One step of `param` with `grad`: returns the new parameter and velocity. With `first`
    /// (a parameter's first step, or no momentum) `velocity` is not read.
    #[allow(clippy::too_many_arguments)]
    fn sgd_update(
        param: FloatTensor<Self>,
        grad: FloatTensor<Self>,
        velocity: FloatTensor<Self>,
        learning_rate: f64,
        momentum: f64,
        dampening: f64,
        weight_decay: f64,
        first: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>);
}

/// `t` as f32 storage of exactly its own elements, offset 0, so that its storage can be
/// written in place (`storage_mut` copies it first if it is shared).
fn owned_f32(t: FlexTensor) -> FlexTensor {
    let n = t.layout().num_elements();
    let whole = t.dtype() == DType::F32
        && t.layout().contiguous_offsets() == Some((0, n))
        && t.bytes().len() == n * std::mem::size_of::<f32>();
    if whole {
        t
    } else {
        FlexTensor::from_data(t.into_data().convert::<f32>())
    }
}

/// Elements per task: large enough that scheduling is negligible, small enough to balance.
const CHUNK: usize = 1 << 15;

impl SgdBackend for Flex {
    fn sgd_update(
        param: FlexTensor,
        grad: FlexTensor,
        velocity: FlexTensor,
        learning_rate: f64,
        momentum: f64,
        dampening: f64,
        weight_decay: f64,
        first: bool,
    ) -> (FlexTensor, FlexTensor) {
        let grad = owned_f32(grad);
        let g = f32_slice(&grad);
        let mut param = owned_f32(param);
        // The first velocity is the (decayed) gradient; a copy of its shape to write it into.
        let mut velocity = owned_f32(if first { grad.clone() } else { velocity });
        let (lr, mu) = (learning_rate as f32, momentum as f32);
        let (keep, decay) = ((1.0 - dampening) as f32, weight_decay as f32);
        let p = param.storage_mut::<f32>();
        let v = velocity.storage_mut::<f32>();
        p.par_chunks_mut(CHUNK)
            .zip(v.par_chunks_mut(CHUNK))
            .zip(g.par_chunks(CHUNK))
            .for_each(|((p, v), g)| {
                for ((p, v), &g) in p.iter_mut().zip(v.iter_mut()).zip(g) {
                    let g = g + decay * *p;
                    *v = if first { g } else { mu * *v + keep * g };
                    *p -= lr * *v;
                }
            });
        (param, velocity)
    }
}

impl Sgd {
    /// burn's arithmetic, for devices without the fused update.
    fn step_with_tensors<const D: usize>(
        &self,
        lr: LearningRate,
        param: Tensor<D>,
        grad: Tensor<D>,
        state: Option<SgdState<D>>,
    ) -> (Tensor<D>, Option<SgdState<D>>) {
        let grad = if self.weight_decay > 0.0 {
            param.clone().mul_scalar(self.weight_decay).add(grad)
        } else {
            grad
        };
        let Some(m) = self.momentum else {
            return (param - grad.mul_scalar(lr), None);
        };
        let velocity = match state {
            Some(s) => grad
                .mul_scalar(1.0 - m.dampening)
                .add(s.velocity.mul_scalar(m.momentum)),
            None => grad,
        };
        let param = param - velocity.clone().mul_scalar(lr);
        (param, Some(SgdState { velocity }))
    }
}

impl Optimizer for Sgd {
    type State<const D: usize> = SgdState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        param: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        if param.device() != Device::flex() {
            return self.step_with_tensors(lr, param, grad, state);
        }
        let (momentum, dampening) = self
            .momentum
            .map_or((0.0, 0.0), |m| (m.momentum, m.dampening));
        let first = self.momentum.is_none() || state.is_none();
        let velocity = state.map_or_else(|| grad.clone(), |s| s.velocity);
        let (param, velocity) = <Dispatch as SgdBackend>::sgd_update(
            param.into_dispatch(),
            grad.into_dispatch(),
            velocity.into_dispatch(),
            lr,
            momentum,
            dampening,
            self.weight_decay,
            first,
        );
        let state = self.momentum.map(|_| SgdState {
            velocity: Tensor::from_dispatch(velocity),
        });
        (Tensor::from_dispatch(param), state)
    }

    fn to_device<const D: usize>(state: Self::State<D>, device: &Device) -> Self::State<D> {
        SgdState {
            velocity: state.velocity.to_device(device),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::optim::SgdConfig;
    use burn::optim::decay::WeightDecayConfig;
    use burn::optim::momentum::MomentumConfig;
    use burn::tensor::TensorData;

    use crate::classifier::batch::values;

    /// Three steps of the fused update against burn's `Sgd` on the same parameter and
    /// gradients, with and without momentum, with weight decay and dampening.
    #[test]
    fn matches_burns_sgd_step_for_step() {
        let device = Device::flex();
        let n = 3 * CHUNK + 17;
        let start: Vec<f32> = (0..n)
            .map(|i| ((i * 37) % 101) as f32 / 50.0 - 1.0)
            .collect();
        for (momentum, decay) in [
            (Some((0.9, 0.1)), 0.01),
            (None, 0.0),
            (Some((0.9, 0.0)), 0.0),
        ] {
            let ours = Sgd {
                momentum: momentum.map(|(momentum, dampening)| Momentum {
                    momentum,
                    dampening,
                }),
                weight_decay: decay,
            };
            let burns = SgdConfig::new()
                .with_momentum(
                    momentum.map(|(m, d)| MomentumConfig::new().with_momentum(m).with_dampening(d)),
                )
                .with_weight_decay((decay > 0.0).then(|| WeightDecayConfig::new(decay as f32)))
                .build();
            let mut a = Tensor::<1>::from_data(TensorData::new(start.clone(), [n]), &device);
            let mut b = a.clone();
            let (mut state_a, mut state_b) = (None, None);
            for step in 0..3 {
                let grad: Vec<f32> = (0..n)
                    .map(|i| (((i + 7 * step) * 13) % 29) as f32 / 14.0 - 1.0)
                    .collect();
                let grad = Tensor::<1>::from_data(TensorData::new(grad, [n]), &device);
                (a, state_a) = ours.step(0.05, a, grad.clone(), state_a);
                (b, state_b) = burns.step(0.05, b, grad, state_b);
                for (x, y) in values(a.clone()).iter().zip(values(b.clone())) {
                    assert!((x - y).abs() < 1e-6, "step {step}: {x} vs {y}");
                }
            }
            assert_eq!(state_a.is_some(), momentum.is_some());
        }
    }

    #[test]
    fn the_velocity_survives_flatten_and_unflatten() {
        let device = Device::flex();
        let velocity = Tensor::<2>::from_data(
            TensorData::new(vec![1.0f32, -2.0, 3.5, 0.25], [2, 2]),
            &device,
        );
        let mut sink = StateSink::default();
        SgdState {
            velocity: velocity.clone(),
        }
        .state_flatten("p7", &mut sink);
        assert_eq!(sink.tensors[0].0, "p7.momentum.velocity");
        let mut src = StateSource::default();
        for (name, data) in sink.tensors {
            src.insert_tensor(name, data);
        }
        let back = SgdState::<2>::state_unflatten("p7", &mut src, &device).expect("recorded");
        assert_eq!(values(back.velocity), values(velocity));
    }
}
