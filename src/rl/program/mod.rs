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
use crate::rl::compact::CompactPolicy;
use crate::rl::interpret::rule_text;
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
        self.passes_value(obs[self.feature])
    }

    /// Whether its feature's value `x` passes.
    pub fn passes_value(&self, x: f32) -> bool {
        self.spans.iter().any(|s| s.contains(x))
    }
}

/// A feature's *piece* for a value: how many of its cuts (ascending) the value is at or above.
/// Every test of the feature is constant on a piece, so a machine's clauses read pieces only. (The
/// exported code computes it; here it serves the tests' model of that code.)
#[cfg(test)]
fn piece(cuts: &[f32], x: f32) -> usize {
    cuts.partition_point(|&c| x >= c)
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
        /// Per feature, ascending, the cuts its clauses' tests change at: [`Program::cuts`].
        cuts: Vec<Vec<f32>>,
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

/// Pieces `low..=high` of a feature, one of the ranges a clause allows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Term {
    /// The feature.
    pub feature: usize,
    /// The first piece allowed.
    pub low: usize,
    /// The last piece allowed.
    pub high: usize,
}

/// A clause as the pieces it allows and its weight in every vote sum. It fires when every feature
/// it constrains lies in one of its terms for that feature (terms grouped by feature, ascending);
/// the AND of the literals it includes, each test being constant on a piece.
#[derive(Debug, Clone, PartialEq)]
pub struct ClauseCode {
    /// The ranges of pieces allowed, grouped by feature; a feature without terms is free.
    pub terms: Vec<Term>,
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
            Body::Rules { rules, .. } => {
                format!("{} rules over {} tests", rules.len(), program.tests.len())
            }
            Body::Machine { clauses, cuts, .. } => format!(
                "{} clauses over {} thresholds",
                clauses.len(),
                cuts.iter().map(Vec::len).sum::<usize>()
            ),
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
                "Policy of Clausal agent {} for {}: {} ({size}), at training episode {}.",
                self.agent, self.env, self.policy, self.episode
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

/// A clause's literals: `(test, negated)`, the test must pass or (negated) fail.
type Literals = Vec<(usize, bool)>;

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
        // Per clause: its literals as (test, negated), its weights and its text.
        let mut included: Vec<(Literals, Vec<i64>, String)> = Vec::new();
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
                included.push((literals, weights, text));
            }
        }
        let (features, actions) = Self::frame(spec);
        let cuts = cuts_of(&table.tests, features.len());
        let clauses = included
            .into_iter()
            .filter_map(|(literals, weights, text)| {
                Some(ClauseCode {
                    terms: terms(&literals, &table.tests, &cuts)?,
                    weights,
                    text,
                })
            })
            .collect();
        let mut input_cuts = vec![Vec::new(); features.len()];
        for (b, bit_spans) in spans.iter().enumerate() {
            input_cuts[meanings[b].feature].extend(bit_spans.iter().flat_map(Span::ends));
        }
        Some(Program {
            features,
            actions,
            tests: table.tests,
            body: Body::Machine {
                cuts,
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
        cuts_of(&self.tests, self.features.len())
    }

    /// Q-values of a machine program (none for rules), as the exported code computes them: the
    /// tests' model of that code, held bit for bit to the server's.
    #[cfg(test)]
    fn q_values(&self, obs: &[f32]) -> Option<Vec<f64>> {
        let Body::Machine {
            cuts,
            clauses,
            sums,
            q_terms,
        } = &self.body
        else {
            return None;
        };
        let pieces: Vec<usize> = cuts.iter().zip(obs).map(|(c, &x)| piece(c, x)).collect();
        let mut votes = vec![0i64; sums.len()];
        for clause in clauses {
            if clause.fires(&pieces) {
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

    /// The action the program takes, as the exported code decides it (the tests' model).
    #[cfg(test)]
    fn act(&self, obs: &[f32]) -> usize {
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

/// Each feature's cuts: the ends of its tests' spans, ascending, each once.
fn cuts_of(tests: &[Test], features: usize) -> Vec<Vec<f32>> {
    let mut cuts = vec![Vec::new(); features];
    for test in tests {
        cuts[test.feature].extend(test.spans.iter().flat_map(Span::ends));
    }
    sorted_cuts(cuts)
}

/// The terms of a clause that includes `literals` (`(test, negated)`): per feature, the runs of
/// pieces on which every literal of that feature is true; none when some feature has no such
/// piece (the clause can never fire).
fn terms(literals: &[(usize, bool)], tests: &[Test], cuts: &[Vec<f32>]) -> Option<Vec<Term>> {
    let mut allowed: Vec<Option<Vec<bool>>> = vec![None; cuts.len()];
    for &(t, negated) in literals {
        let test = &tests[t];
        let f = test.feature;
        let pieces = allowed[f].get_or_insert_with(|| vec![true; cuts[f].len() + 1]);
        for (p, ok) in pieces.iter_mut().enumerate() {
            // Piece p holds the values from cut p − 1 (all values below the first cut for p = 0).
            let x = if p == 0 { -f32::MAX } else { cuts[f][p - 1] };
            if test.passes_value(x) == negated {
                *ok = false;
            }
        }
    }
    let mut terms = Vec::new();
    for (feature, pieces) in allowed.iter().enumerate() {
        let Some(pieces) = pieces else { continue };
        if pieces.iter().all(|&ok| ok) {
            continue;
        }
        let before = terms.len();
        let mut p = 0;
        while p < pieces.len() {
            if pieces[p] {
                let low = p;
                while p + 1 < pieces.len() && pieces[p + 1] {
                    p += 1;
                }
                terms.push(Term {
                    feature,
                    low,
                    high: p,
                });
            }
            p += 1;
        }
        if terms.len() == before {
            return None;
        }
    }
    Some(terms)
}

#[cfg(test)]
impl ClauseCode {
    /// Whether it fires for an observation's pieces.
    fn fires(&self, pieces: &[usize]) -> bool {
        self.terms
            .chunk_by(|a, b| a.feature == b.feature)
            .all(|group| {
                let p = pieces[group[0].feature];
                group.iter().any(|t| (t.low..=t.high).contains(&p))
            })
    }
}

/// The narrowest of 8, 16, 32 and 64 bits whose signed integers hold every value.
pub fn signed_bits(values: impl Iterator<Item = i64> + Clone) -> u32 {
    let fits = |bits: u32| {
        let max = (1i64 << (bits - 1)) - 1;
        values.clone().all(|w| (-max - 1..=max).contains(&w))
    };
    [8, 16, 32].into_iter().find(|&b| fits(b)).unwrap_or(64)
}

/// The narrowest of 8, 16 and 32 bits whose unsigned integers hold every value.
pub fn unsigned_bits(values: impl Iterator<Item = usize>) -> u32 {
    let max = values.max().unwrap_or(0);
    [8, 16].into_iter().find(|&b| max < 1 << b).unwrap_or(32)
}

/// A machine's clauses as flat tables, the form the exported code reads: per clause the range of
/// its terms (`starts[j]..starts[j + 1]`), and per term its feature and pieces.
pub struct ClauseTables {
    /// Where each clause's terms start, and the end of the last.
    pub starts: Vec<usize>,
    /// Every clause's terms, in order.
    pub terms: Vec<Term>,
}

impl ClauseTables {
    /// The tables of `clauses`.
    pub fn of(clauses: &[ClauseCode]) -> Self {
        let mut starts = vec![0];
        let mut terms = Vec::new();
        for clause in clauses {
            terms.extend_from_slice(&clause.terms);
            starts.push(terms.len());
        }
        Self { starts, terms }
    }
}

/// Every feature's cuts in one list, and where each feature's start (plus the end of the last).
pub fn flat_cuts(cuts: &[Vec<f32>]) -> (Vec<f32>, Vec<usize>) {
    let mut starts = vec![0];
    let mut flat = Vec::new();
    for c in cuts {
        flat.extend_from_slice(c);
        starts.push(flat.len());
    }
    (flat, starts)
}

/// How one target language writes the pieces every exported file shares: a test's expression and
/// a list literal. Each emitter has one, so the three languages differ only where they must.
pub struct Syntax {
    /// The true literal.
    pub yes: &'static str,
    /// The false literal.
    pub no: &'static str,
    /// Logical and.
    pub and: &'static str,
    /// Logical or.
    pub or: &'static str,
    /// A list literal's opening bracket.
    pub open: &'static str,
    /// Its closing bracket.
    pub close: &'static str,
    /// A float32 literal that reads back as the same value.
    pub float: fn(f32) -> String,
}

impl Syntax {
    /// `items` as a list literal.
    pub fn list<T>(&self, items: &[T], show: impl Fn(&T) -> String) -> String {
        let items: Vec<String> = items.iter().map(show).collect();
        format!("{}{}{}", self.open, items.join(", "), self.close)
    }

    /// The expression for test `t` passing, on the observation `x`.
    pub fn test(&self, program: &Program, t: usize) -> String {
        let test = &program.tests[t];
        if test.spans.is_empty() {
            return self.no.to_string();
        }
        let x = format!("x[{}]", test.feature);
        let float = self.float;
        let parts: Vec<String> = test
            .spans
            .iter()
            .map(|s| match (s.low, s.high) {
                (None, None) => self.yes.to_string(),
                (Some(lo), None) => format!("{x} >= {}", float(lo)),
                (None, Some(hi)) => format!("{x} < {}", float(hi)),
                (Some(lo), Some(hi)) => {
                    format!("({x} >= {} {} {x} < {})", float(lo), self.and, float(hi))
                }
            })
            .collect();
        parts.join(&format!(" {} ", self.or))
    }
}

/// The vote sums' float64 constants by column, in the order the exported code declares them.
pub fn sum_columns(sums: &[VoteSum]) -> [(&'static str, Vec<f64>); 4] {
    let column = |value: fn(&VoteSum) -> f64| sums.iter().map(value).collect();
    [
        ("SUM_Y_MIN", column(|s| s.y_min)),
        ("SUM_Y_SPAN", column(|s| s.y_span)),
        ("SUM_LOW", column(|s| s.low)),
        ("SUM_HIGH", column(|s| s.high)),
    ]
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
