//! The training schedule, apart from the data loop: the settings, the stages in order, the
//! learning rate of each epoch, and each epoch's shuffle and augmentations drawn from a
//! generator seeded by (seed, stage, epoch), so that a resumed run takes the batches an
//! uninterrupted one would have.

use crate::classifier::batch::{Augment, ColourShift};
use crate::classifier::sgd::{Momentum, Sgd};
use crate::error::{Error, Result};
use crate::rng::SplitMix64;
use burn::optim::ModuleOptimizer;
use serde::{Deserialize, Serialize};
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Seeds initialisation, shuffles, flips and dropout.
    pub seed: u64,
    pub batch_size: usize,
    /// Epochs of each stage.
    pub epochs: usize,
    pub learning_rate: f64,
    /// The rate from `drop_epoch` on (1-based: epochs after the `drop_epoch`-th use it).
    pub late_learning_rate: f64,
    pub drop_epoch: usize,
    pub momentum: f64,
    /// PyTorch's and the paper's 0; burn's own default would be 0.1.
    pub dampening: f64,
    pub weight_decay: f64,
    /// Random horizontal flips, each crop with probability one half.
    pub flip: bool,
    /// Random colour shifts of the colour crops (domain randomisation; the paper has none).
    pub colour_jitter: ColourJitter,
}

/// With `probability`, a colour crop's hue turns by up to `hue_deg` either way and its
/// saturation and value scale by factors drawn from their ranges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ColourJitter {
    pub probability: f64,
    pub hue_deg: f64,
    pub saturation: [f64; 2],
    pub value: [f64; 2],
}

impl Default for ColourJitter {
    fn default() -> Self {
        ColourJitter {
            probability: 0.0,
            hue_deg: 180.0,
            saturation: [0.5, 1.3],
            value: [0.7, 1.3],
        }
    }
}

impl ColourJitter {
    pub(super) fn draw(&self, rng: &mut SplitMix64) -> ColourShift {
        ColourShift {
            hue_deg: rng.between(-self.hue_deg, self.hue_deg) as f32,
            saturation: rng.between(self.saturation[0], self.saturation[1]) as f32,
            value: rng.between(self.value[0], self.value[1]) as f32,
        }
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            seed: 1,
            batch_size: 64,
            epochs: 50,
            learning_rate: 0.01,
            late_learning_rate: 0.001,
            drop_epoch: 30,
            momentum: 0.9,
            dampening: 0.0,
            weight_decay: 0.0,
            flip: true,
            colour_jitter: ColourJitter::default(),
        }
    }
}

impl TrainConfig {
    /// A TOML file of these fields; missing ones keep their defaults. Not yet validated, so
    /// that flags can override it first.
    pub fn from_file(path: &Path) -> Result<Self> {
        twinpick_files::read_toml(path, "read training config")
    }

    pub fn validate(&self) -> Result<()> {
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::config(
                    field,
                    format!("must be a positive number, got {v}"),
                ))
            }
        };
        if self.batch_size == 0 {
            return Err(Error::config("batch_size", "must be at least 1"));
        }
        if self.epochs == 0 {
            return Err(Error::config("epochs", "must be at least 1"));
        }
        positive("learning_rate", self.learning_rate)?;
        positive("late_learning_rate", self.late_learning_rate)?;
        if !(0.0..1.0).contains(&self.momentum) {
            return Err(Error::config(
                "momentum",
                format!("must be in [0, 1), got {}", self.momentum),
            ));
        }
        if !(0.0..=1.0).contains(&self.dampening) {
            return Err(Error::config(
                "dampening",
                format!("must be in [0, 1], got {}", self.dampening),
            ));
        }
        let j = &self.colour_jitter;
        let ordered =
            |r: [f64; 2]| r[0].is_finite() && r[1].is_finite() && 0.0 <= r[0] && r[0] <= r[1];
        if !((0.0..=1.0).contains(&j.probability)
            && j.hue_deg.is_finite()
            && ordered(j.saturation)
            && ordered(j.value))
        {
            return Err(Error::config(
                "colour_jitter",
                "expects a probability in [0, 1], a finite hue_deg and ordered non-negative saturation and value ranges",
            ));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return Err(Error::config(
                "weight_decay",
                format!("must be >= 0, got {}", self.weight_decay),
            ));
        }
        Ok(())
    }

    /// Learning rate of a 1-based epoch.
    pub fn learning_rate_at(&self, epoch: usize) -> f64 {
        if epoch > self.drop_epoch {
            self.late_learning_rate
        } else {
            self.learning_rate
        }
    }

    pub(super) fn optimizer(&self) -> ModuleOptimizer {
        ModuleOptimizer::from(Sgd {
            momentum: (self.momentum > 0.0).then_some(Momentum {
                momentum: self.momentum,
                dampening: self.dampening,
            }),
            weight_decay: self.weight_decay,
        })
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stage {
    Rgb,
    Depth,
    Fusion,
}

impl Stage {
    pub const ALL: [Stage; 3] = [Stage::Rgb, Stage::Depth, Stage::Fusion];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Rgb => "rgb",
            Stage::Depth => "depth",
            Stage::Fusion => "fusion",
        }
    }

    pub(super) fn code(self) -> u64 {
        self as u64 + 1
    }
}

pub(super) fn epoch_plan(
    n: usize,
    config: &TrainConfig,
    stage: Stage,
    epoch: usize,
) -> (Vec<usize>, Vec<Augment>) {
    let mut rng = SplitMix64::new(
        config.seed ^ stage.code().wrapping_mul(0x9E37_79B9) ^ (epoch as u64) << 32,
    );
    let mut order: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    let jitter = &config.colour_jitter;
    let augments = (0..n)
        .map(|_| {
            let flip = config.flip && rng.next_u64() & 1 == 1;
            let colour = (rng.unit() < jitter.probability).then(|| jitter.draw(&mut rng));
            Augment { flip, colour }
        })
        .collect();
    (order, augments)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_learning_rate_steps_down_after_the_drop_epoch() {
        let config = TrainConfig {
            learning_rate: 0.01,
            late_learning_rate: 0.001,
            drop_epoch: 3,
            ..TrainConfig::default()
        };
        let rates: Vec<f64> = (1..=5).map(|e| config.learning_rate_at(e)).collect();
        assert_eq!(rates, [0.01, 0.01, 0.01, 0.001, 0.001]);
    }

    #[test]
    fn the_defaults_are_the_papers_schedule_and_validate() {
        let config = TrainConfig::default();
        assert_eq!(
            (config.batch_size, config.epochs, config.drop_epoch),
            (64, 50, 30)
        );
        assert_eq!(
            (config.learning_rate, config.late_learning_rate),
            (0.01, 0.001)
        );
        assert_eq!((config.momentum, config.dampening), (0.9, 0.0));
        config.validate().expect("valid");
    }

    #[test]
    fn a_setting_out_of_range_is_refused_by_name() {
        let cases = [
            (
                TrainConfig {
                    batch_size: 0,
                    ..TrainConfig::default()
                },
                "batch_size",
            ),
            (
                TrainConfig {
                    epochs: 0,
                    ..TrainConfig::default()
                },
                "epochs",
            ),
            (
                TrainConfig {
                    learning_rate: -1.0,
                    ..TrainConfig::default()
                },
                "learning_rate",
            ),
            (
                TrainConfig {
                    momentum: 1.0,
                    ..TrainConfig::default()
                },
                "momentum",
            ),
            (
                TrainConfig {
                    weight_decay: f64::NAN,
                    ..TrainConfig::default()
                },
                "weight_decay",
            ),
        ];
        for (config, field) in cases {
            let err = config.validate().expect_err(field).to_string();
            assert!(err.contains(&format!("`{field}`")), "{err}");
        }
    }

    #[test]
    fn the_stages_run_colour_then_depth_then_fusion() {
        let names: Vec<&str> = Stage::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(names, ["rgb", "depth", "fusion"]);
        let codes: Vec<u64> = Stage::ALL.iter().map(|s| s.code()).collect();
        assert_eq!(
            codes,
            [1, 2, 3],
            "the codes seed the shuffles: they must not move"
        );
    }

    #[test]
    fn an_epochs_plan_is_a_shuffle_drawn_again_the_same_from_its_seed() {
        let config = TrainConfig::default();
        let (order, augments) = epoch_plan(100, &config, Stage::Rgb, 4);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..100).collect::<Vec<_>>());
        assert_ne!(order, sorted, "shuffled");
        assert_eq!(augments.len(), 100);
        let again = epoch_plan(100, &config, Stage::Rgb, 4);
        assert_eq!(again.0, order);
        assert_ne!(epoch_plan(100, &config, Stage::Rgb, 5).0, order);
        assert_ne!(epoch_plan(100, &config, Stage::Depth, 4).0, order);
    }

    #[test]
    fn flips_and_colour_shifts_come_only_when_asked_for() {
        let plain = TrainConfig {
            flip: false,
            ..TrainConfig::default()
        };
        let (_, augments) = epoch_plan(200, &plain, Stage::Rgb, 1);
        assert!(augments.iter().all(|a| !a.flip && a.colour.is_none()));
        let augmented = TrainConfig {
            colour_jitter: ColourJitter {
                probability: 1.0,
                ..ColourJitter::default()
            },
            ..TrainConfig::default()
        };
        let (_, augments) = epoch_plan(200, &augmented, Stage::Rgb, 1);
        let flips = augments.iter().filter(|a| a.flip).count();
        assert!((70..=130).contains(&flips), "{flips} of 200 flipped");
        let jitter = &augmented.colour_jitter;
        for shift in augments.iter().filter_map(|a| a.colour) {
            assert!(f64::from(shift.hue_deg).abs() <= jitter.hue_deg);
            let s = f64::from(shift.saturation);
            assert!(jitter.saturation[0] <= s && s <= jitter.saturation[1]);
        }
        assert!(augments.iter().all(|a| a.colour.is_some()));
    }
}
