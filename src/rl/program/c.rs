//! A program as one C99 file: `int clausal_act(const float obs[N])` and, for machines,
//! `void clausal_q(const float obs[N], double q[A])`. No allocation, no libm, no headers beyond
//! `<stdint.h>`; every threshold a float literal the compiler reads back exactly.

use super::{
    About, Body, ClauseCode, ClauseTables, Program, Syntax, VoteSum, comment_text, flat_cuts,
    signed_bits, sum_columns, unsigned_bits,
};

/// A float32 as a C literal (the shortest decimal that reads back as the same float).
fn float(x: f32) -> String {
    let text = format!("{x:?}");
    if text.contains(['.', 'e']) {
        format!("{text}f")
    } else {
        format!("{text}.0f")
    }
}

/// How C writes tests and lists.
const C: Syntax = Syntax {
    yes: "1",
    no: "0",
    and: "&&",
    or: "||",
    open: "{",
    close: "}",
    float,
};

/// A double as a C literal (the shortest decimal that reads back as the same double).
fn double(x: f64) -> String {
    format!("{x:?}")
}

/// The program as a C99 source file.
pub fn source(program: &Program, about: &About) -> String {
    let mut out = String::from("/*\n");
    for line in about.lines(program) {
        out.push_str(&format!(" * {}\n", comment_text(&line)));
    }
    out.push_str(
        " * Observations are the environment's, in order, as float32; finite values only.\n */\n",
    );
    out.push_str("#include <stdint.h>\n\n");
    out.push_str(&format!(
        "#define CLAUSAL_FEATURES {}\n#define CLAUSAL_ACTIONS {}\n",
        program.features.len(),
        program.actions.len()
    ));
    out.push_str("int clausal_act(const float x[CLAUSAL_FEATURES]);\n");
    if matches!(program.body, Body::Machine { .. }) {
        out.push_str(
            "void clausal_q(const float x[CLAUSAL_FEATURES], double q[CLAUSAL_ACTIONS]);\n",
        );
    }
    out.push('\n');
    let tests = program.tests.len();
    let rules = matches!(program.body, Body::Rules { .. });
    if rules && tests > 0 {
        out.push_str(&format!("#define CLAUSAL_TESTS {tests}\n\n"));
        out.push_str("/* test[t] is 1 when the observation passes test t. */\n");
        out.push_str("static void clausal_tests(const float x[CLAUSAL_FEATURES], unsigned char test[CLAUSAL_TESTS])\n{\n");
        for (t, test) in program.tests.iter().enumerate() {
            out.push_str(&format!(
                "    test[{t}] = {}; /* {} */\n",
                C.test(program, t),
                comment_text(&test.text)
            ));
        }
        out.push_str("}\n\n");
    }
    match &program.body {
        Body::Rules {
            rules,
            default_action,
        } => {
            out.push_str("int clausal_act(const float x[CLAUSAL_FEATURES])\n{\n");
            if tests > 0 {
                out.push_str("    unsigned char test[CLAUSAL_TESTS];\n");
            }
            out.push_str("    double score[CLAUSAL_ACTIONS] = {0.0};\n");
            out.push_str("    unsigned char fired[CLAUSAL_ACTIONS] = {0};\n");
            out.push_str("    int a, best = -1;\n");
            if tests > 0 {
                out.push_str("    clausal_tests(x, test);\n");
            } else {
                out.push_str("    (void)x;\n");
            }
            out.push_str("    /* The rules in the server's order; each adds its weight to its action's score. */\n");
            for rule in rules {
                let condition = if rule.tests.is_empty() {
                    "1".to_string()
                } else {
                    let parts: Vec<String> =
                        rule.tests.iter().map(|t| format!("test[{t}]")).collect();
                    parts.join(" && ")
                };
                out.push_str(&format!(
                    "    if ({condition}) {{ score[{a}] += {w}; fired[{a}] = 1; }} /* {} when {} */\n",
                    comment_text(&program.actions[rule.action]),
                    comment_text(&rule.text),
                    a = rule.action,
                    w = double(rule.weight),
                ));
            }
            out.push_str("    for (a = 0; a < CLAUSAL_ACTIONS; a++) {\n");
            out.push_str(
                "        if (fired[a] && (best < 0 || score[a] > score[best])) best = a;\n    }\n",
            );
            out.push_str(&format!(
                "    return best < 0 ? {default_action} : best; /* {} when no rule fires */\n}}\n",
                comment_text(&program.actions[*default_action])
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
    let feature_bits = unsigned_bits(std::iter::once(program.features.len()));
    let start_bits = unsigned_bits(
        tables
            .starts
            .iter()
            .copied()
            .chain(cut_starts.iter().copied()),
    );
    let weight_bits = signed_bits(clauses.iter().flat_map(|c| c.weights.iter().copied()));
    out.push_str(&format!(
        "#define CLAUSAL_CLAUSES {}\n#define CLAUSAL_SUMS {}\n\n",
        clauses.len(),
        sums.len()
    ));
    if !clauses.is_empty() {
        out.push_str(
            "/* Each feature's thresholds, ascending: CUT[CUT_START[f]] to CUT[CUT_START[f + 1] - 1]. A value's\n \
             * piece is how many of its feature's thresholds it is at or above. */\n",
        );
        out.push_str(&format!(
            "static const float CUT[{}] = {{\n",
            flat.len().max(1)
        ));
        if flat.is_empty() {
            out.push_str("    0.0f\n");
        }
        for (f, c) in cuts.iter().enumerate().filter(|(_, c)| !c.is_empty()) {
            let values: Vec<String> = c.iter().map(|&x| float(x)).collect();
            out.push_str(&format!(
                "    /* {} */ {},\n",
                comment_text(&program.features[f]),
                values.join(", ")
            ));
        }
        out.push_str("};\n");
        out.push_str(&format!(
            "static const uint{start_bits}_t CUT_START[CLAUSAL_FEATURES + 1] = {};\n\n",
            C.list(&cut_starts, |s| s.to_string())
        ));
        out.push_str(
            "/* Clause j fires when every feature among its terms TERM[TERM_START[j]] to TERM[TERM_START[j + 1] - 1]\n \
             * (grouped by feature) has its piece in one of that feature's terms, low to high inclusive. */\n",
        );
        out.push_str(&format!(
            "typedef struct {{\n    uint{feature_bits}_t feature;\n    uint{piece_bits}_t low, high;\n}} clausal_term;\n\n"
        ));
        out.push_str(&format!(
            "static const clausal_term TERM[{}] = {{\n",
            tables.terms.len().max(1)
        ));
        if tables.terms.is_empty() {
            out.push_str("    {0, 0, 0}\n");
        }
        for (j, clause) in clauses.iter().enumerate() {
            let terms: Vec<String> = clause
                .terms
                .iter()
                .map(|t| format!("{{{}, {}, {}}}", t.feature, t.low, t.high))
                .collect();
            let terms = if terms.is_empty() {
                String::new()
            } else {
                format!("{}, ", terms.join(", "))
            };
            out.push_str(&format!(
                "    {terms}/* {j}: {} */\n",
                comment_text(&clause.text)
            ));
        }
        out.push_str("};\n");
        out.push_str(&format!(
            "static const uint{start_bits}_t TERM_START[CLAUSAL_CLAUSES + 1] = {};\n\n",
            C.list(&tables.starts, |s| s.to_string())
        ));
        out.push_str("/* Each clause's weight in each vote sum. */\n");
        out.push_str(&format!(
            "static const int{weight_bits}_t CLAUSE_WEIGHT[CLAUSAL_CLAUSES][CLAUSAL_SUMS] = {{\n"
        ));
        for clause in clauses {
            out.push_str(&format!(
                "    {},\n",
                C.list(&clause.weights, |w| w.to_string())
            ));
        }
        out.push_str("};\n");
    }
    out.push_str("/* Each vote sum is clamped to [0, T] and mapped to Y_MIN + v * Y_SPAN / T, clamped to [LOW, HIGH]. */\n");
    out.push_str(&format!(
        "static const int64_t SUM_T[CLAUSAL_SUMS] = {};\n",
        C.list(sums, |s| s.threshold.to_string())
    ));
    for (name, values) in sum_columns(sums) {
        out.push_str(&format!(
            "static const double {name}[CLAUSAL_SUMS] = {};\n",
            C.list(&values, |&v| double(v))
        ));
    }
    out.push_str(
        "\nvoid clausal_q(const float x[CLAUSAL_FEATURES], double q[CLAUSAL_ACTIONS])\n{\n",
    );
    out.push_str(
        "    int64_t votes[CLAUSAL_SUMS] = {0};\n    double out[CLAUSAL_SUMS];\n    int s;\n",
    );
    if clauses.is_empty() {
        out.push_str("    (void)x;\n");
    } else {
        out.push_str(&format!(
            "    uint{piece_bits}_t piece[CLAUSAL_FEATURES];\n    int f, j;\n    long k;\n"
        ));
        out.push_str(
            "    for (f = 0; f < CLAUSAL_FEATURES; f++) {\n        k = (long)CUT_START[f];\n",
        );
        out.push_str("        while (k < (long)CUT_START[f + 1] && x[f] >= CUT[k]) k++;\n");
        out.push_str(&format!(
            "        piece[f] = (uint{piece_bits}_t)(k - (long)CUT_START[f]);\n    }}\n"
        ));
        out.push_str("    for (j = 0; j < CLAUSAL_CLAUSES; j++) {\n        int fires = 1;\n        long end = (long)TERM_START[j + 1];\n");
        out.push_str("        k = (long)TERM_START[j];\n        while (fires && k < end) {\n");
        out.push_str("            int feature = TERM[k].feature, inside = 0;\n");
        out.push_str("            for (; k < end && TERM[k].feature == feature; k++) {\n");
        out.push_str("                if (piece[feature] >= TERM[k].low && piece[feature] <= TERM[k].high) inside = 1;\n            }\n");
        out.push_str("            fires = inside;\n        }\n");
        out.push_str("        if (fires) {\n            for (s = 0; s < CLAUSAL_SUMS; s++) votes[s] += CLAUSE_WEIGHT[j][s];\n        }\n    }\n");
    }
    out.push_str("    for (s = 0; s < CLAUSAL_SUMS; s++) {\n");
    out.push_str(
        "        int64_t v = votes[s] < 0 ? 0 : (votes[s] > SUM_T[s] ? SUM_T[s] : votes[s]);\n",
    );
    out.push_str(
        "        double y = SUM_Y_MIN[s] + (double)v * SUM_Y_SPAN[s] / (double)SUM_T[s];\n",
    );
    out.push_str("        out[s] = y < SUM_LOW[s] ? SUM_LOW[s] : (y > SUM_HIGH[s] ? SUM_HIGH[s] : y);\n    }\n");
    for (a, terms) in q_terms.iter().enumerate() {
        let parts: Vec<String> = terms.iter().map(|t| format!("out[{t}]")).collect();
        out.push_str(&format!(
            "    q[{a}] = {}; /* {} */\n",
            parts.join(" + "),
            comment_text(&program.actions[a])
        ));
    }
    out.push_str("}\n\n");
    out.push_str("int clausal_act(const float x[CLAUSAL_FEATURES])\n{\n");
    out.push_str("    double q[CLAUSAL_ACTIONS];\n    int a, best = 0;\n    clausal_q(x, q);\n");
    out.push_str("    /* The largest Q-value; the lowest action on ties. */\n");
    out.push_str("    for (a = 1; a < CLAUSAL_ACTIONS; a++) {\n        if (q[a] > q[best]) best = a;\n    }\n");
    out.push_str("    return best;\n}\n");
}
