//! Environment tests against Gymnasium itself: traces and reset states recorded by
//! `tests/data/record_gym_traces.py` must be reproduced bit for bit, by the library and by the CLI.

use clausal::env::{self, EnvError, seeding::NumpyRng, seeding::SeedSequence};
use serde_json::Value;

use crate::support::{clausal, read_json, read_jsonl, stdout_json_lines};

const ENVS: [&str; 4] = ["CartPole-v1", "CartPole-v0", "MountainCar-v0", "Acrobot-v1"];

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("an array of numbers")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

fn bits_equal(a: &[f64], b: &[f64]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn numpy_seed_sequence_and_pcg64_match_recorded_vectors() {
    let data = read_json("gym/pcg64_vectors.json");
    for v in data["vectors"].as_array().unwrap() {
        let seed = v["seed"].as_u64().unwrap();
        let words: Vec<u32> = v["seed_seq_state_u32"]
            .as_array()
            .unwrap()
            .iter()
            .map(|w| w.as_u64().unwrap() as u32)
            .collect();
        assert_eq!(
            SeedSequence::new(seed).generate_u32(words.len()),
            words,
            "seed {seed}"
        );
        let mut rng = NumpyRng::from_seed(seed);
        let (state, inc) = rng.raw_state();
        assert_eq!(
            state.to_string(),
            v["pcg_state"].as_str().unwrap(),
            "seed {seed}"
        );
        assert_eq!(
            inc.to_string(),
            v["pcg_inc"].as_str().unwrap(),
            "seed {seed}"
        );
        for raw in v["raw"].as_array().unwrap() {
            assert_eq!(
                rng.next_u64().to_string(),
                raw.as_str().unwrap(),
                "seed {seed}"
            );
        }
    }
}

#[test]
fn reset_states_for_seeds_0_to_99_match_gymnasium() {
    let data = read_json("gym/resets.json");
    for name in ENVS {
        let expected = data["envs"][name].as_array().expect("env in resets.json");
        assert_eq!(expected.len(), 100);
        let mut environment = env::make(name).unwrap();
        for (seed, state) in expected.iter().enumerate() {
            environment.reset(Some(seed as u64));
            assert!(
                bits_equal(environment.state(), &floats(state)),
                "{name} seed {seed}: {:?} != {state}",
                environment.state()
            );
            let obs: Vec<f64> = environment
                .observation()
                .iter()
                .map(|&x| f64::from(x))
                .collect();
            assert!(
                bits_equal(&obs, &floats(&data["observations"][name][seed])),
                "{name} obs seed {seed}: {obs:?} vs {}",
                data["observations"][name][seed]
            );
        }
    }
}

#[test]
fn every_step_of_recorded_episodes_matches_gymnasium() {
    for name in ENVS {
        let episodes = read_jsonl(&format!("gym/{name}.jsonl"));
        assert!(
            episodes.len() >= 20,
            "{name}: at least 20 recorded episodes"
        );
        let mut environment = env::make(name).unwrap();
        for ep in &episodes {
            let seed = ep["seed"].as_u64().unwrap();
            environment.reset(Some(seed));
            let states = ep["states"].as_array().unwrap();
            assert!(
                bits_equal(environment.state(), &floats(&states[0])),
                "{name} seed {seed} reset"
            );
            for (t, action) in ep["actions"].as_array().unwrap().iter().enumerate() {
                let outcome = environment.step(action.as_u64().unwrap() as usize).unwrap();
                let ctx = format!("{name} seed {seed} step {}", t + 1);
                assert!(
                    bits_equal(environment.state(), &floats(&states[t + 1])),
                    "{ctx}: state {:?} vs {}",
                    environment.state(),
                    states[t + 1]
                );
                let obs: Vec<f64> = environment
                    .observation()
                    .iter()
                    .map(|&x| f64::from(x))
                    .collect();
                assert!(
                    bits_equal(&obs, &floats(&ep["observations"][t + 1])),
                    "{ctx}: observation"
                );
                assert_eq!(
                    outcome.reward,
                    ep["rewards"][t].as_f64().unwrap(),
                    "{ctx}: reward"
                );
                assert_eq!(
                    outcome.terminated,
                    ep["terminated"][t].as_bool().unwrap(),
                    "{ctx}"
                );
                assert_eq!(
                    outcome.truncated,
                    ep["truncated"][t].as_bool().unwrap(),
                    "{ctx}"
                );
            }
            assert_eq!(
                environment.step(0),
                Err(EnvError::NeedsReset {
                    env: environment.spec().name
                })
            );
        }
    }
}

#[test]
fn balancing_episodes_reach_the_cartpole_time_limit() {
    for (name, limit) in [("CartPole-v1", 500), ("CartPole-v0", 200)] {
        let balanced: Vec<_> = read_jsonl(&format!("gym/{name}.jsonl"))
            .into_iter()
            .filter(|ep| ep["policy"] == "balance")
            .collect();
        assert!(!balanced.is_empty(), "{name} has balancing episodes");
        // Clausal's simulator, given the recorded actions, balances just as long and ends the
        // episode by the time limit at the same step, not by a fall.
        let mut environment = env::make(name).unwrap();
        for ep in balanced {
            let actions = ep["actions"].as_array().unwrap();
            assert_eq!(actions.len(), limit, "Gymnasium's episode ran to the limit");
            environment.reset(ep["seed"].as_u64());
            for (step, action) in actions.iter().enumerate() {
                let outcome = environment.step(action.as_u64().unwrap() as usize).unwrap();
                let last = step + 1 == limit;
                assert!(
                    !outcome.terminated,
                    "{name} seed {}: fell at step {step}",
                    ep["seed"]
                );
                assert_eq!(
                    outcome.truncated, last,
                    "{name} seed {}: step {step}",
                    ep["seed"]
                );
            }
            assert_eq!(environment.elapsed_steps() as usize, limit);
        }
    }
}

#[test]
fn cli_rollout_reproduces_gymnasium_traces() {
    for name in ENVS {
        for ep in read_jsonl(&format!("gym/{name}.jsonl")).iter().step_by(6) {
            let seed = ep["seed"].to_string();
            let actions: Vec<String> = ep["actions"]
                .as_array()
                .unwrap()
                .iter()
                .map(|a| a.to_string())
                .collect();
            let stdin = actions.join("\n");
            let out = clausal(
                &[
                    "env",
                    "rollout",
                    "--env",
                    name,
                    "--seed",
                    &seed,
                    "--actions",
                    "-",
                ],
                Some(&stdin),
            );
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            let frames = stdout_json_lines(&out);
            assert_eq!(
                frames.len(),
                actions.len() + 1,
                "{name} seed {seed}: one line per step plus the reset"
            );
            for (t, frame) in frames.iter().enumerate() {
                assert_eq!(frame["t"], t);
                assert!(
                    bits_equal(&floats(&frame["state"]), &floats(&ep["states"][t])),
                    "{name} seed {seed} t {t}"
                );
                // Observations are float32; the CLI prints their shortest float32 form.
                let obs: Vec<f32> = floats(&frame["observation"])
                    .iter()
                    .map(|&x| x as f32)
                    .collect();
                let want: Vec<f32> = floats(&ep["observations"][t])
                    .iter()
                    .map(|&x| x as f32)
                    .collect();
                assert_eq!(obs, want, "{name} seed {seed} t {t} observation");
            }
            let last = frames.last().unwrap();
            assert_eq!(
                last["terminated"],
                *ep["terminated"].as_array().unwrap().last().unwrap()
            );
            assert_eq!(
                last["truncated"],
                *ep["truncated"].as_array().unwrap().last().unwrap()
            );
        }
    }
}

#[test]
fn cli_rollout_from_an_explicit_state() {
    let out = clausal(
        &[
            "env",
            "rollout",
            "--env",
            "CartPole-v1",
            "--state",
            "0,0,0.1,0",
            "--actions",
            "1,1",
        ],
        None,
    );
    assert!(out.status.success());
    let frames = stdout_json_lines(&out);
    assert_eq!(frames.len(), 3);
    assert_eq!(floats(&frames[0]["state"]), vec![0.0, 0.0, 0.1, 0.0]);
    assert_eq!(frames[1]["action"], 1);
}

#[test]
fn library_rejects_bad_actions_and_states_without_panicking() {
    let mut cart = env::make("CartPole-v1").unwrap();
    assert!(matches!(cart.step(0), Err(EnvError::NeedsReset { .. })));
    cart.reset(Some(3));
    let before = cart.state().to_vec();
    assert!(matches!(
        cart.step(2),
        Err(EnvError::InvalidAction {
            action: 2,
            n_actions: 2,
            ..
        })
    ));
    assert_eq!(cart.state(), before, "a rejected action changes nothing");
    assert!(matches!(
        cart.reset_to(&[0.0, f64::NAN, 0.0, 0.0]),
        Err(EnvError::InvalidState { .. })
    ));
    assert!(matches!(
        cart.reset_to(&[0.0, 0.0]),
        Err(EnvError::InvalidState { .. })
    ));
    assert!(matches!(
        cart.reset_to(&[0.0, f64::INFINITY, 0.0, 0.0]),
        Err(EnvError::InvalidState { .. })
    ));
    assert!(matches!(
        env::make("Pendulum-v1"),
        Err(EnvError::UnknownEnvironment { .. })
    ));
}

#[test]
fn cli_reports_errors_on_stderr_with_a_nonzero_exit() {
    let cases: [(&[&str], &str); 4] = [
        (
            &[
                "env",
                "rollout",
                "--env",
                "Nope-v0",
                "--seed",
                "0",
                "--actions",
                "0",
            ],
            "unknown environment",
        ),
        (
            &[
                "env",
                "rollout",
                "--env",
                "CartPole-v1",
                "--seed",
                "0",
                "--actions",
                "0,5",
            ],
            "out of range",
        ),
        (
            &[
                "env",
                "rollout",
                "--env",
                "CartPole-v1",
                "--state",
                "0,NaN,0,0",
                "--actions",
                "0",
            ],
            "not finite",
        ),
        (
            &[
                "env",
                "rollout",
                "--env",
                "MountainCar-v0",
                "--seed",
                "0",
                "--actions",
                "1,x",
            ],
            "invalid action",
        ),
    ];
    for (args, message) in cases {
        let out = clausal(args, None);
        assert!(!out.status.success(), "{args:?} should fail");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains(message),
            "{args:?}: stderr {stderr:?} should mention {message:?}"
        );
    }
}

#[test]
fn env_list_describes_every_environment() {
    let out = clausal(&["env", "list"], None);
    assert!(out.status.success());
    let list: Value = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = list
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ENVS);
    let cart = &list[0];
    assert_eq!(
        cart["actions"],
        serde_json::json!(["push_left", "push_right"])
    );
    assert_eq!(cart["max_episode_steps"], 500);
    assert_eq!(cart["solved_threshold"], 475.0);
    assert_eq!(cart["win"], "reach_time_limit");
    assert_eq!(list[2]["observations"][1]["name"], "velocity");
    assert_eq!(list[2]["win"], "reach_goal");
}

#[test]
fn acrobot_float32_trig_is_numpys() {
    let data = read_json("gym/numpy_f32_trig.json");
    let inputs = floats(&data["x"]);
    for (name, function, expected) in [
        (
            "cos",
            env::numpy_f32_cos as fn(f32) -> f32,
            floats(&data["cos"]),
        ),
        ("sin", env::numpy_f32_sin, floats(&data["sin"])),
    ] {
        let wrong: Vec<_> = inputs
            .iter()
            .zip(&expected)
            .filter(|(x, want)| f64::from(function(**x as f32)).to_bits() != want.to_bits())
            .take(5)
            .collect();
        assert!(wrong.is_empty(), "{name} differs from numpy at {wrong:?}");
    }
}

#[test]
fn cli_rollout_of_acrobot_from_an_explicit_state() {
    let out = clausal(
        &[
            "env",
            "rollout",
            "--env",
            "Acrobot-v1",
            "--state",
            "0.05,-0.02,0.1,0",
            "--actions",
            "2,2,0",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let frames = stdout_json_lines(&out);
    assert_eq!(frames.len(), 4);
    // A start state is float32, as Gymnasium's reset leaves it; the observation is its sines and cosines.
    let start = floats(&frames[0]["state"]);
    assert_eq!(start[0], f64::from(0.05_f32));
    assert_eq!(floats(&frames[0]["observation"]).len(), 6);
    assert_eq!(frames[3]["action"], 0);
    let wrong = clausal(
        &[
            "env",
            "rollout",
            "--env",
            "Acrobot-v1",
            "--state",
            "0,0",
            "--actions",
            "1",
        ],
        None,
    );
    assert!(!wrong.status.success());
    assert!(
        String::from_utf8_lossy(&wrong.stderr).contains("theta1, theta2"),
        "{}",
        String::from_utf8_lossy(&wrong.stderr)
    );
}
