//! The training kernel behind the classifier's fully connected layer with ReLU, a
//! stream's 10,368 -> 512: `y = relu(x · W + b)` and its gradients, with `W` `[in, out]` as
//! burn's `Linear` holds it. At batch 64 a product with `W` has only 64 rows, and `gemm`
//! shares no work between threads along its 10,368-long sum; the forward pass therefore cuts
//! that sum into a fixed number of parts, one product each, added in order (so that the result
//! does not depend on the thread count). `--example train_op_times` prints its times.

use crate::matmul::{View, matmul_new};
use rayon::prelude::*;

/// Parts the forward pass's sum over inputs is cut into.
const PARTS: usize = 4;

/// Shape of a fully connected layer at one batch size.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DenseShape {
    pub batch: usize,
    pub inputs: usize,
    pub outputs: usize,
}

/// `relu(x · weight + bias)`, `x` `[batch, inputs]`, `weight` `[inputs, outputs]`.
pub fn linear_relu(x: &[f32], weight: &[f32], bias: &[f32], s: &DenseShape) -> Vec<f32> {
    let DenseShape {
        batch,
        inputs,
        outputs,
    } = *s;
    let per_part = inputs.div_ceil(PARTS).max(1);
    let partials: Vec<Vec<f32>> = (0..inputs.div_ceil(per_part))
        .into_par_iter()
        .map(|p| {
            let (first, count) = (p * per_part, per_part.min(inputs - p * per_part));
            matmul_new(
                View {
                    data: &x[first.min(x.len())..],
                    rows: batch,
                    cols: count,
                    row_stride: inputs,
                    col_stride: 1,
                },
                View::rows(&weight[first * outputs..], count, outputs),
                1,
            )
        })
        .collect();
    let mut y: Vec<f32> = bias.iter().copied().cycle().take(batch * outputs).collect();
    for part in &partials {
        for (v, p) in y.iter_mut().zip(part) {
            *v += p;
        }
    }
    for v in &mut y {
        *v = v.max(0.0);
    }
    y
}

/// Gradients of [`linear_relu`].
#[derive(Debug, Clone)]
pub struct LinearGrads {
    /// `None` when not asked for.
    pub x: Option<Vec<f32>>,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// The backward pass from the forward's output `y` and its gradient: ReLU passes the
/// gradient where `y > 0`, then `dW = xᵀ · g`, `db = Σ g`, `dx = g · Wᵀ`.
pub fn linear_relu_backward(
    x: &[f32],
    weight: &[f32],
    y: &[f32],
    grad_output: &[f32],
    s: &DenseShape,
    input_grad: bool,
) -> LinearGrads {
    let DenseShape {
        batch,
        inputs,
        outputs,
    } = *s;
    let threads = rayon::current_num_threads();
    let g: Vec<f32> = grad_output
        .iter()
        .zip(y)
        .map(|(&d, &v)| if v > 0.0 { d } else { 0.0 })
        .collect();
    let mut bias = vec![0.0f32; outputs];
    for row in g.chunks_exact(outputs.max(1)) {
        for (b, v) in bias.iter_mut().zip(row) {
            *b += v;
        }
    }
    let g_view = View::rows(&g, batch, outputs);
    let weight_grad = matmul_new(View::rows(x, batch, inputs).t(), g_view, threads);
    let x_grad =
        input_grad.then(|| matmul_new(g_view, View::rows(weight, inputs, outputs).t(), threads));
    LinearGrads {
        x: x_grad,
        weight: weight_grad,
        bias,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use twinpick_rng::SplitMix64;

    fn random(rng: &mut SplitMix64, n: usize) -> Vec<f32> {
        (0..n).map(|_| rng.between(-1.0, 1.0) as f32).collect()
    }

    /// The forward pass against the definition, with more inputs than parts and a remainder;
    /// the gradients against central differences of `Σ r·y`.
    #[test]
    fn forward_matches_the_definition_and_gradients_the_differences() {
        let mut rng = SplitMix64::new(12);
        let s = DenseShape {
            batch: 3,
            inputs: 11,
            outputs: 4,
        };
        let x = random(&mut rng, s.batch * s.inputs);
        let w = random(&mut rng, s.inputs * s.outputs);
        let b = random(&mut rng, s.outputs);
        let r = random(&mut rng, s.batch * s.outputs);
        let forward = |x: &[f32], w: &[f32], b: &[f32]| -> Vec<f64> {
            (0..s.batch * s.outputs)
                .map(|i| {
                    let (n, o) = (i / s.outputs, i % s.outputs);
                    let sum: f64 = (0..s.inputs)
                        .map(|k| f64::from(x[n * s.inputs + k]) * f64::from(w[k * s.outputs + o]))
                        .sum();
                    (sum + f64::from(b[o])).max(0.0)
                })
                .collect()
        };
        let y = linear_relu(&x, &w, &b, &s);
        for (a, e) in y.iter().zip(forward(&x, &w, &b)) {
            assert!((f64::from(*a) - e).abs() < 1e-5, "{a} vs {e}");
        }
        assert!(
            y.contains(&0.0) && y.iter().any(|&v| v > 0.0),
            "ReLU both ways"
        );
        let loss = |x: &[f32], w: &[f32], b: &[f32]| -> f64 {
            forward(x, w, b)
                .iter()
                .zip(&r)
                .map(|(a, &c)| a * f64::from(c))
                .sum()
        };
        let grads = linear_relu_backward(&x, &w, &y, &r, &s, true);
        let h = 1e-3f32;
        let check = |name: &str, values: &[f32], analytic: &[f32], at: &dyn Fn(&[f32]) -> f64| {
            for i in 0..values.len() {
                let (mut up, mut down) = (values.to_vec(), values.to_vec());
                up[i] += h;
                down[i] -= h;
                let numeric = (at(&up) - at(&down)) / (2.0 * f64::from(h));
                assert!(
                    (numeric - f64::from(analytic[i])).abs() < 1e-3,
                    "{name}[{i}]: {numeric} vs {}",
                    analytic[i]
                );
            }
        };
        // A missing gradient is empty, and the check fails at its first index.
        check("x", &x, grads.x.as_deref().unwrap_or_default(), &|v| {
            loss(v, &w, &b)
        });
        check("weight", &w, &grads.weight, &|v| loss(&x, v, &b));
        check("bias", &b, &grads.bias, &|v| loss(&x, &w, v));
        assert!(linear_relu_backward(&x, &w, &y, &r, &s, false).x.is_none());
    }
}
