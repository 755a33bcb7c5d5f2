//! Sweeps over HTTP: bad specs are refused with the path named and change nothing; a sweep runs its
//! trials as tagged agents, streams its progress and ends with a table; cancel stops it; a restart
//! mid-sweep resumes it and gives the same results as an uninterrupted run.

use std::time::Duration;

use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use crate::support::{TempDir, TestApp, spawn_app_with, spawn_persistent_app};

fn small_spec(name: &str, steps: u64, seeds: Value) -> Value {
    json!({
        "name": name,
        "base": {"preset": "cartpole-tm", "config": {
            "approximator": {"tm": {"clauses": 40, "T": 80}, "value": {"clauses": 40, "T": 80}},
            "training": {"learning_starts": 100},
            "replay": {"kind": "uniform", "capacity": 5000}}},
        "grid": {"approximator.tm.s": [2.0, 4.0]},
        "seeds": seeds,
        "budget": {"steps": steps},
        "eval_episodes": 3
    })
}

fn options(workers: usize) -> clausal::hub::HubOptions {
    clausal::hub::HubOptions {
        workers,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    }
}

/// Waits on the sweep's own condition variable (no polling) until it is no longer running.
async fn wait_for_end(app: &TestApp, id: &str) -> Value {
    let sweep = app.hub.sweep(id).unwrap();
    tokio::task::spawn_blocking(move || {
        for _ in 0..600 {
            let p = sweep.wait_past(usize::MAX - 1, Duration::from_secs(1));
            if sweep.status() != clausal::hub::sweep::SweepStatus::Running {
                return p;
            }
        }
        panic!("the sweep never ended");
    })
    .await
    .unwrap();
    app.get(&format!("/v1/sweeps/{id}")).await.1
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_specs_are_422_with_the_path_and_start_nothing() {
    let app = spawn_app_with(options(1), clausal::api::ApiOptions::default()).await;
    let good = small_spec("bad", 100, json!([1]));
    let with = |patch: Value| {
        let mut spec = good.clone();
        clausal::rl::presets::merge_patch(&mut spec, &patch);
        spec
    };
    let cases = [
        (
            with(json!({"grid": {"approximator.tm.nope": [1]}})),
            "grid.approximator.tm.nope",
        ),
        (
            with(json!({"grid": {"approximator.tm.clauses": ["x"]}})),
            "grid.approximator.tm.clauses",
        ),
        (
            with(json!({"grid": {"approximator.tm.s": []}})),
            "grid.approximator.tm.s",
        ),
        (with(json!({"budget": {"steps": 0}})), "budget"),
        (with(json!({"seeds": []})), "seeds"),
        (with(json!({"eval_episodes": 5000})), "eval_episodes"),
        (
            with(
                json!({"grid": {"approximator.tm.s": (0..101).map(|i| 1.0 + f64::from(i)).collect::<Vec<_>>(), "approximator.tm.T": (1..=101).collect::<Vec<_>>()}}),
            ),
            "seeds",
        ),
        (
            with(
                json!({"random": {"samples": 2, "params": {"approximator.tm.s": {"log_uniform": [-1.0, 3.0]}}}}),
            ),
            "random.params.approximator.tm.s",
        ),
    ];
    for (spec, path) in cases {
        let (status, body) = app.post("/v1/sweeps", spec).await;
        assert_eq!(status, 422, "{path}: {body}");
        assert_eq!(body["error"]["code"], "invalid_sweep", "{body}");
        assert!(
            body["error"]["message"].as_str().unwrap().starts_with(path),
            "{path}: {body}"
        );
        assert!(
            body["error"]["field"].as_str().unwrap().starts_with(path),
            "{path}: {body}"
        );
    }
    let (status, body) = app.post("/v1/sweeps", json!({"name": "x"})).await;
    assert_eq!(status, 422, "{body}");
    // The Slurm executor needs a server with a sweep directory (this one has none); an unknown
    // executor is a malformed spec.
    let (status, body) = app
        .post("/v1/sweeps", with(json!({"executor": "slurm"})))
        .await;
    assert_eq!(status, 422, "{body}");
    assert_eq!(body["error"]["code"], "executor_unavailable", "{body}");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("--sweep-dir"),
        "{body}"
    );
    let (status, body) = app
        .post("/v1/sweeps", with(json!({"executor": "kubernetes"})))
        .await;
    assert_eq!(status, 422, "{body}");
    assert_eq!(app.get("/v1/sweeps").await.1["items"], json!([]));
    assert_eq!(app.get("/v1/agents").await.1["items"], json!([]));
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_runs_tagged_trials_streams_progress_and_ends_with_a_table() {
    let app = spawn_app_with(options(2), clausal::api::ApiOptions::default()).await;
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("{}/v1/stream", app.ws_base))
        .await
        .unwrap();
    let mut spec = small_spec("table", 1500, json!([1, 2]));
    spec["keep_agents"] = json!(true);
    let (status, sweep) = app.post("/v1/sweeps", spec).await;
    assert_eq!(status, 202, "{sweep}");
    assert_eq!(sweep["trials"].as_array().unwrap().len(), 4);
    let id = sweep["id"].as_str().unwrap().to_string();

    let mut progress = 0;
    let finished = loop {
        let message = tokio::time::timeout(Duration::from_secs(120), ws.next())
            .await
            .expect("an event in time")
            .unwrap()
            .unwrap();
        let Message::Text(text) = message else {
            continue;
        };
        let event: Value = serde_json::from_str(&text).unwrap();
        match event["type"].as_str() {
            Some("sweep_progress") if event["sweep"] == id.as_str() => progress += 1,
            Some("sweep_finished") if event["sweep"] == id.as_str() => break event,
            _ => {}
        }
    };
    assert_eq!(progress, 4, "one progress event per trial");
    assert_eq!(finished["status"], "finished");
    let sweep = wait_for_end(&app, &id).await;
    assert_eq!(sweep["status"], "finished");
    assert_eq!(sweep["progress"]["done"], 4);
    let rows = sweep["table"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r["seeds_done"] == 2));
    assert!(rows[0]["mean_return"].as_f64() >= rows[1]["mean_return"].as_f64());
    assert_eq!(sweep["table"]["best"], rows[0]["setting"]);
    // Each row's mean is the mean of its seeds' final evaluations.
    for row in rows {
        let returns: Vec<f64> = row["returns"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r[1].as_f64().unwrap())
            .collect();
        let mean = returns.iter().sum::<f64>() / 2.0;
        assert!((row["mean_return"].as_f64().unwrap() - mean).abs() < 1e-9);
    }
    let (_, agents) = app.get(&format!("/v1/agents?sweep={id}")).await;
    let agents = agents["items"].as_array().unwrap();
    assert_eq!(agents.len(), 4, "kept trial agents are listed by sweep");
    assert!(
        agents
            .iter()
            .all(|a| a["status"] == "finished" && a["sweep"]["sweep"] == id.as_str())
    );
    let (_, none) = app.get("/v1/agents?sweep=nope").await;
    assert_eq!(none["items"], json!([]));
    // The status and environment filters narrow the list the same way.
    for (query, expected) in [
        ("status=finished", 4),
        ("status=training", 0),
        ("env=CartPole-v1", 4),
        ("env=MountainCar-v0", 0),
        ("status=finished&env=CartPole-v1", 4),
    ] {
        let (status, page) = app.get(&format!("/v1/agents?sweep={id}&{query}")).await;
        assert_eq!(status, 200, "{query}: {page}");
        assert_eq!(page["items"].as_array().unwrap().len(), expected, "{query}");
    }
    let (status, body) = app.get("/v1/agents?status=asleep").await;
    assert_eq!(status, 422, "an unknown status is refused: {body}");
    let (status, _) = app
        .post(&format!("/v1/sweeps/{id}/cancel"), json!({}))
        .await;
    assert_eq!(status, 409, "a finished sweep cannot be cancelled");
    let (status, _) = app.delete(&format!("/v1/sweeps/{id}")).await;
    assert_eq!(status, 204);
    assert_eq!(app.get(&format!("/v1/sweeps/{id}")).await.0, 404);
    assert_eq!(
        app.get("/v1/agents").await.1["items"],
        json!([]),
        "its agents went with it"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_stops_running_trials_and_leaves_the_rest_unstarted() {
    let app = spawn_app_with(options(1), clausal::api::ApiOptions::default()).await;
    let (status, sweep) = app
        .post(
            "/v1/sweeps",
            small_spec("cancel", 100_000_000, json!([1, 2, 3])),
        )
        .await;
    assert_eq!(status, 202, "{sweep}");
    let id = sweep["id"].as_str().unwrap().to_string();
    // The first trial's agent exists once it is running.
    let handle = app.hub.sweep(&id).unwrap();
    let hub = app.hub.clone();
    let sweep_id = id.clone();
    tokio::task::spawn_blocking(move || {
        for _ in 0..600 {
            if hub
                .list()
                .iter()
                .any(|a| a.sweep().is_some_and(|t| t.sweep == sweep_id))
            {
                return;
            }
            handle.wait_past(usize::MAX - 1, Duration::from_millis(100));
        }
        panic!("no trial started");
    })
    .await
    .unwrap();
    let (status, body) = app
        .post(&format!("/v1/sweeps/{id}/cancel"), json!({}))
        .await;
    assert_eq!(status, 202, "{body}");
    // The answer says where the sweep is going until its scheduler has got it there.
    match body["status"].as_str().unwrap() {
        "running" => assert_eq!(body["requested_status"], "cancelled", "{body}"),
        _ => assert_eq!(body["requested_status"], serde_json::Value::Null, "{body}"),
    }
    let sweep = wait_for_end(&app, &id).await;
    assert_eq!(sweep["status"], "cancelled");
    assert_eq!(sweep["requested_status"], serde_json::Value::Null);
    let states: Vec<&str> = sweep["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["state"].as_str().unwrap())
        .collect();
    assert!(states.iter().all(|s| *s == "cancelled"), "{states:?}");
    let hub = app.hub.clone();
    let no_trials_left =
        tokio::task::spawn_blocking(move || hub.list().iter().all(|a| a.sweep().is_none()))
            .await
            .unwrap();
    assert!(no_trials_left, "cancelled trials' agents are removed");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sweep_interrupted_by_a_restart_resumes_and_matches_an_uninterrupted_run() {
    let spec = small_spec("restart", 4000, json!([1, 2]));
    let dir = TempDir::new("sweep-restart");
    let (app, store) = spawn_persistent_app(&dir.0, options(1)).await;
    let (status, sweep) = app.post("/v1/sweeps", spec.clone()).await;
    assert_eq!(status, 202, "{sweep}");
    let id = sweep["id"].as_str().unwrap().to_string();
    // Restart once the first of four trials has a result: the rest are running or pending then.
    let handle = app.hub.sweep(&id).unwrap();
    let done =
        tokio::task::spawn_blocking(move || handle.wait_past(0, Duration::from_secs(300)).done)
            .await
            .unwrap();
    assert!((1..4).contains(&done), "{done} trials done at the restart");
    app.stop().await;
    store.close();
    drop(store);

    let (app, store) = spawn_persistent_app(&dir.0, options(1)).await;
    let (_, view) = app.get(&format!("/v1/sweeps/{id}")).await;
    assert_eq!(view["status"], "running", "the sweep came back running");
    let resumed = wait_for_end(&app, &id).await;
    assert_eq!(resumed["status"], "finished");
    assert_eq!(resumed["progress"]["done"], 4, "{resumed}");
    assert_eq!(resumed["progress"]["failed"], 0, "{}", resumed["trials"]);

    // The same sweep in memory, never interrupted, gives the same final evaluations.
    let spec: clausal::hub::sweep::SweepSpec = serde_json::from_value(spec).unwrap();
    let reference = tokio::task::spawn_blocking(move || {
        let hub = clausal::hub::Hub::new(options(2));
        let sweep = hub.start_sweep(spec).unwrap();
        while sweep.status() == clausal::hub::sweep::SweepStatus::Running {
            sweep.wait_past(usize::MAX - 1, Duration::from_secs(1));
        }
        hub.shutdown();
        sweep.results()
    })
    .await
    .unwrap();
    let finals = |trials: &Value| -> Vec<(u64, f64, u64)> {
        trials
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                let r = &t["result"];
                (
                    r["index"].as_u64().unwrap(),
                    r["evaluation"]["mean_return"].as_f64().unwrap(),
                    r["steps"].as_u64().unwrap(),
                )
            })
            .collect()
    };
    let expected: Vec<(u64, f64, u64)> = reference
        .iter()
        .map(|r| {
            (
                r.index as u64,
                r.evaluation.as_ref().unwrap().mean_return,
                r.steps,
            )
        })
        .collect();
    assert_eq!(finals(&resumed["trials"]), expected);
    app.stop().await;
    store.close();
}
