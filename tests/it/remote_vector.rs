//! Remote vector environments (protocol 3): a client stepping a vector of Clausal's own CartPoles
//! on the training slot, one `vector_step` frame per vector step, trains exactly as the embedded
//! agent with `training.envs` K; a `next_step` vector spends the step after an episode on no
//! transition; old protocols, bad autoreset modes and malformed vector answers are refused, and a
//! client lost mid-vector loses only the episodes under way.

use serde_json::{Value, json};

use crate::remote::{
    CartPoleClient, Ws, all_pages, cartpole_config, create_remote_with, next_json, refusal, send,
    wait_status, without_time,
};
use crate::support::{TestApp, spawn_app};

const WIDTH: u64 = 3;

/// A cartpole-tm patch with `WIDTH` sub-environments.
fn vector_config(seed: u64) -> Value {
    let mut config = cartpole_config(seed);
    config["training"]["envs"] = json!(WIDTH);
    config
}

/// Connects to agent `id`'s environment socket on protocol 3 with `autoreset`; checks the hello.
async fn connect_vector(app: &TestApp, id: &str, autoreset: &str) -> Ws {
    let url = format!(
        "{}/v1/agents/{id}/env?protocol=3&autoreset={autoreset}",
        app.ws_base
    );
    let (mut ws, _) = tokio_tungstenite::connect_async(url).await.unwrap();
    let hello = next_json(&mut ws).await;
    assert_eq!(
        (&hello["type"], &hello["protocol"], &hello["envs"]),
        (&json!("hello"), &json!(3), &json!(WIDTH)),
        "{hello}"
    );
    ws
}

async fn start(app: &TestApp, id: &str, job: Value) {
    let (status, body) = app.post(&format!("/v1/agents/{id}/train"), job).await;
    assert_eq!(status, 202, "{body}");
}

async fn episodes(app: &TestApp, id: &str) -> Vec<Value> {
    without_time(all_pages(app, &format!("/v1/agents/{id}/episodes")).await)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_same_step_remote_vector_trains_and_evaluates_exactly_as_the_embedded_vector() {
    let app = spawn_app().await;
    let embedded = app
        .create(json!({"preset": "cartpole-tm", "config": vector_config(31)}))
        .await;
    let remote = create_remote_with(&app, vector_config(31), 30_000).await;
    let job = json!({"steps": 1500, "eval_every": 10, "eval_episodes": 2});
    start(&app, &embedded, job.clone()).await;
    let mut ws = connect_vector(&app, &remote, "same_step").await;
    start(&app, &remote, job).await;
    let mut client = CartPoleClient::default();
    client.serve(&mut ws, "finished", None).await;
    wait_status(&app, &embedded, "finished").await;
    let embedded_episodes = episodes(&app, &embedded).await;
    assert!(embedded_episodes.len() > 20);
    assert_eq!(embedded_episodes, episodes(&app, &remote).await);
    assert_eq!(
        client.actions.len(),
        1500,
        "every training step went through"
    );
    let evaluations = |id: String| {
        let app = &app;
        async move { without_time(all_pages(app, &format!("/v1/agents/{id}/evaluations")).await) }
    };
    let embedded_evaluations = evaluations(embedded.clone()).await;
    assert!(!embedded_evaluations.is_empty());
    assert_eq!(embedded_evaluations, evaluations(remote.clone()).await);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_next_step_vector_spends_the_step_after_an_episode_on_its_reset() {
    let app = spawn_app().await;
    let remote = create_remote_with(&app, vector_config(32), 30_000).await;
    let mut ws = connect_vector(&app, &remote, "next_step").await;
    start(&app, &remote, json!({"steps": 1200})).await;
    let mut client = CartPoleClient::default();
    client.next_step = true;
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["progress"]["steps"], 1200, "{agent}");
    assert_eq!(
        client.sub_steps, 1200,
        "a step per sub-environment per vector step"
    );
    let episodes = episodes(&app, &remote).await;
    assert!(episodes.len() > 10);
    // No episode took an autoreset step for one of its own (it would reward 0).
    assert!(
        episodes
            .iter()
            .all(|e| e["return"].as_f64() == e["steps"].as_f64())
    );
    for sub in 0..WIDTH {
        let mine: Vec<&Value> = episodes.iter().filter(|e| e["sub_env"] == sub).collect();
        let stepped: u64 = mine.iter().map(|e| e["steps"].as_u64().unwrap()).sum();
        // Each ended episode but the last is followed by its reset step, within 400 steps.
        assert!(
            stepped + mine.len() as u64 - 1 <= 1200 / WIDTH,
            "{sub}: {stepped}"
        );
    }
    // The reset steps' actions are not the agent's: the client saw fewer actions than steps.
    assert!(client.actions.len() < 1200);
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_vector_agent_refuses_old_protocols_and_unknown_autoreset_modes() {
    let app = spawn_app().await;
    let remote = create_remote_with(&app, vector_config(33), 30_000).await;
    for query in ["", "?protocol=2", "?protocol=3&autoreset=sometimes"] {
        let path = format!("/v1/agents/{remote}/env{query}");
        assert_eq!(
            refusal(&app, &path).await,
            (400, json!("bad_request")),
            "{query}"
        );
    }
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["remote"]["connected"], false, "{agent}");
    app.stop().await;
}

/// Sends `frame` and returns the error frame it gets.
async fn refused(ws: &mut Ws, frame: Value) -> Value {
    send(ws, frame).await;
    loop {
        let reply = next_json(ws).await;
        if reply["type"] == "error" {
            return reply;
        }
    }
}

/// The next request that is not a status frame.
async fn next_request(ws: &mut Ws) -> Value {
    loop {
        let frame = next_json(ws).await;
        if frame["type"] != "status" {
            return frame;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_vector_answers_get_error_frames_and_a_valid_one_still_counts() {
    let app = spawn_app().await;
    let remote = create_remote_with(&app, vector_config(34), 30_000).await;
    let mut ws = connect_vector(&app, &remote, "same_step").await;
    start(&app, &remote, json!({"steps": 30})).await;
    let reset = next_request(&mut ws).await;
    assert_eq!(reset["type"], "vector_reset", "{reset}");
    assert_eq!(reset["mask"], json!([true, true, true]));
    assert_eq!(
        reset["seeds"],
        json!([34, 35, 36]),
        "seeded as Gymnasium seeds a vector"
    );
    let id = reset["id"].clone();
    let obs = json!([0.0, 0.0, 0.0, 0.0]);
    let short = refused(
        &mut ws,
        json!({"type": "vector_reset_result", "id": id, "env": 0, "observations": [obs, obs]}),
    )
    .await;
    assert_eq!(short["code"], "invalid_observation", "{short}");
    assert!(
        short["message"].as_str().unwrap().contains("3 entries"),
        "{short}"
    );
    let wrong = refused(
        &mut ws,
        json!({"type": "vector_step_result", "id": id, "env": 0, "observations": [obs, obs, obs],
               "rewards": [1, 1, 1], "terminated": [false, false, false],
               "truncated": [false, false, false]}),
    )
    .await;
    assert_eq!(wrong["code"], "unexpected_reply", "{wrong}");
    let mut client = CartPoleClient::default();
    send(&mut ws, client.answer(&reset)).await;

    let step = next_request(&mut ws).await;
    assert_eq!(step["type"], "vector_step", "{step}");
    assert_eq!(step["actions"].as_array().unwrap().len(), WIDTH as usize);
    let id = step["id"].clone();
    let rewards = refused(
        &mut ws,
        json!({"type": "vector_step_result", "id": id, "env": 0, "observations": [obs, obs, obs],
               "rewards": [1, 1], "terminated": [false, false, false],
               "truncated": [false, false, false]}),
    )
    .await;
    assert!(
        rewards["message"].as_str().unwrap().contains("rewards"),
        "{rewards}"
    );
    let no_final = refused(
        &mut ws,
        json!({"type": "vector_step_result", "id": id, "env": 0, "observations": [obs, obs, obs],
               "final_observations": [null, null, null],
               "rewards": [1, 1, 1], "terminated": [false, true, false],
               "truncated": [false, false, false]}),
    )
    .await;
    assert!(
        no_final["message"]
            .as_str()
            .unwrap()
            .contains("final_observations[1]"),
        "{no_final}"
    );
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["progress"]["steps"], 0, "nothing was taken: {agent}");
    send(&mut ws, client.answer(&step)).await;
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["progress"]["steps"], 30, "{agent}");
    app.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_vector_lost_mid_episode_keeps_its_finished_episodes_and_a_new_one_resumes() {
    let app = spawn_app().await;
    let remote = create_remote_with(&app, vector_config(35), 30_000).await;
    let mut ws = connect_vector(&app, &remote, "same_step").await;
    start(&app, &remote, json!({"steps": 900})).await;
    let mut client = CartPoleClient::default();
    client.serve(&mut ws, "never", Some(300)).await;
    drop(ws);
    let agent = wait_status(&app, &remote, "paused").await;
    assert_eq!(agent["reason_code"], "environment_lost", "{agent}");
    let kept = episodes(&app, &remote).await;
    assert_eq!(agent["progress"]["episodes"], kept.len() as u64);
    let recorded: u64 = kept.iter().map(|e| e["steps"].as_u64().unwrap()).sum();
    assert!(recorded < 300, "only finished episodes: {recorded}");

    let mut ws = connect_vector(&app, &remote, "same_step").await;
    let (status, body) = app
        .post(&format!("/v1/agents/{remote}/resume"), json!({}))
        .await;
    assert_eq!(status, 202, "{body}");
    let first = next_request(&mut ws).await;
    // Every episode under way is over: the new client starts them all.
    assert_eq!(first["type"], "vector_reset", "{first}");
    assert_eq!(first["mask"], json!([true, true, true]));
    // The new client's streams are not the ones the episodes ran on: the server seeds every one.
    let seeds = first["seeds"].as_array().unwrap();
    assert!(seeds.iter().all(Value::is_u64), "{first}");
    let mut client = CartPoleClient::default();
    send(&mut ws, client.answer(&first)).await;
    client.serve(&mut ws, "finished", None).await;
    let (_, agent) = app.get(&format!("/v1/agents/{remote}")).await;
    assert_eq!(agent["status"], "finished", "{agent}");
    assert_eq!(agent["progress"]["steps"], 900);
    let all = episodes(&app, &remote).await;
    assert_eq!(all[..kept.len()], kept[..]);
    assert!(all.len() > kept.len());
    app.stop().await;
}
