//! A program as one `no_std` Rust file: `pub fn act(x: &[f32; FEATURES]) -> usize` and, for
//! machines, `pub fn q(x: &[f32; FEATURES]) -> [f64; ACTIONS]`. Constants only, no allocation; a
//! crate of its own (`#![no_std]` at the top) or a module (drop that line).

use super::{
    About, Body, ClauseCode, ClauseTables, Program, Syntax, VoteSum, flat_cuts, signed_bits,
    sum_columns, unsigned_bits,
};

fn float(x: f32) -> String {
    format!("{x:?}_f32")
}

/// How Rust writes tests and lists.
const RUST: Syntax = Syntax {
    yes: "true",
    no: "false",
    and: "&&",
    or: "||",
    open: "[",
    close: "]",
    float,
};

fn double(x: f64) -> String {
    format!("{x:?}_f64")
}

/// The program as a `no_std` Rust source file.
pub fn source(program: &Program, about: &About) -> String {
    let mut out = String::from("#![no_std]\n");
    for line in about.lines(program) {
        out.push_str(&format!("//! {line}\n"));
    }
    out.push_str(
        "//! Observations are the environment's, in order, as float32; finite values only.\n\n",
    );
    out.push_str(&format!(
        "/// Observation features.\npub const FEATURES: usize = {};\n/// Actions.\npub const ACTIONS: usize = {};\n\n",
        program.features.len(),
        program.actions.len()
    ));
    out.push_str(&format!(
        "/// The action names, by index.\npub const ACTION_NAMES: [&str; ACTIONS] = {};\n\n",
        RUST.list(&program.actions, |a| format!("{a:?}"))
    ));
    match &program.body {
        Body::Rules {
            rules,
            default_action,
        } => {
            out.push_str(&format!(
                "/// Tests the decision reads.\nconst TESTS: usize = {};\n\n",
                program.tests.len()
            ));
            out.push_str("/// `test[t]` is true when the observation passes test t.\n#[allow(unused_variables)]\nfn tests(x: &[f32; FEATURES]) -> [bool; TESTS] {\n    [\n");
            for (t, test) in program.tests.iter().enumerate() {
                out.push_str(&format!(
                    "        {}, // {t}: {}\n",
                    RUST.test(program, t),
                    test.text
                ));
            }
            out.push_str("    ]\n}\n\n");
            out.push_str("/// The action index for an observation.\npub fn act(x: &[f32; FEATURES]) -> usize {\n");
            out.push_str("    let test = tests(x);\n    let mut score = [0.0_f64; ACTIONS];\n    let mut fired = [false; ACTIONS];\n");
            out.push_str("    // The rules in the server's order; each adds its weight to its action's score.\n");
            for rule in rules {
                let condition = if rule.tests.is_empty() {
                    "true".to_string()
                } else {
                    let parts: Vec<String> =
                        rule.tests.iter().map(|t| format!("test[{t}]")).collect();
                    parts.join(" && ")
                };
                out.push_str(&format!(
                    "    if {condition} {{\n        // {} when {}\n        score[{a}] += {w};\n        fired[{a}] = true;\n    }}\n",
                    program.actions[rule.action],
                    rule.text,
                    a = rule.action,
                    w = double(rule.weight)
                ));
            }
            out.push_str("    let _ = test;\n    let mut best: Option<usize> = None;\n    for a in 0..ACTIONS {\n");
            out.push_str("        if fired[a] && best.is_none_or(|b| score[a] > score[b]) {\n            best = Some(a);\n        }\n    }\n");
            out.push_str(&format!(
                "    best.unwrap_or({default_action}) // {} when no rule fires\n}}\n",
                program.actions[*default_action]
            ));
        }
        Body::Machine {
            cuts,
            clauses,
            sums,
            q_terms,
        } => machine(&mut out, program, cuts, clauses, sums, q_terms),
    }
    out
}

fn machine(
    out: &mut String,
    program: &Program,
    cuts: &[Vec<f32>],
    clauses: &[ClauseCode],
    sums: &[VoteSum],
    q_terms: &[Vec<usize>],
) {
    let tables = ClauseTables::of(clauses);
    let (flat, cut_starts) = flat_cuts(cuts);
    let piece_bits = unsigned_bits(cuts.iter().map(Vec::len));
    let weight_bits = signed_bits(clauses.iter().flat_map(|c| c.weights.iter().copied()));
    out.push_str(&format!(
        "const CLAUSES: usize = {};\nconst SUMS: usize = {};\n\n",
        clauses.len(),
        sums.len()
    ));
    out.push_str("/// Each feature's thresholds, ascending: `CUT[CUT_START[f]..CUT_START[f + 1]]`. A value's piece is how\n/// many of its feature's thresholds it is at or above.\n");
    out.push_str(&format!("const CUT: [f32; {}] = [\n", flat.len()));
    for (f, c) in cuts.iter().enumerate().filter(|(_, c)| !c.is_empty()) {
        let values: Vec<String> = c.iter().map(|&x| float(x)).collect();
        out.push_str(&format!(
            "    // {}\n    {},\n",
            program.features[f],
            values.join(", ")
        ));
    }
    out.push_str(&format!(
        "];\nconst CUT_START: [usize; FEATURES + 1] = {};\n\n",
        RUST.list(&cut_starts, |s| s.to_string())
    ));
    out.push_str("/// Clause j fires when every feature among its terms `TERM[TERM_START[j]..TERM_START[j + 1]]` (grouped by\n/// feature) has its piece in one of that feature's terms `(feature, low, high)`, low to high inclusive.\n");
    out.push_str(&format!(
        "const TERM: [(usize, u{piece_bits}, u{piece_bits}); {}] = [\n",
        tables.terms.len()
    ));
    for (j, clause) in clauses.iter().enumerate() {
        let terms: Vec<String> = clause
            .terms
            .iter()
            .map(|t| format!("({}, {}, {})", t.feature, t.low, t.high))
            .collect();
        out.push_str(&format!("    // {j}: {}\n", clause.text));
        if !terms.is_empty() {
            out.push_str(&format!("    {},\n", terms.join(", ")));
        }
    }
    out.push_str(&format!(
        "];\nconst TERM_START: [usize; CLAUSES + 1] = {};\n",
        RUST.list(&tables.starts, |s| s.to_string())
    ));
    out.push_str(&format!(
        "/// Each clause's weight in each vote sum.\nconst CLAUSE_WEIGHT: [[i{weight_bits}; SUMS]; CLAUSES] = [\n"
    ));
    for clause in clauses {
        out.push_str(&format!(
            "    {},\n",
            RUST.list(&clause.weights, |w| w.to_string())
        ));
    }
    out.push_str("];\n/// Each vote sum is clamped to [0, T] and mapped to Y_MIN + v * Y_SPAN / T, clamped to [LOW, HIGH].\n");
    out.push_str(&format!(
        "const SUM_T: [i64; SUMS] = {};\n",
        RUST.list(sums, |s| s.threshold.to_string())
    ));
    for (name, values) in sum_columns(sums) {
        out.push_str(&format!(
            "const {name}: [f64; SUMS] = {};\n",
            RUST.list(&values, |&v| double(v))
        ));
    }
    out.push_str(&format!(
        r#"
/// The Q-value of every action for an observation.
pub fn q(x: &[f32; FEATURES]) -> [f64; ACTIONS] {{
    let mut piece = [0u{piece_bits}; FEATURES];
    for f in 0..FEATURES {{
        let cuts = &CUT[CUT_START[f]..CUT_START[f + 1]];
        piece[f] = cuts.iter().take_while(|&&c| x[f] >= c).count() as u{piece_bits};
    }}
    let mut votes = [0i64; SUMS];
    for j in 0..CLAUSES {{
        let terms = &TERM[TERM_START[j]..TERM_START[j + 1]];
        let fires = terms.chunk_by(|a, b| a.0 == b.0).all(|group| {{
            let p = piece[group[0].0];
            group.iter().any(|&(_, low, high)| low <= p && p <= high)
        }});
        if fires {{
            for (v, &w) in votes.iter_mut().zip(CLAUSE_WEIGHT[j].iter()) {{
                *v += i64::from(w);
            }}
        }}
    }}
    let mut out = [0.0_f64; SUMS];
    for s in 0..SUMS {{
        let v = votes[s].clamp(0, SUM_T[s]) as f64;
        out[s] = (SUM_Y_MIN[s] + v * SUM_Y_SPAN[s] / SUM_T[s] as f64).clamp(SUM_LOW[s], SUM_HIGH[s]);
    }}
    [{q}]
}}

/// The action index for an observation: the largest Q-value, the lowest action on ties.
pub fn act(x: &[f32; FEATURES]) -> usize {{
    let q = q(x);
    let mut best = 0;
    for a in 1..ACTIONS {{
        if q[a] > q[best] {{
            best = a;
        }}
    }}
    best
}}
"#,
        q = q_terms
            .iter()
            .map(|t| t.iter().map(|s| format!("out[{s}]")).collect::<Vec<_>>().join(" + "))
            .collect::<Vec<_>>()
            .join(", ")
    ));
}
