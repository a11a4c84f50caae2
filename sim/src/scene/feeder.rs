//! A feeder at the belt's upstream end, as a production line has: it drops objects one at a
//! time onto the running belt for a set time, at a mean rate and in a mix of families and
//! poses, from its own seed; what the cell does not pick rides to the belt's end.

use crate::error::{Result, bad_field};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeederConfig {
    /// Mean arrivals per minute. The gaps between them are drawn as a Poisson feed's; one that
    /// would come before the belt has carried the last object clear of the drop waits until it
    /// has, as a feeder's singulator holds the next part back, so a rate the belt cannot carry
    /// apart comes out lower (the report counts what arrived).
    pub rate_per_min: f64,
    /// When the feeder starts, seconds of sim time.
    pub start_s: f64,
    /// How long it feeds, seconds: nothing is dropped after `start_s + duration_s`.
    pub duration_s: f64,
    pub seed: u64,
    /// Families and their weights in the mix; empty: every family, equally.
    pub mix: BTreeMap<String, f64>,
    /// The share of objects that arrive lying on their side (tipped 90°, turned at random
    /// about their own axis); the others stand.
    pub tipped_share: f64,
    /// Where the feeder drops, metres downstream of the belt's upstream end.
    pub drop_from_end_m: f64,
    /// Objects land within this far either side of the belt's centre line, metres.
    pub lane_half_width_m: f64,
    /// Least clearance between a new object and those dropped before it, metres.
    pub gap_m: f64,
    /// Height of an object's lowest point above the belt as it is let go, metres.
    pub drop_m: f64,
}

impl Default for FeederConfig {
    fn default() -> Self {
        FeederConfig {
            rate_per_min: 4.0,
            start_s: 0.0,
            duration_s: 120.0,
            seed: 0,
            mix: BTreeMap::new(),
            tipped_share: 0.0,
            drop_from_end_m: 0.15,
            lane_half_width_m: 0.1,
            gap_m: 0.05,
            drop_m: 0.005,
        }
    }
}

impl FeederConfig {
    /// Checks the feeder's own numbers and that its lane fits a belt `belt_width_m` wide and
    /// its drop one `belt_length_m` long.
    pub fn validate(&self, path: &Path, belt_length_m: f64, belt_width_m: f64) -> Result<()> {
        let field = |f: &str| format!("feeder.{f}");
        if !(self.rate_per_min.is_finite() && self.rate_per_min > 0.0 && self.rate_per_min <= 120.0)
        {
            return Err(bad_field(
                path,
                field("rate_per_min"),
                format!(
                    "expected a rate above 0 and at most 120 a minute, got {}",
                    self.rate_per_min
                ),
            ));
        }
        for (name, value) in [("start_s", self.start_s), ("duration_s", self.duration_s)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad_field(
                    path,
                    field(name),
                    format!("expected a time >= 0, got {value}"),
                ));
            }
        }
        if self.rate_per_min * self.duration_s / 60.0 > 1000.0 {
            return Err(bad_field(
                path,
                field("duration_s"),
                "expected at most 1000 objects fed (rate_per_min × duration_s / 60)",
            ));
        }
        for (family, weight) in &self.mix {
            if !(weight.is_finite() && *weight >= 0.0) {
                return Err(bad_field(
                    path,
                    field(&format!("mix.{family}")),
                    format!("expected a weight >= 0, got {weight}"),
                ));
            }
        }
        if !self.mix.is_empty() && self.mix.values().all(|w| *w == 0.0) {
            return Err(bad_field(
                path,
                field("mix"),
                "expected at least one family with a weight above 0",
            ));
        }
        if !(0.0..=1.0).contains(&self.tipped_share) {
            return Err(bad_field(
                path,
                field("tipped_share"),
                format!("expected a share in [0, 1], got {}", self.tipped_share),
            ));
        }
        if !(self.drop_from_end_m.is_finite()
            && self.drop_from_end_m >= 0.0
            && self.drop_from_end_m < belt_length_m)
        {
            return Err(bad_field(
                path,
                field("drop_from_end_m"),
                format!(
                    "expected a distance from 0 to the belt's length ({belt_length_m} m), got {}",
                    self.drop_from_end_m
                ),
            ));
        }
        if !(self.lane_half_width_m.is_finite()
            && self.lane_half_width_m >= 0.0
            && self.lane_half_width_m < belt_width_m / 2.0)
        {
            return Err(bad_field(
                path,
                field("lane_half_width_m"),
                format!(
                    "expected a distance from 0 to half the belt's width ({} m), got {}",
                    belt_width_m / 2.0,
                    self.lane_half_width_m
                ),
            ));
        }
        for (name, value) in [("gap_m", self.gap_m), ("drop_m", self.drop_m)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad_field(
                    path,
                    field(name),
                    format!("expected a distance >= 0, got {value}"),
                ));
            }
        }
        Ok(())
    }
}
