//! Per-channel batch moments gathered while the convolution's output is still in cache: each
//! tile's count, mean and sum of squared deviations, merged tile by tile with the pairwise
//! update of Chan, Golub and LeVeque. Batch norm then needs no pass of its own over the map for
//! its statistics, and the variance has none of the cancellation of `Σz² - (Σz)²/n`.

/// Moments of one channel-last set of values (`[pixels, channels]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    count: f64,
    mean: Vec<f64>,
    /// Σ (z - mean)² per channel.
    deviations: Vec<f64>,
}

/// Pixels summed in f32 before the sum moves to f64: a row of a map, about.
const RUN: usize = 64;

impl Moments {
    /// The moments of no values.
    pub fn empty(channels: usize) -> Self {
        Moments {
            count: 0.0,
            mean: vec![0.0; channels],
            deviations: vec![0.0; channels],
        }
    }

    /// The moments of `pixels`, `channels` values each, in two passes over them (cheap while
    /// they are in cache): a first mean, then the deviations from it, whose sum corrects that
    /// mean and whose squares, so corrected, are the sum of squared deviations.
    pub fn of_pixels(pixels: &[f32], channels: usize) -> Self {
        let count = pixels.len() / channels.max(1);
        if count == 0 {
            return Moments::empty(channels);
        }
        let n = count as f64;
        let centre: Vec<f32> = run_sums(pixels, channels)
            .iter()
            .map(|s| (s / n) as f32)
            .collect();
        let (shift, squares) = deviation_sums(pixels, &centre);
        Moments {
            count: n,
            mean: centre
                .iter()
                .zip(&shift)
                .map(|(&c, d)| f64::from(c) + d / n)
                .collect(),
            deviations: squares
                .iter()
                .zip(&shift)
                .map(|(q, d)| (q - d * d / n).max(0.0))
                .collect(),
        }
    }

    /// Adds `other`'s values to these.
    pub fn merge(&mut self, other: &Moments) {
        let total = self.count + other.count;
        if other.count == 0.0 {
            return;
        }
        let weight = other.count / total;
        let cross = self.count * other.count / total;
        for ((m, q), (&om, &oq)) in self
            .mean
            .iter_mut()
            .zip(self.deviations.iter_mut())
            .zip(other.mean.iter().zip(&other.deviations))
        {
            let delta = om - *m;
            *m += delta * weight;
            *q += oq + delta * delta * cross;
        }
        self.count = total;
    }

    /// The moments of every part's values together, merged in the parts' order.
    pub fn merged<'a>(channels: usize, parts: impl IntoIterator<Item = &'a Moments>) -> Self {
        parts
            .into_iter()
            .fold(Moments::empty(channels), |mut all, part| {
                all.merge(part);
                all
            })
    }

    pub fn count(&self) -> f64 {
        self.count
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// The biased (population) variance of each channel; 0 for no values.
    pub fn variance(&self) -> Vec<f64> {
        let count = self.count.max(1.0);
        self.deviations.iter().map(|q| q / count).collect()
    }
}

/// Per-channel sums, in f32 over runs of [`RUN`] pixels (one vector lane per channel) and in
/// f64 across runs.
fn run_sums(pixels: &[f32], channels: usize) -> Vec<f64> {
    let mut total = vec![0.0f64; channels];
    let mut run = vec![0.0f32; channels];
    for block in pixels.chunks(RUN * channels) {
        run.fill(0.0);
        for pixel in block.chunks_exact(channels) {
            for (acc, &v) in run.iter_mut().zip(pixel) {
                *acc += v;
            }
        }
        for (t, &r) in total.iter_mut().zip(&run) {
            *t += f64::from(r);
        }
    }
    total
}

/// Per-channel sums of `z - centre` and of its square, as [`run_sums`] adds.
fn deviation_sums(pixels: &[f32], centre: &[f32]) -> (Vec<f64>, Vec<f64>) {
    let channels = centre.len();
    let (mut sum, mut squares) = (vec![0.0f64; channels], vec![0.0f64; channels]);
    let (mut run, mut run_squares) = (vec![0.0f32; channels], vec![0.0f32; channels]);
    for block in pixels.chunks(RUN * channels) {
        run.fill(0.0);
        run_squares.fill(0.0);
        for pixel in block.chunks_exact(channels) {
            for (((acc, acc2), &v), &c) in run
                .iter_mut()
                .zip(run_squares.iter_mut())
                .zip(pixel)
                .zip(centre)
            {
                let d = v - c;
                *acc += d;
                *acc2 += d * d;
            }
        }
        for ((t, t2), (&r, &r2)) in sum
            .iter_mut()
            .zip(squares.iter_mut())
            .zip(run.iter().zip(&run_squares))
        {
            *t += f64::from(r);
            *t2 += f64::from(r2);
        }
    }
    (sum, squares)
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinpick_rng::SplitMix64;

    /// Mean and biased variance in f64, two passes.
    fn reference(values: &[f32], channels: usize) -> (Vec<f64>, Vec<f64>) {
        let n = (values.len() / channels) as f64;
        let mut mean = vec![0.0; channels];
        for (i, &v) in values.iter().enumerate() {
            mean[i % channels] += f64::from(v) / n;
        }
        let mut var = vec![0.0; channels];
        for (i, &v) in values.iter().enumerate() {
            var[i % channels] += (f64::from(v) - mean[i % channels]).powi(2) / n;
        }
        (mean, var)
    }

    /// Tiles of uneven sizes merged give the whole set's moments, here for values far from
    /// zero against their spread, where `Σz² - (Σz)²/n` in f32 would lose every digit.
    #[test]
    fn merged_tiles_give_the_moments_of_the_whole_set() {
        let mut rng = SplitMix64::new(7);
        let channels = 5;
        let values: Vec<f32> = (0..channels * 1000)
            .map(|i| 1000.0 * (i % channels) as f32 + rng.between(-1.0, 1.0) as f32)
            .collect();
        let mut merged = Moments::empty(channels);
        let mut start = 0;
        for tile_pixels in [1, 130, 7, 400, 462] {
            let end = start + tile_pixels * channels;
            merged.merge(&Moments::of_pixels(&values[start..end], channels));
            start = end;
        }
        assert_eq!(start, values.len());
        assert_eq!(merged.count(), 1000.0);
        let (mean, var) = reference(&values, channels);
        for c in 0..channels {
            let tolerance = 1e-7 * mean[c].abs().max(1.0);
            assert!((merged.mean()[c] - mean[c]).abs() < tolerance, "mean {c}");
            let v = merged.variance()[c];
            assert!(
                (v - var[c]).abs() < 1e-6 * var[c],
                "variance {c}: {v} vs {}",
                var[c]
            );
        }
    }

    #[test]
    fn empty_sets_change_nothing() {
        let mut m = Moments::of_pixels(&[1.0, 3.0], 1);
        m.merge(&Moments::empty(1));
        m.merge(&Moments::of_pixels(&[], 1));
        assert_eq!((m.count(), m.mean()[0], m.variance()[0]), (2.0, 2.0, 1.0));
    }
}
