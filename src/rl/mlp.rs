//! A small multilayer perceptron Q-network for the DQN baseline: ReLU hidden layers, a linear output
//! per action, Huber loss on the taken action's value, gradient-norm clipping and Adam.
//!
//! Hand-written rather than pulled from a deep-learning crate: the networks are tiny (a few thousand
//! weights), the whole forward and backward pass is ~150 lines, and the large frameworks would add
//! hundreds of dependencies and minutes of build time for no measurable gain at this size.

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

/// The Q-network with its optimizer state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mlp {
    layers: Vec<Dense>,
    /// Observations are divided by these before the first layer.
    input_scale: Vec<f32>,
    learning_rate: f32,
    max_grad_norm: f32,
    adam: Adam,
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

    /// Number of outputs (actions).
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.outputs)
    }

    /// Runs the network, keeping every layer's activations (input first) in `acts`.
    fn forward_keep(&self, obs: &[f32], acts: &mut Vec<Vec<f32>>) {
        acts.resize(self.layers.len() + 1, Vec::new());
        acts[0].clear();
        acts[0].extend(obs.iter().zip(&self.input_scale).map(|(x, s)| x / s));
        for (i, layer) in self.layers.iter().enumerate() {
            let (done, rest) = acts.split_at_mut(i + 1);
            let input = &done[i];
            let out = &mut rest[0];
            out.clear();
            let last = i + 1 == self.layers.len();
            for o in 0..layer.outputs {
                let row = &layer.weights[o * layer.inputs..(o + 1) * layer.inputs];
                let z = layer.biases[o] + row.iter().zip(input).map(|(w, x)| w * x).sum::<f32>();
                out.push(if last { z } else { z.max(0.0) });
            }
        }
    }

    /// Q-values for one observation.
    pub fn q_values(&self, obs: &[f32], out: &mut [f64]) {
        let mut acts = Vec::new();
        self.forward_keep(obs, &mut acts);
        for (o, &q) in out.iter_mut().zip(acts.last().expect("output layer")) {
            *o = f64::from(q);
        }
    }

    /// One Adam step on a batch of (observation, action, target, importance weight); returns each
    /// sample's TD error (target − Q before the step) in `td`.
    pub fn train<'a>(
        &mut self,
        batch: impl ExactSizeIterator<Item = (&'a [f32], usize, f64, f64)>,
        td: &mut Vec<f64>,
    ) {
        td.clear();
        let mut grads: Vec<f32> = vec![0.0; self.adam.m.len()];
        let mut acts = Vec::new();
        let mut delta: Vec<f32> = Vec::new();
        let mut next_delta: Vec<f32> = Vec::new();
        let n = batch.len().max(1) as f32;
        for (obs, action, target, weight) in batch {
            self.forward_keep(obs, &mut acts);
            let q = acts.last().expect("output layer")[action];
            let error = q - target as f32;
            td.push(-f64::from(error));
            // Huber (δ = 1) derivative, scaled by the importance weight and the batch mean.
            let d = error.clamp(-1.0, 1.0) * weight as f32 / n;
            delta.clear();
            delta.resize(self.outputs(), 0.0);
            delta[action] = d;
            let mut offset = grads.len();
            for (i, layer) in self.layers.iter().enumerate().rev() {
                let size = layer.weights.len() + layer.biases.len();
                offset -= size;
                let input = &acts[i];
                let (gw, gb) = grads[offset..offset + size].split_at_mut(layer.weights.len());
                for o in 0..layer.outputs {
                    if delta[o] == 0.0 {
                        continue;
                    }
                    gb[o] += delta[o];
                    let row = &mut gw[o * layer.inputs..(o + 1) * layer.inputs];
                    for (g, x) in row.iter_mut().zip(input) {
                        *g += delta[o] * x;
                    }
                }
                if i > 0 {
                    next_delta.clear();
                    next_delta.resize(layer.inputs, 0.0);
                    let rows = layer.weights.chunks_exact(layer.inputs);
                    for (&d, row) in delta.iter().zip(rows).filter(|(d, _)| **d != 0.0) {
                        for (nd, w) in next_delta.iter_mut().zip(row) {
                            *nd += d * w;
                        }
                    }
                    // ReLU derivative of the layer below.
                    for (nd, &a) in next_delta.iter_mut().zip(&acts[i]) {
                        if a <= 0.0 {
                            *nd = 0.0;
                        }
                    }
                    std::mem::swap(&mut delta, &mut next_delta);
                }
            }
        }
        let norm = grads.iter().map(|g| g * g).sum::<f32>().sqrt();
        if norm > self.max_grad_norm {
            let scale = self.max_grad_norm / norm;
            grads.iter_mut().for_each(|g| *g *= scale);
        }
        self.adam_step(&grads);
    }

    fn adam_step(&mut self, grads: &[f32]) {
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        const EPS: f32 = 1e-8;
        self.adam.t += 1;
        let t = self.adam.t as i32;
        let lr = self.learning_rate * (1.0 - B2.powi(t)).sqrt() / (1.0 - B1.powi(t));
        let mut k = 0;
        for layer in &mut self.layers {
            for p in layer.weights.iter_mut().chain(layer.biases.iter_mut()) {
                let g = grads[k];
                let m = &mut self.adam.m[k];
                let v = &mut self.adam.v[k];
                *m = B1 * *m + (1.0 - B1) * g;
                *v = B2 * *v + (1.0 - B2) * g * g;
                *p -= lr * *m / (v.sqrt() + EPS);
                k += 1;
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
}
