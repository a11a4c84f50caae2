//! How objects rest in a training frame. Objects on a real belt do not all stand: they fall
//! over, lie across each other and lean on their neighbours, and a classifier trained only on
//! standing objects names a lying bottle anything. The generator places a share of the objects
//! that have an upright tipped over or leaning, and labels every crop with the pose its object
//! settled in, measured in the twin, not the pose it was placed in.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How an object rests, by the angle between its own vertical axis and the world's. Each pose
/// is the Washington layout's video number of its crops, so a set keeps the layout and an
/// evaluation can score each pose apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestingPose {
    /// On its base, or upside down on its top (within [`STANDING_MAX_DEG`]).
    Standing,
    /// Tipped part of the way: against a neighbour, or lying across one.
    Leaning,
    /// On its side (beyond [`LYING_MIN_DEG`]).
    Lying,
    /// A shape with no upright (round fruit, balls, bananas): it rests any way up.
    Any,
}

/// Tipped less than this from upright (or from upside down), an object stands.
pub const STANDING_MAX_DEG: f64 = 15.0;
/// Tipped more than this, an object lies on its side: a bottle lying on its cap's side is
/// tipped a few degrees short of 90, one lying across a can some 20.
pub const LYING_MIN_DEG: f64 = 65.0;

impl RestingPose {
    pub const ALL: [RestingPose; 4] = [
        RestingPose::Standing,
        RestingPose::Leaning,
        RestingPose::Lying,
        RestingPose::Any,
    ];

    /// The pose of an object whose axis is `tilt_deg` from the vertical.
    pub fn of(has_upright: bool, tilt_deg: f64) -> Self {
        if !has_upright {
            return RestingPose::Any;
        }
        // Upside down is standing on the other end.
        let from_vertical = tilt_deg.min(180.0 - tilt_deg);
        if from_vertical <= STANDING_MAX_DEG {
            RestingPose::Standing
        } else if from_vertical >= LYING_MIN_DEG {
            RestingPose::Lying
        } else {
            RestingPose::Leaning
        }
    }

    pub fn video(self) -> u32 {
        match self {
            RestingPose::Standing => 1,
            RestingPose::Leaning => 2,
            RestingPose::Lying => 3,
            RestingPose::Any => 4,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            RestingPose::Standing => "standing",
            RestingPose::Leaning => "leaning",
            RestingPose::Lying => "lying",
            RestingPose::Any => "any (no upright)",
        }
    }

    /// Every pose's video number and name, as the set's manifest lists them.
    pub fn videos() -> BTreeMap<u32, String> {
        RestingPose::ALL
            .iter()
            .map(|p| (p.video(), p.name().to_string()))
            .collect()
    }
}

/// How the objects that have an upright are placed, as weights (they need not sum to 1):
/// standing, tipped onto their side, or tipped toward a standing neighbour to fall against it
/// or across it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseMix {
    pub standing: f64,
    pub lying: f64,
    pub leaning: f64,
}

impl Default for PoseMix {
    fn default() -> Self {
        PoseMix {
            // Half the leaners slide off their neighbour to lie or fall back to stand, and a
            // leaner needs room beside a standing neighbour: at these weights about 45 % of the
            // crops of objects with an upright stand, 35 % lie and 15 % lean.
            standing: 0.4,
            lying: 0.3,
            leaning: 0.3,
        }
    }
}

/// The pose an object is placed in; where it ends up is measured after it settles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placed {
    Standing,
    Lying,
    Leaning,
}

impl PoseMix {
    /// Whether every weight is finite, none negative and one positive.
    pub fn is_valid(&self) -> bool {
        let w = [self.standing, self.lying, self.leaning];
        w.iter().all(|v| v.is_finite() && *v >= 0.0) && w.iter().sum::<f64>() > 0.0
    }

    /// A placement drawn by weight from `u`, uniform in [0, 1).
    pub fn draw(&self, u: f64) -> Placed {
        let total = self.standing + self.lying + self.leaning;
        let x = u * total;
        if x < self.standing {
            Placed::Standing
        } else if x < self.standing + self.lying {
            Placed::Lying
        } else {
            Placed::Leaning
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_by_tilt_with_upside_down_as_standing() {
        let of = |t| RestingPose::of(true, t);
        assert_eq!(of(0.0), RestingPose::Standing);
        assert_eq!(of(14.0), RestingPose::Standing);
        assert_eq!(of(176.0), RestingPose::Standing);
        assert_eq!(of(30.0), RestingPose::Leaning);
        assert_eq!(of(120.0), RestingPose::Leaning);
        assert_eq!(of(88.0), RestingPose::Lying);
        assert_eq!(of(100.0), RestingPose::Lying);
        assert_eq!(RestingPose::of(false, 90.0), RestingPose::Any);
        let videos = RestingPose::videos();
        assert_eq!(videos.len(), 4);
        assert_eq!(videos[&3], "lying");
    }

    #[test]
    fn draws_follow_the_weights() {
        let mix = PoseMix {
            standing: 1.0,
            lying: 2.0,
            leaning: 1.0,
        };
        assert_eq!(mix.draw(0.2), Placed::Standing);
        assert_eq!(mix.draw(0.3), Placed::Lying);
        assert_eq!(mix.draw(0.74), Placed::Lying);
        assert_eq!(mix.draw(0.8), Placed::Leaning);
        assert!(mix.is_valid());
        let none = PoseMix {
            standing: 0.0,
            lying: 0.0,
            leaning: 0.0,
        };
        assert!(!none.is_valid());
        let negative = PoseMix {
            lying: -1.0,
            ..PoseMix::default()
        };
        assert!(!negative.is_valid());
    }
}
