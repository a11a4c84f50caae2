//! The layer table `twinpick model summary` prints, read off a real forward pass so the shapes
//! are the ones the network computes.

use super::model::{INPUT_SIZE, TwoStream};
use burn::module::Module;
use burn::tensor::{Device, Tensor};
use serde::Serialize;

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct LayerRow {
    pub name: String,
    /// Output shape, batch first.
    pub shape: Vec<usize>,
    pub params: usize,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Summary {
    pub classes: usize,
    pub layers: Vec<LayerRow>,
    /// Every trainable parameter, batch norm's scale and shift included.
    pub total_params: usize,
    /// Batch norm's scale and shift (its running statistics are state, not parameters).
    pub batch_norm_params: usize,
}

impl Summary {
    /// The paper's count: everything but batch norm.
    pub fn params_without_batch_norm(&self) -> usize {
        self.total_params - self.batch_norm_params
    }
}

/// Runs one sample through a freshly initialised network for `classes` classes.
pub fn summarise(classes: usize, device: &Device) -> Summary {
    let model = TwoStream::new(classes, device).valid();
    let rgb = Tensor::<4>::zeros([1, 3, INPUT_SIZE, INPUT_SIZE], device);
    let depth = Tensor::<4>::zeros([1, 1, INPUT_SIZE, INPUT_SIZE], device);
    let mut layers = Vec::new();
    model.forward_traced(
        rgb,
        depth,
        &mut |name: &str, shape: &[usize], params: usize| {
            layers.push(LayerRow {
                name: name.trim_start_matches('.').to_string(),
                shape: shape.to_vec(),
                params,
            });
        },
    );
    let batch_norm_params = layers
        .iter()
        .filter(|l| l.name.ends_with(".norm"))
        .map(|l| l.params)
        .sum();
    let total_params = layers.iter().map(|l| l.params).sum();
    Summary {
        classes,
        layers,
        total_params,
        batch_norm_params,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_count_for_51_classes() {
        let s = summarise(51, &Device::flex());
        assert_eq!(s.params_without_batch_norm(), 11_684_019);
        assert_eq!(s.total_params, 11_685_939);
        assert_eq!(s.batch_norm_params, 1_920);
        // burn's own count adds batch norm's running mean and variance.
        let model = TwoStream::new(51, &Device::flex());
        assert_eq!(model.num_params(), s.total_params + s.batch_norm_params);
    }

    #[test]
    fn shapes_per_layer_follow_the_spec() {
        let s = summarise(11, &Device::flex());
        let shape = |name: &str| {
            s.layers
                .iter()
                .find(|l| l.name == name)
                .map(|l| l.shape.clone())
                .unwrap_or_else(|| panic!("no layer {name}"))
        };
        for stream in ["rgb", "depth"] {
            assert_eq!(shape(&format!("{stream}.block1.conv")), [1, 32, 60, 60]);
            assert_eq!(shape(&format!("{stream}.pool1")), [1, 32, 30, 30]);
            assert_eq!(shape(&format!("{stream}.block2.conv")), [1, 64, 26, 26]);
            assert_eq!(shape(&format!("{stream}.pool2")), [1, 64, 13, 13]);
            assert_eq!(shape(&format!("{stream}.block3.conv")), [1, 128, 9, 9]);
            assert_eq!(shape(&format!("{stream}.flatten")), [1, 10_368]);
            assert_eq!(shape(&format!("{stream}.fc")), [1, 512]);
        }
        assert_eq!(shape("concat"), [1, 1024]);
        assert_eq!(shape("fusion.fc1"), [1, 512]);
        assert_eq!(shape("fusion.fc2"), [1, 11]);
        // Convolutions carry no bias: 3 * 32 * 5 * 5 weights exactly.
        assert_eq!(s.layers[0].params, 2_400);
    }
}
