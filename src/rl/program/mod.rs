//! A served policy as a small program over float32 tests, the one form behind every exported source
//! file ([`c`], [`rust`], [`python`]) and behind verification's cells ([`crate::rl::verify`]).
//!
//! A *test* is "feature f lies in these float32 spans" ([`Span`]): an encoder bit for a Tsetlin
//! machine, a rule condition for a compact policy. Both kinds of policy decide from their tests
//! alone, so code that evaluates the tests with float comparisons and then the clauses or rules with
//! integer and float arithmetic in the server's order decides exactly as the server does:
//!
//! * **machines**: a clause fires when every literal it includes is true (a clause with none never
//!   fires); each *vote sum* adds the weights of the firing clauses, is clamped to [0, T] and mapped
//!   onto [y_min, y_max] as `y_min + v·(y_max − y_min)/T`, clamped again; Q(a) is its sum (per-action
//!   and shared machines) or advantage sum plus value sum (dueling); the action is the first largest Q.
//! * **compact policies**: the rules in the server's order add their weights to their action's score;
//!   the action is the first largest score among actions with a fired rule, the default when none
//!   fired.
//!
//! Only what can change a decision is kept: clauses that include a literal and carry a weight, and
//! the tests they read.

pub mod c;
pub mod python;
pub mod rust;

use crate::encode::{Span, span_between};
use crate::env::EnvSpec;
use crate::rl::interpret::rule_text;
use crate::rl::policy::CompactPolicy;
use crate::rl::{Approximator, EvaluationReport};
use crate::tm::{ClauseBank, LiteralRef, TmConfig};

/// A policy as tests and the arithmetic over them.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The observation's features, in order.
    pub features: Vec<String>,
    /// The actions, in order.
    pub actions: Vec<String>,
    /// The tests the decision reads.
    pub tests: Vec<Test>,
    /// How the tests decide.
    pub body: Body,
    /// Per feature, ascending, where the policy's input can change: every encoder bit's span ends
    /// for a machine (its cells are the encoder's), the rule conditions' for a compact policy.
    pub input_cuts: Vec<Vec<f32>>,
}

/// One test: whether a feature lies in any of its spans.
#[derive(Debug, Clone, PartialEq)]
pub struct Test {
    /// The feature's index.
    pub feature: usize,
    /// The values that pass (none: the test never passes).
    pub spans: Vec<Span>,
    /// What passing means, for people.
    pub text: String,
}

impl Test {
    /// Whether an observation passes.
    pub fn passes(&self, obs: &[f32]) -> bool {
        self.spans.iter().any(|s| s.contains(obs[self.feature]))
    }
}

/// How a program's tests decide.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// A compact policy's rules.
    Rules {
        /// In the server's order.
        rules: Vec<RuleCode>,
        /// The action when no rule fires.
        default_action: usize,
    },
    /// A Tsetlin machine's clauses.
    Machine {
        /// The clauses that can fire and carry a weight.
        clauses: Vec<ClauseCode>,
        /// The vote sums the clauses add to.
        sums: Vec<VoteSum>,
        /// Per action, the vote sums whose outputs add up to its Q-value, in the server's order.
        q_terms: Vec<Vec<usize>>,
    },
}

/// A rule of a compact policy.
#[derive(Debug, Clone, PartialEq)]
pub struct RuleCode {
    /// The action it votes for.
    pub action: usize,
    /// Its vote.
    pub weight: f64,
    /// The tests that must all pass.
    pub tests: Vec<usize>,
    /// The rule as text.
    pub text: String,
}

/// A clause: the literals it includes and its weight in every vote sum.
#[derive(Debug, Clone, PartialEq)]
pub struct ClauseCode {
    /// `(test, negated)`: the test must pass, or (negated) must fail.
    pub literals: Vec<(usize, bool)>,
    /// Its weight in each vote sum (0 where it has none).
    pub weights: Vec<i64>,
    /// The clause as a rule, for people.
    pub text: String,
}

/// One machine output: its clamp and its map from votes to a value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoteSum {
    /// T: votes are clamped to [0, T].
    pub threshold: u32,
    /// The value of 0 votes.
    pub y_min: f64,
    /// y_max − y_min, as the server computes it.
    pub y_span: f64,
    /// The smaller end of [y_min, y_max].
    pub low: f64,
    /// The larger end.
    pub high: f64,
}

impl VoteSum {
    fn of(config: &TmConfig) -> Self {
        Self {
            threshold: config.threshold,
            y_min: config.y_min,
            y_span: config.y_max - config.y_min,
            low: config.y_min.min(config.y_max),
            high: config.y_min.max(config.y_max),
        }
    }

    /// The output for a vote sum, as [`TmConfig::output`] computes it.
    pub fn output(&self, votes: i64) -> f64 {
        let v = votes.clamp(0, i64::from(self.threshold)) as f64;
        (self.y_min + v * self.y_span / f64::from(self.threshold)).clamp(self.low, self.high)
    }
}

/// What an exported file says about where its policy came from.
#[derive(Debug, Clone, PartialEq)]
pub struct About {
    /// The agent's id.
    pub agent: String,
    /// Its environment.
    pub env: String,
    /// The policy: `compact`, or the machine's kind (`rtm`, `multi_output`, …).
    pub policy: String,
    /// The training episode of the snapshot (or the compact policy's build).
    pub episode: u64,
    /// Its greedy evaluation at that episode, when there is one.
    pub evaluation: Option<EvaluationReport>,
}

impl About {
    /// The lines every exported file opens with.
    pub fn lines(&self, program: &Program) -> Vec<String> {
        let size = match &program.body {
            Body::Rules { rules, .. } => format!("{} rules", rules.len()),
            Body::Machine { clauses, .. } => format!("{} clauses", clauses.len()),
        };
        let evaluation = self.evaluation.as_ref().map_or(
            "Not evaluated at this episode.".to_string(),
            |e| {
                format!(
                    "Greedy evaluation: mean return {:.2} (std {:.2}, win rate {:.2}) over {} episodes.",
                    e.mean_return, e.std_return, e.win_rate, e.episodes
                )
            },
        );
        vec![
            format!(
                "Policy of Clausal agent {} for {}: {} ({size}, {} tests), at training episode {}.",
                self.agent,
                self.env,
                self.policy,
                program.tests.len(),
                self.episode
            ),
            evaluation,
            format!("Features: {}.", program.features.join(", ")),
            format!("Actions: {}.", program.actions.join(", ")),
            "Decides exactly as the server does for finite observations (read as float32); \
             generated code, no dependencies."
                .to_string(),
        ]
    }
}

/// Tests in the order first asked for, each kept once.
#[derive(Default)]
struct TestTable {
    tests: Vec<Test>,
}

impl TestTable {
    fn index(&mut self, test: Test) -> usize {
        if let Some(i) = self
            .tests
            .iter()
            .position(|t| t.feature == test.feature && t.spans == test.spans)
        {
            return i;
        }
        self.tests.push(test);
        self.tests.len() - 1
    }
}

/// A clause bank and, per clause, its weight in each vote sum.
struct Part<'a> {
    bank: &'a ClauseBank,
    weights: Box<dyn Fn(usize) -> Vec<i64> + 'a>,
}

/// A weight vector with `w` at `sum` and 0 elsewhere.
fn one_sum(sums: usize, sum: usize, w: i64) -> Vec<i64> {
    let mut v = vec![0; sums];
    v[sum] = w;
    v
}

impl Program {
    fn frame(spec: &EnvSpec) -> (Vec<String>, Vec<String>) {
        (
            spec.observations
                .iter()
                .map(|f| f.name.to_string())
                .collect(),
            spec.actions.iter().map(|a| a.to_string()).collect(),
        )
    }

    /// A Tsetlin-machine approximator as a program; none for the MLP.
    pub fn of_machine(approximator: &Approximator, spec: &EnvSpec) -> Option<Program> {
        let encoder = approximator.encoder()?;
        let n = approximator.n_actions();
        let (parts, sums, q_terms): (Vec<Part>, Vec<VoteSum>, Vec<Vec<usize>>) = match approximator
        {
            Approximator::PerAction { machines, .. } => (
                machines
                    .iter()
                    .enumerate()
                    .map(|(a, m)| Part {
                        bank: m.bank(),
                        weights: Box::new(move |j| one_sum(n, a, i64::from(m.weights()[j]))),
                    })
                    .collect(),
                machines.iter().map(|m| VoteSum::of(m.config())).collect(),
                (0..n).map(|a| vec![a]).collect(),
            ),
            Approximator::Shared { machine, .. } => (
                vec![Part {
                    bank: machine.bank(),
                    weights: Box::new(|j| {
                        machine
                            .clause_weights(j)
                            .iter()
                            .map(|&w| i64::from(w))
                            .collect()
                    }),
                }],
                vec![VoteSum::of(machine.config()); n],
                (0..n).map(|a| vec![a]).collect(),
            ),
            Approximator::Dueling {
                value, advantage, ..
            } => (
                vec![
                    Part {
                        bank: advantage.bank(),
                        weights: Box::new(|j| {
                            let mut w: Vec<i64> = advantage
                                .clause_weights(j)
                                .iter()
                                .map(|&w| i64::from(w))
                                .collect();
                            w.push(0);
                            w
                        }),
                    },
                    Part {
                        bank: value.bank(),
                        weights: Box::new(move |j| {
                            one_sum(n + 1, n, i64::from(value.weights()[j]))
                        }),
                    },
                ],
                std::iter::repeat_n(VoteSum::of(advantage.config()), n)
                    .chain([VoteSum::of(value.config())])
                    .collect(),
                // The server adds the value to each advantage: A(s, a) + V(s).
                (0..n).map(|a| vec![a, n]).collect(),
            ),
            Approximator::Mlp(_) => return None,
        };
        let n_bits = encoder.n_bits();
        let spans = encoder.bit_spans();
        let meanings = encoder.meanings();
        let mut table = TestTable::default();
        let mut clauses = Vec::new();
        for part in &parts {
            for j in 0..part.bank.n_clauses() {
                let weights = (part.weights)(j);
                let literals: Vec<LiteralRef> = part
                    .bank
                    .included_literals(j)
                    .map(|l| LiteralRef::from_index(n_bits, l))
                    .collect();
                if literals.is_empty() || weights.iter().all(|&w| w == 0) {
                    continue;
                }
                let text = rule_text(encoder, &literals);
                let literals = literals
                    .iter()
                    .map(|l| {
                        let test = table.index(Test {
                            feature: meanings[l.feature].feature,
                            spans: spans[l.feature].clone(),
                            text: meanings[l.feature].when_set.clone(),
                        });
                        (test, l.negated)
                    })
                    .collect();
                clauses.push(ClauseCode {
                    literals,
                    weights,
                    text,
                });
            }
        }
        let (features, actions) = Self::frame(spec);
        let mut input_cuts = vec![Vec::new(); features.len()];
        for (b, bit_spans) in spans.iter().enumerate() {
            input_cuts[meanings[b].feature].extend(bit_spans.iter().flat_map(Span::ends));
        }
        Some(Program {
            features,
            actions,
            tests: table.tests,
            body: Body::Machine {
                clauses,
                sums,
                q_terms,
            },
            input_cuts: sorted_cuts(input_cuts),
        })
    }

    /// A compact policy as a program.
    pub fn of_compact(policy: &CompactPolicy, spec: &EnvSpec) -> Program {
        let mut table = TestTable::default();
        let mut rules = Vec::new();
        for action in &policy.actions {
            for rule in &action.rules {
                let tests = rule
                    .conditions
                    .iter()
                    .map(|c| {
                        // low ≤ x < high on the observation as the server reads it.
                        let (low, high) = (c.low, c.high);
                        let span = span_between(
                            |x| low.is_none_or(|l| f64::from(x) >= l),
                            |x| high.is_some_and(|h| f64::from(x) >= h),
                        );
                        table.index(Test {
                            feature: c.index,
                            spans: span.into_iter().collect(),
                            text: c.text(),
                        })
                    })
                    .collect();
                rules.push(RuleCode {
                    action: action.action,
                    weight: rule.weight,
                    tests,
                    text: rule.rule.clone(),
                });
            }
        }
        let (features, actions) = Self::frame(spec);
        let mut program = Program {
            features,
            actions,
            tests: table.tests,
            body: Body::Rules {
                rules,
                default_action: policy.default_action,
            },
            input_cuts: Vec::new(),
        };
        program.input_cuts = program.cuts();
        program
    }

    /// Per feature, the values where some test's result can change, ascending, each once.
    pub fn cuts(&self) -> Vec<Vec<f32>> {
        let mut cuts = vec![Vec::new(); self.features.len()];
        for test in &self.tests {
            cuts[test.feature].extend(test.spans.iter().flat_map(Span::ends));
        }
        sorted_cuts(cuts)
    }

    /// Q-values of a machine program (none for rules), as the exported code computes them.
    pub fn q_values(&self, obs: &[f32]) -> Option<Vec<f64>> {
        let Body::Machine {
            clauses,
            sums,
            q_terms,
        } = &self.body
        else {
            return None;
        };
        let passed: Vec<bool> = self.tests.iter().map(|t| t.passes(obs)).collect();
        let mut votes = vec![0i64; sums.len()];
        for clause in clauses {
            if clause
                .literals
                .iter()
                .all(|&(t, negated)| passed[t] != negated)
            {
                votes
                    .iter_mut()
                    .zip(&clause.weights)
                    .for_each(|(v, w)| *v += w);
            }
        }
        let outputs: Vec<f64> = sums.iter().zip(&votes).map(|(s, &v)| s.output(v)).collect();
        Some(
            q_terms
                .iter()
                .map(|terms| {
                    let mut q = outputs[terms[0]];
                    terms[1..].iter().for_each(|&t| q += outputs[t]);
                    q
                })
                .collect(),
        )
    }

    /// The action the program takes, as the exported code decides it.
    pub fn act(&self, obs: &[f32]) -> usize {
        match &self.body {
            Body::Machine { .. } => {
                crate::rl::approximator::greedy(&self.q_values(obs).expect("a machine"))
            }
            Body::Rules {
                rules,
                default_action,
            } => {
                let passed: Vec<bool> = self.tests.iter().map(|t| t.passes(obs)).collect();
                let mut score = vec![0.0; self.actions.len()];
                let mut fired = vec![false; self.actions.len()];
                for rule in rules {
                    if rule.tests.iter().all(|&t| passed[t]) {
                        score[rule.action] += rule.weight;
                        fired[rule.action] = true;
                    }
                }
                let mut best: Option<usize> = None;
                for a in 0..score.len() {
                    if fired[a] && best.is_none_or(|b| score[a] > score[b]) {
                        best = Some(a);
                    }
                }
                best.unwrap_or(*default_action)
            }
        }
    }
}

/// Each feature's cuts ascending, each value once (−0 and +0 are one value).
fn sorted_cuts(mut cuts: Vec<Vec<f32>>) -> Vec<Vec<f32>> {
    for c in &mut cuts {
        c.sort_by(f32::total_cmp);
        c.dedup_by(|a, b| a == b);
    }
    cuts
}

/// The literal of a test in a clause's include mask: `t` for "passes", `tests + t` for "fails".
pub fn literal_index(test: usize, negated: bool, tests: usize) -> usize {
    if negated { tests + test } else { test }
}

impl ClauseCode {
    /// Its include mask over the `2 · tests` literals, in words of `bits` bits.
    pub fn include_words(&self, tests: usize, bits: usize) -> Vec<u64> {
        let mut words = vec![0u64; (2 * tests).div_ceil(bits)];
        for &(t, negated) in &self.literals {
            let l = literal_index(t, negated, tests);
            words[l / bits] |= 1 << (l % bits);
        }
        words
    }
}

/// The narrowest of 16, 32 and 64 bits that holds every clause weight.
pub fn weight_bits(clauses: &[ClauseCode]) -> u32 {
    let fits = |bits: u32| {
        let max = (1i64 << (bits - 1)) - 1;
        clauses
            .iter()
            .flat_map(|c| &c.weights)
            .all(|&w| (-max - 1..=max).contains(&w))
    };
    [16, 32].into_iter().find(|&b| fits(b)).unwrap_or(64)
}

/// The text of a comment line, safe inside a C block comment and on one line.
pub fn comment_text(text: &str) -> String {
    text.replace("*/", "* /").replace(['\n', '\r'], " ")
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng, rngs::StdRng};
    use serde_json::{Value, json};

    use super::*;
    use crate::rl::presets;

    /// A CartPole approximator configured by `patch` over `cartpole-tm`, trained on random targets
    /// until its clauses include literals.
    fn trained(patch: Value) -> (Approximator, &'static EnvSpec) {
        let config = presets::resolve(Some("cartpole-tm"), Some(&patch)).unwrap();
        let spec = config.spec();
        let mut rng = StdRng::seed_from_u64(3);
        let observation = |rng: &mut StdRng| -> Vec<f32> {
            (0..spec.obs_dim())
                .map(|_| rng.random_range(-3.0f32..3.0))
                .collect()
        };
        let warmup: Vec<Vec<f32>> = (0..500).map(|_| observation(&mut rng)).collect();
        let mut approximator = Approximator::build(&config, &warmup).unwrap();
        let mut scratch = approximator.scratch();
        let mut td = Vec::new();
        for _ in 0..400 {
            let batch: Vec<(Vec<f32>, usize, f64)> = (0..16)
                .map(|_| {
                    let o = observation(&mut rng);
                    (o, rng.random_range(0..2), rng.random_range(0.0..120.0))
                })
                .collect();
            approximator.train(
                batch.iter().map(|(o, a, t)| (o.as_slice(), *a, *t, 1.0)),
                &mut scratch,
                &mut td,
            );
        }
        (approximator, spec)
    }

    /// Every cut of the program and its float32 neighbours on each feature (the others random),
    /// and random observations.
    fn probes(program: &Program, n: usize) -> Vec<Vec<f32>> {
        let mut rng = StdRng::seed_from_u64(11);
        let dims = program.features.len();
        let random = |rng: &mut StdRng| -> Vec<f32> {
            (0..dims).map(|_| rng.random_range(-4.0f32..4.0)).collect()
        };
        let mut out: Vec<Vec<f32>> = (0..n).map(|_| random(&mut rng)).collect();
        for (f, cuts) in program.input_cuts.iter().enumerate() {
            for &c in cuts {
                for x in [c, c.next_up(), c.next_down()] {
                    let mut o = random(&mut rng);
                    o[f] = x;
                    out.push(o);
                }
            }
        }
        out
    }

    #[test]
    fn a_machine_program_computes_the_servers_q_values_bit_for_bit() {
        let small = json!({"clauses": 40, "T": 80});
        let kind = |kind: &str, encoder: Value| {
            json!({"approximator": {
                "kind": kind, "encoder": encoder, "tm": small, "q_range": [0.0, 120.0],
                "value": null, "advantage_range": null
            }})
        };
        for patch in [
            json!({"approximator": {"tm": small, "value": small}}),
            kind("iw_rtm", json!({"kind": "thesis_unsigned", "bins": 6})),
            kind("rtm", json!({"kind": "thesis_greater_than", "bins": 5})),
            kind("multi_output", json!({"kind": "onehot", "bins": 7})),
            kind(
                "rtm",
                json!({"kind": "quantile_thermometer", "bins": 9, "warmup_steps": 500, "ranges": null}),
            ),
            kind(
                "multi_output",
                json!({"kind": "thesis_signed_bins", "bins": 4}),
            ),
            kind("iw_rtm", json!({"kind": "thesis_less_than", "bins": 5})),
        ] {
            let (approximator, spec) = trained(patch.clone());
            let program = Program::of_machine(&approximator, spec).unwrap();
            let Body::Machine { clauses, .. } = &program.body else {
                panic!("a machine");
            };
            assert!(clauses.len() > 10, "{patch}: clauses include literals");
            let probes = probes(&program, 3000);
            let mut actions = [0usize; 2];
            for obs in &probes {
                let server = approximator.q_values(obs).unwrap();
                let mine = program.q_values(obs).unwrap();
                let bits = |q: &[f64]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&mine), bits(&server), "{patch} at {obs:?}");
                assert_eq!(program.act(obs), crate::rl::approximator::greedy(&server));
                actions[program.act(obs)] += 1;
            }
            assert!(
                actions.iter().all(|&n| n > 0),
                "{patch}: both actions taken {actions:?}"
            );
        }
    }
}
