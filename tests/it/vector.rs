//! Vector environments (`training.envs`): K embedded copies stepped in lockstep. Each copy's
//! transitions in replay are exactly its own Gymnasium episode from reset(seed + i), with the next
//! episode starting at the next vector step (SAME_STEP autoreset); a checkpoint taken between vector
//! steps, mid-episode on every copy, continues exactly; episodes carry their copy's index.

use clausal::env;
use clausal::rl::trainer::Checkpoint;
use clausal::rl::{AgentConfig, Trainer, presets};
use serde_json::json;

use crate::support::{small_agent, spawn_app};

/// A small cartpole-tm with `envs` copies, one-step returns (so replay holds each step as it
/// happened) and learning from step 200.
fn config(envs: usize) -> AgentConfig {
    let mut config = presets::get("cartpole-tm").unwrap().config;
    config.training.envs = envs;
    config.training.n_step = 1;
    config.training.learning_starts = 200;
    if let Some(tm) = config.approximator.tm_params_mut() {
        tm.clauses = 40;
    }
    config.seed = 17;
    config
}

#[test]
fn each_copy_steps_its_own_gymnasium_episodes_from_seed_plus_i_and_resets_at_the_next_step() {
    let envs = 4;
    let mut trainer = Trainer::new(config(envs)).unwrap();
    let vector_steps = 300;
    let mut ended = Vec::new();
    while trainer.steps() < (vector_steps * envs) as u64 || trainer.has_pending_episodes() {
        if let Some(report) = trainer.step().unwrap() {
            ended.push(report);
        }
    }
    assert_eq!(
        trainer.steps(),
        (vector_steps * envs) as u64,
        "K steps a vector step"
    );
    let replay = trainer.replay();
    assert_eq!(replay.len(), vector_steps * envs);
    for copy in 0..envs {
        let mut cart = env::make("CartPole-v1").unwrap();
        cart.reset(Some(17 + copy as u64));
        let mut episodes = 0;
        for t in 0..vector_steps {
            let i = t * envs + copy;
            assert_eq!(replay.obs(i), cart.observation(), "copy {copy}, step {t}");
            let outcome = cart.step(replay.action(i)).unwrap();
            assert_eq!(
                replay.next_obs(i),
                cart.observation(),
                "copy {copy}, step {t}"
            );
            assert_eq!(replay.ret(i), outcome.reward);
            if outcome.done() {
                episodes += 1;
                // The copy's next vector step acts on a fresh episode of its own random stream.
                cart.reset(None);
            }
        }
        let reported = ended
            .iter()
            .filter(|r| r.sub_env == Some(copy as u32))
            .count();
        assert_eq!(
            reported, episodes,
            "copy {copy}'s episodes are reported with its index"
        );
    }
    // Episodes are numbered in the order they ended, every one once.
    let numbers: Vec<u64> = ended.iter().map(|r| r.episode).collect();
    assert_eq!(numbers, (1..=ended.len() as u64).collect::<Vec<_>>());
    assert!(ended.iter().all(|r| r.total_steps % envs as u64 == 0));
}

#[test]
fn a_checkpoint_between_vector_steps_continues_exactly() {
    let envs = 3;
    let run = |trainer: &mut Trainer, until: u64| {
        let mut reports = Vec::new();
        while trainer.steps() < until || trainer.has_pending_episodes() {
            if let Some(report) = trainer.step().unwrap() {
                reports.push((report.episode, report.sub_env, report.episode_return));
            }
        }
        reports
    };
    let mut straight = Trainer::new(config(envs)).unwrap();
    let all = run(&mut straight, 1500);

    let mut first = Trainer::new(config(envs)).unwrap();
    let mut resumed = run(&mut first, 700);
    let bytes = first.checkpoint(true).to_bytes();
    let checkpoint = Checkpoint::from_bytes(&bytes).unwrap();
    assert_eq!(checkpoint.lanes.len(), envs - 1, "every copy is kept");
    let source = first.source().clone();
    drop(first);
    let mut second = Trainer::from_checkpoint(checkpoint, source).unwrap();
    resumed.extend(run(&mut second, 1500));
    assert_eq!(resumed, all);
    assert_eq!(
        second.checkpoint(true).online,
        straight.checkpoint(true).online,
        "the machines too"
    );
}

#[test]
fn one_copy_reports_no_index_and_a_checkpoint_of_another_width_is_refused() {
    let mut one = Trainer::new(config(1)).unwrap();
    let report = one.run_episode().unwrap();
    assert_eq!(report.sub_env, None);
    let mut checkpoint = one.checkpoint(true);
    checkpoint.config = {
        let mut wider = checkpoint.config.clone().into_inner();
        wider.training.envs = 2;
        clausal::rl::config::ValidConfig::parse(wider).unwrap()
    };
    let source = one.source().clone();
    assert!(Trainer::from_checkpoint(checkpoint, source).is_err());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_agent_with_a_vector_trains_its_budget_and_records_each_copys_episodes() {
    let app = spawn_app().await;
    let mut body = small_agent("vector");
    body["config"]["training"]["envs"] = json!(4);
    let id = app.create(body).await;
    let (status, _) = app
        .post(&format!("/v1/agents/{id}/train"), json!({"steps": 4000}))
        .await;
    assert_eq!(status, 202);
    crate::support::wait_for_status(&app, &id, "finished").await;
    let (_, agent) = app.get(&format!("/v1/agents/{id}")).await;
    assert!(agent["progress"]["steps"].as_u64().unwrap() >= 4000);
    assert_eq!(agent["progress"]["steps"].as_u64().unwrap() % 4, 0);
    let (_, page) = app
        .get(&format!("/v1/agents/{id}/episodes?limit=1000"))
        .await;
    let copies: std::collections::BTreeSet<u64> = page["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["sub_env"].as_u64().unwrap())
        .collect();
    assert_eq!(copies, (0..4).collect());
    for (envs, field) in [
        (json!(0), "config.training.envs"),
        (json!(257), "config.training.envs"),
    ] {
        let mut body = small_agent("bad");
        body["config"]["training"]["envs"] = envs;
        let (status, answer) = app.post("/v1/agents", body).await;
        assert_eq!(status, 422, "{answer}");
        assert_eq!(answer["error"]["field"], field);
    }
}
