//! The two-stream network of spec section 4: one stream for colour (3 channels), one for depth
//! (1), each three 5x5 valid convolutions without bias, batch norm and ReLU after each, 2x2 max
//! pooling after the first two, dropout 0.2 after the second pooling and 0.4 after the third
//! convolution, then FC 10,368 -> 512 and ReLU. The fusion head concatenates both streams'
//! 512 features: FC 1024 -> 512, batch norm, ReLU, dropout 0.5, FC 512 -> classes.
//!
//! For stage-wise training each stream also gets a head of its own (FC 512 -> classes), which
//! the fused network drops.

use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{
    BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Initializer, Linear, LinearConfig,
};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

use super::train_ops::{self, conv_valid, linear_relu_train, norm_relu_pool_train};

/// Side of the square input crop.
pub const INPUT_SIZE: usize = 64;
/// Filters of the three convolutions of a stream.
pub const FILTERS: [usize; 3] = [32, 64, 128];
/// Width of a stream's feature vector and of the fusion's hidden layer.
pub const FEATURES: usize = 512;
const KERNEL: usize = 5;

/// How a new network's weights start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weights {
    /// Drawn at random, burn's default for each layer: a network to train.
    Random,
    /// Zeros: a network whose weights are read from a file next. Loading with a cast to the
    /// network's dtype reads every parameter's current value first, and drawing ten million
    /// random numbers for it took about 0.3 s a load.
    ToLoad,
}

impl Weights {
    fn linear(self, config: LinearConfig, device: &Device) -> Linear {
        match self {
            Weights::Random => config.init(device),
            Weights::ToLoad => config.with_initializer(Initializer::Zeros).init(device),
        }
    }

    fn conv(self, config: Conv2dConfig, device: &Device) -> Conv2d {
        match self {
            Weights::Random => config.init(device),
            Weights::ToLoad => config.with_initializer(Initializer::Zeros).init(device),
        }
    }
}

/// A layer's name, output shape (batch first) and parameter count, as the summary lists them.
pub type LayerTrace<'a> = &'a mut dyn FnMut(&str, &[usize], usize);

fn no_trace() -> impl FnMut(&str, &[usize], usize) {
    |_: &str, _: &[usize], _: usize| {}
}

/// Side of the map after the last convolution: 64 -5+1-> 60 /2-> 30 -5+1-> 26 /2-> 13 -5+1-> 9.
pub const fn final_map_side() -> usize {
    const fn valid(side: usize) -> usize {
        side + 1 - KERNEL
    }
    let after_first = valid(INPUT_SIZE) / 2;
    let after_second = valid(after_first) / 2;
    valid(after_second)
}

/// Inputs to a stream's first fully connected layer: 128 x 9 x 9 = 10,368.
pub const FLATTENED: usize = FILTERS[2] * final_map_side() * final_map_side();

/// Batch norm's trainable scale and shift; `num_params` would add its running statistics.
fn batch_norm_params(norm: &BatchNorm) -> usize {
    norm.gamma.shape().num_elements() + norm.beta.shape().num_elements()
}

/// Convolution, batch norm, ReLU.
#[derive(Module, Debug)]
pub struct ConvBlock {
    pub conv: Conv2d,
    pub norm: BatchNorm,
}

impl ConvBlock {
    fn new(channels_in: usize, channels_out: usize, weights: Weights, device: &Device) -> Self {
        ConvBlock {
            conv: weights.conv(
                Conv2dConfig::new([channels_in, channels_out], [KERNEL, KERNEL]).with_bias(false),
                device,
            ),
            norm: BatchNormConfig::new(channels_out).init(device),
        }
    }

    fn forward(&self, x: Tensor<4>, name: &str, trace: LayerTrace<'_>) -> Tensor<4> {
        let x = self.conv.forward(x);
        trace(&format!("{name}.conv"), &x.dims(), self.conv.num_params());
        let x = self.norm.forward(x);
        trace(
            &format!("{name}.norm"),
            &x.dims(),
            batch_norm_params(&self.norm),
        );
        let x = relu(x);
        trace(&format!("{name}.relu"), &x.dims(), 0);
        x
    }

    fn trains(&self) -> bool {
        self.norm.training.is_enabled()
    }

    /// The training forward through [`train_ops`] (flex with autodiff): the convolution, then
    /// batch norm with batch statistics, ReLU, optional pooling and the optional `dropout`
    /// that follows the block, as one operation. The running statistics move as burn's
    /// `BatchNorm` moves them.
    fn forward_train_fused(
        &self,
        x: Tensor<4>,
        pool: bool,
        dropout: Option<&Dropout>,
    ) -> Tensor<4> {
        let (z, stats) = conv_valid(x, self.conv.weight.val());
        let norm = &self.norm;
        let drop_probability = dropout
            .filter(|d| d.training.is_enabled())
            .map_or(0.0, |d| d.prob);
        let y = norm_relu_pool_train(
            z,
            stats.clone(),
            norm.gamma.val(),
            norm.beta.val(),
            norm.epsilon,
            pool,
            drop_probability,
        );
        let channels = stats.dims()[1];
        let m = norm.momentum;
        let blend = |running: Tensor<1>, row: usize| {
            let batch: Tensor<1> = stats
                .clone()
                .slice([row..row + 1, 0..channels])
                .reshape([channels]);
            running
                .mul_scalar(1.0 - m)
                .add(batch.mul_scalar(m))
                .detach()
        };
        norm.running_mean
            .update(blend(norm.running_mean.value_sync(), 0));
        norm.running_var
            .update(blend(norm.running_var.value_sync(), 1));
        y
    }
}

/// One stream: an image crop (`[batch, channels, 64, 64]`) to 512 features.
#[derive(Module, Debug)]
pub struct Stream {
    pub block1: ConvBlock,
    pub block2: ConvBlock,
    pub block3: ConvBlock,
    pub pool: MaxPool2d,
    pub dropout_pool: Dropout,
    pub dropout_conv: Dropout,
    pub fc: Linear,
}

impl Stream {
    pub fn new(channels: usize, device: &Device) -> Self {
        Self::starting(channels, Weights::Random, device)
    }

    pub fn starting(channels: usize, weights: Weights, device: &Device) -> Self {
        let _draws = (weights == Weights::Random).then(super::draws::in_order);
        Stream {
            block1: ConvBlock::new(channels, FILTERS[0], weights, device),
            block2: ConvBlock::new(FILTERS[0], FILTERS[1], weights, device),
            block3: ConvBlock::new(FILTERS[1], FILTERS[2], weights, device),
            pool: MaxPool2dConfig::new([2, 2]).init(),
            dropout_pool: DropoutConfig::new(0.2).init(),
            dropout_conv: DropoutConfig::new(0.4).init(),
            fc: weights.linear(LinearConfig::new(FLATTENED, FEATURES), device),
        }
    }

    /// On flex with autodiff, a stream in training takes [`train_ops`]; elsewhere burn's layers.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        let blocks = [&self.block1, &self.block2, &self.block3];
        if train_ops::supports(&x.device()) && blocks.iter().all(|b| b.trains()) {
            self.forward_train_fused(x)
        } else {
            self.forward_traced(x, "", &mut no_trace())
        }
    }

    /// Between the blocks the maps are channels-last, as the operations pass them on; the
    /// last one goes back to channel-major before flattening, the order the FC's weights use.
    fn forward_train_fused(&self, x: Tensor<4>) -> Tensor<2> {
        let x = self
            .block1
            .forward_train_fused(x.permute([0, 2, 3, 1]), true, None);
        let x = self
            .block2
            .forward_train_fused(x, true, Some(&self.dropout_pool));
        let x = self
            .block3
            .forward_train_fused(x, false, Some(&self.dropout_conv));
        let x = x.permute([0, 3, 1, 2]).flatten(1, 3);
        match &self.fc.bias {
            Some(bias) => linear_relu_train(x, self.fc.weight.val(), bias.val()),
            None => relu(self.fc.forward(x)),
        }
    }

    /// The forward pass, reporting each layer's output (what `model summary` prints).
    pub fn forward_traced(&self, x: Tensor<4>, name: &str, trace: LayerTrace<'_>) -> Tensor<2> {
        let x = self.block1.forward(x, &format!("{name}.block1"), trace);
        let x = self.pool.forward(x);
        trace(&format!("{name}.pool1"), &x.dims(), 0);
        let x = self.block2.forward(x, &format!("{name}.block2"), trace);
        let x = self.pool.forward(x);
        trace(&format!("{name}.pool2"), &x.dims(), 0);
        let x = self.dropout_pool.forward(x);
        trace(&format!("{name}.dropout(0.2)"), &x.dims(), 0);
        let x = self.block3.forward(x, &format!("{name}.block3"), trace);
        let x = self.dropout_conv.forward(x);
        trace(&format!("{name}.dropout(0.4)"), &x.dims(), 0);
        let x: Tensor<2> = x.flatten(1, 3);
        trace(&format!("{name}.flatten"), &x.dims(), 0);
        let x = self.fc.forward(x);
        trace(&format!("{name}.fc"), &x.dims(), self.fc.num_params());
        let x = relu(x);
        trace(&format!("{name}.relu"), &x.dims(), 0);
        x
    }
}

/// A stream with its own classifier, for the first training stage.
#[derive(Module, Debug)]
pub struct StreamClassifier {
    pub stream: Stream,
    pub head: Linear,
}

impl StreamClassifier {
    pub fn new(channels: usize, classes: usize, device: &Device) -> Self {
        StreamClassifier {
            stream: Stream::new(channels, device),
            head: LinearConfig::new(FEATURES, classes).init(device),
        }
    }

    /// Class logits.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        self.head.forward(self.stream.forward(x))
    }
}

/// The fusion layers: both streams' features (`[batch, 1024]`) to class logits.
#[derive(Module, Debug)]
pub struct Fusion {
    pub fc1: Linear,
    pub norm: BatchNorm,
    pub dropout: Dropout,
    pub fc2: Linear,
}

impl Fusion {
    pub fn new(classes: usize, device: &Device) -> Self {
        Self::starting(classes, Weights::Random, device)
    }

    pub fn starting(classes: usize, weights: Weights, device: &Device) -> Self {
        let _draws = (weights == Weights::Random).then(super::draws::in_order);
        Fusion {
            fc1: weights.linear(LinearConfig::new(2 * FEATURES, FEATURES), device),
            norm: BatchNormConfig::new(FEATURES).init(device),
            dropout: DropoutConfig::new(0.5).init(),
            fc2: weights.linear(LinearConfig::new(FEATURES, classes), device),
        }
    }

    pub fn forward(&self, features: Tensor<2>) -> Tensor<2> {
        self.forward_traced(features, "fusion", &mut no_trace())
    }

    pub fn forward_traced(&self, x: Tensor<2>, name: &str, trace: LayerTrace<'_>) -> Tensor<2> {
        let x = self.fc1.forward(x);
        trace(&format!("{name}.fc1"), &x.dims(), self.fc1.num_params());
        let x = self.norm.forward(x);
        trace(
            &format!("{name}.norm"),
            &x.dims(),
            batch_norm_params(&self.norm),
        );
        let x = relu(x);
        trace(&format!("{name}.relu"), &x.dims(), 0);
        let x = self.dropout.forward(x);
        trace(&format!("{name}.dropout(0.5)"), &x.dims(), 0);
        let x = self.fc2.forward(x);
        trace(&format!("{name}.fc2"), &x.dims(), self.fc2.num_params());
        x
    }
}

/// The whole classifier: colour and depth crops to class logits.
#[derive(Module, Debug)]
pub struct TwoStream {
    pub rgb: Stream,
    pub depth: Stream,
    pub fusion: Fusion,
}

impl TwoStream {
    pub fn new(classes: usize, device: &Device) -> Self {
        Self::starting(classes, Weights::Random, device)
    }

    pub fn starting(classes: usize, weights: Weights, device: &Device) -> Self {
        let _draws = (weights == Weights::Random).then(super::draws::in_order);
        TwoStream {
            rgb: Stream::starting(3, weights, device),
            depth: Stream::starting(1, weights, device),
            fusion: Fusion::starting(classes, weights, device),
        }
    }

    /// Class logits for `rgb` (`[batch, 3, 64, 64]`) and `depth` (`[batch, 1, 64, 64]`).
    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> Tensor<2> {
        self.fusion.forward(self.features(rgb, depth))
    }

    pub fn forward_traced(
        &self,
        rgb: Tensor<4>,
        depth: Tensor<4>,
        trace: LayerTrace<'_>,
    ) -> Tensor<2> {
        let features = self.features_traced(rgb, depth, trace);
        self.fusion.forward_traced(features, "fusion", trace)
    }

    /// Both streams' features side by side, `[batch, 1024]`.
    pub fn features(&self, rgb: Tensor<4>, depth: Tensor<4>) -> Tensor<2> {
        Tensor::cat(vec![self.rgb.forward(rgb), self.depth.forward(depth)], 1)
    }

    fn features_traced(
        &self,
        rgb: Tensor<4>,
        depth: Tensor<4>,
        trace: LayerTrace<'_>,
    ) -> Tensor<2> {
        let r = self.rgb.forward_traced(rgb, "rgb", trace);
        let d = self.depth.forward_traced(depth, "depth", trace);
        let x = Tensor::cat(vec![r, d], 1);
        trace("concat", &x.dims(), 0);
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;
    use twinpick_kernels::train_conv;

    fn values<const D: usize>(t: Tensor<D>) -> Vec<f32> {
        t.into_data().convert::<f32>().try_to_vec().expect("f32")
    }

    /// Relative L2 error within `tolerance`. A near-tie in a pooling window may route one
    /// gradient to a different pixel in the two paths (their float order differs), so
    /// elementwise equality is too strict.
    fn assert_close(name: &str, a: Vec<f32>, b: Vec<f32>, tolerance: f64) {
        assert_eq!(a.len(), b.len(), "{name}: lengths");
        let norm =
            |v: &mut dyn Iterator<Item = f32>| v.map(|x| (x as f64).powi(2)).sum::<f64>().sqrt();
        let diff = norm(&mut a.iter().zip(&b).map(|(x, y)| x - y));
        let size = norm(&mut b.iter().copied()).max(1e-6);
        assert!(
            diff / size <= tolerance,
            "{name}: relative error {:.2e}",
            diff / size
        );
    }

    /// The fused training ops give what burn's own layers give: outputs, every gradient and the
    /// running statistics, to 1e-2 on the vector units. With the forward convolutions on the
    /// matrix tiles (where the CPU has them) the gradients use the same f32 kernels, but the
    /// tiles' rounding tips some of pooling's near-ties and so routes a few gradients elsewhere
    /// (1e-2 and more at this batch of 3); there the forward's own results are held to 1e-3:
    /// the output, the running statistics and the FC's weight gradient.
    #[test]
    fn fused_training_forward_and_backward_match_burns_layers() {
        let device = Device::flex().autodiff();
        // Dropout draws differ between the paths; without it both are deterministic.
        let without_dropout = |mut s: Stream| {
            s.dropout_pool = DropoutConfig::new(0.0).init();
            s.dropout_conv = DropoutConfig::new(0.0).init();
            s
        };
        let stream = without_dropout(Stream::new(3, &device));
        // Clones share running statistics; a loaded record does not.
        let copy =
            || without_dropout(Stream::new(3, &device).load_record(stream.clone().into_record()));
        let (reference, on_tiles) = (copy(), copy());
        let x = Tensor::<4>::random([3, 3, 64, 64], Distribution::Normal(0.2, 1.0), &device);
        let weights = Tensor::<2>::random([3, FEATURES], Distribution::Normal(0.0, 1.0), &device);
        let run = |s: &Stream, fused: bool| {
            let x = x.clone().require_grad();
            let out = if fused {
                s.forward(x.clone())
            } else {
                s.forward_traced(x.clone(), "", &mut no_trace())
            };
            let grads = (out.clone() * weights.clone()).sum().backward();
            let blocks = [&s.block1, &s.block2, &s.block3];
            let mut all = vec![
                ("output", values(out)),
                ("input", values(x.grad(&grads).expect("x"))),
            ];
            for b in blocks {
                let g = |t: Tensor<4>| values(t.grad(&grads).expect("grad"));
                all.push(("conv weight", g(b.conv.weight.val())));
                let g1 = |t: Tensor<1>| values(t.grad(&grads).expect("grad"));
                all.push(("gamma", g1(b.norm.gamma.val())));
                all.push(("beta", g1(b.norm.beta.val())));
                all.push(("running mean", values(b.norm.running_mean.value_sync())));
                all.push(("running var", values(b.norm.running_var.value_sync())));
            }
            all.push((
                "fc weight",
                values(s.fc.weight.val().grad(&grads).expect("fc")),
            ));
            all
        };
        let burn = run(&reference, false);
        let fused = train_conv::on_vector_units(|| run(&stream, true));
        for ((name, a), (_, b)) in fused.into_iter().zip(burn.clone()) {
            assert_close(name, a, b, 1e-2);
        }
        for ((name, a), (_, b)) in run(&on_tiles, true).into_iter().zip(burn) {
            if ["output", "running mean", "running var", "fc weight"].contains(&name) {
                assert_close(&format!("{name} (tiles)"), a, b, 1e-3);
            }
        }
    }
}
