//! Every (status, command) pair over HTTP, for live agents and for agents restored after a restart:
//! the answer (202 or 409) and the status the agent ends up in are those of the lifecycle table.

use std::time::Duration;

use serde_json::json;

use crate::support::{
    TempDir, TestApp, small_agent, spawn_persistent_app, wait_for_status as wait_for,
};

const COMMANDS: [&str; 4] = ["train", "pause", "resume", "stop"];
const FOREVER: u64 = 10_000_000;

fn options() -> clausal::hub::HubOptions {
    clausal::hub::HubOptions {
        workers: 1,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    }
}

/// Sends a lifecycle command; its status, after checking the body says what the status does: the
/// agent itself on 202, an `invalid_state` error naming the status and the verb on 409.
async fn command(app: &TestApp, id: &str, verb: &str) -> u16 {
    let body = if verb == "train" {
        json!({"episodes": FOREVER})
    } else {
        json!({})
    };
    let (status, body) = app.post(&format!("/v1/agents/{id}/{verb}"), body).await;
    match status {
        200 | 202 => {
            assert_eq!(body["id"], id, "{verb} answers with the agent: {body}");
            assert!(
                body["status"].is_string() && body["allowed"].is_array(),
                "{body}"
            );
        }
        409 => {
            assert_eq!(body["error"]["code"], "invalid_state", "{verb}: {body}");
            assert!(
                body["error"]["message"].as_str().unwrap().contains(verb),
                "the refusal names the command: {body}"
            );
        }
        other => panic!("{verb} on {id}: unexpected {other} {body}"),
    }
    status
}

/// Whether the command leaves an agent in `status` as it is (200): a repeated pause or stop.
fn unchanged(status: &str, verb: &str) -> bool {
    matches!((status, verb), ("paused", "pause") | ("stopped", "stop"))
}

/// The status a 202 leads to, or None when the command must be refused (or changes nothing).
fn outcome(status: &str, verb: &str) -> Option<&'static str> {
    match (status, verb) {
        ("created" | "finished" | "stopped", "train") => Some("training"),
        ("queued" | "training", "pause") => Some("paused"),
        ("paused", "resume") => Some("training"),
        ("queued" | "training" | "paused", "stop") => Some("stopped"),
        _ => None,
    }
}

/// Brings a new agent to `status`; `blocker` is an agent that may be made to hold the one slot.
async fn prepare(app: &TestApp, status: &str, blocker: &str) -> String {
    let id = app.create(small_agent(status)).await;
    match status {
        "created" => {}
        "finished" => {
            app.post(&format!("/v1/agents/{id}/train"), json!({"episodes": 2}))
                .await;
            wait_for(app, &id, "finished").await;
        }
        "queued" => {
            assert_eq!(command(app, blocker, "train").await, 202);
            wait_for(app, blocker, "training").await;
            assert_eq!(command(app, &id, "train").await, 202);
            wait_for(app, &id, "queued").await;
        }
        other => {
            assert_eq!(command(app, &id, "train").await, 202);
            wait_for(app, &id, "training").await;
            if other != "training" {
                let verb = if other == "paused" { "pause" } else { "stop" };
                assert_eq!(command(app, &id, verb).await, 202);
                wait_for(app, &id, other).await;
            }
        }
    }
    id
}

/// Sends `verb` to an agent in `status` and checks the answer and where the agent ends up; then
/// stops whatever still trains so the slot is free for the next case.
async fn check(app: &TestApp, id: &str, status: &str, verb: &str, blocker: &str, label: &str) {
    // The agent view says which commands its status allows, as the table here does.
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    if agent["status"] == status {
        let allowed: Vec<&str> = agent["allowed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(
            allowed.contains(&verb),
            outcome(status, verb).is_some(),
            "{label}: a {status} agent allows {allowed:?}; {verb}?"
        );
    }
    let code = command(app, id, verb).await;
    match outcome(status, verb) {
        None if unchanged(status, verb) => {
            assert_eq!(code, 200, "{label}: {verb} on a {status} agent");
            let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
            assert_eq!(
                agent["status"], status,
                "{label}: a repeated {verb} changes nothing"
            );
        }
        None => {
            assert_eq!(code, 409, "{label}: {verb} on a {status} agent");
            let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
            assert_eq!(
                agent["status"], status,
                "{label}: a refused {verb} changes nothing"
            );
        }
        Some(after) => {
            assert_eq!(code, 202, "{label}: {verb} on a {status} agent");
            if status == "queued" && verb != "stop" {
                // The blocker holds the slot; the pause lands while queued.
                wait_for(app, id, after).await;
            } else if after == "training" {
                // Queued first when another agent holds the slot, training once it is free.
                let (_, agent) = app.get(&format!("/v1/agents/{blocker}")).await;
                if agent["status"] == "training" {
                    app.post(&format!("/v1/agents/{blocker}/stop"), json!({}))
                        .await;
                }
                wait_for(app, id, after).await;
            } else {
                wait_for(app, id, after).await;
            }
        }
    }
    for agent in [id, blocker] {
        let (_, view) = app.get(&format!("/v1/agents/{agent}")).await;
        if matches!(view["status"].as_str(), Some("queued" | "training")) {
            app.post(&format!("/v1/agents/{agent}/stop"), json!({}))
                .await;
            wait_for(app, agent, "stopped").await;
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_status_and_command_does_what_the_lifecycle_says_live_and_after_a_restart() {
    let dir = TempDir::new("lifecycle");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let blocker = app.create(small_agent("blocker")).await;

    // Live agents.
    for status in [
        "created", "queued", "training", "paused", "finished", "stopped",
    ] {
        for verb in COMMANDS {
            let id = prepare(&app, status, &blocker).await;
            check(&app, &id, status, verb, &blocker, "live").await;
        }
    }

    // Agents restored by a restart: one per (status, command), prepared before it. An agent that
    // was training when the server stopped comes back paused; the last one prepared is still
    // training at the shutdown (one slot: the others were paused, as a shutdown parks them).
    let mut restored = Vec::new();
    for status in ["created", "paused", "finished", "stopped", "training"] {
        for verb in COMMANDS {
            let id = prepare(&app, status, &blocker).await;
            if status == "training" && verb != "stop" {
                assert_eq!(command(&app, &id, "pause").await, 202);
                wait_for(&app, &id, "paused").await;
            }
            restored.push((id, status, verb));
        }
    }
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    for (id, status, verb) in restored {
        let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
        let status = if status == "training" {
            "paused"
        } else {
            status
        };
        assert_eq!(agent["status"], status, "restored {id}");
        if verb == "stop"
            && status == "paused"
            && agent["reason"]
                .as_str()
                .is_some_and(|r| r.contains("restart"))
        {
            // The agent the shutdown interrupted: the defect was that it could never be stopped.
            assert!(agent["progress"]["job"].is_object());
        }
        check(&app, &id, status, verb, &blocker, "restored").await;
    }
    app.stop().await;
    store.close();
}
