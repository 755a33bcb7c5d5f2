//! Remote environments over the agent's WebSocket: a client stepping Clausal's own CartPole produces
//! exactly the embedded agent's episodes; lost, silent and malformed clients, a second client, and
//! requests without a client are all answered without losing or changing anything stored.

use std::collections::HashMap;
use std::time::Duration;

use clausal::env::{self, Environment};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

use crate::support::{TestApp, remote_declaration, spawn_app};

pub(crate) type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

/// The thermometer ranges cartpole-tm uses by default, given explicitly so that a remote CartPole
/// (whose velocities are declared unbounded, as Gymnasium's are) encodes the same way, and an
/// evaluation budget, so that the two agents are also seen to skip the same evaluations.
pub(crate) fn cartpole_config(seed: u64) -> Value {
    json!({
        "seed": seed,
        "selection": {"eval_share": 1.0},
        "approximator": {
            "encoder": {"kind": "thermometer", "bins": 32,
                        "ranges": {"explicit": [[-2.4, 2.4], [-3.0, 3.0], [-0.2095, 0.2095], [-3.5, 3.5]]}},
            "tm": {"clauses": 40, "T": 80}, "value": {"clauses": 40, "T": 80}},
        "training": {"learning_starts": 100}
    })
}

/// CartPole-v1's description as `GET /v1/environments` gives it, as a remote declaration.
async fn cartpole_decl(app: &TestApp, timeout_ms: u64) -> Value {
    let (_, page) = app.get("/v1/environments").await;
    let mut declaration = remote_declaration(&page, "CartPole-v1");
    declaration["timeout_ms"] = json!(timeout_ms);
    declaration
}

async fn create_remote(app: &TestApp, seed: u64, timeout_ms: u64) -> String {
    create_remote_with(app, cartpole_config(seed), timeout_ms).await
}

/// A remote CartPole agent of `config` (a patch over cartpole-tm).
pub(crate) async fn create_remote_with(
    app: &TestApp,
    mut config: Value,
    timeout_ms: u64,
) -> String {
    config["env"] = json!("CartPole-v1");
    config["remote"] = cartpole_decl(app, timeout_ms).await;
    app.create(json!({"preset": "cartpole-tm", "config": config}))
        .await
}

/// Waits until agent `id` is paused because no client was connected to step it.
async fn paused_for_want_of_a_client(app: &TestApp, id: &str) {
    let agent = wait_status(app, id, "paused").await;
    assert!(
        agent["reason"]
            .as_str()
            .unwrap()
            .contains("no environment client"),
        "{agent}"
    );
}

/// The HTTP refusal of a WebSocket handshake to `path`: its status and error code.
pub(crate) async fn refusal(app: &TestApp, path: &str) -> (u16, Value) {
    match tokio_tungstenite::connect_async(format!("{}{path}", app.ws_base)).await {
        Err(tokio_tungstenite::tungstenite::Error::Http(response)) => {
            let body: Value = serde_json::from_slice(response.body().as_deref().unwrap()).unwrap();
            (response.status().as_u16(), body["error"]["code"].clone())
        }
        other => panic!("{path} must be refused, got {other:?}"),
    }
}

async fn connect(app: &TestApp, id: &str) -> Ws {
    connect_speaking(app, id, 1).await
}

/// Connects to agent `id`'s environment socket asking for `protocol`.
async fn connect_speaking(app: &TestApp, id: &str, protocol: u8) -> Ws {
    let query = if protocol == 1 {
        String::new()
    } else {
        format!("?protocol={protocol}")
    };
    let (mut ws, _) =
        tokio_tungstenite::connect_async(format!("{}/v1/agents/{id}/env{query}", app.ws_base))
            .await
            .expect("the environment socket connects");
    let hello = next_json(&mut ws).await;
    assert_eq!(hello["type"], "hello", "{hello}");
    assert_eq!(hello["agent"], id);
    assert_eq!(hello["protocol"], protocol, "{hello}");
    ws
}

pub(crate) async fn next_json(ws: &mut Ws) -> Value {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    loop {
        let frame = tokio::time::timeout_at(deadline, ws.next())
            .await
            .expect("a frame in time")
            .expect("socket open")
            .expect("a frame");
        if let Message::Text(text) = frame {
            return serde_json::from_str(&text).expect("frames are JSON");
        }
    }
}

pub(crate) async fn send(ws: &mut Ws, value: Value) {
    ws.send(Message::Text(value.to_string().into()))
        .await
        .unwrap();
}

/// A client whose environments are Clausal's own CartPole-v1, one per slot, as a Gymnasium client
/// keeps one `gymnasium.make("CartPole-v1")` per slot; for vector calls, a vector of them on the
/// training slot that resets an ended sub-environment as Gymnasium's `SAME_STEP` does, or with
/// `next_step` as `NEXT_STEP` does.
#[derive(Default)]
pub(crate) struct CartPoleClient {
    envs: HashMap<u64, Box<dyn Environment>>,
    pub(crate) steps: u64,
    pub(crate) actions: Vec<u64>,
    vector: Vec<Box<dyn Environment>>,
    /// Steps of the vector's sub-environments answered.
    pub(crate) sub_steps: u64,
    /// The vector resets in the step after an episode ends (and which sub-environments do next).
    pub(crate) next_step: bool,
    resets_next: Vec<bool>,
}

impl CartPoleClient {
    /// The answer to a vector request.
    fn answer_vector(&mut self, request: &Value) -> Value {
        let id = request["id"].clone();
        if request["type"] == "vector_reset" {
            let seeds = request["seeds"].as_array().unwrap();
            let mask = request["mask"].as_array().unwrap();
            if self.vector.len() != seeds.len() {
                self.vector = (0..seeds.len())
                    .map(|_| env::make("CartPole-v1").unwrap())
                    .collect();
                self.resets_next = vec![false; seeds.len()];
            }
            for (i, env) in self.vector.iter_mut().enumerate() {
                if mask[i] == true {
                    env.reset(seeds[i].as_u64());
                    self.resets_next[i] = false;
                }
            }
            let observations: Vec<&[f32]> = self.vector.iter().map(|e| e.observation()).collect();
            return json!({"type": "vector_reset_result", "id": id, "env": 0,
                          "observations": observations});
        }
        let actions = request["actions"].as_array().unwrap();
        let (mut observations, mut finals, mut rewards, mut terminated, mut truncated) =
            (vec![], vec![], vec![], vec![], vec![]);
        for (i, env) in self.vector.iter_mut().enumerate() {
            self.sub_steps += 1;
            if std::mem::take(&mut self.resets_next[i]) {
                env.reset(None);
                observations.push(env.observation().to_vec());
                finals.push(Value::Null);
                rewards.push(0.0);
                terminated.push(false);
                truncated.push(false);
                continue;
            }
            let action = actions[i].as_u64().unwrap();
            self.actions.push(action);
            let outcome = env.step(action as usize).unwrap();
            let done = outcome.terminated || outcome.truncated;
            finals.push(if done && !self.next_step {
                json!(env.observation())
            } else {
                Value::Null
            });
            if done && !self.next_step {
                env.reset(None);
            }
            self.resets_next[i] = done && self.next_step;
            observations.push(env.observation().to_vec());
            rewards.push(outcome.reward);
            terminated.push(outcome.terminated);
            truncated.push(outcome.truncated);
        }
        json!({"type": "vector_step_result", "id": id, "env": 0, "observations": observations,
               "final_observations": finals, "rewards": rewards, "terminated": terminated,
               "truncated": truncated})
    }

    /// The answer to a request frame.
    pub(crate) fn answer(&mut self, request: &Value) -> Value {
        if request["type"].as_str().unwrap().starts_with("vector_") {
            return self.answer_vector(request);
        }
        let slot = request["env"].as_u64().unwrap();
        let env = self
            .envs
            .entry(slot)
            .or_insert_with(|| env::make("CartPole-v1").unwrap());
        let id = request["id"].clone();
        match request["type"].as_str().unwrap() {
            "reset" => {
                env.reset(request["seed"].as_u64());
                json!({"type": "reset_result", "id": id, "env": slot, "observation": env.observation()})
            }
            "step" => {
                let action = request["action"].as_u64().unwrap();
                if slot == 0 {
                    self.actions.push(action);
                }
                self.steps += 1;
                let outcome = env.step(action as usize).unwrap();
                json!({"type": "step_result", "id": id, "env": slot, "observation": env.observation(),
                       "reward": outcome.reward, "terminated": outcome.terminated,
                       "truncated": outcome.truncated, "info": {}})
            }
            other => panic!("unexpected request {other}"),
        }
    }

    /// Answers requests until a status frame says `until`, or `stop_after` steps were answered.
    pub(crate) async fn serve(
        &mut self,
        ws: &mut Ws,
        until: &str,
        stop_after: Option<u64>,
    ) -> Vec<Value> {
        let mut statuses = Vec::new();
        loop {
            let frame = next_json(ws).await;
            match frame["type"].as_str().unwrap() {
                "reset" | "step" | "vector_reset" | "vector_step" => {
                    if stop_after.is_some_and(|n| self.steps >= n) {
                        return statuses;
                    }
                    let answer = self.answer(&frame);
                    send(ws, answer).await;
                }
                "batch" => {
                    let calls = frame["calls"].as_array().expect("a batch has calls");
                    assert!(calls.len() > 1, "a batch holds several calls: {frame}");
                    let results: Vec<Value> = calls.iter().map(|c| self.answer(c)).collect();
                    send(ws, json!({"type": "batch_result", "results": results})).await;
                }
                "status" => {
                    let done = frame["status"] == until;
                    statuses.push(frame);
                    if done {
                        return statuses;
                    }
                }
                _ => panic!("unexpected frame {frame}"),
            }
        }
    }
}

pub(crate) async fn all_pages(app: &TestApp, path: &str) -> Vec<Value> {
    let mut items = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let url = match &cursor {
            Some(c) => format!("{path}?cursor={c}"),
            None => path.to_string(),
        };
        let (status, page) = app.get(&url).await;
        assert_eq!(status, 200, "{page}");
        items.extend(page["items"].as_array().unwrap().iter().cloned());
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => return items,
        }
    }
}

/// The fields of an episode or evaluation that do not depend on the clock.
pub(crate) fn without_time(mut items: Vec<Value>) -> Vec<Value> {
    for item in &mut items {
        let object = item.as_object_mut().unwrap();
        object.remove("time");
        object.remove("wall_s");
    }
    items
}

pub(crate) async fn wait_status(app: &TestApp, id: &str, status: &str) -> Value {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(120);
    let mut events =
        tokio_tungstenite::connect_async(format!("{}/v1/agents/{id}/stream", app.ws_base))
            .await
            .unwrap()
            .0;
    loop {
        let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
        if agent["status"] == status {
            return agent;
        }
        // Wait for the next event rather than polling on a timer.
        tokio::time::timeout_at(deadline, events.next())
            .await
            .unwrap_or_else(|_| panic!("agent {id} never became {status}: {agent}"));
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_remote_cartpole_trains_evaluates_and_rolls_out_exactly_as_the_embedded_one() {
    let app = spawn_app().await;
    let embedded = app
        .create(json!({"preset": "cartpole-tm", "config": cartpole_config(11)}))
        .await;
    let remote = create_remote(&app, 11, 30_000).await;
    let job = json!({"steps": 3000, "eval_every": 10, "eval_episodes": 3});
    let (status, body) = app
        .post(&format!("/v1/agents/{embedded}/train"), job.clone())
        .await;
    assert_eq!(status, 202, "{body}");
    let mut ws = connect(&app, &remote).await;
    let (status, body) = app.post(&format!("/v1/agents/{remote}/train"), job).await;
    assert_eq!(status, 202, "{body}");
    let mut client = CartPoleClient::default();
    let statuses = client.serve(&mut ws, "finished", None).await;
    assert!(statuses.iter().any(|s| s["status"] == "training"));
    wait_status(&app, &embedded, "finished").await;

    let episodes = |id: String| {
        let app = &app;
        async move { without_time(all_pages(app, &format!("/v1/agents/{id}/episodes")).await) }
    };
    let (embedded_episodes, remote_episodes) = (
        episodes(embedded.clone()).await,
        episodes(remote.clone()).await,
    );
    assert!(embedded_episodes.len() > 20, "{}", embedded_episodes.len());
    assert_eq!(embedded_episodes, remote_episodes);
    let recorded_steps: u64 = remote_episodes
        .iter()
        .map(|e| e["steps"].as_u64().unwrap())
        .sum();
    assert_eq!(
        client.actions.len(),
        3000,
        "every training step went through the client"
    );
    assert!(recorded_steps <= 3000);
    let evaluations = |id: String| {
        let app = &app;
        async move { without_time(all_pages(app, &format!("/v1/agents/{id}/evaluations")).await) }
    };
    let embedded_evaluations = evaluations(embedded.clone()).await;
    assert!(embedded_evaluations.len() >= 2);
    assert_eq!(embedded_evaluations, evaluations(remote.clone()).await);

    // Greedy work runs through the connected client while it serves in the background.
    let server = tokio::spawn(async move {
        client.serve(&mut ws, "never", None).await;
    });
    for path in ["rollout?seed=77", "rollout?seed=78"] {
        let (a, one) = app.get(&format!("/v1/agents/{embedded}/{path}")).await;
        let (b, other) = app.get(&format!("/v1/agents/{remote}/{path}")).await;
        assert_eq!((a, b), (200, 200), "{one} {other}");
        let actions = |r: &Value| -> Vec<Value> {
            r["frames"]
                .as_array()
                .unwrap()
                .iter()
                .map(|f| f["action"].clone())
                .collect()
        };
        assert!(!actions(&one).is_empty());
        assert_eq!(actions(&one), actions(&other));
        assert_eq!(one["return"], other["return"]);
    }
    let body = json!({"episodes": 5, "seed": 4242});
    let (_, one) = app
        .post(&format!("/v1/agents/{embedded}/evaluate"), body.clone())
        .await;
    let (status, other) = app
        .post(&format!("/v1/agents/{remote}/evaluate"), body)
        .await;
    assert_eq!(status, 200, "{other}");
    assert_eq!(one["returns"], other["returns"]);
    let observation = json!({"observation": [0.01, -0.2, 0.03, 0.4]});
    let (_, one) = app
        .post(&format!("/v1/agents/{embedded}/act"), observation.clone())
        .await;
    let (_, other) = app
        .post(&format!("/v1/agents/{remote}/act"), observation)
        .await;
    assert_eq!(one["q_values"], other["q_values"]);
    server.abort();
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn with_overlapped_steps_a_remote_agent_still_trains_exactly_as_the_embedded_one() {
    let app = spawn_app().await;
    let overlapped = |mut config: Value| {
        config["training"]["overlap_env_step"] = json!(true);
        config
    };
    let embedded = app
        .create(json!({"preset": "cartpole-tm", "config": overlapped(cartpole_config(5))}))
        .await;
    let serial = app
        .create(json!({"preset": "cartpole-tm", "config": cartpole_config(5)}))
        .await;
    let remote = create_remote_with(&app, overlapped(cartpole_config(5)), 30_000).await;
    let job = json!({"steps": 2000});
    for id in [&embedded, &serial] {
        let (status, body) = app
            .post(&format!("/v1/agents/{id}/train"), job.clone())
            .await;
        assert_eq!(status, 202, "{body}");
    }
    let mut ws = connect(&app, &remote).await;
    let (status, body) = app.post(&format!("/v1/agents/{remote}/train"), job).await;
    assert_eq!(status, 202, "{body}");
    let mut client = CartPoleClient::default();
    client.serve(&mut ws, "finished", None).await;
    assert_eq!(client.actions.len(), 2000);
    wait_status(&app, &embedded, "finished").await;
    wait_status(&app, &serial, "finished").await;
    let episodes = |id: String| {
        let app = &app;
        async move { without_time(all_pages(app, &format!("/v1/agents/{id}/episodes")).await) }
    };
    let overlapped_episodes = episodes(embedded.clone()).await;
    assert!(overlapped_episodes.len() > 10);
    assert_eq!(overlapped_episodes, episodes(remote.clone()).await);
    // Training before the step is another learner: its episodes part from the serial one's.
    assert_ne!(overlapped_episodes, episodes(serial.clone()).await);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_a_client_episodes_are_refused_and_a_second_client_is_refused() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 3, 30_000).await;
    for (method, path) in [("POST", "evaluate"), ("GET", "rollout")] {
        let url = format!("/v1/agents/{remote}/{path}");
        let (status, body) = if method == "POST" {
            app.post(&url, json!({"episodes": 2})).await
        } else {
            app.get(&url).await
        };
        assert_eq!(status, 409, "{body}");
        assert_eq!(body["error"]["code"], "no_environment", "{body}");
    }
    // act needs no environment.
    let (status, body) = app
        .post(
            &format!("/v1/agents/{remote}/act"),
            json!({"observation": [0.0, 0.0, 0.0, 0.0]}),
        )
        .await;
    assert_eq!(status, 200, "{body}");
    let _first = connect(&app, &remote).await;
    let path = format!("/v1/agents/{remote}/env");
    assert_eq!(
        refusal(&app, &path).await,
        (409, json!("environment_connected")),
        "a second client"
    );
    let embedded = app
        .create(json!({"preset": "cartpole-tm", "config": cartpole_config(3)}))
        .await;
    let path = format!("/v1/agents/{embedded}/env");
    assert_eq!(
        refusal(&app, &path).await,
        (409, json!("not_remote")),
        "an embedded agent takes no client"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lost_client_pauses_the_agent_without_recording_its_episode_and_a_new_one_resumes() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 5, 30_000).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/train"), json!({"steps": 600}))
        .await;
    let mut client = CartPoleClient::default();
    // 150 steps in, mid-episode (or at a reset), the client goes away.
    client.serve(&mut ws, "never", Some(150)).await;
    drop(ws);
    let agent = wait_status(&app, &remote, "paused").await;
    let reason = agent["reason"].as_str().unwrap();
    assert!(reason.contains("environment lost"), "{reason}");
    assert_eq!(agent["reason_code"], "environment_lost");
    let episodes = all_pages(&app, &format!("/v1/agents/{remote}/episodes")).await;
    let recorded: u64 = episodes.iter().map(|e| e["steps"].as_u64().unwrap()).sum();
    assert!(
        recorded < 150,
        "only finished episodes are recorded: {recorded} of 150 steps"
    );
    assert_eq!(
        agent["progress"]["episodes"].as_u64().unwrap(),
        episodes.len() as u64
    );
    // Training it again is refused with a word on how to go on.
    let (status, refusal) = app
        .post(&format!("/v1/agents/{remote}/train"), json!({"steps": 10}))
        .await;
    assert_eq!(status, 409, "{refusal}");
    let message = refusal["error"]["message"].as_str().unwrap();
    assert!(
        message.contains("resume") && message.contains("agent.resume(env)"),
        "{message}"
    );

    let mut ws = connect(&app, &remote).await;
    let (status, body) = app
        .post(&format!("/v1/agents/{remote}/resume"), json!({}))
        .await;
    assert_eq!(status, 202, "{body}");
    let mut client = CartPoleClient::default();
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["status"], "finished", "{agent}");
    assert!(agent["progress"]["steps"].as_u64().unwrap() >= 600);
    app.stop().await;
}

/// Starts a `steps` training job on agent `id` through a new connection and a new client (as each
/// `agent.train(env, ...)` of the Python client is), serves it to the end, and closes the connection;
/// returns the first request the job sent.
async fn train_on_a_new_connection(app: &TestApp, id: &str, steps: u64) -> Value {
    let mut ws = connect(app, id).await;
    let (status, body) = app
        .post(&format!("/v1/agents/{id}/train"), json!({"steps": steps}))
        .await;
    assert_eq!(status, 202, "{body}");
    let first = loop {
        let frame = next_json(&mut ws).await;
        if frame["type"] != "status" {
            break frame;
        }
    };
    let mut client = CartPoleClient::default();
    let answer = client.answer(&first);
    send(&mut ws, answer).await;
    client.serve(&mut ws, "finished", None).await;
    first
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_job_on_a_new_connection_starts_with_a_reset_and_spends_its_whole_budget() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 8, 30_000).await;
    // 333 steps end mid-episode (CartPole episodes of a new agent last tens of steps).
    let first = train_on_a_new_connection(&app, &remote, 333).await;
    assert_eq!(
        (first["type"].as_str(), first["seed"].as_u64()),
        (Some("reset"), Some(8))
    );
    let episodes = all_pages(&app, &format!("/v1/agents/{remote}/episodes")).await;
    let recorded: u64 = episodes.iter().map(|e| e["steps"].as_u64().unwrap()).sum();
    assert!(recorded < 333, "the first job ends mid-episode: {recorded}");

    // An evaluation on a connection of its own between the two jobs.
    let mut ws = connect(&app, &remote).await;
    let mut client = CartPoleClient::default();
    let server = tokio::spawn(async move {
        client.serve(&mut ws, "never", None).await;
    });
    let (status, body) = app
        .post(
            &format!("/v1/agents/{remote}/evaluate"),
            json!({"episodes": 2}),
        )
        .await;
    assert_eq!(status, 200, "{body}");
    server.abort();
    let _ = server.await;

    // A fresh client never saw the unfinished episode: the job resets it first, and spends its budget.
    let first = train_on_a_new_connection(&app, &remote, 333).await;
    assert_eq!(first["type"], "reset", "{first}");
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["status"], "finished", "{agent}");
    assert_eq!(agent["progress"]["steps"], 666, "{agent}");
    let after = all_pages(&app, &format!("/v1/agents/{remote}/episodes")).await;
    let recorded_after: u64 = after.iter().map(|e| e["steps"].as_u64().unwrap()).sum();
    assert!(
        after.len() > episodes.len() && recorded_after < 666,
        "{recorded_after}"
    );
    assert_eq!(
        agent["progress"]["episodes"].as_u64().unwrap(),
        after.len() as u64
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_client_times_out_and_pauses_the_agent() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 6, 300).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/train"), json!({"steps": 100}))
        .await;
    // Never answer: the first request times out and the server says so.
    loop {
        let frame = next_json(&mut ws).await;
        if frame["type"] == "error" {
            assert_eq!(frame["code"], "timeout", "{frame}");
            break;
        }
    }
    let agent = wait_status(&app, &remote, "paused").await;
    assert!(
        agent["reason"].as_str().unwrap().contains("did not answer"),
        "{agent}"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_frames_get_error_frames_and_a_valid_answer_still_counts() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 8, 30_000).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/train"), json!({"steps": 50}))
        .await;
    let mut request = next_json(&mut ws).await;
    while request["type"] != "reset" {
        request = next_json(&mut ws).await;
    }
    let id = request["id"].clone();
    let wrong = [
        (Value::String("not json".into()), "invalid_json"),
        (json!({"type": "teleport"}), "unknown_message"),
        (
            json!({"type": "reset_result", "observation": [0.0]}),
            "invalid_frame",
        ),
        (
            json!({"type": "reset_result", "id": id, "env": 0, "observation": [0.0, 0.0]}),
            "invalid_observation",
        ),
        (
            json!({"type": "reset_result", "id": id, "env": 0, "observation": [0.0, 1e39, 0.0, 0.0]}),
            "invalid_observation",
        ),
        (
            json!({"type": "step_result", "id": id, "env": 0, "observation": [0.0, 0.0, 0.0, 0.0],
                "reward": 1.0, "terminated": false, "truncated": false}),
            "unexpected_reply",
        ),
        (
            json!({"type": "reset_result", "id": 999_999, "env": 0, "observation": [0.0, 0.0, 0.0, 0.0]}),
            "unexpected_reply",
        ),
    ];
    for (frame, code) in wrong {
        let text = match &frame {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        ws.send(Message::Text(text.into())).await.unwrap();
        let error = loop {
            let reply = next_json(&mut ws).await;
            if reply["type"] == "error" {
                break reply;
            }
        };
        assert_eq!(error["code"], code, "{frame} -> {error}");
        assert_eq!(error["id"], id, "the reset still waits: {error}");
    }
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["progress"]["steps"], 0, "nothing was taken: {agent}");
    let mut client = CartPoleClient::default();
    let answer = client.answer(&request);
    send(&mut ws, answer).await;
    let step = loop {
        let frame = next_json(&mut ws).await;
        if frame["type"] == "step" {
            break frame;
        }
    };
    // A step's answer without its outcome is malformed, not a reward of 0.
    let outcomeless = json!({"type": "step_result", "id": step["id"], "env": 0,
                             "observation": [0.0, 0.0, 0.0, 0.0], "terminated": false});
    send(&mut ws, outcomeless).await;
    let error = next_json(&mut ws).await;
    assert_eq!(error["code"], "invalid_frame", "{error}");
    let answer = client.answer(&step);
    send(&mut ws, answer).await;
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["progress"]["steps"], 50, "{agent}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_a_restart_a_remote_agent_is_paused_and_a_reconnected_client_resumes_it() {
    let dir = crate::support::TempDir::new("remote-restart");
    let options = clausal::hub::HubOptions {
        checkpoint_every: 1,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    };
    let (app, store) = crate::support::spawn_persistent_app(&dir.0, options.clone()).await;
    let remote = create_remote(&app, 9, 30_000).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/train"), json!({"steps": 800}))
        .await;
    let mut client = CartPoleClient::default();
    // Mid-job the server shuts down: the client's connection closes with it.
    client.serve(&mut ws, "never", Some(300)).await;
    app.stop().await;
    store.close();
    drop(store);
    let (app, _store) = crate::support::spawn_persistent_app(&dir.0, options).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["status"], "paused", "{agent}");
    assert_eq!(
        agent["config"]["remote"]["actions"],
        json!(["push_left", "push_right"])
    );
    let before = all_pages(&app, &format!("/v1/agents/{remote}/episodes"))
        .await
        .len();
    let (status, body) = app
        .post(&format!("/v1/agents/{remote}/resume"), json!({}))
        .await;
    // Without a client the job cannot take a step: it pauses again, saying why.
    assert_eq!(status, 202, "{body}");
    paused_for_want_of_a_client(&app, &remote).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/resume"), json!({}))
        .await;
    let mut client = CartPoleClient::default();
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert!(
        agent["progress"]["steps"].as_u64().unwrap() >= 800,
        "{agent}"
    );
    let after = all_pages(&app, &format!("/v1/agents/{remote}/episodes"))
        .await
        .len();
    assert!(
        after > before,
        "training went on: {before} -> {after} episodes"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_quantile_encoder_of_an_unbounded_remote_environment_is_fitted_through_the_client() {
    let app = spawn_app().await;
    let mut decl = cartpole_decl(&app, 30_000).await;
    for feature in decl["observations"].as_array_mut().unwrap() {
        feature["low"] = Value::Null;
        feature["high"] = Value::Null;
    }
    let mut config = cartpole_config(9);
    config["approximator"]["encoder"] =
        json!({"kind": "quantile_thermometer", "bins": 16, "warmup_steps": 300, "ranges": null});
    config["env"] = json!("my-cartpole");
    config["remote"] = decl.clone();
    // With the default ranges the unbounded features are refused, naming one.
    let mut bounded = config.clone();
    bounded["approximator"]["encoder"] = json!({"kind": "thermometer", "bins": 16});
    let (status, body) = app
        .post(
            "/v1/agents",
            json!({"preset": "cartpole-tm", "config": bounded}),
        )
        .await;
    assert_eq!(status, 422, "{body}");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("cart_position"),
        "{body}"
    );
    let id = app
        .create(json!({"preset": "cartpole-tm", "config": config}))
        .await;
    let mut ws = connect(&app, &id).await;
    app.post(&format!("/v1/agents/{id}/train"), json!({"steps": 400}))
        .await;
    // The first requests are the warm-up's: greedy slot 1, from seed + 7777.
    let first = next_json(&mut ws).await;
    let first = if first["type"] == "status" {
        let mut next = next_json(&mut ws).await;
        while next["type"] == "status" {
            next = next_json(&mut ws).await;
        }
        next
    } else {
        first
    };
    assert_eq!(
        (
            first["type"].as_str(),
            first["env"].as_u64(),
            first["seed"].as_u64()
        ),
        (Some("reset"), Some(1), Some(9 + 7777)),
        "{first}"
    );
    let mut client = CartPoleClient::default();
    let answer = client.answer(&first);
    send(&mut ws, answer).await;
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["progress"]["steps"], 400, "{agent}");
    // Fitted through the client, the encoder is the one the embedded CartPole fits: the two agents
    // then train alike, episode for episode.
    let mut embedded = config.clone();
    embedded["env"] = json!("CartPole-v1");
    embedded["remote"] = Value::Null;
    let embedded = app
        .create(json!({"preset": "cartpole-tm", "config": embedded}))
        .await;
    app.post(
        &format!("/v1/agents/{embedded}/train"),
        json!({"steps": 400}),
    )
    .await;
    wait_status(&app, &embedded, "finished").await;
    let episodes = |id: String| {
        let app = &app;
        async move { without_time(all_pages(app, &format!("/v1/agents/{id}/episodes")).await) }
    };
    let remote_episodes = episodes(id.clone()).await;
    assert!(remote_episodes.len() > 3, "{remote_episodes:?}");
    assert_eq!(remote_episodes, episodes(embedded).await);
    let (status, clauses) = app.get(&format!("/v1/agents/{id}/clauses?limit=3")).await;
    assert_eq!(status, 200, "{clauses}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_remote_agent_exports_and_imports_like_any_other_and_takes_a_client_again() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 12, 30_000).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/train"), json!({"steps": 300}))
        .await;
    CartPoleClient::default()
        .serve(&mut ws, "finished", None)
        .await;
    drop(ws);
    let export = app
        .http
        .get(format!("{}/v1/agents/{remote}/export", app.base))
        .send()
        .await
        .unwrap()
        .bytes()
        .await
        .unwrap();
    let imported = app
        .http
        .post(format!("{}/v1/agents/import", app.base))
        .header("content-type", "application/json")
        .body(export)
        .send()
        .await
        .unwrap();
    assert_eq!(imported.status().as_u16(), 201);
    let imported: Value = imported.json().await.unwrap();
    let id = imported["id"].as_str().unwrap().to_string();
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["remote"]["connected"], false, "{agent}");
    assert_eq!(
        agent["config"]["remote"]["observations"][0]["name"],
        "cart_position"
    );
    let (status, body) = app
        .post(&format!("/v1/agents/{id}/evaluate"), json!({"episodes": 2}))
        .await;
    assert_eq!(
        (status, body["error"]["code"].clone()),
        (409, json!("no_environment"))
    );
    let mut ws = connect(&app, &id).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["remote"]["connected"], true, "{agent}");
    app.post(&format!("/v1/agents/{id}/train"), json!({"steps": 100}))
        .await;
    CartPoleClient::default()
        .serve(&mut ws, "finished", None)
        .await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert!(
        agent["progress"]["steps"].as_u64().unwrap() >= 400,
        "{agent}"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_started_before_any_client_still_resets_its_first_episode_with_the_agents_seed() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 13, 30_000).await;
    app.post(&format!("/v1/agents/{remote}/train"), json!({"steps": 50}))
        .await;
    paused_for_want_of_a_client(&app, &remote).await;
    let mut ws = connect(&app, &remote).await;
    app.post(&format!("/v1/agents/{remote}/resume"), json!({}))
        .await;
    let mut first = next_json(&mut ws).await;
    while first["type"] != "reset" {
        first = next_json(&mut ws).await;
    }
    // The failed start took no step: the first episode is the one an uninterrupted job starts.
    assert_eq!(
        (first["env"].as_u64(), first["seed"].as_u64()),
        (Some(0), Some(13)),
        "{first}"
    );
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_preset_takes_the_embedded_ranges_of_a_remote_environment_of_its_id_and_shape() {
    let app = spawn_app().await;
    // Gymnasium's CartPole-v1 as the Python client declares it: its velocities unbounded.
    let mut decl = cartpole_decl(&app, 30_000).await;
    for feature in [1, 3] {
        decl["observations"][feature]["low"] = Value::Null;
        decl["observations"][feature]["high"] = Value::Null;
    }
    let body = json!({"preset": "cartpole-tm", "config": {"env": "CartPole-v1", "remote": decl}});
    let (status, agent) = app.post("/v1/agents", body).await;
    assert_eq!(status, 201, "{agent}");
    let ranges = &agent["config"]["approximator"]["encoder"]["ranges"];
    assert_eq!(ranges, &json!({"embedded": "CartPole-v1"}), "{agent}");
    // Another id, or the id with another shape, keeps the declared bounds, so unbounded ones refuse.
    let mut renamed = decl.clone();
    renamed["observations"][0]["name"] = json!("cart_x");
    for (env, decl) in [("MyCartPole-v0", decl.clone()), ("Acrobot-v1", decl)] {
        let body = json!({"preset": "cartpole-tm", "config": {"env": env, "remote": decl}});
        let (status, refusal) = app.post("/v1/agents", body).await;
        assert_eq!(status, 422, "{env}: {refusal}");
        assert!(
            refusal["error"]["message"]
                .as_str()
                .unwrap()
                .contains("unbounded"),
            "{refusal}"
        );
    }
    let (_, page) = app.get("/v1/agents").await;
    assert_eq!(page["items"].as_array().unwrap().len(), 1, "{page}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_solved_threshold_that_the_step_limit_and_reward_cannot_reach_is_refused() {
    let app = spawn_app().await;
    let mut decl = cartpole_decl(&app, 30_000).await;
    decl["max_episode_steps"] = json!(200);
    let body =
        json!({"preset": "cartpole-tm", "config": {"env": "CartPole-v1", "remote": decl.clone()}});
    let (status, refusal) = app.post("/v1/agents", body).await;
    assert_eq!(status, 422, "{refusal}");
    let field = refusal["error"]["field"].as_str().unwrap_or_default();
    assert!(field.ends_with("remote.solved_threshold"), "{refusal}");
    assert!(
        refusal["error"]["message"]
            .as_str()
            .unwrap()
            .contains("at most 200"),
        "{refusal}"
    );
    decl["solved_threshold"] = json!(195);
    let body = json!({"preset": "cartpole-tm", "config": {"env": "CartPole-v1", "remote": decl}});
    let (status, agent) = app.post("/v1/agents", body).await;
    assert_eq!(status, 201, "{agent}");
    app.stop().await;
}

/// The next event of `kind` on an agent's event stream.
async fn next_event(events: &mut Ws, kind: &str) -> Value {
    loop {
        let event = next_json(events).await;
        if event["type"] == kind {
            return event;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_agent_view_shows_the_declaration_and_the_stream_tells_when_a_client_comes_and_goes() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 3, 30_000).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(
        agent["remote"],
        json!({"connected": false, "env": "CartPole-v1",
               "observations": ["cart_position", "cart_velocity", "pole_angle", "pole_angular_velocity"],
               "actions": ["push_left", "push_right"], "max_episode_steps": 500, "solved_threshold": 475.0}),
        "{agent}"
    );
    let (mut events, _) =
        tokio_tungstenite::connect_async(format!("{}/v1/agents/{remote}/stream", app.ws_base))
            .await
            .unwrap();
    let ws = connect(&app, &remote).await;
    let event = next_event(&mut events, "remote").await;
    assert_eq!(
        (event["agent"].as_str(), &event["connected"]),
        (Some(remote.as_str()), &json!(true))
    );
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["remote"]["connected"], true, "{agent}");
    drop(ws);
    let event = next_event(&mut events, "remote").await;
    assert_eq!(event["connected"], false, "{event}");
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["remote"]["connected"], false, "{agent}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_evaluation_sends_a_step_to_each_of_its_lanes_before_it_waits_for_any() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 4, 30_000).await;
    let mut ws = connect(&app, &remote).await;
    let request = app
        .http
        .post(format!("{}/v1/agents/{remote}/evaluate", app.base))
        .json(&json!({"episodes": 3, "seed": 9}));
    let evaluation = tokio::spawn(async move { request.send().await.unwrap().status() });
    // Each lane resets in turn; then a step comes for every lane before any step is answered.
    let mut client = CartPoleClient::default();
    for _ in 0..3 {
        let reset = next_json(&mut ws).await;
        assert_eq!(reset["type"], "reset", "{reset}");
        let answer = client.answer(&reset);
        send(&mut ws, answer).await;
    }
    let mut waiting = Vec::new();
    for _ in 0..3 {
        waiting.push(next_json(&mut ws).await);
    }
    let slots: Vec<u64> = waiting.iter().map(|s| s["env"].as_u64().unwrap()).collect();
    assert!(waiting.iter().all(|s| s["type"] == "step"), "{waiting:?}");
    assert_eq!(slots, [2, 3, 4], "one lane per slot from 2");
    for step in &waiting {
        let answer = client.answer(step);
        send(&mut ws, answer).await;
    }
    let served = tokio::spawn(async move { client.serve(&mut ws, "never", None).await });
    assert_eq!(evaluation.await.unwrap().as_u16(), 200);
    served.abort();
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn on_protocol_2_an_evaluation_steps_its_lanes_in_one_batch_and_plays_as_on_protocol_1() {
    let app = spawn_app().await;
    let remote = create_remote(&app, 4, 30_000).await;
    let body = json!({"episodes": 6, "seed": 31});
    let evaluate = |body: Value| {
        let request = app
            .http
            .post(format!("{}/v1/agents/{remote}/evaluate", app.base))
            .json(&body);
        tokio::spawn(async move {
            let response = request.send().await.unwrap();
            let status = response.status().as_u16();
            (status, response.json::<Value>().await.unwrap())
        })
    };
    // The agent's events say when the first client is gone, so the second connects after it.
    let (mut events, _) =
        tokio_tungstenite::connect_async(format!("{}/v1/agents/{remote}/stream", app.ws_base))
            .await
            .unwrap();
    // Protocol 1: every call a frame of its own.
    let mut ws = connect(&app, &remote).await;
    let one = evaluate(body.clone());
    let served = tokio::spawn(async move {
        let mut client = CartPoleClient::default();
        client.serve(&mut ws, "never", None).await;
    });
    let (status, one) = one.await.unwrap();
    assert_eq!(status, 200, "{one}");
    served.abort();
    let _ = served.await;
    while next_event(&mut events, "remote").await["connected"] != false {}

    let mut ws = connect_speaking(&app, &remote, 2).await;
    let two = evaluate(body);
    let mut client = CartPoleClient::default();
    let mut request = next_json(&mut ws).await;
    while request["type"] == "reset" {
        let answer = client.answer(&request);
        send(&mut ws, answer).await;
        request = next_json(&mut ws).await;
    }
    // The lanes step in two halves, each half's steps in one frame, both sent before any answer.
    let first = request;
    let second = next_json(&mut ws).await;
    let calls = |batch: &Value| batch["calls"].as_array().unwrap().clone();
    for batch in [&first, &second] {
        assert_eq!(
            batch["type"], "batch",
            "a half's steps come as one frame: {batch}"
        );
        assert!(calls(batch).iter().all(|c| c["type"] == "step"), "{batch}");
    }
    let slots: Vec<u64> = [calls(&first), calls(&second)]
        .concat()
        .iter()
        .map(|c| c["env"].as_u64().unwrap())
        .collect();
    assert_eq!(slots, [2, 3, 4, 5, 6, 7], "a step for every lane");
    // One refused result in a batch gets its error; the others are taken.
    let first = calls(&first);
    let mut results: Vec<Value> = first.iter().map(|c| client.answer(c)).collect();
    let good_first = results[0].clone();
    results[0]["observation"] = json!([0.0]);
    send(&mut ws, json!({"type": "batch_result", "results": results})).await;
    let error = next_json(&mut ws).await;
    assert_eq!(error["type"], "error", "{error}");
    assert_eq!(error["code"], "invalid_observation", "{error}");
    assert_eq!(
        error["id"], first[0]["id"],
        "the refused step still waits: {error}"
    );
    send(
        &mut ws,
        json!({"type": "batch_result", "results": [good_first]}),
    )
    .await;
    let results: Vec<Value> = calls(&second).iter().map(|c| client.answer(c)).collect();
    send(&mut ws, json!({"type": "batch_result", "results": results})).await;
    let served = tokio::spawn(async move { client.serve(&mut ws, "never", None).await });
    let (status, two) = two.await.unwrap();
    assert_eq!(status, 200, "{two}");
    assert_eq!(one["returns"], two["returns"]);
    served.abort();

    // A protocol newer than the server's (3) is refused.
    let (status, code) = refusal(&app, &format!("/v1/agents/{remote}/env?protocol=4")).await;
    assert_eq!((status, code), (400, json!("bad_request")));
    app.stop().await;
}
