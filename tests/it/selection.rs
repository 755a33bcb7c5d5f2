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

/// The greedy steps of CartPole evaluations (every step returns 1), before each one and in all.
fn greedy_steps_before_each(evaluations: &[Value]) -> (Vec<(u64, f64)>, f64) {
    let mut spent = 0.0;
    let mut before = Vec::new();
    for e in evaluations {
        before.push((e["total_steps"].as_u64().unwrap(), spent));
        spent += e["mean_return"].as_f64().unwrap() * e["episodes"].as_f64().unwrap();
    }
    (before, spent)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_evaluation_budget_runs_evaluations_only_while_their_steps_are_within_its_share() {
    let app = spawn_app().await;
    let train = json!({"steps": 4000, "eval_every": 1, "eval_episodes": 5});
    // Without keep-best, so that no confirmation takes greedy steps the evaluations do not show.
    let unbounded = app
        .create(agent(json!({"keep_best": false, "eval_share": null})))
        .await;
    let view = train_and_wait(&app, &unbounded, train.clone()).await;
    let (_, all) = app
        .get(&format!("/v1/agents/{unbounded}/evaluations?limit=1000"))
        .await;
    let all = all["items"].as_array().unwrap();
    let episodes = view["progress"]["episodes"].as_u64().unwrap();
    assert!(
        all.len() as u64 >= episodes,
        "one per episode and the final one: {} for {episodes}",
        all.len()
    );

    let share = 0.2;
    let bounded = app
        .create(agent(json!({"keep_best": false, "eval_share": share})))
        .await;
    let view = train_and_wait(&app, &bounded, train).await;
    assert_eq!(view["status"], "finished", "{view}");
    assert_eq!(view["config"]["selection"]["eval_share"], share);
    let (_, some) = app
        .get(&format!("/v1/agents/{bounded}/evaluations?limit=1000"))
        .await;
    let some = some["items"].as_array().unwrap();
    let (before, spent) = greedy_steps_before_each(some);
    assert!(
        some.len() >= 2 && some.len() * 3 < all.len(),
        "{} of {}",
        some.len(),
        all.len()
    );
    for (trained, spent_before) in before {
        assert!(
            spent_before <= share * trained as f64,
            "{spent_before} > {share} x {trained}"
        );
    }
    // Overdrawn by at most the last evaluation.
    let last = some.last().unwrap();
    let last_steps = last["mean_return"].as_f64().unwrap() * last["episodes"].as_f64().unwrap();
    assert!(spent - last_steps <= share * 4000.0, "{spent}");

    // The same configuration evaluates at the same points, run after run.
    let again = app
        .create(agent(json!({"keep_best": false, "eval_share": share})))
        .await;
    train_and_wait(
        &app,
        &again,
        json!({"steps": 4000, "eval_every": 1, "eval_episodes": 5}),
    )
    .await;
    let (_, repeated) = app
        .get(&format!("/v1/agents/{again}/evaluations?limit=1000"))
        .await;
    let points = |items: &[Value]| -> Vec<Value> {
        items.iter().map(|e| e["total_steps"].clone()).collect()
    };
    assert_eq!(points(repeated["items"].as_array().unwrap()), points(some));

    let (status, refusal) = app
        .post("/v1/agents", agent(json!({"eval_share": 0})))
        .await;
    assert_eq!(status, 422, "{refusal}");
    assert_eq!(
        refusal["error"]["field"], "config.selection.eval_share",
        "{refusal}"
    );
    app.stop().await;
}
