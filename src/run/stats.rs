//! Rates with their 95 % confidence intervals.

use serde::{Deserialize, Serialize};

/// `successes` of `trials`, with the Wilson score interval at 95 %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    pub successes: usize,
    pub trials: usize,
    /// `successes / trials`; 1 when there were no trials (nothing failed).
    pub rate: f64,
    pub low: f64,
    pub high: f64,
}

/// z for a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

impl Default for Rate {
    /// None of none: what a report written before a measure existed reads as.
    fn default() -> Rate {
        Rate::new(0, 0)
    }
}

impl Rate {
    pub fn new(successes: usize, trials: usize) -> Rate {
        if trials == 0 {
            return Rate {
                successes,
                trials,
                rate: 1.0,
                low: 0.0,
                high: 1.0,
            };
        }
        let n = trials as f64;
        let p = successes as f64 / n;
        let z2 = Z95 * Z95;
        let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
        let half = Z95 * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
        Rate {
            successes,
            trials,
            rate: p,
            low: (centre - half).max(0.0),
            high: (centre + half).min(1.0),
        }
    }
}

impl std::fmt::Display for Rate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}/{} = {:.1} % [{:.1}, {:.1}]",
            self.successes,
            self.trials,
            100.0 * self.rate,
            100.0 * self.low,
            100.0 * self.high
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_intervals_match_the_textbook() {
        // 45 of 50: [0.786, 0.957] (Wilson 1927, as tabulated by Newcombe 1998).
        let r = Rate::new(45, 50);
        assert!(
            (r.low - 0.7864).abs() < 5e-4 && (r.high - 0.9565).abs() < 5e-4,
            "{r:?}"
        );
        let all = Rate::new(10, 10);
        assert!(
            (all.high - 1.0).abs() < 1e-12 && (all.low - 0.7225).abs() < 5e-4,
            "{all:?}"
        );
        let none = Rate::new(0, 10);
        assert!(
            none.low == 0.0 && (none.high - 0.2775).abs() < 5e-4,
            "{none:?}"
        );
    }
}
