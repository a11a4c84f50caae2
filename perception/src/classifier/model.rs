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
use burn::nn::{BatchNorm, BatchNormConfig, Dropout, DropoutConfig, Linear, LinearConfig};
use burn::tensor::activation::relu;
use burn::tensor::{Device, Tensor};

/// Side of the square input crop.
pub const INPUT_SIZE: usize = 64;
/// Filters of the three convolutions of a stream.
pub const FILTERS: [usize; 3] = [32, 64, 128];
/// Width of a stream's feature vector and of the fusion's hidden layer.
pub const FEATURES: usize = 512;
const KERNEL: usize = 5;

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
    fn new(channels_in: usize, channels_out: usize, device: &Device) -> Self {
        ConvBlock {
            conv: Conv2dConfig::new([channels_in, channels_out], [KERNEL, KERNEL])
                .with_bias(false)
                .init(device),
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
        Stream {
            block1: ConvBlock::new(channels, FILTERS[0], device),
            block2: ConvBlock::new(FILTERS[0], FILTERS[1], device),
            block3: ConvBlock::new(FILTERS[1], FILTERS[2], device),
            pool: MaxPool2dConfig::new([2, 2]).init(),
            dropout_pool: DropoutConfig::new(0.2).init(),
            dropout_conv: DropoutConfig::new(0.4).init(),
            fc: LinearConfig::new(FLATTENED, FEATURES).init(device),
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<2> {
        self.forward_traced(x, "", &mut no_trace())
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
        Fusion {
            fc1: LinearConfig::new(2 * FEATURES, FEATURES).init(device),
            norm: BatchNormConfig::new(FEATURES).init(device),
            dropout: DropoutConfig::new(0.5).init(),
            fc2: LinearConfig::new(FEATURES, classes).init(device),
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
        TwoStream {
            rgb: Stream::new(3, device),
            depth: Stream::new(1, device),
            fusion: Fusion::new(classes, device),
        }
    }

    /// Class logits for `rgb` (`[batch, 3, 64, 64]`) and `depth` (`[batch, 1, 64, 64]`).
    pub fn forward(&self, rgb: Tensor<4>, depth: Tensor<4>) -> Tensor<2> {
        self.forward_traced(rgb, depth, &mut no_trace())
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
        self.features_traced(rgb, depth, &mut no_trace())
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
