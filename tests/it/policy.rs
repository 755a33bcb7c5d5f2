//! Compact policies over HTTP: limits enforced and bad ones refused, the policy served, acted and
//! evaluated with, exported as C, Rust and Python that agree with the server, and kept across restarts
//! and export/import; with `selection.distill`, training ends with one that the agent serves when it
//! plays as well as the machine; the full agent's explanations list only the clauses that carry its
//! vote.

use std::time::Duration;

use rand::{Rng, SeedableRng};
use serde_json::{Value, json};

use clausal::hub::serving::PolicyChoice;

use crate::support::{TempDir, TestApp, spawn_app_with, spawn_persistent_app};

fn options() -> clausal::hub::HubOptions {
    clausal::hub::HubOptions {
        workers: 1,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    }
}

/// A small `cartpole-tm` configuration with `selection` merged in.
fn small_config(selection: Value) -> Value {
    json!({
        "preset": "cartpole-tm",
        "config": {
            "approximator": {"tm": {"clauses": 60, "T": 120}, "value": {"clauses": 60, "T": 120}},
            "training": {"learning_starts": 100},
            "replay": {"kind": "uniform", "capacity": 5000},
            "selection": selection
        }
    })
}

async fn trained_agent(app: &TestApp) -> String {
    trained_agent_with(app, json!({})).await
}

/// A small agent, created with `selection` merged into its configuration and trained 4000 steps.
async fn trained_agent_with(app: &TestApp, selection: Value) -> String {
    let id = app.create(small_config(selection)).await;
    let (status, body) = app
        .post(&format!("/v1/agents/{id}/policy"), json!({}))
        .await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (409, Some("nothing_learned")),
        "{body}"
    );
    let (status, _) = app
        .post(&format!("/v1/agents/{id}/train"), json!({"steps": 4000}))
        .await;
    assert_eq!(status, 202);
    let agent = app.hub.get(&id).unwrap();
    tokio::task::spawn_blocking(move || agent.wait_for_job_end())
        .await
        .unwrap();
    id
}

/// Random observations around the region CartPole visits (and a little beyond).
fn observations(n: usize) -> Vec<[f32; 4]> {
    let mut rng = clausal::tm::random::TmRng::seed_from_u64(42);
    (0..n)
        .map(|_| {
            [
                rng.random_range(-2.6f32..2.6),
                rng.random_range(-3.0f32..3.0),
                rng.random_range(-0.25f32..0.25),
                rng.random_range(-3.5f32..3.5),
            ]
        })
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_compact_policy_is_built_within_its_limits_served_exported_and_kept() {
    let dir = TempDir::new("policy");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let id = trained_agent(&app).await;
    let path = format!("/v1/agents/{id}/policy");
    let (status, body) = app.get(&path).await;
    assert_eq!(
        (status, &body["error"]["code"]),
        (409, &json!("no_policy")),
        "none built yet"
    );
    for bad in [
        json!({"max_rules_per_action": 0}),
        json!({"max_rules_per_action": 1001}),
        json!({"max_conditions": 2.5}),
        json!({"max_conditions": "two"}),
        json!({"seed": -1}),
        json!({"colour": 1}),
        json!({"min_interval_share": -0.1}),
        json!({"min_interval_share": 0.5}),
        json!({"min_interval_share": "wide"}),
    ] {
        let (status, body) = app.post(&path, bad.clone()).await;
        assert_eq!(status, 422, "{bad}: {body}");
        assert!(body["error"]["message"].as_str().is_some());
    }
    assert_eq!(app.get(&path).await.0, 409, "bad limits built nothing");

    let (status, policy) = app
        .post(
            &path,
            json!({"max_rules_per_action": 3, "max_conditions": 2, "seed": 5}),
        )
        .await;
    assert_eq!(status, 200, "{policy}");
    for a in policy["actions"].as_array().unwrap() {
        let rules = a["rules"].as_array().unwrap();
        assert!(rules.len() <= 3, "{a}");
        for r in rules {
            assert!(r["conditions"].as_array().unwrap().len() <= 2, "{r}");
            assert!(r["weight"].as_f64().unwrap() > 0.0);
        }
    }
    assert_eq!(
        policy["limits"],
        json!({"max_rules_per_action": 3, "max_conditions": 2, "min_interval_share": 0.02})
    );
    let fidelity = policy["fidelity"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&fidelity));
    assert_eq!(policy["evaluation"]["compact"]["episodes"], 100);
    assert_eq!(policy["evaluation"]["full"]["episodes"], 100);
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    // Distilled from the policy the agent serves: its best evaluated one (the preset keeps it).
    let served_episode = match &agent["progress"]["best_evaluation"] {
        Value::Null => &agent["progress"]["episodes"],
        best => &best["after_episode"],
    };
    assert_eq!(&policy["built_at_episode"], served_episode, "{agent}");
    assert_eq!(app.get(&path).await.1, policy);

    // Acting and evaluating with it decide exactly as the policy does.
    let compact = app.hub.get(&id).unwrap().policy().unwrap();
    let obs = observations(200);
    for o in &obs[..50] {
        let (status, decision) = app
            .post(
                &format!("/v1/agents/{id}/act"),
                json!({"observation": o, "policy": "compact"}),
            )
            .await;
        assert_eq!(status, 200, "{decision}");
        assert_eq!(decision["action"], compact.act(o));
        assert_eq!(decision["policy"], "compact");
        let fired = decision["fired"].as_array().unwrap();
        assert_eq!(decision["default"], fired.is_empty());
        assert!(
            fired
                .iter()
                .all(|f| f["weight"].as_f64().is_some() && f["rule"].is_string())
        );
    }
    let (_, evaluation) = app
        .post(
            &format!("/v1/agents/{id}/evaluate"),
            // On the seeds the policy's own evaluation used (apart from the agent's evaluations).
            json!({"episodes": 100, "policy": "compact", "seed": policy["evaluation"]["seed"]}),
        )
        .await;
    assert_ne!(policy["evaluation"]["seed"], 1_000_000);
    assert_eq!(
        evaluation["mean_return"],
        policy["evaluation"]["compact"]["mean_return"]
    );
    assert_eq!(evaluation["policy"], "compact");

    // The exported C, Rust and Python decide as the server does.
    let expected: Vec<String> = obs.iter().map(|o| compact.act(o).to_string()).collect();
    let states: Vec<Vec<f32>> = obs.iter().map(|o| o.to_vec()).collect();
    let work = TempDir::new("policy-code");
    for (format, content_type) in [
        ("c", "text/x-c"),
        ("rust", "text/x-rust"),
        ("python", "text/x-python"),
    ] {
        let response = reqwest::get(format!("{}{path}?format={format}", app.base))
            .await
            .unwrap();
        assert!(
            response.headers()["content-type"]
                .to_str()
                .unwrap()
                .starts_with(content_type)
        );
        let source = response.text().await.unwrap();
        let decisions = match format {
            "c" => crate::ship::run_c(&work.0, &source, false, &states).0,
            "rust" => crate::ship::run_rust(&work.0, &source, false, &states),
            _ => crate::ship::run_python(&work.0, &source, false, &states),
        };
        assert_eq!(decisions, expected, "{format} agrees");
    }

    // Kept across a restart and carried by export/import.
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    assert_eq!(app.get(&path).await.1, policy);
    let copy = app.export_import(&id).await;
    let copy = copy.as_str();
    assert_eq!(
        app.get(&format!("/v1/agents/{copy}/policy")).await.1,
        policy
    );
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_selection_distill_training_ends_with_a_compact_policy_served_when_it_plays_as_well() {
    let dir = TempDir::new("distill");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    for (bad, field) in [
        (
            json!({"max_rules_per_action": 0}),
            "config.selection.distill.max_rules_per_action",
        ),
        (
            json!({"max_conditions": 1001}),
            "config.selection.distill.max_conditions",
        ),
        (
            json!({"min_interval_share": 0.5}),
            "config.selection.distill.min_interval_share",
        ),
    ] {
        let (status, body) = app
            .post("/v1/agents", small_config(json!({"distill": bad})))
            .await;
        assert_eq!(status, 422, "{bad}: {body}");
        assert_eq!(body["error"]["field"], field, "{body}");
    }
    let (status, body) = app
        .post("/v1/agents", small_config(json!({"distill": {"rules": 3}})))
        .await;
    assert_eq!(status, 422, "an unknown limit: {body}");
    assert_eq!(
        app.get("/v1/agents").await.1["items"],
        json!([]),
        "nothing created"
    );

    let id = trained_agent_with(&app, json!({"distill": {"max_rules_per_action": 3}})).await;
    let (status, policy) = app.get(&format!("/v1/agents/{id}/policy")).await;
    assert_eq!(status, 200, "the finished request built one: {policy}");
    assert_eq!(policy["limits"]["max_rules_per_action"], 3);
    assert_eq!(policy["seed"], 1, "seeded by the agent's seed");
    let (_, view) = app.get(&format!("/v1/agents/{id}")).await;
    let served_episode = match &view["progress"]["best_evaluation"] {
        Value::Null => &view["progress"]["episodes"],
        best => &best["after_episode"],
    };
    assert_eq!(
        &policy["built_at_episode"], served_episode,
        "of the served machine"
    );
    let evaluation = &policy["evaluation"];
    let as_good = evaluation["compact"]["mean_return"].as_f64().unwrap()
        >= evaluation["full"]["mean_return"].as_f64().unwrap();
    let serves = if as_good { "compact" } else { "full" };
    assert_eq!(view["serves"], serves, "{evaluation}");

    // Acting and evaluating by default use the served policy; by name, the one named.
    let compact = app.hub.get(&id).unwrap().policy().unwrap();
    let act = |policy: Value, o: [f32; 4]| {
        let mut body = json!({"observation": o});
        if !policy.is_null() {
            body["policy"] = policy;
        }
        let (app, path) = (&app, format!("/v1/agents/{id}/act"));
        async move { app.post(&path, body).await }
    };
    for o in observations(20) {
        let (status, served) = act(Value::Null, o).await;
        assert_eq!(status, 200, "{served}");
        assert_eq!(served["policy"], serves);
        assert_eq!(act(json!("served"), o).await.1, served);
        let (_, named) = act(json!(serves), o).await;
        assert_eq!(named["action"], served["action"]);
        if as_good {
            assert_eq!(served["action"], compact.act(&o));
        }
        assert_eq!(act(json!("full"), o).await.1["policy"], "full");
    }
    let evaluate = |policy: &str| {
        let body = json!({"episodes": 10, "policy": policy});
        let (app, path) = (&app, format!("/v1/agents/{id}/evaluate"));
        async move { app.post(&path, body).await }
    };
    let (status, mut served) = evaluate("served").await;
    assert_eq!(status, 200, "{served}");
    assert_eq!(served["policy"], serves, "named as the policy it ran");
    let (_, mut named) = evaluate(serves).await;
    for evaluation in [&mut served, &mut named] {
        evaluation.as_object_mut().unwrap().remove("time");
    }
    assert_eq!(named, served, "the same episodes");

    // A MountainCar agent that has learned nothing yet: its machine and its rules never reach the
    // flag (-200 on every episode), a tie, so it serves the rules.
    let idle = app
        .create(json!({
            "preset": "mountaincar-tm",
            "config": {
                "approximator": {"tm": {"clauses": 40, "T": 80}},
                "training": {"learning_starts": 200},
                "selection": {"distill": {"max_rules_per_action": 2}}
            }
        }))
        .await;
    let (status, _) = app
        .post(&format!("/v1/agents/{idle}/train"), json!({"steps": 1000}))
        .await;
    assert_eq!(status, 202);
    let agent = app.hub.get(&idle).unwrap();
    let waited = agent.clone();
    tokio::task::spawn_blocking(move || waited.wait_for_job_end())
        .await
        .unwrap();
    let rules = agent.policy().expect("built when the request finished");
    assert_eq!(rules.evaluation.compact.mean_return, -200.0);
    assert_eq!(rules.evaluation.full.mean_return, -200.0);
    assert_eq!(
        app.get(&format!("/v1/agents/{idle}")).await.1["serves"],
        "compact"
    );
    for o in [[-0.5f32, 0.0], [-1.1, 0.05], [0.3, -0.04]] {
        let path = format!("/v1/agents/{idle}/act");
        let (status, served) = app.post(&path, json!({"observation": o})).await;
        assert_eq!(status, 200, "{served}");
        assert_eq!(served["policy"], "compact");
        assert_eq!(served["action"], rules.act(&o));
        let (_, machine) = app
            .post(&path, json!({"observation": o, "policy": "full"}))
            .await;
        assert_eq!(machine["policy"], "full");
    }

    // Kept across a restart and carried by export/import.
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    assert_eq!(
        app.get(&format!("/v1/agents/{id}")).await.1["serves"],
        serves
    );
    assert_eq!(
        app.get(&format!("/v1/agents/{idle}")).await.1["serves"],
        "compact"
    );
    let copy = app.export_import(&id).await;
    assert_eq!(
        app.get(&format!("/v1/agents/{copy}")).await.1["serves"],
        serves
    );
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_explanation_lists_the_clauses_that_carry_the_vote_and_sums_the_rest() {
    let dir = TempDir::new("explain-top");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let id = trained_agent(&app).await;
    for (top, cap) in [(None, 5), (Some(2), 2), (Some(50), 50)] {
        let mut body = json!({"observation": [0.01, -0.2, 0.03, 0.25], "explain": true});
        if let Some(k) = top {
            body["explain_top"] = json!(k);
        }
        let (status, decision) = app.post(&format!("/v1/agents/{id}/act"), body).await;
        assert_eq!(status, 200, "{decision}");
        for e in decision["explanation"].as_array().unwrap() {
            let fired = e["fired"].as_array().unwrap();
            assert!(fired.len() <= cap, "{e}");
            let listed: f64 = fired
                .iter()
                .map(|f| f["share"].as_f64().unwrap().abs())
                .sum();
            let rest = e["rest"]["share"].as_f64().unwrap();
            if !fired.is_empty() {
                assert!((listed + rest - 1.0).abs() < 1e-9, "shares add up: {e}");
                // Fewest that carry 80 %: without the last listed one, less than 80 % was carried.
                let without_last = listed - fired.last().unwrap()["share"].as_f64().unwrap().abs();
                assert!(without_last < 0.8, "{e}");
                assert!(listed >= 0.8 || fired.len() == cap, "{e}");
            }
        }
    }
    let (status, _) = app
        .post(
            &format!("/v1/agents/{id}/act"),
            json!({"observation": [0.0, 0.0, 0.0, 0.0], "explain": true, "explain_top": 0}),
        )
        .await;
    assert_eq!(status, 422);
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_policy_map_is_the_policy_s_own_choice_over_two_features_served_as_svg() {
    let app = spawn_app_with(options(), clausal::api::ApiOptions::default()).await;
    let id = trained_agent(&app).await;
    let agent = app.hub.get(&id).unwrap();
    let map = {
        let agent = agent.clone();
        tokio::task::spawn_blocking(move || {
            agent.policy_map(
                (Some("pole_angle"), Some("pole_angular_velocity")),
                PolicyChoice::Full,
                12,
                Some(3),
                &|| false,
            )
        })
        .await
        .unwrap()
        .unwrap()
    };
    assert_eq!((map.x, map.y, map.resolution), (2, 3, 12));
    // Every cell is what `act` answers for the held observation with the cell's two values.
    for (cell, action) in map.actions.iter().enumerate() {
        let (row, column) = (cell / 12, cell % 12);
        let centre =
            |range: [f32; 2], k: usize| range[0] + (range[1] - range[0]) * (k as f32 + 0.5) / 12.0;
        let mut obs: Vec<f64> = map.held.iter().map(|&v| f64::from(v)).collect();
        obs[2] = f64::from(centre(map.x_range, column));
        obs[3] = f64::from(centre(map.y_range, row));
        let (status, decision) = app
            .post(&format!("/v1/agents/{id}/act"), json!({"observation": obs}))
            .await;
        assert_eq!(status, 200, "{decision}");
        assert_eq!(decision["action"], *action, "cell {cell}");
    }
    // The trajectory is the greedy rollout of the same seed.
    let (_, rollout) = app.get(&format!("/v1/agents/{id}/rollout?seed=3")).await;
    let frames = rollout["frames"].as_array().unwrap();
    assert_eq!(map.trajectory.len(), frames.len());
    assert_eq!(map.episode_return, rollout["return"].as_f64().unwrap());

    let svg = |query: &str| {
        let url = format!("{}/v1/agents/{id}/policy-map.svg{query}", app.base);
        let http = app.http.clone();
        async move {
            let response = http.get(url).send().await.unwrap();
            let status = response.status().as_u16();
            let kind = response.headers()["content-type"]
                .to_str()
                .unwrap()
                .to_string();
            (status, kind, response.text().await.unwrap())
        }
    };
    let (status, kind, body) = svg("").await;
    assert_eq!((status, kind.as_str()), (200, "image/svg+xml"), "{body}");
    assert!(body.starts_with("<svg") && body.contains(r#"<g id="trajectory">"#));
    let (status, _, body) = svg("?x=cart_velocity&y=pole_angle&resolution=8").await;
    assert_eq!(status, 200);
    assert!(body.contains(r#"data-x="cart_velocity" data-y="pole_angle""#));
    for (query, code) in [
        ("?x=pole_angle", "invalid_value"),
        ("?x=pole_angle&y=pole_angle", "invalid_value"),
        ("?x=nope&y=pole_angle", "invalid_value"),
        ("?resolution=1", "invalid_value"),
        ("?resolution=129", "invalid_value"),
        ("?colour=red", "invalid_value"),
    ] {
        let (status, body) = app
            .get(&format!("/v1/agents/{id}/policy-map.svg{query}"))
            .await;
        assert_eq!(status, 422, "{query}: {body}");
        assert_eq!(body["error"]["code"], code, "{query}: {body}");
    }
    // No compact policy yet: the same answer as every other compact route.
    let (status, body) = app
        .get(&format!("/v1/agents/{id}/policy-map.svg?policy=compact"))
        .await;
    let (act_status, act_body) = app
        .post(
            &format!("/v1/agents/{id}/act"),
            json!({"observation": [0.0, 0.0, 0.0, 0.0], "policy": "compact"}),
        )
        .await;
    assert_eq!(
        (status, &body["error"]["code"]),
        (act_status, &act_body["error"]["code"])
    );
    app.stop().await;
}
