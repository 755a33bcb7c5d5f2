//! A program as one `no_std` Rust file: `pub fn act(x: &[f32; FEATURES]) -> usize` and, for
//! machines, `pub fn q(x: &[f32; FEATURES]) -> [f64; ACTIONS]`. Constants only, no allocation; a
//! crate of its own (`#![no_std]` at the top) or a module (drop that line).

use super::{About, Body, ClauseCode, Program, VoteSum, weight_bits};

fn float(x: f32) -> String {
    format!("{x:?}_f32")
}

fn double(x: f64) -> String {
    format!("{x:?}_f64")
}

fn test_expression(program: &Program, t: usize) -> String {
    let test = &program.tests[t];
    if test.spans.is_empty() {
        return "false".to_string();
    }
    let x = format!("x[{}]", test.feature);
    let parts: Vec<String> = test
        .spans
        .iter()
        .map(|s| match (s.low, s.high) {
            (None, None) => "true".to_string(),
            (Some(lo), None) => format!("{x} >= {}", float(lo)),
            (None, Some(hi)) => format!("{x} < {}", float(hi)),
            (Some(lo), Some(hi)) => format!("({x} >= {} && {x} < {})", float(lo), float(hi)),
        })
        .collect();
    parts.join(" || ")
}

fn list<T>(items: &[T], show: impl Fn(&T) -> String) -> String {
    let items: Vec<String> = items.iter().map(show).collect();
    format!("[{}]", items.join(", "))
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
        "/// Observation features.\npub const FEATURES: usize = {};\n/// Actions.\npub const ACTIONS: usize = {};\n/// Tests the decision reads.\nconst TESTS: usize = {};\n\n",
        program.features.len(),
        program.actions.len(),
        program.tests.len()
    ));
    out.push_str(&format!(
        "/// The action names, by index.\npub const ACTION_NAMES: [&str; ACTIONS] = {};\n\n",
        list(&program.actions, |a| format!("{a:?}"))
    ));
    out.push_str("/// `test[t]` is true when the observation passes test t.\n#[allow(unused_variables)]\nfn tests(x: &[f32; FEATURES]) -> [bool; TESTS] {\n    [\n");
    for (t, test) in program.tests.iter().enumerate() {
        out.push_str(&format!(
            "        {}, // {t}: {}\n",
            test_expression(program, t),
            test.text
        ));
    }
    out.push_str("    ]\n}\n\n");
    match &program.body {
        Body::Rules {
            rules,
            default_action,
        } => {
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
            clauses,
            sums,
            q_terms,
        } => machine(&mut out, program, clauses, sums, q_terms),
    }
    out
}

fn machine(
    out: &mut String,
    program: &Program,
    clauses: &[ClauseCode],
    sums: &[VoteSum],
    q_terms: &[Vec<usize>],
) {
    let tests = program.tests.len();
    let words = (2 * tests).div_ceil(64).max(1);
    let bits = weight_bits(clauses);
    out.push_str(&format!(
        "const WORDS: usize = {words};\nconst CLAUSES: usize = {};\nconst SUMS: usize = {};\n\n",
        clauses.len(),
        sums.len()
    ));
    out.push_str("/// Clause j fires when every literal its mask includes is true: literal t is \"test t passes\",\n/// literal TESTS + t is \"test t fails\".\nconst CLAUSE_INCLUDE: [[u64; WORDS]; CLAUSES] = [\n");
    for (j, clause) in clauses.iter().enumerate() {
        let mut mask = clause.include_words(tests, 64);
        mask.resize(words, 0);
        out.push_str(&format!(
            "    {}, // {j}: {}\n",
            list(&mask, |w| format!("0x{w:016x}")),
            clause.text
        ));
    }
    out.push_str(&format!(
        "];\n/// Each clause's weight in each vote sum.\nconst CLAUSE_WEIGHT: [[i{bits}; SUMS]; CLAUSES] = [\n"
    ));
    for clause in clauses {
        out.push_str(&format!(
            "    {},\n",
            list(&clause.weights, |w| w.to_string())
        ));
    }
    out.push_str("];\n/// Each vote sum is clamped to [0, T] and mapped to Y_MIN + v * Y_SPAN / T, clamped to [LOW, HIGH].\n");
    out.push_str(&format!(
        "const SUM_T: [i64; SUMS] = {};\n",
        list(sums, |s| s.threshold.to_string())
    ));
    for (name, value) in [
        ("SUM_Y_MIN", (|s: &VoteSum| s.y_min) as fn(&VoteSum) -> f64),
        ("SUM_Y_SPAN", |s| s.y_span),
        ("SUM_LOW", |s| s.low),
        ("SUM_HIGH", |s| s.high),
    ] {
        out.push_str(&format!(
            "const {name}: [f64; SUMS] = {};\n",
            list(sums, |s| double(value(s)))
        ));
    }
    out.push_str("\n/// The Q-value of every action for an observation.\npub fn q(x: &[f32; FEATURES]) -> [f64; ACTIONS] {\n");
    out.push_str("    let test = tests(x);\n    let mut literal = [0u64; WORDS];\n    for (t, &passed) in test.iter().enumerate() {\n");
    out.push_str("        let l = if passed { t } else { TESTS + t };\n        literal[l / 64] |= 1 << (l % 64);\n    }\n");
    out.push_str("    let mut votes = [0i64; SUMS];\n    for (include, weights) in CLAUSE_INCLUDE.iter().zip(CLAUSE_WEIGHT.iter()) {\n");
    out.push_str("        if include.iter().zip(literal.iter()).all(|(i, l)| i & !l == 0) {\n");
    out.push_str("            for (v, &w) in votes.iter_mut().zip(weights.iter()) {\n                *v += i64::from(w);\n            }\n        }\n    }\n");
    out.push_str("    let mut out = [0.0_f64; SUMS];\n    for s in 0..SUMS {\n        let v = votes[s].clamp(0, SUM_T[s]) as f64;\n");
    out.push_str("        out[s] = (SUM_Y_MIN[s] + v * SUM_Y_SPAN[s] / SUM_T[s] as f64).clamp(SUM_LOW[s], SUM_HIGH[s]);\n    }\n");
    let terms: Vec<String> = q_terms
        .iter()
        .map(|t| {
            let parts: Vec<String> = t.iter().map(|s| format!("out[{s}]")).collect();
            parts.join(" + ")
        })
        .collect();
    out.push_str(&format!("    [{}]\n}}\n\n", terms.join(", ")));
    out.push_str("/// The action index for an observation: the largest Q-value, the lowest action on ties.\npub fn act(x: &[f32; FEATURES]) -> usize {\n");
    out.push_str("    let q = q(x);\n    let mut best = 0;\n    for a in 1..ACTIONS {\n        if q[a] > q[best] {\n            best = a;\n        }\n    }\n    best\n}\n");
}
