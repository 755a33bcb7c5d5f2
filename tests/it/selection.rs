//! Evaluations that decide: keep-best serves the best evaluated policy across requests and restarts,
//! stop-when-solved ends a request early, and the first evaluation at the threshold is announced.

use std::time::Duration;

use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use crate::support::{TempDir, spawn_app, spawn_persistent_app};

fn agent(selection: Value) -> Value {
    json!({
        "preset": "cartpole-tm",
        "config": {
            "approximator": {"tm": {"clauses": 40, "T": 80}, "value": {"clauses": 40, "T": 80}},
            "training": {"learning_starts": 100},
            "replay": {"kind": "uniform", "capacity": 5000},
            "selection": selection
        }
    })
}

async fn train_and_wait(app: &crate::support::TestApp, id: &str, body: Value) -> Value {
    let (status, answer) = app.post(&format!("/v1/agents/{id}/train"), body).await;
    assert_eq!(status, 202, "{answer}");
    let handle = app.hub.get(id).unwrap();
    tokio::task::spawn_blocking(move || handle.wait_for_job_end())
        .await
        .unwrap();
    app.get(&format!("/v1/agents/{id}")).await.1
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn keep_best_serves_the_best_evaluation_across_requests_and_restarts() {
    let dir = TempDir::new("keep-best");
    let options = clausal::hub::HubOptions {
        workers: 1,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    };
    let (app, store) = spawn_persistent_app(&dir.0, options.clone()).await;
    let id = app.create(agent(json!({"keep_best": true}))).await;
    let train = json!({"steps": 3000, "eval_every": 5, "eval_episodes": 3});
    train_and_wait(&app, &id, train.clone()).await;
    let view = train_and_wait(&app, &id, train).await;
    let (_, evaluations) = app
        .get(&format!("/v1/agents/{id}/evaluations?limit=1000"))
        .await;
    let evaluations = evaluations["items"].as_array().unwrap();
    assert!(evaluations.len() > 4);
    // The served policy is the first evaluation with the highest mean (strictly better replaces).
    let best = evaluations
        .iter()
        .fold(None::<&Value>, |b, e| match b {
            Some(b) if b["mean_return"].as_f64() >= e["mean_return"].as_f64() => Some(b),
            _ => Some(e),
        })
        .unwrap();
    let best_view = &view["progress"]["best_evaluation"];
    assert_eq!(
        best_view["after_episode"], best["after_episode"],
        "{best_view}"
    );
    assert_eq!(best_view["mean_return"], best["mean_return"]);
    // Evaluating the served snapshot on the agent's own evaluation seeds reproduces that evaluation.
    let (_, again) = app
        .post(&format!("/v1/agents/{id}/evaluate"), json!({"episodes": 3}))
        .await;
    assert_eq!(again["mean_return"], best["mean_return"], "{again}");
    assert_eq!(again["after_episode"], best["after_episode"]);
    // The kept policy survives a restart.
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options).await;
    let (_, view) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(view["progress"]["best_evaluation"], *best_view);
    let (_, again) = app
        .post(&format!("/v1/agents/{id}/evaluate"), json!({"episodes": 3}))
        .await;
    assert_eq!(again["mean_return"], best["mean_return"]);
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stop_when_solved_ends_the_request_and_solved_is_announced_once() {
    let app = spawn_app().await;
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("{}/v1/stream", app.ws_base))
        .await
        .unwrap();
    // A threshold every policy reaches: the first evaluation solves it.
    let id = app
        .create(agent(json!({"stop_when_solved": true, "threshold": 8.0})))
        .await;
    let view = train_and_wait(
        &app,
        &id,
        json!({"steps": 1_000_000, "eval_every": 3, "eval_episodes": 2}),
    )
    .await;
    assert_eq!(view["status"], "finished");
    assert!(
        view["reason"].as_str().unwrap().contains("solved"),
        "{view}"
    );
    assert_eq!(
        view["progress"]["episodes"], 3,
        "it stopped at the first evaluation"
    );
    let mut solved = Vec::new();
    loop {
        let message = tokio::time::timeout(Duration::from_secs(60), ws.next())
            .await
            .expect("events in time")
            .unwrap()
            .unwrap();
        let Message::Text(text) = message else {
            continue;
        };
        let event: Value = serde_json::from_str(&text).unwrap();
        if event["agent"] != id.as_str() {
            continue;
        }
        if event["type"] == "solved" {
            solved.push(event.clone());
        }
        if event["type"] == "status" && event["status"] == "finished" {
            break;
        }
    }
    assert_eq!(solved.len(), 1, "{solved:?}");
    assert_eq!(solved[0]["threshold"], 8.0);
    assert_eq!(solved[0]["after_episode"], 3);
    // Without the option the same agent trains its whole budget.
    let other = app.create(agent(json!({"threshold": 8.0}))).await;
    let view = train_and_wait(
        &app,
        &other,
        json!({"episodes": 9, "eval_every": 3, "eval_episodes": 2}),
    )
    .await;
    assert_eq!(view["progress"]["episodes"], 9);
    assert!(view["reason"].is_null());
    app.stop().await;
}
