//! A multilayer perceptron Q-network for the DQN baseline: ReLU hidden layers, a linear output per
//! action, Huber loss on the taken action's value, gradient-norm clipping and Adam — the loss,
//! optimizer and initialisation of Stable-Baselines3's DQN with PyTorch's defaults.
//!
//! A batch goes through the network as matrices: every layer's forward and backward pass is a single
//! float32 GEMM from the `matrixmultiply` crate (cache-blocked, SIMD kernels chosen at run time), which
//! is what makes the zoo-sized 256×256 networks train as fast as PyTorch here.

use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::tm::random::TmRng;

/// One fully connected layer: `out × in` weights, row-major, and `out` biases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Dense {
    inputs: usize,
    outputs: usize,
    weights: Vec<f32>,
    biases: Vec<f32>,
}

/// Adam's moment estimates for every parameter, in parameter order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: u64,
}

/// Buffers reused from one training batch to the next (never serialized, never compared).
#[derive(Debug, Default)]
struct Scratch {
    /// Every layer's activations for the batch, input first (`batch × width`, row-major).
    acts: Vec<Vec<f32>>,
    /// The loss gradient at a layer's output, and at its input.
    delta: Vec<f32>,
    delta_below: Vec<f32>,
    /// The gradient of every parameter, in parameter order.
    grads: Vec<f32>,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        Self::default()
    }
}

impl PartialEq for Scratch {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

/// The Q-network with its optimizer state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    layers: Vec<Dense>,
    /// Observations are divided by these before the first layer (all 1 unless inputs are scaled).
    input_scale: Vec<f32>,
    learning_rate: f32,
    max_grad_norm: f32,
    adam: Adam,
    #[serde(skip)]
    scratch: Scratch,
}

/// `c = a · bᵀ` (+ `c` when `accumulate`) for row-major `a` (m × k), `b` (n × k) and `c` (m × n).
fn gemm_abt(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32], accumulate: bool) {
    assert!(a.len() >= m * k && b.len() >= n * k && c.len() >= m * n);
    // SAFETY: the slices hold at least the m×k, n×k and m×n elements the strides address.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            k as isize,
            1,
            b.as_ptr(),
            1,
            k as isize,
            if accumulate { 1.0 } else { 0.0 },
            c.as_mut_ptr(),
            n as isize,
            1,
        )
    }
}

/// `c = aᵀ · b` for row-major `a` (k × m), `b` (k × n) and `c` (m × n).
fn gemm_atb(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= k * m && b.len() >= k * n && c.len() >= m * n);
    // SAFETY: as in `gemm_abt`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            1,
            m as isize,
            b.as_ptr(),
            n as isize,
            1,
            0.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        )
    }
}

/// `c = a · b` for row-major `a` (m × k), `b` (k × n) and `c` (m × n).
fn gemm_ab(m: usize, k: usize, n: usize, a: &[f32], b: &[f32], c: &mut [f32]) {
    assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    // SAFETY: as in `gemm_abt`.
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            k as isize,
            1,
            b.as_ptr(),
            n as isize,
            1,
            0.0,
            c.as_mut_ptr(),
            n as isize,
            1,
        )
    }
}

impl Mlp {
    /// A network `inputs → hidden… → outputs`, initialised like PyTorch's `Linear`
    /// (U(−1/√fan_in, 1/√fan_in) for weights and biases).
    pub fn new(
        inputs: usize,
        hidden: &[usize],
        outputs: usize,
        input_scale: Vec<f32>,
        learning_rate: f64,
        max_grad_norm: f64,
        seed: u64,
    ) -> Self {
        let mut rng = TmRng::seed_from_u64(seed);
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(outputs);
        let layers: Vec<Dense> = sizes
            .windows(2)
            .map(|w| {
                let bound = 1.0 / (w[0] as f32).sqrt();
                let mut draw = || rng.random_range(-bound..bound);
                Dense {
                    inputs: w[0],
                    outputs: w[1],
                    weights: (0..w[0] * w[1]).map(|_| draw()).collect(),
                    biases: (0..w[1]).map(|_| draw()).collect(),
                }
            })
            .collect();
        let n_params = layers
            .iter()
            .map(|l| l.weights.len() + l.biases.len())
            .sum();
        Self {
            layers,
            input_scale,
            learning_rate: learning_rate as f32,
            max_grad_norm: max_grad_norm as f32,
            adam: Adam {
                m: vec![0.0; n_params],
                v: vec![0.0; n_params],
                t: 0,
            },
            scratch: Scratch::default(),
        }
    }

    /// Checks that a deserialized network is consistent: `inputs` in, `outputs` out, every layer and
    /// optimizer array sized to match.
    pub fn check_integrity(&self, inputs: usize, outputs: usize) -> Result<(), &'static str> {
        let mut width = inputs;
        let mut params = 0;
        for layer in &self.layers {
            if layer.inputs != width
                || layer.weights.len() != layer.inputs * layer.outputs
                || layer.biases.len() != layer.outputs
            {
                return Err("layers do not fit together");
            }
            width = layer.outputs;
            params += layer.weights.len() + layer.biases.len();
        }
        if width != outputs || self.layers.is_empty() || self.input_scale.len() != inputs {
            return Err("wrong number of inputs or outputs");
        }
        if self.adam.m.len() != params || self.adam.v.len() != params {
            return Err("optimizer state does not match the network");
        }
        Ok(())
    }

    /// Number of weights and biases.
    pub fn parameters(&self) -> usize {
        self.adam.m.len()
    }

    /// Number of outputs (actions).
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    /// Number of inputs.
    fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |l| l.inputs)
    }

    /// Runs a batch of `rows` observations (`input`, row-major, already scaled) through the network,
    /// keeping every layer's activations in `acts` (input first).
    fn forward(&self, rows: usize, acts: &mut Vec<Vec<f32>>) {
        acts.resize(self.layers.len() + 1, Vec::new());
        for (i, layer) in self.layers.iter().enumerate() {
            let (done, rest) = acts.split_at_mut(i + 1);
            let input = &done[i];
            let out = &mut rest[0];
            out.clear();
            out.resize(rows * layer.outputs, 0.0);
            for row in out.chunks_exact_mut(layer.outputs) {
                row.copy_from_slice(&layer.biases);
            }
            gemm_abt(
                rows,
                layer.inputs,
                layer.outputs,
                input,
                &layer.weights,
                out,
                true,
            );
            if i + 1 < self.layers.len() {
                out.iter_mut().for_each(|z| *z = z.max(0.0));
            }
        }
    }

    /// Copies scaled observations into the first activation buffer.
    fn load_inputs<'a>(&self, observations: impl Iterator<Item = &'a [f32]>, input: &mut Vec<f32>) {
        input.clear();
        for obs in observations {
            input.extend(obs.iter().zip(&self.input_scale).map(|(x, s)| x / s));
        }
    }

    /// Q-values for one observation.
    pub fn q_values(&self, obs: &[f32], out: &mut [f64]) {
        let mut acts = vec![Vec::with_capacity(self.inputs())];
        self.load_inputs(std::iter::once(obs), &mut acts[0]);
        self.forward(1, &mut acts);
        for (o, &q) in out.iter_mut().zip(acts.last().expect("output layer")) {
            *o = f64::from(q);
        }
    }

    /// Q-values for many observations at once (one GEMM per layer): `out` gets `outputs()` values per
    /// observation, in order.
    pub fn q_values_batch<'a>(
        &self,
        observations: impl ExactSizeIterator<Item = &'a [f32]>,
        out: &mut Vec<f64>,
    ) {
        let rows = observations.len();
        let mut acts = vec![Vec::with_capacity(rows * self.inputs())];
        self.load_inputs(observations, &mut acts[0]);
        self.forward(rows, &mut acts);
        out.clear();
        out.extend(
            acts.last()
                .expect("output layer")
                .iter()
                .map(|&q| f64::from(q)),
        );
    }

    /// One Adam step on a batch of (observation, action, target, importance weight); returns each
    /// sample's TD error (target − Q before the step) in `td`.
    pub fn train<'a>(
        &mut self,
        batch: impl ExactSizeIterator<Item = (&'a [f32], usize, f64, f64)>,
        td: &mut Vec<f64>,
    ) {
        td.clear();
        let rows = batch.len();
        if rows == 0 {
            return;
        }
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.acts.resize(self.layers.len() + 1, Vec::new());
        let mut samples = Vec::with_capacity(rows);
        scratch.acts[0].clear();
        for (obs, action, target, weight) in batch {
            scratch.acts[0].extend(obs.iter().zip(&self.input_scale).map(|(x, s)| x / s));
            samples.push((action, target, weight));
        }
        self.forward(rows, &mut scratch.acts);

        // Huber (δ = 1) derivative of the mean loss on each taken action, scaled by its weight.
        let outputs = self.outputs();
        let n = rows as f32;
        scratch.delta.clear();
        scratch.delta.resize(rows * outputs, 0.0);
        let q = scratch.acts.last().expect("output layer");
        for (r, &(action, target, weight)) in samples.iter().enumerate() {
            let error = q[r * outputs + action] - target as f32;
            td.push(-f64::from(error));
            scratch.delta[r * outputs + action] = error.clamp(-1.0, 1.0) * weight as f32 / n;
        }

        let n_params = self.adam.m.len();
        scratch.grads.clear();
        scratch.grads.resize(n_params, 0.0);
        let mut offset = n_params;
        for (i, layer) in self.layers.iter().enumerate().rev() {
            let size = layer.weights.len() + layer.biases.len();
            offset -= size;
            let (gw, gb) = scratch.grads[offset..offset + size].split_at_mut(layer.weights.len());
            // dW = δᵀ · A_below; db = column sums of δ.
            gemm_atb(
                layer.outputs,
                rows,
                layer.inputs,
                &scratch.delta,
                &scratch.acts[i],
                gw,
            );
            for row in scratch.delta.chunks_exact(layer.outputs) {
                for (g, d) in gb.iter_mut().zip(row) {
                    *g += d;
                }
            }
            if i > 0 {
                // δ_below = (δ · W) ⊙ ReLU′(A_below).
                scratch.delta_below.clear();
                scratch.delta_below.resize(rows * layer.inputs, 0.0);
                gemm_ab(
                    rows,
                    layer.outputs,
                    layer.inputs,
                    &scratch.delta,
                    &layer.weights,
                    &mut scratch.delta_below,
                );
                for (d, &a) in scratch.delta_below.iter_mut().zip(&scratch.acts[i]) {
                    if a <= 0.0 {
                        *d = 0.0;
                    }
                }
                std::mem::swap(&mut scratch.delta, &mut scratch.delta_below);
            }
        }
        let norm = scratch.grads.iter().map(|g| g * g).sum::<f32>().sqrt();
        if norm > self.max_grad_norm {
            let scale = self.max_grad_norm / norm;
            scratch.grads.iter_mut().for_each(|g| *g *= scale);
        }
        self.adam_step(&scratch.grads);
        self.scratch = scratch;
    }

    /// One Adam step (PyTorch's form: bias-corrected moments, ε added to √v̂). Moments below 1e-30
    /// are flushed to zero: the weights of dead ReLU units get zero gradients, their moments decay
    /// into subnormal floats, and subnormal arithmetic is a hundred times slower on x86; a moment that
    /// small moves no weight.
    fn adam_step(&mut self, grads: &[f32]) {
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        const EPS: f32 = 1e-8;
        const FLUSH: f32 = 1e-30;
        self.adam.t += 1;
        let t = self.adam.t as i32;
        let step = self.learning_rate / (1.0 - B1.powi(t));
        let root_correction = (1.0 - B2.powi(t)).sqrt();
        let mut offset = 0;
        for layer in &mut self.layers {
            for params in [&mut layer.weights, &mut layer.biases] {
                let range = offset..offset + params.len();
                offset = range.end;
                let moments = self.adam.m[range.clone()]
                    .iter_mut()
                    .zip(&mut self.adam.v[range.clone()]);
                for ((p, &g), (m, v)) in params.iter_mut().zip(&grads[range]).zip(moments) {
                    let m1 = B1 * *m + (1.0 - B1) * g;
                    let v1 = B2 * *v + (1.0 - B2) * g * g;
                    // Selects, not branches, so the loop stays vectorised.
                    *m = if m1.abs() < FLUSH { 0.0 } else { m1 };
                    *v = if v1 < FLUSH { 0.0 } else { v1 };
                    *p -= step * *m / (v.sqrt() / root_correction + EPS);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn learns_a_simple_regression_of_one_action() {
        let mut net = Mlp::new(1, &[16], 2, vec![1.0], 1e-2, 10.0, 3);
        let xs: Vec<[f32; 1]> = (0..32).map(|i| [i as f32 / 16.0 - 1.0]).collect();
        let mut td = Vec::new();
        for _ in 0..2000 {
            let batch: Vec<(&[f32], usize, f64, f64)> = xs
                .iter()
                .map(|x| (&x[..], 1, f64::from(2.0 * x[0]), 1.0))
                .collect();
            net.train(batch.iter().copied(), &mut td);
        }
        let mut q = [0.0; 2];
        net.q_values(&[0.5], &mut q);
        assert!((q[1] - 1.0).abs() < 0.1, "{q:?}");
    }

    /// The batched backward pass against finite differences of the mean Huber loss.
    #[test]
    fn gradients_match_finite_differences() {
        let base = Mlp::new(3, &[5, 4], 2, vec![1.0; 3], 1e-3, 1e9, 7);
        let obs: Vec<[f32; 3]> = vec![[0.3, -0.2, 0.9], [-0.5, 0.4, 0.1], [0.2, 0.2, -0.7]];
        let actions = [0usize, 1, 1];
        let targets = [0.4f64, -0.3, 0.05];
        let loss = |net: &Mlp| -> f64 {
            let mut total = 0.0;
            for ((o, &a), &y) in obs.iter().zip(&actions).zip(&targets) {
                let mut q = [0.0; 2];
                net.q_values(o, &mut q);
                let e = q[a] - y;
                total += if e.abs() <= 1.0 {
                    0.5 * e * e
                } else {
                    e.abs() - 0.5
                };
            }
            total / obs.len() as f64
        };
        let mut net = base.clone();
        let batch: Vec<(&[f32], usize, f64, f64)> = obs
            .iter()
            .zip(&actions)
            .zip(&targets)
            .map(|((o, &a), &y)| (&o[..], a, y, 1.0))
            .collect();
        let mut td = Vec::new();
        net.train(batch.iter().copied(), &mut td);
        let grads = net.scratch.grads.clone();
        let mut k = 0;
        for l in 0..base.layers.len() {
            let n_weights = base.layers[l].weights.len();
            for p in 0..n_weights + base.layers[l].biases.len() {
                let nudge = |delta: f32| {
                    let mut m = base.clone();
                    let layer = &mut m.layers[l];
                    if p < n_weights {
                        layer.weights[p] += delta;
                    } else {
                        layer.biases[p - n_weights] += delta;
                    }
                    loss(&m)
                };
                let numeric = (nudge(1e-3) - nudge(-1e-3)) / 2e-3;
                assert!(
                    (numeric - f64::from(grads[k])).abs() < 2e-3,
                    "layer {l} parameter {p}: numeric {numeric}, backprop {}",
                    grads[k]
                );
                k += 1;
            }
        }
    }

    #[test]
    fn batched_and_single_q_values_agree() {
        let net = Mlp::new(4, &[32, 32], 3, vec![1.0; 4], 1e-3, 10.0, 1);
        let obs: Vec<[f32; 4]> = (0..5)
            .map(|i| [i as f32 * 0.1, -0.2, 0.3, i as f32 * -0.05])
            .collect();
        let mut batch = Vec::new();
        net.q_values_batch(obs.iter().map(|o| &o[..]), &mut batch);
        for (i, o) in obs.iter().enumerate() {
            let mut q = [0.0; 3];
            net.q_values(o, &mut q);
            for a in 0..3 {
                assert!((q[a] - batch[3 * i + a]).abs() < 1e-5);
            }
        }
    }
}
