//! Structured fuzzing of every parser a client reaches: agent configurations and merge patches,
//! training, evaluation, act and policy bodies, import files and checkpoints. Inputs are arbitrary
//! JSON built from the real field names (so that they get past the first check) and mutations of valid
//! documents; each must end in a typed error or a 4xx, never a panic or a 5xx. The cases come from a
//! fixed seed so that CI is reproducible; `CLAUSAL_FUZZ_SEED=n cargo test fuzz::` explores others.

use std::sync::OnceLock;

use axum::body::Body;
use axum::http::Request;
use clausal::api::{ApiOptions, AppState, router};
use clausal::hub::{Hub, HubOptions, TrainRequest};
use clausal::rl::presets;
use clausal::rl::trainer::{Checkpoint, Trainer};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use serde_json::{Map, Value, json};
use tower::ServiceExt;

/// Keys that occur in real documents, and a few that do not.
const KEYS: &[&str] = &[
    "env",
    "seed",
    "gamma",
    "approximator",
    "kind",
    "encoder",
    "bins",
    "ranges",
    "tm",
    "clauses",
    "T",
    "s",
    "states",
    "feedback",
    "q_range",
    "value",
    "advantage_range",
    "hidden",
    "learning_rate",
    "replay",
    "capacity",
    "alpha",
    "beta",
    "exploration",
    "start",
    "end",
    "duration",
    "per",
    "training",
    "batch_size",
    "n_step",
    "learning_starts",
    "train_every",
    "target_sync_every",
    "selection",
    "keep_best",
    "eval_every",
    "eval_episodes",
    "episodes",
    "steps",
    "observation",
    "explain",
    "explain_top",
    "policy",
    "max_rules_per_action",
    "max_conditions",
    "format",
    "version",
    "checkpoint",
    "config",
    "preset",
    "name",
    "unknown",
];

/// Strings that occur as values in real documents, and some that do not.
const WORDS: &[&str] = &[
    "CartPole-v1",
    "MountainCar-v0",
    "dueling",
    "multi_output",
    "iw_rtm",
    "rtm",
    "mlp",
    "thermometer",
    "uniform",
    "prioritized",
    "linear",
    "constant",
    "step",
    "episode",
    "compact",
    "full",
    "served",
    "clausal-agent",
    "",
    "\u{0}",
    "é",
];

fn leaf() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        (-3i64..2000).prop_map(Value::from),
        any::<i64>().prop_map(Value::from),
        any::<f64>().prop_map(|f| json!(f)),
        (0..WORDS.len()).prop_map(|i| json!(WORDS[i])),
        "[a-z_]{0,8}".prop_map(Value::String),
    ]
}

fn key() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (0..KEYS.len()).prop_map(|i| KEYS[i].to_string()),
        1 => "[a-zA-Z_]{0,6}",
    ]
}

/// Arbitrary JSON, nested a few levels, with realistic keys.
fn document() -> impl Strategy<Value = Value> {
    leaf().prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..5).prop_map(Value::Array),
            prop::collection::btree_map(key(), inner, 0..6)
                .prop_map(|m| Value::Object(m.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

/// Every leaf path of `value` (object keys and array indices).
fn leaf_paths(value: &Value, prefix: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match value {
        Value::Object(map) => map.iter().for_each(|(k, v)| {
            prefix.push(k.clone());
            leaf_paths(v, prefix, out);
            prefix.pop();
        }),
        Value::Array(items) => items.iter().enumerate().for_each(|(i, v)| {
            prefix.push(i.to_string());
            leaf_paths(v, prefix, out);
            prefix.pop();
        }),
        _ => out.push(prefix.clone()),
    }
}

/// `value` with the leaf at `path` replaced.
fn replace(value: &mut Value, path: &[String], new: Value) {
    match path.split_first() {
        None => *value = new,
        Some((head, rest)) => {
            let next = match value {
                Value::Object(map) => map.get_mut(head),
                Value::Array(items) => head.parse::<usize>().ok().and_then(|i| items.get_mut(i)),
                _ => None,
            };
            if let Some(next) = next {
                replace(next, rest, new);
            }
        }
    }
}

/// `doc` with up to three of its leaves replaced by arbitrary documents.
fn mutated(doc: Value) -> impl Strategy<Value = Value> {
    let mut paths = Vec::new();
    leaf_paths(&doc, &mut Vec::new(), &mut paths);
    let n = paths.len().max(1);
    prop::collection::vec((0..n, document()), 1..4).prop_map(move |changes| {
        let mut doc = doc.clone();
        for (i, new) in changes {
            if let Some(path) = paths.get(i) {
                replace(&mut doc, path, new);
            }
        }
        doc
    })
}

/// A small agent's configuration as JSON.
fn small_config(preset: &str) -> Value {
    let machine = json!({"clauses": 20, "T": 40});
    let approximator = match preset {
        "cartpole-tm" => json!({"tm": machine, "value": machine}),
        "mountaincar-dqn" => json!({"hidden": [16]}),
        _ => json!({"tm": machine}),
    };
    let patch = json!({"approximator": approximator, "training": {"learning_starts": 50},
                       "replay": {"capacity": 500}});
    let config = presets::resolve(Some(preset), Some(&patch)).unwrap();
    serde_json::to_value(config.into_inner()).unwrap()
}

/// A trained small agent's export file, its checkpoint as JSON, and the checkpoint in its stored
/// (CBOR) form, made once.
fn valid_documents() -> &'static (Vec<u8>, Value, Vec<u8>) {
    static DOCS: OnceLock<(Vec<u8>, Value, Vec<u8>)> = OnceLock::new();
    DOCS.get_or_init(|| {
        let config = serde_json::from_value(small_config("cartpole-tm")).unwrap();
        let mut trainer = Trainer::new(config).unwrap();
        for _ in 0..5 {
            trainer.run_episode().unwrap();
        }
        let checkpoint = serde_json::to_value(trainer.checkpoint(true)).unwrap();
        let stored = trainer.checkpoint(true).to_bytes();
        let hub = Hub::new(HubOptions::default());
        let config = presets::resolve(None, Some(&small_config("cartpole-tm"))).unwrap();
        let agent = hub.create(None, None, config).unwrap();
        let request: TrainRequest = serde_json::from_value(json!({"episodes": 5})).unwrap();
        hub.train(agent.id(), request).unwrap();
        let state = agent.wait_for_job_end();
        assert_eq!(state.episodes, 5, "the exported agent has trained");
        let export = clausal::hub::transfer::export(&agent).unwrap();
        (export, checkpoint, stored)
    })
}

/// `bytes` with up to five bytes replaced and perhaps cut short.
fn mutate_bytes(
    mut bytes: Vec<u8>,
    flips: Vec<(prop::sample::Index, u8)>,
    cut: prop::sample::Index,
    truncate: bool,
) -> Vec<u8> {
    for (at, byte) in flips {
        let i = at.index(bytes.len());
        bytes[i] = byte;
    }
    if truncate {
        bytes.truncate(cut.index(bytes.len()));
    }
    bytes
}

/// An in-process server with one small trained agent per environment family; its ids.
fn app() -> &'static (tokio::runtime::Runtime, axum::Router, Vec<String>) {
    static APP: OnceLock<(tokio::runtime::Runtime, axum::Router, Vec<String>)> = OnceLock::new();
    APP.get_or_init(|| {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .enable_all()
            .build()
            .unwrap();
        let hub = Hub::new(HubOptions::default());
        let mut ids = Vec::new();
        for preset in ["cartpole-tm", "mountaincar-dqn"] {
            let config = presets::resolve(None, Some(&small_config(preset))).unwrap();
            ids.push(hub.create(None, None, config).unwrap().id().to_string());
        }
        let state = AppState::new(
            hub,
            ApiOptions::default(),
            tokio_util::sync::CancellationToken::new(),
        );
        (runtime, router(state), ids)
    })
}

/// `cases` cases from the fixed seed (or `CLAUSAL_FUZZ_SEED`).
fn config(cases: u32) -> ProptestConfig {
    let seed = std::env::var("CLAUSAL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(seed),
        ..ProptestConfig::default()
    }
}

/// Sends `POST path` with `body` to the in-process server; its status.
fn post(path: &str, body: &[u8]) -> u16 {
    let (runtime, router, _) = app();
    let request = Request::post(path)
        .header("content-type", "application/json")
        .body(Body::from(body.to_vec()))
        .unwrap();
    runtime
        .block_on(router.clone().oneshot(request))
        .unwrap()
        .status()
        .as_u16()
}

/// A resumed trainer's episode, if it ran, took at least a step and counts from where it resumed.
fn episode_is_whole(
    episode: Result<clausal::rl::trainer::EpisodeReport, clausal::env::EnvError>,
) -> Result<(), TestCaseError> {
    if let Ok(report) = episode {
        prop_assert!(report.steps >= 1, "{report:?}");
        prop_assert!(report.total_steps >= u64::from(report.steps), "{report:?}");
        prop_assert!(report.episode >= 1, "{report:?}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(400))]

    #[test]
    fn any_patch_over_a_preset_is_a_config_or_an_error(patch in document()) {
        for preset in [Some("cartpole-tm"), Some("mountaincar-dqn"), None] {
            match presets::resolve(preset, Some(&patch)) {
                // What parses and validates must also build.
                Ok(config) => {
                    let source = config.new_env_source();
                    prop_assert!(Trainer::build(config, source).is_ok());
                }
                Err(e) => prop_assert!(!e.to_string().is_empty(), "a refusal says why"),
            }
        }
    }

    #[test]
    fn a_mutated_configuration_is_a_config_or_an_error(
        doc in mutated(small_config("cartpole-tm")),
        other in mutated(small_config("mountaincar-dqn")),
    ) {
        for doc in [doc, other] {
            if let Ok(config) = presets::resolve(None, Some(&doc)) {
                // What parses and validates must also build.
                let source = config.new_env_source();
                prop_assert!(Trainer::build(config, source).is_ok());
            }
        }
    }

    #[test]
    fn any_training_request_parses_or_is_refused(doc in document()) {
        // What parses is a request that reads back as itself.
        if let Ok(request) = serde_json::from_value::<TrainRequest>(doc) {
            let again = serde_json::to_value(request).unwrap();
            prop_assert_eq!(serde_json::from_value::<TrainRequest>(again).unwrap(), request);
        }
    }

    #[test]
    fn a_mutated_checkpoint_resumes_or_is_refused(doc in mutated(valid_documents().1.clone())) {
        if let Ok(checkpoint) = serde_json::from_value::<Checkpoint>(doc)
            && let Ok(mut trainer) = {
                let source = checkpoint.config.new_env_source();
                Trainer::from_checkpoint(checkpoint, source)
            }
        {
            episode_is_whole(trainer.run_episode())?;
        }
    }
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn a_byte_mutated_export_file_imports_or_is_refused(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let bytes = mutate_bytes(valid_documents().0.clone(), flips, cut, truncate);
        let _ = clausal::hub::transfer::parse_import(&bytes);
    }

    #[test]
    fn a_byte_mutated_stored_checkpoint_resumes_or_is_refused(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let bytes = mutate_bytes(valid_documents().2.clone(), flips, cut, truncate);
        if let Ok(checkpoint) = Checkpoint::from_bytes(&bytes)
            && let Ok(mut trainer) = {
                let source = checkpoint.config.new_env_source();
                Trainer::from_checkpoint(checkpoint, source)
            }
        {
            episode_is_whole(trainer.run_episode())?;
        }
    }

    #[test]
    fn request_bodies_get_an_answer_below_500(doc in document(), which in 0usize..2) {
        let id = &app().2[which];
        let body = serde_json::to_vec(&doc).unwrap();
        for route in ["act", "evaluate", "policy", "train"] {
            let status = post(&format!("/v1/agents/{id}/{route}"), &body);
            prop_assert!(status < 500, "{route} {doc} -> {status}");
        }
        let status = post("/v1/agents", &body);
        prop_assert!(status < 500, "create {doc} -> {status}");
        let status = post("/v1/sweeps", &body);
        prop_assert!(status < 500, "sweep {doc} -> {status}");
    }
}
