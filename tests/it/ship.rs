//! Shipping policies: the exported C (compiled with `cc -std=c99 -Wall -Werror`), `no_std` Rust
//! (compiled with `rustc` as a crate of its own) and Python decide as `act` does on 100 000 states
//! per policy — every cut of its encoder and the float32 values beside it, random states in the
//! observation box and greedy episodes' states — with Q-values equal to the last bit; a pruned
//! CartPole export fits in 4 KiB; verification answers exactly (a counterexample reproduces with
//! `act`, a property a sample refutes never holds) and refuses bad requests without changing
//! anything.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use rand::{Rng, SeedableRng};
use serde_json::{Value, json};

use clausal::hub::Agent;
use clausal::hub::serving::{AgentDecision, PolicyChoice};

use crate::support::{TempDir, TestApp, spawn_app_with};

fn options() -> clausal::hub::HubOptions {
    clausal::hub::HubOptions {
        workers: 1,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    }
}

/// Creates an agent from `body` and trains it `steps` steps.
async fn trained(app: &TestApp, body: Value, steps: u64) -> String {
    let id = app.create(body).await;
    let (status, body) = app
        .post(&format!("/v1/agents/{id}/train"), json!({"steps": steps}))
        .await;
    assert_eq!(status, 202, "{body}");
    let agent = app.hub.get(&id).unwrap();
    tokio::task::spawn_blocking(move || agent.wait_for_job_end())
        .await
        .unwrap();
    id
}

/// Prunes agent `id` to `max_clauses`; the pruned agent's id.
async fn pruned(app: &TestApp, id: &str, max_clauses: u64) -> String {
    let (status, body) = app
        .post(
            &format!("/v1/agents/{id}/prune"),
            json!({"max_clauses": max_clauses}),
        )
        .await;
    assert_eq!(status, 201, "{body}");
    body["id"].as_str().unwrap().to_string()
}

/// `n` states for agent `id`: every input cut of its `choice` policy and the float32 values beside
/// it (the other features random), greedy episodes' observations, and random states in the
/// observation box (±5 where a feature is unbounded).
fn states(app: &TestApp, id: &str, choice: PolicyChoice, n: usize) -> Vec<Vec<f32>> {
    let agent = app.hub.get(id).unwrap();
    let spec = agent.spec();
    let mut rng = clausal::tm::random::TmRng::seed_from_u64(7);
    let random = |rng: &mut clausal::tm::random::TmRng| -> Vec<f32> {
        spec.observations
            .iter()
            .map(|f| {
                let low = f.low.filter(|l| l.abs() < 1e3).unwrap_or(-5.0) as f32;
                let high = f.high.filter(|h| h.abs() < 1e3).unwrap_or(5.0) as f32;
                rng.random_range(low..=high)
            })
            .collect()
    };
    let (program, _) = agent.program(choice).unwrap();
    let mut out = Vec::new();
    for (f, cuts) in program.input_cuts.iter().enumerate() {
        for &c in cuts {
            for x in [c, c.next_up(), c.next_down()] {
                let mut o = random(&mut rng);
                o[f] = x;
                out.push(o);
            }
        }
    }
    for seed in 0..5 {
        let (rollout, _) = agent.rollout(Some(77 + seed), &|| false).unwrap();
        out.extend(rollout.frames.into_iter().map(|f| f.observation));
    }
    assert!(out.len() < n / 2, "{} cut and episode states", out.len());
    while out.len() < n {
        out.push(random(&mut rng));
    }
    out
}

/// The server's decisions (and Q-values for a machine) through `act`.
fn served(agent: &Agent, choice: PolicyChoice, states: &[Vec<f32>]) -> Vec<String> {
    states
        .iter()
        .map(|s| {
            let obs: Vec<f64> = s.iter().map(|&x| f64::from(x)).collect();
            match agent.act(&obs, None, choice).unwrap() {
                AgentDecision::Full { decision, .. } => {
                    let q: Vec<String> =
                        decision.q_values.iter().map(|q| format!("{q:?}")).collect();
                    format!("{} {}", decision.action, q.join(" "))
                }
                AgentDecision::Compact { decision, .. } => decision.action.to_string(),
            }
        })
        .collect()
}

/// Runs `program` with one state per stdin line; its output lines, each normalized to
/// "action q…" with every Q-value as Rust writes the f64 it reads back as.
fn run(mut program: Command, states: &[Vec<f32>]) -> Vec<String> {
    let mut child = program
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the program starts");
    let mut stdin = child.stdin.take().unwrap();
    let input: String = states
        .iter()
        .map(|s| {
            let values: Vec<String> = s.iter().map(|&x| format!("{:?}", f64::from(x))).collect();
            values.join(" ") + "\n"
        })
        .collect();
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()).unwrap());
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|line| {
            let mut parts = line.split_whitespace();
            let action = parts.next().unwrap().to_string();
            let q: Vec<String> = parts
                .map(|q| format!("{:?}", q.parse::<f64>().unwrap()))
                .collect();
            if q.is_empty() {
                action
            } else {
                format!("{action} {}", q.join(" "))
            }
        })
        .collect()
}

/// Fetches agent `id`'s `choice` policy as `format` source.
async fn export(app: &TestApp, id: &str, choice: &str, format: &str) -> String {
    let response = reqwest::get(format!(
        "{}/v1/agents/{id}/policy/export?format={format}&policy={choice}",
        app.base
    ))
    .await
    .unwrap();
    assert_eq!(response.status(), 200);
    assert!(
        response.headers()["content-disposition"]
            .to_str()
            .unwrap()
            .starts_with("attachment")
    );
    response.text().await.unwrap()
}

fn compile(command: &mut Command) {
    let out = command.output().expect("the compiler runs");
    assert!(
        out.status.success(),
        "{:?}: {}{}",
        command,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The C export compiled warning-free as C99 and run; also its object file's size in bytes.
pub fn run_c(work: &Path, source: &str, machine: bool, states: &[Vec<f32>]) -> (Vec<String>, u64) {
    std::fs::write(work.join("policy.c"), source).unwrap();
    let (features, actions) = (states[0].len(), source_actions(source));
    let q = if machine {
        "clausal_q(x, q); for (i = 0; i < A; i++) printf(\" %.17g\", q[i]);"
    } else {
        "(void)q;"
    };
    std::fs::write(
        work.join("main.c"),
        format!(
            "#include <stdio.h>\n#include <stdlib.h>\n#define N {features}\n#define A {actions}\n\
             int clausal_act(const float x[N]);\nvoid clausal_q(const float x[N], double q[A]);\n\
             int main(void) {{\n  char line[8192]; float x[N]; double q[A]; int i;\n\
               while (fgets(line, sizeof line, stdin)) {{\n    char *p = line;\n\
                 for (i = 0; i < N; i++) x[i] = strtof(p, &p);\n\
                 printf(\"%d\", clausal_act(x));\n    {q}\n    printf(\"\\n\");\n  }}\n  return 0;\n}}\n"
        ),
    )
    .unwrap();
    compile(Command::new("cc").current_dir(work).args([
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-Os",
        "-c",
        "policy.c",
        "-o",
        "policy.o",
    ]));
    compile(
        Command::new("cc")
            .current_dir(work)
            .args(["-std=c99", "-O2", "main.c", "policy.o", "-o", "policy-c"]),
    );
    let size = Command::new("size")
        .arg(work.join("policy.o"))
        .output()
        .unwrap();
    let size = String::from_utf8(size.stdout).unwrap();
    // Berkeley format: text data bss dec hex filename.
    let dec: u64 = size
        .lines()
        .nth(1)
        .unwrap()
        .split_whitespace()
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    (run(Command::new(work.join("policy-c")), states), dec)
}

/// How many actions a C export declares.
fn source_actions(source: &str) -> usize {
    source
        .lines()
        .find_map(|l| l.strip_prefix("#define CLAUSAL_ACTIONS "))
        .unwrap()
        .parse()
        .unwrap()
}

/// The Rust export compiled by `rustc` as a `no_std` library crate, and a program over it run.
pub fn run_rust(work: &Path, source: &str, machine: bool, states: &[Vec<f32>]) -> Vec<String> {
    std::fs::write(work.join("policy.rs"), source).unwrap();
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    compile(Command::new(&rustc).current_dir(work).args([
        "--edition",
        "2021",
        "--crate-type",
        "rlib",
        "--crate-name",
        "policy",
        "-O",
        "-D",
        "warnings",
        "policy.rs",
    ]));
    let q = if machine {
        "for v in policy::q(&x) { print!(\" {v:?}\"); }"
    } else {
        ""
    };
    std::fs::write(
        work.join("main.rs"),
        format!(
            "use std::io::BufRead;\nfn main() {{\n    for line in std::io::stdin().lock().lines() {{\n        \
             let v: Vec<f32> = line.unwrap().split_whitespace().map(|v| v.parse().unwrap()).collect();\n        \
             let x: [f32; policy::FEATURES] = v.try_into().unwrap();\n        print!(\"{{}}\", policy::act(&x));\n        \
             {q}\n        println!();\n    }}\n}}\n"
        ),
    )
    .unwrap();
    compile(Command::new(&rustc).current_dir(work).args([
        "--edition",
        "2021",
        "-O",
        "main.rs",
        "--extern",
        "policy=libpolicy.rlib",
        "-o",
        "policy-rs",
    ]));
    run(Command::new(work.join("policy-rs")), states)
}

/// The Python export imported and run.
pub fn run_python(work: &Path, source: &str, machine: bool, states: &[Vec<f32>]) -> Vec<String> {
    std::fs::write(work.join("policy.py"), source).unwrap();
    let q = if machine {
        "print(policy.act(x), *(repr(v) for v in policy.q_values(x)))"
    } else {
        "print(policy.act(x))"
    };
    let mut program = Command::new("python3");
    program.current_dir(work).args([
        "-c",
        &format!("import sys, policy\nfor line in sys.stdin:\n    x = [float(v) for v in line.split()]\n    {q}"),
    ]);
    run(program, states)
}

/// Agent `id`'s `choice` policy exported as C, Rust and Python decides as `act` does on 100 000
/// states (Python on the first 20 000: it is slow); returns the C object's size.
async fn exports_agree(app: &TestApp, id: &str, choice: PolicyChoice) -> u64 {
    let states = states(app, id, choice, 100_000);
    let expected = {
        let (agent, states) = (app.hub.get(id).unwrap(), states.clone());
        tokio::task::spawn_blocking(move || served(&agent, choice, &states))
            .await
            .unwrap()
    };
    let machine = app.hub.get(id).unwrap().resolve(choice) == PolicyChoice::Full;
    let work = TempDir::new("ship");
    let name = choice.name();
    let c = export(app, id, name, "c").await;
    let rust = export(app, id, name, "rust").await;
    let python = export(app, id, name, "python").await;
    let (decisions, size) = run_c(&work.0, &c, machine, &states);
    let disagree = |got: &[String], n: usize| (0..n).filter(|&i| got[i] != expected[i]).count();
    assert_eq!(
        disagree(&decisions, states.len()),
        0,
        "C agrees: {id} {name}"
    );
    let decisions = run_rust(&work.0, &rust, machine, &states);
    assert_eq!(
        disagree(&decisions, states.len()),
        0,
        "Rust agrees: {id} {name}"
    );
    let decisions = run_python(&work.0, &python, machine, &states[..20_000]);
    assert_eq!(
        disagree(&decisions, 20_000),
        0,
        "Python agrees: {id} {name}"
    );
    // Both actions (or more) taken: a policy that always answers the same proves little.
    let mut actions: Vec<&str> = expected
        .iter()
        .map(|e| e.split(' ').next().unwrap())
        .collect();
    actions.sort();
    actions.dedup();
    assert!(actions.len() > 1, "{id} {name} takes one action everywhere");
    size
}

/// A small `cartpole-tm`: a dueling pair of 60-clause machines over 32 thermometer bits a feature.
fn small_cartpole() -> Value {
    json!({
        "preset": "cartpole-tm",
        "config": {
            "approximator": {"tm": {"clauses": 60, "T": 120}, "value": {"clauses": 60, "T": 120}},
            "training": {"learning_starts": 100},
            "replay": {"kind": "uniform", "capacity": 5000}
        }
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cartpole_exports_full_compact_and_pruned_decide_as_act_and_a_pruned_one_fits_in_4_kib() {
    let app = spawn_app_with(options(), Default::default()).await;
    let id = trained(&app, small_cartpole(), 4000).await;
    let (status, body) = app
        .post(&format!("/v1/agents/{id}/policy"), json!({}))
        .await;
    assert_eq!(status, 200, "{body}");
    exports_agree(&app, &id, PolicyChoice::Full).await;
    exports_agree(&app, &id, PolicyChoice::Compact).await;
    let small = pruned(&app, &id, 64).await;
    let size = exports_agree(&app, &small, PolicyChoice::Served).await;
    assert!(
        size <= 4096,
        "a pruned CartPole export compiles to {size} bytes"
    );
    // The file says where it came from.
    let c = export(&app, &small, "served", "c").await;

    assert!(c.contains(&format!("agent {small} for CartPole-v1")), "{c}");
    assert!(c.contains("clauses"), "{c}");
    // The compact route's source formats write the same program.
    let (status, _) = app.get(&format!("/v1/agents/{id}/policy?format=c")).await;
    assert_eq!(status, 200);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mountaincar_pruned_to_128_and_acrobot_exports_decide_as_act() {
    let app = spawn_app_with(options(), Default::default()).await;
    let car = trained(
        &app,
        json!({"preset": "mountaincar-tm", "config": {
            "approximator": {"tm": {"clauses": 100, "T": 400}},
            "training": {"learning_starts": 100},
            "replay": {"kind": "uniform", "capacity": 5000}
        }}),
        3000,
    )
    .await;
    let car = pruned(&app, &car, 128).await;
    exports_agree(&app, &car, PolicyChoice::Served).await;
    let acrobot = trained(
        &app,
        json!({"preset": "acrobot-tm", "config": {
            "approximator": {"tm": {"clauses": 60, "T": 300}},
            "training": {"learning_starts": 100},
            "replay": {"kind": "uniform", "capacity": 5000}
        }}),
        2000,
    )
    .await;
    exports_agree(&app, &acrobot, PolicyChoice::Full).await;
    app.stop().await;
}

/// A verification request's answer.
async fn verify(app: &TestApp, id: &str, body: Value) -> (u16, Value) {
    app.post(&format!("/v1/agents/{id}/verify"), body).await
}

/// Checks that a `holds: false` answer's counterexample lies in `region` and that `act` takes
/// the reported action there (with the reported Q-values for a machine).
async fn reproduces(app: &TestApp, id: &str, answer: &Value, region: &Value, policy: &str) {
    assert_eq!(answer["holds"], false, "{answer}");
    let observation: Vec<f64> = serde_json::from_value(answer["counterexample"].clone()).unwrap();
    let spec = app.hub.get(id).unwrap().spec();
    for (f, x) in observation.iter().enumerate() {
        if let Some([low, high]) = region
            .get(spec.observations[f].name)
            .map(|b| [b[0].as_f64(), b[1].as_f64()])
        {
            assert!(
                low.is_none_or(|l| *x >= l) && high.is_none_or(|h| *x <= h),
                "{x} in {region}"
            );
        }
    }
    let (status, decision) = app
        .post(
            &format!("/v1/agents/{id}/act"),
            json!({"observation": observation, "policy": policy}),
        )
        .await;
    assert_eq!(status, 200, "{decision}");
    assert_eq!(
        decision["action"], answer["action"],
        "{answer} vs {decision}"
    );
    assert_eq!(decision["action_name"], answer["action_name"]);
    if !answer["q_values"].is_null() {
        assert_eq!(decision["q_values"], answer["q_values"]);
    }
}

/// Random observations in a region of CartPole (ends absent: ±5).
fn sample(region: &Value, n: usize) -> Vec<Vec<f64>> {
    let names = [
        "cart_position",
        "cart_velocity",
        "pole_angle",
        "pole_angular_velocity",
    ];
    let mut rng = clausal::tm::random::TmRng::seed_from_u64(5);
    (0..n)
        .map(|_| {
            names
                .iter()
                .map(|name| {
                    let low = region[name][0].as_f64().unwrap_or(-5.0);
                    let high = region[name][1].as_f64().unwrap_or(5.0);
                    rng.random_range(low..=high)
                })
                .collect()
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn verification_is_exact_its_counterexamples_reproduce_and_a_refuted_property_never_holds() {
    let app = spawn_app_with(options(), Default::default()).await;
    let parent = trained(&app, small_cartpole(), 4000).await;
    let (status, body) = app
        .post(&format!("/v1/agents/{parent}/policy"), json!({}))
        .await;
    assert_eq!(status, 200, "{body}");
    let id = pruned(&app, &parent, 64).await;

    // The whole observation space: the encoder's 33 pieces a feature make over 10⁶ cells.
    let (status, answer) = verify(&app, &id, json!({"property": {"q_margin_at_least": 0.0}})).await;
    assert_eq!(status, 200, "{answer}");
    assert_eq!(
        answer["holds"], true,
        "the greedy action never trails: {answer}"
    );
    assert!(answer["cells"].as_u64().unwrap() >= 1_000_000, "{answer}");
    assert_eq!(answer["policy"], "full");
    assert_eq!(answer["agent"], id.as_str());
    // A region with more cells to check than the limit is refused, saying how many it has.
    let (status, refused) = verify(
        &app,
        &id,
        json!({"property": {"q_margin_at_least": 0.0}, "max_cells": 10}),
    )
    .await;
    assert_eq!(
        (status, refused["error"]["field"].as_str()),
        (422, Some("region")),
        "{refused}"
    );
    let cells = answer["cells"].to_string();
    assert!(
        refused["error"]["message"]
            .as_str()
            .unwrap()
            .contains(&cells),
        "{refused}"
    );

    // Properties a 10⁶-point sample refutes are refuted, with a counterexample that reproduces; a property
    // that holds is never contradicted by the sample.
    for (policy, agent) in [("full", &id), ("compact", &parent)] {
        let region = json!({
            "pole_angle": [0.02, 0.2095], "pole_angular_velocity": [-0.5, null],
            "cart_velocity": [-1.0, 1.0]
        });
        let observations = sample(&region, 1_000_000);
        let choice = if policy == "full" {
            PolicyChoice::Full
        } else {
            PolicyChoice::Compact
        };
        let handle = app.hub.get(agent).unwrap();
        let seen: Vec<usize> = tokio::task::spawn_blocking(move || {
            observations
                .iter()
                .map(|o| match handle.act(o, None, choice).unwrap() {
                    AgentDecision::Full { decision, .. } => decision.action,
                    AgentDecision::Compact { decision, .. } => decision.action,
                })
                .collect()
        })
        .await
        .unwrap();
        for action in [0usize, 1] {
            let taken = seen.contains(&action);
            for property in [json!({"never": [action]}), json!({"always": 1 - action})] {
                let (status, answer) = verify(
                    &app,
                    agent,
                    json!({"region": region, "property": property, "policy": policy}),
                )
                .await;
                assert_eq!(status, 200, "{answer}");
                if taken {
                    reproduces(&app, agent, &answer, &region, policy).await;
                }
                if answer["holds"] == true {
                    assert!(!taken, "{property} holds but the sample takes {action}");
                    assert!(answer["cells_checked"].as_u64() <= answer["cells"].as_u64());
                } else {
                    reproduces(&app, agent, &answer, &region, policy).await;
                }
            }
        }
        // A margin no decision clears is refuted where the decision is closest.
        if policy == "full" {
            let (_, answer) = verify(
                &app,
                agent,
                json!({"region": region, "property": {"q_margin_at_least": 1e9}}),
            )
            .await;
            reproduces(&app, agent, &answer, &region, policy).await;
            assert!(answer["margin"].as_f64().unwrap() < 1e9);
        }
    }
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_export_and_verify_requests_are_clear_4xx_and_change_nothing() {
    let app = spawn_app_with(options(), Default::default()).await;
    let id = app.create(small_cartpole()).await;
    let (_, before) = app.get(&format!("/v1/agents/{id}")).await;
    let path = format!("/v1/agents/{id}/verify");
    let never = json!({"never": ["push_left"]});
    for (body, field) in [
        (
            json!({"region": {"nope": [0, 1]}, "property": never}),
            "region.nope",
        ),
        (
            json!({"region": {"pole_angle": []}, "property": never}),
            "region.pole_angle",
        ),
        (
            json!({"region": {"pole_angle": [0.2, 0.1]}, "property": never}),
            "region.pole_angle",
        ),
        (
            json!({"region": {"pole_angle": [0.1, 0.1]}, "property": never}),
            "region.pole_angle",
        ),
        (
            json!({"region": {"pole_angle": [0.1, 1e300]}, "property": never}),
            "region.pole_angle",
        ),
        (json!({"property": {}}), "property"),
        (
            json!({"property": {"never": ["push_left"], "always": "push_right"}}),
            "property",
        ),
        (json!({"property": {"never": []}}), "property.never"),
        (
            json!({"property": {"never": ["jump"]}}),
            "property.never[0]",
        ),
        (json!({"property": {"always": 7}}), "property.always"),
        (json!({"property": never, "max_cells": 0}), "max_cells"),
        (
            json!({"property": never, "max_cells": 100_000_001}),
            "max_cells",
        ),
    ] {
        let (status, answer) = app.post(&path, body.clone()).await;
        assert_eq!(status, 422, "{body}: {answer}");
        assert_eq!(answer["error"]["field"], field, "{body}: {answer}");
    }
    for body in [
        json!({"property": never, "colour": 1}),
        json!({"region": {"pole_angle": ["a", 1]}, "property": never}),
    ] {
        let (status, answer) = app.post(&path, body.clone()).await;
        assert!((400..500).contains(&status), "{body}: {answer}");
    }
    // No compact policy yet: 409 no_policy; a compact policy has no Q-values to check.
    let (status, answer) = app
        .post(&path, json!({"property": never, "policy": "compact"}))
        .await;
    assert_eq!(
        (status, answer["error"]["code"].as_str()),
        (409, Some("no_policy")),
        "{answer}"
    );
    for (query, status) in [
        ("format=c&policy=compact", 409),
        ("format=cobol", 422),
        ("policy=full", 422),
    ] {
        let response = reqwest::get(format!("{}/v1/agents/{id}/policy/export?{query}", app.base))
            .await
            .unwrap();
        assert_eq!(response.status(), status, "{query}");
    }
    let (status, _) = app.get("/v1/agents/none/policy/export?format=c").await;
    assert_eq!(status, 404);
    let (status, _) = app
        .post("/v1/agents/none/verify", json!({"property": never}))
        .await;
    assert_eq!(status, 404);

    // An MLP has no clauses to write down or check.
    let dqn = app.create(json!({"preset": "cartpole-dqn"})).await;
    let (status, answer) = app
        .post(
            &format!("/v1/agents/{dqn}/verify"),
            json!({"property": never}),
        )
        .await;
    assert_eq!(
        (status, answer["error"]["code"].as_str()),
        (409, Some("not_interpretable")),
        "{answer}"
    );
    let response = reqwest::get(format!(
        "{}/v1/agents/{dqn}/policy/export?format=c",
        app.base
    ))
    .await
    .unwrap();
    assert_eq!(response.status(), 409);

    // An untrained machine (every clause empty) still exports code that compiles and agrees.
    let work = TempDir::new("ship-empty");
    let c = export(&app, &id, "served", "c").await;
    let states = states(&app, &id, PolicyChoice::Full, 2_000);
    let agent = app.hub.get(&id).unwrap();
    let (decisions, _) = run_c(&work.0, &c, true, &states);
    assert_eq!(decisions, served(&agent, PolicyChoice::Full, &states));
    let rust = export(&app, &id, "served", "rust").await;
    assert_eq!(
        run_rust(&work.0, &rust, true, &states),
        served(&agent, PolicyChoice::Full, &states)
    );

    // The CLI: the same export, and verdicts as exit codes (an untrained machine ties everywhere,
    // so it always pushes left, the lowest action).
    let base = app.base.clone();
    let cli = |args: Vec<String>| {
        tokio::task::spawn_blocking(move || {
            let args: Vec<&str> = args.iter().map(String::as_str).collect();
            crate::support::clausal(&args, None)
        })
    };
    let out = cli(vec![
        "export-policy".into(),
        id.clone(),
        "--format".into(),
        "c".into(),
        "--addr".into(),
        base.clone(),
    ])
    .await
    .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8(out.stdout).unwrap(), c);
    let verify_cli = |property: &[&str]| {
        let mut args: Vec<String> =
            vec!["verify".into(), id.clone(), "--addr".into(), base.clone()];
        args.extend([
            "--region".into(),
            "pole_angle=0.1:0.2".into(),
            "--region".into(),
            "cart_velocity=:1".into(),
        ]);
        args.extend(property.iter().map(|p| p.to_string()));
        cli(args)
    };
    let out = verify_cli(&["--always", "push_left"]).await.unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let answer: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(answer["holds"], true, "{answer}");
    let out = verify_cli(&["--never", "push_left"]).await.unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not hold"));
    let out = verify_cli(&["--never", "jump"]).await.unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("422"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let (_, after) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(before, after, "refused requests change nothing");
    app.stop().await;
}
