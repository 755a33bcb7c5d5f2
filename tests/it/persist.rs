//! Nothing is lost: restarts, crashes, export and import, and unusable data directories.

use std::process::Command;
use std::time::Duration;

use clausal::hub::HubOptions;
use clausal::rl::{AgentConfig, Trainer};
use serde_json::{Value, json};

use crate::support::{
    TempDir, TestApp, send_sigterm, small_agent, spawn_app, spawn_persistent_app,
};

fn options() -> HubOptions {
    HubOptions {
        workers: 1,
        checkpoint_every: 5,
        checkpoint_interval: Duration::ZERO,
        ..HubOptions::default()
    }
}

async fn history(app: &TestApp, id: &str) -> (Vec<Value>, Vec<Value>) {
    let (_, episodes) = app
        .get(&format!("/v1/agents/{id}/episodes?limit=1000"))
        .await;
    let (_, evaluations) = app
        .get(&format!("/v1/agents/{id}/evaluations?limit=1000"))
        .await;
    (
        episodes["items"].as_array().unwrap().clone(),
        evaluations["items"].as_array().unwrap().clone(),
    )
}

/// Returns of episodes, ignoring wall-clock fields.
fn returns(episodes: &[Value]) -> Vec<(u64, f64, u64)> {
    episodes
        .iter()
        .map(|e| {
            (
                e["episode"].as_u64().unwrap(),
                e["return"].as_f64().unwrap(),
                e["total_steps"].as_u64().unwrap(),
            )
        })
        .collect()
}

async fn wait_for_status(app: &TestApp, id: &str, status: &str) -> Value {
    // Bounded polling: the agent's status is a property of the hub, not an event this client holds.
    for _ in 0..6000 {
        let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
        if agent["status"] == status {
            return agent;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("agent {id} never became {status}");
}

/// Trains agent `id` for `episodes` episodes and waits until it has finished.
async fn train_to_end(app: &TestApp, id: &str, episodes: u64) {
    let (status, body) = app
        .post(
            &format!("/v1/agents/{id}/train"),
            json!({"episodes": episodes}),
        )
        .await;
    assert_eq!(status, 202, "{body}");
    wait_for_status(app, id, "finished").await;
}

async fn wait_for_episodes(app: &TestApp, id: &str, at_least: u64) {
    for _ in 0..6000 {
        let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
        if agent["progress"]["episodes"].as_u64().unwrap() >= at_least {
            return;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("agent {id} never reached {at_least} episodes");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graceful_restart_keeps_everything_and_resuming_matches_an_uninterrupted_run() {
    // A budget far larger than the test waits for, so the shutdown always lands mid-request whatever
    // the machine's speed.
    const BUDGET: u64 = 100_000;
    let dir = TempDir::new("restart");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let id = app.create(small_agent("restart")).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    let config: AgentConfig = serde_json::from_value(agent["config"].clone()).unwrap();
    let (status, _) = app
        .post(
            &format!("/v1/agents/{id}/train"),
            json!({"episodes": BUDGET, "eval_every": 10, "eval_episodes": 2}),
        )
        .await;
    assert_eq!(status, 202);
    wait_for_episodes(&app, &id, 25).await;
    app.stop().await;
    store.close();
    drop(store);

    // The first server's view after shutdown, from a fresh read of the store.
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["status"], "paused");
    assert!(agent["reason"].as_str().unwrap().contains("restart"));
    assert_eq!(agent["reason_code"], "interrupted_by_restart");
    let stopped_at = agent["progress"]["episodes"].as_u64().unwrap();
    assert!(stopped_at >= 25, "stopped at {stopped_at}");
    let (episodes, evaluations) = history(&app, &id).await;
    assert_eq!(
        episodes.len() as u64,
        stopped_at,
        "every episode up to the shutdown is kept"
    );
    assert_eq!(evaluations.len() as u64, stopped_at / 10);
    assert_eq!(
        agent["progress"]["job"]["episodes"].as_u64().unwrap(),
        BUDGET - stopped_at
    );

    // A second restart without training in between changes nothing.
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    assert_eq!(
        history(&app, &id).await,
        (episodes.clone(), evaluations.clone())
    );

    // Resume: the episode count continues and the returns are those of an uninterrupted run.
    let (status, body) = app
        .post(&format!("/v1/agents/{id}/resume"), json!({}))
        .await;
    assert_eq!(status, 202, "{body}");
    wait_for_episodes(&app, &id, stopped_at + 20).await;
    let (status, _) = app.post(&format!("/v1/agents/{id}/stop"), json!({})).await;
    assert_eq!(status, 202);
    wait_for_status(&app, &id, "stopped").await;
    let (episodes, _) = history(&app, &id).await;
    assert!(episodes.len() as u64 >= stopped_at + 20);
    let mut uninterrupted = Trainer::new(config).unwrap();
    let expected: Vec<(u64, f64, u64)> = (0..episodes.len())
        .map(|_| {
            let r = uninterrupted.run_episode().unwrap();
            (r.episode, r.episode_return, r.total_steps)
        })
        .collect();
    assert_eq!(returns(&episodes), expected);
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_request_still_queued_at_a_restart_is_kept_and_runs_after_it() {
    let dir = TempDir::new("queued-restart");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    // The only worker is busy with `busy` (a budget no test waits for), so `queued` never starts and
    // has no checkpoint before the shutdown; `again` finished once and is queued for a second request.
    let busy = app.create(small_agent("busy")).await;
    let queued = app.create(small_agent("queued")).await;
    let again = app.create(small_agent("again")).await;
    train_to_end(&app, &again, 3).await;
    let (status, _) = app
        .post(
            &format!("/v1/agents/{busy}/train"),
            json!({"episodes": 100_000}),
        )
        .await;
    assert_eq!(status, 202);
    wait_for_episodes(&app, &busy, 1).await;
    for id in [&queued, &again] {
        let (status, body) = app
            .post(&format!("/v1/agents/{id}/train"), json!({"episodes": 4}))
            .await;
        assert_eq!(status, 202, "{body}");
        let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
        assert_eq!(agent["status"], "queued");
    }
    app.stop().await;
    store.close();
    drop(store);

    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    for (id, done) in [(&queued, 0), (&again, 3)] {
        let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
        assert_eq!(agent["status"], "paused", "{agent}");
        assert_eq!(agent["progress"]["episodes"], done);
        assert_eq!(agent["progress"]["job"]["episodes"], 4, "{agent}");
        let (status, body) = app
            .post(&format!("/v1/agents/{id}/resume"), json!({}))
            .await;
        assert_eq!(status, 202, "{body}");
    }
    let (status, _) = app
        .post(&format!("/v1/agents/{busy}/stop"), json!({}))
        .await;
    assert_eq!(status, 202);
    for (id, done) in [(&queued, 0), (&again, 3)] {
        let agent = wait_for_status(&app, id, "finished").await;
        assert_eq!(agent["progress"]["episodes"], done + 4, "{agent}");
    }
    app.stop().await;
    store.close();
}

/// Starts `clausal serve` with one worker and a data directory.
fn start_server(data_dir: &std::path::Path, extra: &[&str]) -> crate::support::ServerProcess {
    let mut args: Vec<&std::ffi::OsStr> = vec!["--workers".as_ref(), "1".as_ref()];
    args.push("--data-dir".as_ref());
    args.push(data_dir.as_os_str());
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    crate::support::ServerProcess::start(data_dir, &args)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn after_a_sigkill_the_database_opens_and_the_agent_resumes_from_its_last_checkpoint() {
    let dir = TempDir::new("crash");
    let flags = ["--checkpoint-every", "5", "--checkpoint-interval-s", "0"];
    let mut server = start_server(&dir.0, &flags);
    let base = server.base.clone();
    let http = reqwest::Client::new();
    let id = create_small(&http, &base, "crash").await;
    start_long_job(&http, &base, &id).await;
    wait_for_count(&http, &base, &id, 40).await;
    server.child().kill().unwrap(); // SIGKILL: no shutdown, no final checkpoint
    server.wait();

    let mut server = start_server(&dir.0, &flags);
    let base = server.base.clone();
    // A periodic checkpoint was taken before the kill; the history is exactly the checkpoint's, no
    // gap, no duplicate.
    let at = paused_with_whole_history(&http, &base, &id, 5).await;
    let r = http
        .post(format!("{base}/v1/agents/{id}/resume"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 202);
    wait_for_count(&http, &base, &id, at + 10).await;
    http.post(format!("{base}/v1/agents/{id}/stop"))
        .send()
        .await
        .unwrap();
    let numbers = episode_numbers(&http, &base, &id).await;
    assert!(numbers.len() as u64 >= at + 10);
    assert_eq!(
        numbers,
        (1..=numbers.len() as u64).collect::<Vec<_>>(),
        "resumed episodes continue the count"
    );
    // SIGTERM: a graceful shutdown exits 0.
    send_sigterm(server.child());
    assert!(server.wait().success());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sigterm_logs_no_error_and_keeps_every_episode_and_status_written_before_it() {
    let dir = TempDir::new("sigterm");
    let mut server = start_server(&dir.0, &[]);
    let base = server.base.clone();
    let http = reqwest::Client::new();
    let idle = create_small(&http, &base, "idle").await;
    let busy = create_small(&http, &base, "busy").await;
    start_long_job(&http, &base, &busy).await;
    wait_for_count(&http, &base, &busy, 20).await;
    send_sigterm(server.child());
    assert!(server.wait().success());
    let log = std::fs::read_to_string(dir.0.join(crate::support::ServerProcess::LOG)).unwrap();
    assert!(log.contains("shut down cleanly"), "{log}");
    assert!(
        !log.contains("ERROR"),
        "a clean shutdown logs no error:\n{log}"
    );

    let mut server = start_server(&dir.0, &[]);
    let base = server.base.clone();
    // Every episode seen before the signal is kept.
    paused_with_whole_history(&http, &base, &busy, 20).await;
    let i = get_json(&http, format!("{base}/v1/agents/{idle}")).await;
    assert_eq!(i["status"], "created", "{i}");
    send_sigterm(server.child());
    assert!(server.wait().success());
}

/// Creates a [`small_agent`] named `name` on the server at `base`; its id.
async fn create_small(http: &reqwest::Client, base: &str, name: &str) -> String {
    let agent: Value = http
        .post(format!("{base}/v1/agents"))
        .json(&small_agent(name))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    agent["id"].as_str().unwrap().to_string()
}

/// Starts a job on agent `id` that outlasts any test.
async fn start_long_job(http: &reqwest::Client, base: &str, id: &str) {
    let r = http
        .post(format!("{base}/v1/agents/{id}/train"))
        .json(&json!({"episodes": 10_000_000}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 202);
}

/// Checks that agent `id`, restored after its server stopped, is paused (resume continues it) with
/// at least `at_least` episodes and their whole history, numbered from 1 without a gap; its episodes.
async fn paused_with_whole_history(
    http: &reqwest::Client,
    base: &str,
    id: &str,
    at_least: u64,
) -> u64 {
    let a = get_json(http, format!("{base}/v1/agents/{id}")).await;
    assert_eq!(a["status"], "paused", "{a}");
    assert!(a["reason"].as_str().unwrap().contains("resume"), "{a}");
    let at = a["progress"]["episodes"].as_u64().unwrap();
    assert!(
        at >= at_least,
        "{at} episodes, at least {at_least} expected"
    );
    assert_eq!(
        episode_numbers(http, base, id).await,
        (1..=at).collect::<Vec<_>>()
    );
    at
}

/// `GET url` as JSON.
async fn get_json(http: &reqwest::Client, url: String) -> Value {
    http.get(url).send().await.unwrap().json().await.unwrap()
}

/// The episode numbers an agent's history holds, in order.
async fn episode_numbers(http: &reqwest::Client, base: &str, id: &str) -> Vec<u64> {
    let page = get_json(http, format!("{base}/v1/agents/{id}/episodes?limit=1000")).await;
    page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["episode"].as_u64().unwrap())
        .collect()
}

/// Polls (bounded) until the agent has at least `n` episodes.
async fn wait_for_count(http: &reqwest::Client, base: &str, id: &str, n: u64) {
    for _ in 0..12000 {
        let a = get_json(http, format!("{base}/v1/agents/{id}")).await;
        if a["progress"]["episodes"].as_u64().unwrap() >= n {
            return;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("agent {id} never reached {n} episodes");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn export_then_import_gives_an_identical_policy() {
    let app = spawn_app().await;
    let id = app.create(small_agent("exported")).await;
    train_to_end(&app, &id, 30).await;
    let file = app
        .http
        .get(format!("{}/v1/agents/{id}/export", app.base))
        .send()
        .await
        .unwrap();
    assert_eq!(file.status().as_u16(), 200);
    assert!(
        file.headers()["content-disposition"]
            .to_str()
            .unwrap()
            .contains("attachment")
    );
    let bytes = file.bytes().await.unwrap();
    let imported = app
        .http
        .post(format!("{}/v1/agents/import", app.base))
        .body(bytes.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(imported.status().as_u16(), 201);
    let imported: Value = imported.json().await.unwrap();
    let copy = imported["id"].as_str().unwrap().to_string();
    assert_ne!(copy, id);
    assert_eq!(imported["progress"]["episodes"], 30);
    assert_eq!(history(&app, &copy).await, history(&app, &id).await);
    let original = app.hub.get(&id).unwrap().snapshot();
    let restored = app.hub.get(&copy).unwrap().snapshot();
    let mut rng = 12345u64;
    for _ in 0..1000 {
        let obs: Vec<f32> = (0..4)
            .map(|_| {
                rng = rng
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((rng >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 2.0
            })
            .collect();
        let a = original.approximator.q_values(&obs).unwrap();
        let b = restored.approximator.q_values(&obs).unwrap();
        assert_eq!(a, b);
    }
    // Acting over HTTP agrees too.
    let (_, x) = app
        .post(
            &format!("/v1/agents/{id}/act"),
            json!({"observation": [0.1, 0.2, 0.03, -0.4]}),
        )
        .await;
    let (_, y) = app
        .post(
            &format!("/v1/agents/{copy}/act"),
            json!({"observation": [0.1, 0.2, 0.03, -0.4]}),
        )
        .await;
    assert_eq!(
        (x["action"].clone(), x["q_values"].clone()),
        (y["action"].clone(), y["q_values"].clone())
    );

    // Corrupt, truncated and foreign files are refused, and nothing is created.
    let before = app.hub.len();
    let text = String::from_utf8(bytes.to_vec()).unwrap();
    let mut flipped = text.clone().into_bytes();
    let middle = flipped.len() / 2;
    flipped[middle] = b'#';
    let truncated = text[..text.len() / 3].to_string();
    let foreign = json!({"format": "keras-model", "version": 1}).to_string();
    let future = text.replacen("\"version\":1", "\"version\":99", 1);
    let mut wrong_dims: Value = serde_json::from_str(&text).unwrap();
    wrong_dims["checkpoint"]["obs"] = json!([0.0]);
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("corrupt", flipped),
        ("truncated", truncated.into_bytes()),
        ("foreign", foreign.into_bytes()),
        ("future version", future.into_bytes()),
        ("inconsistent", wrong_dims.to_string().into_bytes()),
        ("empty", Vec::new()),
        ("binary", vec![0xff, 0x00, 0x13, 0x37]),
    ];
    for (name, body) in cases {
        let r = app
            .http
            .post(format!("{}/v1/agents/import", app.base))
            .body(body)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status().as_u16(), 422, "{name}");
        let body: Value = r.json().await.unwrap();
        assert_eq!(body["error"]["code"], "invalid_import", "{name}: {body}");
        assert_eq!(app.hub.len(), before, "{name} created nothing");
    }
    app.stop().await;
}

#[test]
fn unusable_data_directories_fail_at_start_with_a_clear_error() {
    // (The label must not contain the expected message: the error names the directory.)
    let full = TempDir::new("dev-sink");
    std::os::unix::fs::symlink("/dev/full", full.0.join("clausal.db")).unwrap();
    let file = TempDir::new("file");
    let not_a_dir = file.0.join("plain-file");
    std::fs::write(&not_a_dir, b"x").unwrap();
    let cases = [
        (
            std::path::PathBuf::from("/proc/clausal-read-only"),
            "cannot create it",
        ),
        (full.0.clone(), "disk is full"),
        (not_a_dir, "cannot create it"),
    ];
    for (dir, message) in cases {
        let out = Command::new(env!("CARGO_BIN_EXE_clausal"))
            .args(["serve", "--addr", "127.0.0.1:0", "--data-dir"])
            .arg(&dir)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{}", dir.display());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(message), "{}: {stderr}", dir.display());
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn headless_training_runs_show_up_in_the_server() {
    let dir = TempDir::new("headless");
    let out = crate::support::clausal(
        &[
            "train",
            "--preset",
            "cartpole-tm",
            "--episodes",
            "7",
            "--eval-episodes",
            "3",
            "--json",
            "--name",
            "headless",
            "--data-dir",
            dir.0.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = crate::support::stdout_json_lines(&out);
    let id = lines.last().unwrap()["agent"].as_str().unwrap().to_string();
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert_eq!(agent["name"], "headless");
    assert_eq!(agent["status"], "finished");
    assert_eq!(agent["progress"]["episodes"], 7);
    let (episodes, evaluations) = history(&app, &id).await;
    let printed: Vec<f64> = lines
        .iter()
        .filter(|l| l["type"] == "episode")
        .map(|l| l["return"].as_f64().unwrap())
        .collect();
    assert_eq!(
        episodes
            .iter()
            .map(|e| e["return"].as_f64().unwrap())
            .collect::<Vec<_>>(),
        printed
    );
    assert_eq!(evaluations.len(), 1);
    app.stop().await;
    store.close();
}

/// Makes every checkpoint write fail inside SQLite itself (a trigger), as a full disk would, while the
/// rest of the database keeps working.
fn fail_checkpoint_writes(data_dir: &std::path::Path, fail: bool) {
    let conn = rusqlite::Connection::open(data_dir.join("clausal.db")).unwrap();
    conn.busy_timeout(Duration::from_secs(10)).unwrap();
    let sql = if fail {
        "CREATE TRIGGER fail_checkpoints BEFORE INSERT ON checkpoints BEGIN SELECT RAISE(ABORT, 'injected disk failure'); END;"
    } else {
        "DROP TRIGGER fail_checkpoints;"
    };
    conn.execute_batch(sql).unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn storage_failures_are_reported_and_nothing_unstored_is_acknowledged() {
    use clausal::hub::Recorder;
    let dir = TempDir::new("failing-store");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let trained = app.create(small_agent("trained")).await;
    let (_, health) = app.get("/v1/health").await;
    assert_eq!(health["status"], "ok", "{health}");

    fail_checkpoint_writes(&dir.0, true);
    // Creating an agent stores its first checkpoint: that fails, so the agent is not created.
    let (status, body) = app.post("/v1/agents", small_agent("unstored")).await;
    assert_eq!(status, 503, "{body}");
    assert_eq!(body["error"]["code"], "storage_failed", "{body}");
    assert!(
        body["error"]["message"]
            .as_str()
            .unwrap()
            .contains("injected disk failure"),
        "{body}"
    );
    let (_, list) = app.get("/v1/agents").await;
    let names: Vec<&Value> = list["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| &a["name"])
        .collect();
    assert_eq!(names, [&json!("trained")], "no half-created agent");

    // A training agent's checkpoints fail: its status says so, health is degraded, the metric counts.
    train_to_end(&app, &trained, 3).await;
    // Wait until the writer has tried every queued write; the health says what failed.
    store.flush().expect("the writer answers");
    let (_, agent) = app.get(&format!("/v1/agents/{trained}")).await;
    let reason = agent["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("checkpoint could not be stored"), "{agent}");
    let (_, health) = app.get("/v1/health").await;
    assert_eq!(health["status"], "degraded", "{health}");
    assert!(health["storage"]["failed_writes"].as_u64().unwrap() >= 1);
    assert!(
        health["reason"].as_str().unwrap().contains("checkpoint of"),
        "{health}"
    );
    let metrics = app.metrics().await;
    let failed: u64 = metrics
        .lines()
        .find_map(|l| l.strip_prefix("clausal_store_failed_writes_total "))
        .and_then(|n| n.parse().ok())
        .expect("the failure metric");
    assert!(failed >= 2, "{failed}");

    // Once the disk takes writes again, the next checkpoint clears the agent's reason and the health.
    fail_checkpoint_writes(&dir.0, false);
    train_to_end(&app, &trained, 1).await;
    store.flush().expect("stored again");
    let (_, agent) = app.get(&format!("/v1/agents/{trained}")).await;
    assert!(agent["reason"].is_null(), "{agent}");
    let (_, health) = app.get("/v1/health").await;
    assert_eq!(health["status"], "ok", "{health}");
    app.stop().await;
}
