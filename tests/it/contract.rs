//! What a generated client relies on beyond the schemas: a wrong value's error names its field, and
//! a create retried with its `Idempotency-Key` makes one agent or sweep (across a restart too), while
//! the same key with another body is refused and changes nothing.

use serde_json::{Value, json};

use crate::support::{TempDir, TestApp, small_agent, spawn_app, spawn_persistent_app};

/// `POST path` with `body` and an `Idempotency-Key`; the status, the `Idempotent-Replayed` header
/// and the body.
async fn post_with_key(
    app: &TestApp,
    path: &str,
    key: &str,
    body: &Value,
) -> (u16, Option<String>, Value) {
    post_text_with_key(app, path, key, body.to_string()).await
}

/// [`post_with_key`] with the body's JSON text as given.
async fn post_text_with_key(
    app: &TestApp,
    path: &str,
    key: &str,
    text: String,
) -> (u16, Option<String>, Value) {
    let response = app
        .http
        .post(format!("{}{path}", app.base))
        .header("Idempotency-Key", key)
        .header("content-type", "application/json")
        .body(text)
        .send()
        .await
        .unwrap();
    let status = response.status().as_u16();
    let replayed = response
        .headers()
        .get("idempotent-replayed")
        .map(|v| v.to_str().unwrap().to_string());
    (status, replayed, response.json().await.unwrap())
}

async fn agent_count(app: &TestApp) -> usize {
    let (_, page) = app.get("/v1/agents").await;
    page["items"].as_array().unwrap().len()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_wrong_value_names_its_field_in_the_body() {
    let app = spawn_app().await;
    let cases = [
        (
            json!({"preset": "cartpole-tm", "config": {"approximator": {"tm": {"clauses": 0}}}}),
            "config.approximator.tm.clauses",
        ),
        (
            json!({"preset": "cartpole-tm", "config": {"training": {"n_step": "five"}}}),
            "config.training.n_step",
        ),
        (
            json!({"preset": "cartpole-tm", "config": {"gamma": 2.0}}),
            "config.gamma",
        ),
        (json!({"preset": "no-such-preset"}), "preset"),
        (json!({"name": 7, "preset": "cartpole-tm"}), "name"),
    ];
    for (body, field) in cases {
        let (status, error) = app.post("/v1/agents", body.clone()).await;
        assert_eq!(status, 422, "{body}: {error}");
        assert_eq!(error["error"]["field"], field, "{body}: {error}");
    }
    let id = app.create(small_agent("fields")).await;
    let (status, error) = app
        .post(&format!("/v1/agents/{id}/train"), json!({"steps": "many"}))
        .await;
    assert_eq!(status, 422, "{error}");
    assert_eq!(error["error"]["field"], "steps");
    // A body that is not JSON has no field to name.
    let response = app
        .http
        .post(format!("{}/v1/agents", app.base))
        .header("content-type", "application/json")
        .body("{")
        .send()
        .await
        .unwrap();
    assert_eq!(response.status().as_u16(), 400);
    let error: Value = response.json().await.unwrap();
    assert_eq!(error["error"]["code"], "malformed_json");
    assert!(error["error"].get("field").is_none(), "{error}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_create_retried_with_its_idempotency_key_makes_one_agent_even_after_a_restart() {
    let dir = TempDir::new("idempotency");
    let options = || clausal::hub::HubOptions {
        workers: 1,
        ..Default::default()
    };
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let body = small_agent("once");
    let (status, replayed, first) = post_with_key(&app, "/v1/agents", "create-1", &body).await;
    assert_eq!((status, replayed), (201, None), "{first}");
    // The same document with its keys in another order, and other spacing, is the same request.
    let reordered = r#"{ "preset": "cartpole-tm", "name": "once",
        "config": { "training": {"learning_starts": 100},
                    "approximator": {"value": {"clauses": 40, "T": 80}, "tm": {"T": 80, "clauses": 40}} } }"#;
    assert_eq!(serde_json::from_str::<Value>(reordered).unwrap(), body);
    assert_ne!(reordered, body.to_string());
    let (status, replayed, again) =
        post_text_with_key(&app, "/v1/agents", "create-1", reordered.to_string()).await;
    assert_eq!(
        (status, replayed.as_deref()),
        (201, Some("true")),
        "{again}"
    );
    assert_eq!(again["id"], first["id"]);
    assert_eq!(agent_count(&app).await, 1);

    // Another body under the same key is refused and makes nothing.
    let other = small_agent("other");
    let (status, _, error) = post_with_key(&app, "/v1/agents", "create-1", &other).await;
    assert_eq!(status, 422, "{error}");
    assert_eq!(error["error"]["code"], "idempotency_key_reused");
    assert_eq!(error["error"]["field"], "Idempotency-Key");
    assert_eq!(agent_count(&app).await, 1);

    // A key that is not one is refused; a refused create leaves its key free.
    let (status, _, error) = post_with_key(&app, "/v1/agents", "two words", &body).await;
    assert_eq!(status, 422, "{error}");
    let bad = json!({"preset": "cartpole-tm", "config": {"gamma": 2.0}});
    let (status, _, _) = post_with_key(&app, "/v1/agents", "create-2", &bad).await;
    assert_eq!(status, 422);
    let (status, replayed, second) = post_with_key(&app, "/v1/agents", "create-2", &other).await;
    assert_eq!((status, replayed), (201, None), "{second}");
    assert_eq!(agent_count(&app).await, 2);

    // The keys outlive a restart.
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let (status, replayed, after) = post_with_key(&app, "/v1/agents", "create-1", &body).await;
    assert_eq!(
        (status, replayed.as_deref()),
        (201, Some("true")),
        "{after}"
    );
    assert_eq!(after["id"], first["id"]);
    assert_eq!(agent_count(&app).await, 2);

    // A key whose agent was deleted since says so.
    let id = first["id"].as_str().unwrap();
    assert_eq!(app.delete(&format!("/v1/agents/{id}")).await.0, 204);
    let (status, _, gone) = post_with_key(&app, "/v1/agents", "create-1", &body).await;
    assert_eq!(status, 404, "{gone}");
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_retried_with_its_idempotency_key_starts_once() {
    let app = spawn_app().await;
    let spec = json!({
        "name": "once",
        "base": {"preset": "cartpole-tm", "config": {
            "approximator": {"tm": {"clauses": 40, "T": 80}, "value": {"clauses": 40, "T": 80}}}},
        "seeds": [1],
        "budget": {"episodes": 1},
        "eval_episodes": 1
    });
    let (status, replayed, first) = post_with_key(&app, "/v1/sweeps", "sweep-1", &spec).await;
    assert_eq!((status, replayed), (202, None), "{first}");
    let (status, replayed, again) = post_with_key(&app, "/v1/sweeps", "sweep-1", &spec).await;
    assert_eq!(
        (status, replayed.as_deref()),
        (202, Some("true")),
        "{again}"
    );
    assert_eq!(again["id"], first["id"]);
    let (_, page) = app.get("/v1/sweeps").await;
    assert_eq!(page["items"].as_array().unwrap().len(), 1);
    // The same key names another create for agents.
    let (status, replayed, _) =
        post_with_key(&app, "/v1/agents", "sweep-1", &small_agent("a")).await;
    assert_eq!((status, replayed), (201, None));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_accepted_pause_shows_what_was_asked_until_the_agent_gets_there() {
    let app = spawn_app().await;
    let id = app.create(small_agent("requested")).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["requested_status"], Value::Null);
    let train = app
        .post(
            &format!("/v1/agents/{id}/train"),
            json!({"steps": 100_000_000}),
        )
        .await;
    assert_eq!(train.0, 202);
    let (status, paused) = app.post(&format!("/v1/agents/{id}/pause"), json!({})).await;
    assert_eq!(status, 202, "{paused}");
    // Either the worker has parked already, or the answer says where the agent is going.
    match paused["status"].as_str().unwrap() {
        "paused" => assert_eq!(paused["requested_status"], Value::Null, "{paused}"),
        "queued" | "training" => assert_eq!(paused["requested_status"], "paused", "{paused}"),
        other => panic!("unexpected status {other}: {paused}"),
    }
    crate::support::wait_for_status(&app, &id, "paused").await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["requested_status"], Value::Null, "{agent}");
    app.stop().await;
}
