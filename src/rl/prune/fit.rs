//! Sparse refitting of a clause bank: greedy forward selection of clauses, each new one the clause
//! whose weight would lower the loss most, with every chosen weight refit by coordinate descent.
//!
//! The model is linear in the clause outputs: zₐ(s) = baseₐ + unitₐ · Σⱼ wⱼₐ · Cⱼ(s), where unitₐ is
//! the Q-value of one vote of output a's machine (negative for a machine counting down) and the
//! weights are in votes. A clause of a per-action machine feeds one output with a weight ≥ 0; a
//! clause of a shared bank feeds every output with a signed weight each.
//!
//! The loss per state, weighted by how often it was visited, is the squared error of every output
//! against the full agent's value (over the targets' spread σ²) plus, for a policy, a squared hinge
//! that asks the full agent's greedy action y to lead every other action by the margin γ:
//! Σₐ (zₐ − tₐ)²/σ² + λ Σ_{a≠y} max(0, 1 − (z_y − zₐ)/γ)². Both parts are convex, so one weight's
//! exact Newton step (on the hinge's current active set) is a coordinate-descent step, and the loss
//! decrease that step promises, g²/2H, ranks the clauses not yet chosen.

/// How a candidate clause's weights feed the outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// One weight ≥ 0 on output `0` (a clause of that output's own machine).
    One(usize),
    /// One signed weight per output (a clause of a shared bank).
    All,
}

/// A clause that may be kept.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// Which machine it is in (an index the caller gives meaning to).
    pub machine: usize,
    /// Its index in that machine's bank.
    pub clause: usize,
    /// The outputs its weights feed.
    pub head: Head,
    /// The states it fires on, increasing.
    pub fires: Vec<u32>,
}

/// One distinct state: how often it was visited, the full agent's greedy action and values.
#[derive(Debug, Clone)]
pub struct Row {
    /// Visits (the state's weight in the loss).
    pub count: f64,
    /// The full agent's greedy action.
    pub label: usize,
    /// The values to fit, one per output.
    pub targets: Vec<f64>,
}

/// A fitting problem: states, the model's fixed parts, candidate clauses.
#[derive(Debug, Clone)]
pub struct Problem {
    /// Outputs (actions, or 1 for a value machine).
    pub outputs: usize,
    /// Distinct states.
    pub rows: Vec<Row>,
    /// Each output's value with no vote.
    pub base: Vec<f64>,
    /// Each output's value per vote.
    pub unit: Vec<f64>,
    /// The clauses to choose from.
    pub candidates: Vec<Candidate>,
    /// Weight λ of the greedy action's margin (0: fit the values only).
    pub margin_weight: f64,
    /// Every output gets at least one clause of its own (per-action machines cannot be empty).
    pub one_per_output: bool,
}

/// The chosen clauses and their (real-valued) weights in votes.
#[derive(Debug, Clone)]
pub struct Fit {
    /// Chosen candidates, in the order chosen.
    pub chosen: Vec<usize>,
    /// Their weights: one per output for [`Head::All`], else one.
    pub weights: Vec<Vec<f64>>,
    /// The model's outputs on every row, `outputs` per row.
    pub z: Vec<f64>,
}

/// Coordinate-descent sweeps over the chosen weights after each new clause.
const SWEEPS_PER_CLAUSE: usize = 2;
/// Sweeps once every clause is chosen.
const FINAL_SWEEPS: usize = 30;

/// The per-row loss derivatives the steps need.
struct Derivatives {
    /// dL/dzₐ per row and output.
    grad: Vec<f64>,
    /// d²L/dzₐ² per row and output.
    curv: Vec<f64>,
}

impl Problem {
    /// σ² and γ: the targets' spread across actions (or across states for one output) and the typical
    /// margin of the greedy action over the runner-up (half the median).
    fn scales(&self) -> (f64, f64) {
        let k = self.outputs;
        let total: f64 = self.rows.iter().map(|r| r.count).sum::<f64>().max(1.0);
        let spread = if k == 1 {
            let mean = self
                .rows
                .iter()
                .map(|r| r.count * r.targets[0])
                .sum::<f64>()
                / total;
            self.rows
                .iter()
                .map(|r| r.count * (r.targets[0] - mean).powi(2))
                .sum::<f64>()
                / total
        } else {
            self.rows
                .iter()
                .map(|r| {
                    let mean = r.targets.iter().sum::<f64>() / k as f64;
                    r.count * r.targets.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / k as f64
                })
                .sum::<f64>()
                / total
        };
        let mut margins: Vec<f64> = self
            .rows
            .iter()
            .filter(|_| k > 1)
            .map(|r| {
                let y = r.targets[r.label];
                r.targets
                    .iter()
                    .enumerate()
                    .filter(|&(a, _)| a != r.label)
                    .map(|(_, t)| y - t)
                    .fold(f64::INFINITY, f64::min)
            })
            .filter(|m| m.is_finite() && *m > 0.0)
            .collect();
        margins.sort_by(f64::total_cmp);
        let gamma = margins.get(margins.len() / 2).map_or(1.0, |m| m / 2.0);
        let sigma2 = if spread > 0.0 { spread } else { gamma * gamma };
        (sigma2.max(1e-12), gamma.max(1e-9))
    }

    /// The loss's derivatives at `z` on every row.
    fn derivatives(&self, z: &[f64], sigma2: f64, gamma: f64, out: &mut Derivatives) {
        out.grad.resize(z.len(), 0.0);
        out.curv.resize(z.len(), 0.0);
        for s in 0..self.rows.len() {
            self.row_derivatives(s, z, sigma2, gamma, out);
        }
    }

    /// The loss's derivatives at `z` on row `s`.
    fn row_derivatives(&self, s: usize, z: &[f64], sigma2: f64, gamma: f64, out: &mut Derivatives) {
        let k = self.outputs;
        let row = &self.rows[s];
        let zs = &z[s * k..(s + 1) * k];
        let g = &mut out.grad[s * k..(s + 1) * k];
        let h = &mut out.curv[s * k..(s + 1) * k];
        for a in 0..k {
            g[a] = 2.0 * row.count * (zs[a] - row.targets[a]) / sigma2;
            h[a] = 2.0 * row.count / sigma2;
        }
        if self.margin_weight > 0.0 {
            let y = row.label;
            let c = 2.0 * row.count * self.margin_weight / (gamma * gamma);
            for a in (0..k).filter(|&a| a != y) {
                let short = gamma - (zs[y] - zs[a]);
                if short > 0.0 {
                    g[a] += c * short;
                    g[y] -= c * short;
                    h[a] += c;
                    h[y] += c;
                }
            }
        }
    }

    /// The weights a candidate has.
    fn arity(&self, head: Head) -> usize {
        match head {
            Head::One(_) => 1,
            Head::All => self.outputs,
        }
    }

    /// The output weight `i` of a candidate with `head` feeds.
    fn output_of(head: Head, i: usize) -> usize {
        match head {
            Head::One(a) => a,
            Head::All => i,
        }
    }

    /// The Newton step of weight `i` of candidate `c` from `w` and the loss decrease it promises.
    fn step(&self, c: &Candidate, i: usize, w: f64, d: &Derivatives) -> (f64, f64) {
        let k = self.outputs;
        let a = Self::output_of(c.head, i);
        let unit = self.unit[a];
        let (mut g, mut h) = (0.0, 0.0);
        for &s in &c.fires {
            let at = s as usize * k + a;
            g += d.grad[at];
            h += d.curv[at];
        }
        let (g, h) = (g * unit, h * unit * unit);
        if h <= 0.0 {
            return (w, 0.0);
        }
        let mut next = w - g / h;
        if matches!(c.head, Head::One(_)) {
            next = next.max(0.0);
        }
        let delta = next - w;
        // The quadratic model's decrease for the (possibly clamped) step.
        let gain = -(g * delta + 0.5 * h * delta * delta);
        (next, gain.max(0.0))
    }

    /// Moves weight `i` of candidate `c` from `w` to `next`, updating the model's outputs.
    fn apply(&self, c: &Candidate, i: usize, w: f64, next: f64, z: &mut [f64]) {
        let a = Self::output_of(c.head, i);
        let change = (next - w) * self.unit[a];
        if change != 0.0 {
            for &s in &c.fires {
                z[s as usize * self.outputs + a] += change;
            }
        }
    }

    /// One coordinate-descent sweep over the chosen weights.
    fn sweep(&self, fit: &mut Fit, sigma2: f64, gamma: f64, d: &mut Derivatives) {
        for (n, &ci) in fit.chosen.iter().enumerate() {
            let c = &self.candidates[ci];
            for i in 0..self.arity(c.head) {
                // Only this clause's rows change the step; recomputing them all keeps the code plain
                // and costs one pass per weight.
                self.rows_derivatives(c, &fit.z, sigma2, gamma, d);
                let w = fit.weights[n][i];
                let (next, _) = self.step(c, i, w, d);
                self.apply(c, i, w, next, &mut fit.z);
                fit.weights[n][i] = next;
            }
        }
    }

    /// Refreshes the derivatives on the rows candidate `c` fires on.
    fn rows_derivatives(
        &self,
        c: &Candidate,
        z: &[f64],
        sigma2: f64,
        gamma: f64,
        d: &mut Derivatives,
    ) {
        for &s in &c.fires {
            self.row_derivatives(s as usize, z, sigma2, gamma, d);
        }
    }

    /// Chooses at most `budget` clauses and fits their weights; `cancelled` stops the choosing early.
    pub fn fit(&self, budget: usize, cancelled: &dyn Fn() -> bool) -> Fit {
        let k = self.outputs;
        let (sigma2, gamma) = self.scales();
        let mut z = Vec::with_capacity(self.rows.len() * k);
        for _ in &self.rows {
            z.extend_from_slice(&self.base);
        }
        let mut fit = Fit {
            chosen: Vec::new(),
            weights: Vec::new(),
            z,
        };
        let mut taken = vec![false; self.candidates.len()];
        let mut d = Derivatives {
            grad: Vec::new(),
            curv: Vec::new(),
        };
        let mut need_own: Vec<bool> = vec![self.one_per_output; k];
        while fit.chosen.len() < budget && !cancelled() {
            self.derivatives(&fit.z, sigma2, gamma, &mut d);
            let must = need_own.iter().position(|&n| n);
            let mut best: Option<(usize, f64)> = None;
            for (ci, c) in self.candidates.iter().enumerate() {
                if taken[ci] || must.is_some_and(|a| c.head != Head::One(a)) {
                    continue;
                }
                let gain: f64 = (0..self.arity(c.head))
                    .map(|i| self.step(c, i, 0.0, &d).1)
                    .sum();
                if best.is_none_or(|(_, g)| gain > g) {
                    best = Some((ci, gain));
                }
            }
            let Some((ci, gain)) = best else {
                match must {
                    // An output none of whose clauses fire anywhere: nothing to give it.
                    Some(a) => {
                        need_own[a] = false;
                        continue;
                    }
                    None => break,
                }
            };
            if must.is_none() && gain <= 1e-12 {
                break;
            }
            let c = &self.candidates[ci];
            if let Head::One(a) = c.head {
                need_own[a] = false;
            }
            taken[ci] = true;
            fit.chosen.push(ci);
            fit.weights.push(vec![0.0; self.arity(c.head)]);
            for _ in 0..SWEEPS_PER_CLAUSE {
                self.sweep(&mut fit, sigma2, gamma, &mut d);
            }
        }
        for _ in 0..FINAL_SWEEPS {
            self.sweep(&mut fit, sigma2, gamma, &mut d);
        }
        fit
    }

    /// The weighted share of rows whose greedy output under `z` is the row's label.
    pub fn agreement(&self, z: &[f64]) -> f64 {
        let k = self.outputs;
        let total: f64 = self.rows.iter().map(|r| r.count).sum();
        let agree: f64 = self
            .rows
            .iter()
            .enumerate()
            .filter(|(s, r)| crate::rl::approximator::greedy(&z[s * k..(s + 1) * k]) == r.label)
            .map(|(_, r)| r.count)
            .sum();
        agree / total.max(1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two actions over four states; clause 0 fires on states 0 and 1, clause 1 on 2 and 3, clause 2
    /// on every state. Action 0 is best on states 0–1, action 1 on 2–3.
    fn problem(head: fn(usize) -> Head) -> Problem {
        let rows = (0..4)
            .map(|s| Row {
                count: 1.0,
                label: usize::from(s >= 2),
                targets: if s < 2 {
                    vec![2.0, 1.0]
                } else {
                    vec![1.0, 2.0]
                },
            })
            .collect();
        let fires = [vec![0, 1], vec![2, 3], vec![0, 1, 2, 3]];
        let candidates = fires
            .iter()
            .enumerate()
            .map(|(j, f)| Candidate {
                machine: 0,
                clause: j,
                head: head(j),
                fires: f.clone(),
            })
            .collect();
        Problem {
            outputs: 2,
            rows,
            base: vec![0.0, 0.0],
            unit: vec![1.0, 1.0],
            candidates,
            margin_weight: 1.0,
            one_per_output: false,
        }
    }

    #[test]
    fn two_shared_clauses_fit_exactly_where_one_cannot() {
        let p = problem(|_| Head::All);
        let fit = p.fit(2, &|| false);
        assert_eq!(fit.chosen.len(), 2);
        assert_eq!(p.agreement(&fit.z), 1.0);
        for (s, row) in p.rows.iter().enumerate() {
            for a in 0..2 {
                assert!((fit.z[2 * s + a] - row.targets[a]).abs() < 1e-6);
            }
        }
        let one = p.fit(1, &|| false);
        assert_eq!(one.chosen.len(), 1);
        assert!(p.agreement(&one.z) < 1.0);
    }

    #[test]
    fn per_action_weights_stay_non_negative_and_each_output_gets_a_clause() {
        // Clause j belongs to action j % 2's machine.
        let mut p = problem(|j| Head::One(j % 2));
        p.one_per_output = true;
        let fit = p.fit(2, &|| false);
        let outputs: Vec<Head> = fit.chosen.iter().map(|&c| p.candidates[c].head).collect();
        assert!(outputs.contains(&Head::One(0)) && outputs.contains(&Head::One(1)));
        assert!(fit.weights.iter().flatten().all(|&w| w >= 0.0));
        assert_eq!(p.agreement(&fit.z), 1.0);
    }

    #[test]
    fn choosing_stops_when_no_clause_helps() {
        let mut p = problem(|_| Head::All);
        for r in &mut p.rows {
            r.targets = vec![0.0, 0.0];
            r.label = 0;
        }
        p.margin_weight = 0.0;
        assert!(p.fit(3, &|| false).chosen.is_empty());
    }
}
