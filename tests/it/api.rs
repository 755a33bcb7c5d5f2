//! The server over real sockets: lifecycle, live streams, serving while training, lagging
//! subscribers, graceful shutdown.

use std::time::Duration;

use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use crate::support::{TestApp, small_agent, spawn_app, spawn_app_with};

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(app: &TestApp, path: &str) -> Ws {
    tokio_tungstenite::connect_async(format!("{}{path}", app.ws_base))
        .await
        .expect("websocket connects")
        .0
}

/// A WebSocket client whose TCP receive buffer is 4 KiB, so that a client that stops reading fills
/// its buffers quickly.
async fn connect_small_buffer(app: &TestApp, path: &str) -> Ws {
    let addr: std::net::SocketAddr = app.base.trim_start_matches("http://").parse().unwrap();
    let socket = tokio::net::TcpSocket::new_v4().unwrap();
    socket.set_recv_buffer_size(4096).unwrap();
    let stream = socket.connect(addr).await.unwrap();
    let url = format!("{}{path}", app.ws_base);
    tokio_tungstenite::client_async(url, tokio_tungstenite::MaybeTlsStream::Plain(stream))
        .await
        .expect("websocket connects")
        .0
}

/// Reads JSON events until `done` says so (bounded by a generous timeout, not a sleep).
async fn read_until(ws: &mut Ws, mut done: impl FnMut(&Value) -> bool) -> Vec<Value> {
    let mut seen = Vec::new();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        let msg = tokio::time::timeout_at(deadline, ws.next())
            .await
            .expect("events arrive in time");
        match msg.expect("stream open").expect("frame") {
            Message::Text(text) => {
                let event: Value = serde_json::from_str(&text).expect("events are JSON");
                let stop = done(&event);
                seen.push(event);
                if stop {
                    return seen;
                }
            }
            Message::Close(_) => panic!("closed early"),
            _ => {}
        }
    }
}

/// The ids of a list page's items.
fn ids_of(page: &Value) -> Vec<String> {
    page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["id"].as_str().unwrap().to_string())
        .collect()
}

fn is_status(event: &Value, status: &str) -> bool {
    event["type"] == "status" && event["status"] == status
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn create_train_stream_act_explain_clauses_pause_resume_stop_delete() {
    let app = spawn_app().await;
    let id = app.create(small_agent("lifecycle")).await;
    let mut ws = connect(&app, &format!("/v1/agents/{id}/stream")).await;

    let (status, body) = app
        .post(
            &format!("/v1/agents/{id}/train"),
            json!({"episodes": 40, "eval_every": 20, "eval_episodes": 3}),
        )
        .await;
    assert_eq!(status, 202, "{body}");
    let events = read_until(&mut ws, |e| is_status(e, "finished")).await;
    let episodes: Vec<&Value> = events.iter().filter(|e| e["type"] == "episode").collect();
    assert_eq!(episodes.len(), 40);
    // Every event is numbered in the order it was published, and timed.
    let seqs: Vec<u64> = events.iter().map(|e| e["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "{seqs:?}");
    assert!(
        events
            .iter()
            .all(|e| e["time"].as_str().is_some_and(|t| t.ends_with('Z')))
    );
    assert!(
        episodes
            .iter()
            .all(|e| e["agent"] == id.as_str() && e["return"].as_f64() == e["steps"].as_f64()),
        "CartPole pays 1 per step: {episodes:?}"
    );
    assert_eq!(episodes[39]["episode"], 40);
    // The learning diagnostics of every episode after learning started (100 steps in).
    let learning: Vec<&&Value> = episodes
        .iter()
        .filter(|e| e["total_steps"].as_u64().unwrap() - e["steps"].as_u64().unwrap() > 200)
        .collect();
    assert!(!learning.is_empty());
    for e in &learning {
        let td = e["td_error"]
            .as_f64()
            .unwrap_or_else(|| panic!("td_error in {e}"));
        assert!(td.is_finite() && td >= 0.0, "{e}");
        let literals = e["literals_per_clause"].as_f64().unwrap();
        assert!((0.0..=32.0 * 4.0 * 2.0).contains(&literals), "{e}");
        let share = e["firing_share"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share), "{e}");
    }
    assert!(
        learning.iter().any(|e| e["mean_max_q"].is_f64()),
        "some greedy steps: {learning:?}"
    );
    assert!(
        learning
            .iter()
            .any(|e| e["literals_per_clause"].as_f64().unwrap() > 0.0),
        "clauses pick up literals as they learn"
    );
    let metrics = app.metrics().await;
    for name in [
        "clausal_agent_epsilon",
        "clausal_agent_td_error",
        "clausal_agent_literals_per_clause",
        "clausal_agent_clause_firing_share",
    ] {
        assert!(
            metrics.contains(&format!("{name}{{agent=\"{id}\"}}")),
            "{name} for {id} in /metrics"
        );
    }
    let evaluations: Vec<&Value> = events
        .iter()
        .filter(|e| e["type"] == "evaluation")
        .collect();
    assert_eq!(evaluations.len(), 2, "one at episode 20, one at the end");
    assert!(events.iter().any(|e| e["type"] == "clauses"));
    assert!(events.iter().any(|e| is_status(e, "training")));

    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["status"], "finished");
    assert_eq!(agent["progress"]["episodes"], 40);
    assert_eq!(agent["progress"]["last_evaluation"]["episodes"], 3);

    let (status, decision) = app
        .post(
            &format!("/v1/agents/{id}/act"),
            json!({"observation": [0.0, 0.1, 0.02, -0.1], "explain": true}),
        )
        .await;
    assert_eq!(status, 200, "{decision}");
    assert_eq!(decision["q_values"].as_array().unwrap().len(), 2);
    let action = decision["action"].as_u64().unwrap() as usize;
    assert_eq!(decision["action_name"], ["push_left", "push_right"][action]);
    let explanation = decision["explanation"].as_array().unwrap();
    assert_eq!(explanation.len(), 2);
    let mut listed = 0;
    for e in explanation {
        for fired in e["fired"].as_array().unwrap() {
            assert!(!fired["rule"].as_str().unwrap().is_empty());
            assert!(fired["share"].as_f64().unwrap().abs() <= 1.0);
            listed += 1;
        }
    }
    assert!(
        listed > 0,
        "after 40 episodes some clause fires: {decision}"
    );

    let (status, clauses) = app
        .get(&format!(
            "/v1/agents/{id}/clauses?action=push_right&limit=3&sort=fired"
        ))
        .await;
    assert_eq!(status, 200, "{clauses}");
    assert_eq!(clauses["actions"].as_array().unwrap().len(), 1);
    assert_eq!(
        clauses["actions"][0]["clauses"].as_array().unwrap().len(),
        3,
        "the limit, from machines of 40 clauses: {clauses}"
    );
    assert_eq!(clauses["literal_importance"].as_array().unwrap().len(), 4);
    assert_eq!(clauses["literal_importance"][2]["feature"], "pole_angle");

    let (_, page1) = app.get(&format!("/v1/agents/{id}/episodes?limit=25")).await;
    assert_eq!(page1["items"].as_array().unwrap().len(), 25);
    let cursor = page1["next_cursor"].as_str().unwrap().to_string();
    let (_, page2) = app
        .get(&format!(
            "/v1/agents/{id}/episodes?limit=25&cursor={cursor}"
        ))
        .await;
    assert_eq!(page2["items"].as_array().unwrap().len(), 15);
    assert_eq!(page2["next_cursor"], Value::Null);
    assert_eq!(page2["items"][0]["episode"], 26);
    let (_, evals) = app.get(&format!("/v1/agents/{id}/evaluations")).await;
    assert_eq!(evals["items"].as_array().unwrap().len(), 2);

    let (status, eval) = app
        .post(
            &format!("/v1/agents/{id}/evaluate"),
            json!({"episodes": 4, "seed": 9}),
        )
        .await;
    assert_eq!(status, 200, "{eval}");
    assert_eq!(eval["returns"].as_array().unwrap().len(), 4);
    let (_, again) = app
        .post(
            &format!("/v1/agents/{id}/evaluate"),
            json!({"episodes": 4, "seed": 9}),
        )
        .await;
    assert_eq!(
        eval["returns"], again["returns"],
        "evaluation is deterministic"
    );

    let (status, rollout) = app.get(&format!("/v1/agents/{id}/rollout?seed=3")).await;
    assert_eq!(status, 200);
    let frames = rollout["frames"].as_array().unwrap();
    assert!(!frames.is_empty());
    assert_eq!(frames[0]["state"].as_array().unwrap().len(), 4);
    assert_eq!(rollout["return"].as_f64().unwrap(), frames.len() as f64);

    // A long request to pause, resume and stop.
    let (status, _) = app
        .post(
            &format!("/v1/agents/{id}/train"),
            json!({"episodes": 10_000_000}),
        )
        .await;
    assert_eq!(status, 202);
    read_until(&mut ws, |e| e["type"] == "episode").await;
    let (status, body) = app.post(&format!("/v1/agents/{id}/pause"), json!({})).await;
    assert_eq!(status, 202, "{body}");
    read_until(&mut ws, |e| is_status(e, "paused")).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["status"], "paused");
    let (status, _) = app
        .post(
            &format!("/v1/agents/{id}/act"),
            json!({"observation": [0.0, 0.0, 0.0, 0.0]}),
        )
        .await;
    assert_eq!(status, 200, "serving works while paused");
    let (status, _) = app
        .post(&format!("/v1/agents/{id}/resume"), json!({}))
        .await;
    assert_eq!(status, 202);
    read_until(&mut ws, |e| is_status(e, "training")).await;
    let (status, _) = app.post(&format!("/v1/agents/{id}/stop"), json!({})).await;
    assert_eq!(status, 202);
    read_until(&mut ws, |e| is_status(e, "stopped")).await;

    let (status, _) = app.delete(&format!("/v1/agents/{id}")).await;
    assert_eq!(status, 204);
    let (status, body) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(status, 404);
    assert_eq!(body["error"]["code"], "not_found");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn several_agents_train_at_once_while_act_is_served() {
    let app = spawn_app().await;
    let mut ids = Vec::new();
    for i in 0..3 {
        ids.push(app.create(small_agent(&format!("agent-{i}"))).await);
    }
    let mut ws = connect(&app, "/v1/stream").await;
    for id in &ids {
        let (status, _) = app
            .post(
                &format!("/v1/agents/{id}/train"),
                json!({"episodes": 10_000_000}),
            )
            .await;
        assert_eq!(status, 202);
    }
    // Two workers: two agents train, the third waits in the queue.
    let mut training = std::collections::HashSet::new();
    read_until(&mut ws, |e| {
        if is_status(e, "training") {
            training.insert(e["agent"].as_str().unwrap().to_string());
        }
        training.len() == 2
    })
    .await;
    let queued: Vec<String> = ids
        .iter()
        .filter(|id| !training.contains(*id))
        .cloned()
        .collect();
    assert_eq!(queued.len(), 1);
    let (_, agent) = app.get(&format!("/v1/agents/{}", queued[0])).await;
    assert_eq!(agent["status"], "queued");

    let mut requests = Vec::new();
    for i in 0..150 {
        let app_http = app.http.clone();
        let id = ids[i % 3].clone();
        let url = format!("{}/v1/agents/{id}/act", app.base);
        requests.push(tokio::spawn(async move {
            let response = app_http
                .post(url)
                .json(&json!({"observation": [0.01, -0.2, 0.03, 0.1]}))
                .send()
                .await
                .unwrap();
            let status = response.status().as_u16();
            (id, status, response.json::<Value>().await.unwrap())
        }));
    }
    for r in requests {
        let (id, status, body) = r.await.unwrap();
        assert_eq!(status, 200, "{body}");
        // Each answer is a whole decision of the agent asked, from a consistent snapshot.
        assert_eq!(body["agent"], id.as_str(), "{body}");
        let q: Vec<f64> = body["q_values"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(q.len(), 2, "{body}");
        let best = if q[1] > q[0] { 1 } else { 0 };
        assert_eq!(
            body["action"], best,
            "the greedy action of its own Q-values: {body}"
        );
        assert!(body["snapshot_episode"].is_u64(), "{body}");
    }
    let (_, list) = app.get("/v1/agents?limit=2").await;
    let first = ids_of(&list);
    assert_eq!(first.len(), 2);
    let cursor = list["next_cursor"].as_str().expect("an opaque cursor");
    // Deleting the last agent of a page while paging skips no other agent.
    let (_, all) = app.get("/v1/agents").await;
    let all = ids_of(&all);
    let extra = app.create(small_agent("paged-away")).await;
    let later = app.create(small_agent("after-it")).await;
    let (_, page1) = app
        .get(&format!("/v1/agents?limit={}", all.len() + 1))
        .await;
    assert_eq!(
        page1["items"].as_array().unwrap().last().unwrap()["id"],
        extra.as_str()
    );
    let after = page1["next_cursor"].as_str().unwrap().to_string();
    assert_eq!(app.delete(&format!("/v1/agents/{extra}")).await.0, 204);
    let (_, page2) = app.get(&format!("/v1/agents?cursor={after}")).await;
    assert_eq!(
        ids_of(&page2),
        vec![later.clone()],
        "the page after a deleted agent goes on after it"
    );
    assert_eq!(app.delete(&format!("/v1/agents/{later}")).await.0, 204);
    let (_, second) = app
        .get(&format!("/v1/agents?limit=2&cursor={cursor}"))
        .await;
    assert!(
        second["items"]
            .as_array()
            .unwrap()
            .iter()
            .all(|a| !first.iter().any(|f| a["id"] == f.as_str())),
        "pages do not repeat agents"
    );
    for id in &ids {
        let (status, body) = app.post(&format!("/v1/agents/{id}/stop"), json!({})).await;
        assert_eq!(status, 202, "{body}");
    }
    let mut stopped = std::collections::HashSet::new();
    read_until(&mut ws, |e| {
        if is_status(e, "stopped") {
            stopped.insert(e["agent"].as_str().unwrap().to_string());
        }
        stopped.len() == 3
    })
    .await;
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_subscriber_that_falls_behind_is_told_how_much_it_missed_and_continues() {
    let app = spawn_app_with(
        clausal::hub::HubOptions {
            workers: 1,
            event_capacity: 16,
            ..Default::default()
        },
        clausal::api::ApiOptions::default(),
    )
    .await;
    // Random actions and no learning: tens of thousands of short episodes (about 12 MB of events),
    // far more than this client's deliberately small socket buffers hold while it does not read. It
    // reads only after training has finished, so falling behind does not depend on machine speed.
    let id = app
        .create(json!({
            "preset": "cartpole-tm",
            "config": {
                "approximator": {"tm": {"clauses": 8, "T": 16}, "value": {"clauses": 8, "T": 16}},
                // Merge-patch semantics: the preset's linear-schedule keys are removed with null.
                "exploration": {"kind": "constant", "epsilon": 1.0, "start": null, "end": null, "duration": null, "per": null},
                "training": {"learning_starts": 100_000_000},
                "replay": {"kind": "uniform", "capacity": 1000}
            }
        }))
        .await;
    let mut ws = connect_small_buffer(&app, "/v1/stream").await;
    let (status, _) = app
        .post(
            &format!("/v1/agents/{id}/train"),
            json!({"episodes": 60_000, "eval_episodes": 1}),
        )
        .await;
    assert_eq!(status, 202);
    // Bounded polling of the hub: the status is not an event this (deliberately idle) client sees.
    let agent = app.hub.get(&id).unwrap();
    let end = tokio::task::spawn_blocking(move || agent.wait_for_job_end())
        .await
        .unwrap();
    assert_eq!(
        end.status,
        clausal::hub::Status::Finished,
        "the job ran to its end"
    );
    let events = read_until(&mut ws, |e| is_status(e, "finished")).await;
    let lagged: Vec<&Value> = events.iter().filter(|e| e["type"] == "lagged").collect();
    assert!(!lagged.is_empty(), "the slow subscriber was told it lagged");
    assert!(lagged.iter().all(|e| e["skipped"].as_u64().unwrap() > 0));
    let delivered = events.iter().filter(|e| e["type"] == "episode").count() as u64;
    let skipped: u64 = lagged.iter().map(|e| e["skipped"].as_u64().unwrap()).sum();
    assert!(
        delivered > 0 && delivered < 60_000,
        "it kept receiving after lagging"
    );
    assert!(skipped > 0);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn graceful_shutdown_closes_streams_and_parks_trainers_at_a_step_boundary() {
    let app = spawn_app().await;
    let id = app.create(small_agent("shutdown")).await;
    let mut ws = connect(&app, "/v1/stream").await;
    app.post(
        &format!("/v1/agents/{id}/train"),
        json!({"episodes": 10_000_000}),
    )
    .await;
    read_until(&mut ws, |e| e["type"] == "episode").await;
    app.shutdown.cancel();
    // The stream ends with a close frame (events may precede it).
    let deadline = tokio::time::Instant::now() + Duration::from_secs(60);
    loop {
        match tokio::time::timeout_at(deadline, ws.next())
            .await
            .expect("close in time")
        {
            Some(Ok(Message::Close(frame))) => {
                assert_eq!(u16::from(frame.expect("a close frame").code), 1001);
                break;
            }
            Some(Ok(_)) => continue,
            other => panic!("expected a close frame, got {other:?}"),
        }
    }
    let hub = app.hub.clone();
    app.server.await.unwrap().unwrap();
    tokio::task::spawn_blocking(move || hub.shutdown())
        .await
        .unwrap();
    let agent = app.hub.get(&id).unwrap();
    let state = agent.state();
    assert_eq!(state.status, clausal::hub::Status::Paused);
    let reason = state.reason.unwrap();
    assert_eq!(
        reason.code,
        clausal::hub::reason::ReasonCode::ServerShutdown
    );
    assert!(reason.message.contains("shut down"));
    assert!(
        agent.has_parked_trainer(),
        "the trainer is parked, not lost"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clausal_health_reports_a_running_server_and_a_missing_one() {
    let app = spawn_app().await;
    let addr = app.base.trim_start_matches("http://").to_string();
    let up = tokio::task::spawn_blocking(move || {
        crate::support::clausal(&["health", "--addr", &addr], None)
    })
    .await
    .unwrap();
    assert!(
        up.status.success(),
        "{}",
        String::from_utf8_lossy(&up.stderr)
    );
    app.stop().await;
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let down = crate::support::clausal(&["health", "--addr", &format!("127.0.0.1:{port}")], None);
    assert!(!down.status.success());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_over_the_time_limit_gets_408_in_the_error_shape() {
    let app = spawn_app_with(
        clausal::hub::HubOptions::default(),
        clausal::api::ApiOptions {
            request_timeout: Duration::from_millis(1),
            ..Default::default()
        },
    )
    .await;
    let id = tokio::task::spawn_blocking({
        let hub = app.hub.clone();
        move || {
            let config = clausal::rl::presets::get("cartpole-tm").unwrap().config;
            let config = clausal::rl::ValidConfig::parse(config).unwrap();
            hub.create(None, None, config).unwrap().id().to_string()
        }
    })
    .await
    .unwrap();
    // A thousand greedy episodes take far longer than a millisecond.
    let (status, body) = app
        .post(
            &format!("/v1/agents/{id}/evaluate"),
            json!({"episodes": 1000}),
        )
        .await;
    assert_eq!(status, 408, "{body}");
    assert_eq!(body["error"]["code"], "timeout");
    app.stop().await;
}
