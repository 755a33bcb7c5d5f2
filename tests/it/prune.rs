//! Pruned agents over HTTP: budgets validated, agents that learned nothing refused, the pruned agent
//! an ordinary one (its machines within the budget, acting, explaining its margin, evaluating,
//! training, exporting) that keeps its derivation across a restart; `clausal train --prune` headless.

use std::time::Duration;

use serde_json::{Value, json};

use crate::support::{TempDir, TestApp, clausal, spawn_persistent_app, stdout_json_lines};

fn options() -> clausal::hub::HubOptions {
    clausal::hub::HubOptions {
        workers: 1,
        checkpoint_interval: Duration::ZERO,
        ..Default::default()
    }
}

/// Waits until agent `id`'s job has ended.
async fn job_end(app: &TestApp, id: &str) {
    let agent = app.hub.get(id).unwrap();
    tokio::task::spawn_blocking(move || agent.wait_for_job_end())
        .await
        .unwrap();
}

/// Clauses in all of an agent configuration's machines, as its machines report them.
fn clauses_of(agent: &Value) -> u64 {
    let a = &agent["config"]["approximator"];
    match a["kind"].as_str().unwrap() {
        "dueling" => a["tm"]["clauses"].as_u64().unwrap() + a["value"]["clauses"].as_u64().unwrap(),
        kind => panic!("unexpected kind {kind}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_pruned_agent_keeps_its_budget_acts_like_its_parent_and_is_kept() {
    let dir = TempDir::new("prune");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let id = app
        .create(json!({
            "preset": "cartpole-tm",
            "config": {
                "approximator": {"tm": {"clauses": 60, "T": 120}, "value": {"clauses": 60, "T": 120}},
                "training": {"learning_starts": 100},
                "replay": {"kind": "uniform", "capacity": 5000}
            }
        }))
        .await;
    let path = format!("/v1/agents/{id}/prune");
    let (status, body) = app.post(&path, json!({"max_clauses": 16})).await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (409, Some("nothing_learned")),
        "{body}"
    );
    let (status, _) = app
        .post(&format!("/v1/agents/{id}/train"), json!({"steps": 4000}))
        .await;
    assert_eq!(status, 202);
    job_end(&app, &id).await;
    for bad in [
        json!({"max_clauses": 0}),
        json!({"max_clauses": 1}),
        json!({"max_clauses": 121}),
        json!({"max_clauses": -3}),
        json!({"max_clauses": 2.5}),
        json!({"max_clauses": "few"}),
        json!({}),
        json!({"max_clauses": 16, "colour": 1}),
        json!({"max_clauses": 16, "seed": null}),
        json!({"max_clauses": 16, "fine_tune_steps": 0}),
        json!({"max_clauses": 16, "fine_tune_steps": 100_000_001u64}),
    ] {
        let (status, body) = app.post(&path, bad.clone()).await;
        assert_eq!(status, 422, "{bad}: {body}");
        assert!(body["error"]["message"].as_str().is_some(), "{body}");
    }
    assert_eq!(app.hub.len(), 1, "refused prunings made no agent");
    let (status, body) = app
        .post("/v1/agents/none/prune", json!({"max_clauses": 16}))
        .await;
    assert_eq!(status, 404, "{body}");

    let (status, pruned) = app
        .post(&path, json!({"max_clauses": 16, "name": "small"}))
        .await;
    assert_eq!(status, 201, "{pruned}");
    let pid = pruned["id"].as_str().unwrap().to_string();
    assert_ne!(pid, id);
    assert_eq!(pruned["derived_from"], json!(id));
    assert_eq!(pruned["name"], json!("small"));
    assert_eq!(pruned["env"], json!("CartPole-v1"));
    let report = &pruned["pruning"];
    assert_eq!(report["max_clauses"], json!(16));
    assert_eq!(report["full_clauses"], json!(120));
    assert!(report["clauses"].as_u64().unwrap() <= 16, "{report}");
    assert!(clauses_of(&pruned) <= 16, "{pruned}");
    let fidelity = report["fidelity"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&fidelity), "{report}");
    assert_eq!(report["evaluation"]["pruned"]["episodes"], json!(100));
    assert_eq!(report["explanations"]["share"], json!(0.8));
    assert!(report["explanations"]["decisions"].as_u64().unwrap() > 0);
    // The parent's encoder, unchanged.
    let parent = app.get(&format!("/v1/agents/{id}")).await.1;
    assert_eq!(
        pruned["config"]["approximator"]["encoder"],
        parent["config"]["approximator"]["encoder"]
    );
    // Its served policy is the pruned one, evaluated as the report says.
    assert_eq!(
        pruned["progress"]["best_evaluation"]["mean_return"],
        report["evaluation"]["pruned"]["mean_return"]
    );

    // An ordinary agent: clauses, act with a margin explanation, evaluate, policy map.
    let (status, clauses) = app.get(&format!("/v1/agents/{pid}/clauses")).await;
    assert_eq!(status, 200, "{clauses}");
    let obs = json!([0.02, 0.1, -0.03, -0.2]);
    let (status, act) = app
        .post(
            &format!("/v1/agents/{pid}/act"),
            json!({"observation": obs, "explain": true}),
        )
        .await;
    assert_eq!(status, 200, "{act}");
    let margin = &act["margin"];
    let q: Vec<f64> = serde_json::from_value(act["q_values"].clone()).unwrap();
    let (a, r) = (
        act["action"].as_u64().unwrap() as usize,
        margin["runner_up"].as_u64().unwrap() as usize,
    );
    assert_ne!(a, r);
    assert!(
        (margin["margin"].as_f64().unwrap() - (q[a] - q[r])).abs() < 1e-9,
        "{act}"
    );
    let shown: f64 = margin["clauses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["part"].as_f64().unwrap())
        .sum();
    let m = margin["margin"].as_f64().unwrap();
    if m > 0.0 {
        assert!((margin["shown_share"].as_f64().unwrap() - shown / m).abs() < 1e-9);
    }
    let (status, evaluation) = app
        .post(
            &format!("/v1/agents/{pid}/evaluate"),
            json!({"episodes": 3}),
        )
        .await;
    assert_eq!(status, 200, "{evaluation}");
    let svg = reqwest::get(format!("{}/v1/agents/{pid}/policy-map.svg", app.base))
        .await
        .unwrap();
    assert_eq!(svg.status(), 200);

    // Fine-tuning: the new agent starts a training job of that many steps at once.
    let parent_steps = parent["progress"]["steps"].as_u64().unwrap();
    let (status, tuned) = app
        .post(&path, json!({"max_clauses": 16, "fine_tune_steps": 300}))
        .await;
    assert_eq!(status, 201, "{tuned}");
    let tid = tuned["id"].as_str().unwrap().to_string();
    job_end(&app, &tid).await;
    let (_, tuned) = app.get(&format!("/v1/agents/{tid}")).await;
    assert_eq!(tuned["status"], json!("finished"), "{tuned}");
    assert!(
        tuned["progress"]["steps"].as_u64().unwrap() >= parent_steps + 300,
        "{tuned}"
    );

    // Restart: the pruned agent and its derivation are kept, and it acts as before.
    app.stop().await;
    store.close();
    drop(store);
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let (status, again) = app.get(&format!("/v1/agents/{pid}")).await;
    assert_eq!(status, 200);
    assert_eq!(again["derived_from"], json!(id));
    assert_eq!(again["pruning"], pruned["pruning"]);
    let (_, act_again) = app
        .post(
            &format!("/v1/agents/{pid}/act"),
            json!({"observation": obs, "explain": true}),
        )
        .await;
    assert_eq!(act_again["q_values"], act["q_values"]);
    assert_eq!(act_again["margin"], act["margin"]);

    // It exports, imports, and trains on like any agent.
    let copy = app.export_import(&pid).await;
    let copy = copy.as_str();
    let (_, act_copy) = app
        .post(
            &format!("/v1/agents/{copy}/act"),
            json!({"observation": obs}),
        )
        .await;
    assert_eq!(act_copy["q_values"], act["q_values"]);
    let (status, _) = app
        .post(&format!("/v1/agents/{pid}/train"), json!({"steps": 300}))
        .await;
    assert_eq!(status, 202);
    job_end(&app, &pid).await;
    let (_, trained) = app.get(&format!("/v1/agents/{pid}")).await;
    assert_eq!(trained["status"], json!("finished"), "{trained}");
    app.stop().await;
    store.close();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_mlp_agent_has_no_clauses_to_prune() {
    let dir = TempDir::new("prune-mlp");
    let (app, store) = spawn_persistent_app(&dir.0, options()).await;
    let id = app.create(json!({"preset": "cartpole-dqn"})).await;
    let (status, body) = app
        .post(
            &format!("/v1/agents/{id}/prune"),
            json!({"max_clauses": 16}),
        )
        .await;
    assert_eq!(
        (status, body["error"]["code"].as_str()),
        (409, Some("not_interpretable")),
        "{body}"
    );
    app.stop().await;
    store.close();
}

#[test]
fn train_prune_reports_the_pruned_agent() {
    let printed = clausal(
        &["train", "--preset", "mountaincar-tm", "--print-config"],
        None,
    );
    let mut config: Value = serde_json::from_slice(&printed.stdout).unwrap();
    config["approximator"]["tm"]["clauses"] = json!(30);
    config["training"]["learning_starts"] = json!(100);
    let dir = TempDir::new("prune-cli");
    // With its best kept (the preset) the served machines are 3 × 30 clauses, averaging or not;
    // without it, averaging serves the pool of the learner's last 3 snapshots, 3 × 90, and the
    // pruned agent starts without the parent's snapshots (they are not of its machines).
    for (keep_best, snapshots, full_clauses) in [(true, 3, 90), (false, 3, 270)] {
        config["selection"]["keep_best"] = json!(keep_best);
        config["selection"]["average_snapshots"] = json!(snapshots);
        config["selection"]["snapshot_every"] = json!(2);
        prune_from_cli(&dir, &config, full_clauses);
    }
}

fn prune_from_cli(dir: &TempDir, config: &Value, full_clauses: u64) {
    let path = dir.0.join("config.json");
    std::fs::write(&path, config.to_string()).unwrap();
    let out = clausal(
        &[
            "train",
            "--config",
            path.to_str().unwrap(),
            "--steps",
            "3000",
            "--prune",
            "12",
            "--json",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = stdout_json_lines(&out);
    let pruned = lines
        .iter()
        .find(|l| l["type"] == "pruned")
        .expect("a pruned line");
    assert!(pruned["clauses"].as_u64().unwrap() <= 12, "{pruned}");
    assert_eq!(pruned["full_clauses"], json!(full_clauses));
    assert!(
        pruned["seconds"].as_f64().is_some(),
        "the report says how long pruning took: {pruned}"
    );
}
