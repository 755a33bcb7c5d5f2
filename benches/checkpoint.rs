//! Checkpoint size and write time for a CartPole agent with 2000 clauses per action: serializing the
//! trainer (with and without its replay memory of 20 000 transitions) and committing it to SQLite.

use clausal::hub::{Record, Recorder};
use clausal::rl::AgentConfig;
use clausal::rl::{Trainer, presets};
use divan::Bencher;

fn main() {
    divan::main();
}

fn trained() -> Trainer {
    let mut config = presets::get("cartpole-tm").unwrap().config;
    if let Some(tm) = config.approximator.tm_params_mut() {
        tm.clauses = 2000;
    }
    let mut trainer = Trainer::new(config).unwrap();
    while trainer.steps() < 20_000 {
        trainer.step().expect("an embedded environment steps");
    }
    let with = trainer.checkpoint(true).to_bytes().len();
    let without = trainer.checkpoint(false).to_bytes().len();
    eprintln!("checkpoint bytes: {with} with replay, {without} without");
    trainer
}

#[divan::bench(args = [true, false])]
fn serialize(bencher: Bencher, replay: bool) {
    let trainer = trained();
    bencher.bench_local(|| trainer.checkpoint(replay).to_bytes().len());
}

#[divan::bench(args = [true, false])]
fn serialize_and_commit(bencher: Bencher, replay: bool) {
    let trainer = trained();
    let dir = std::env::temp_dir().join(format!("clausal-bench-{}", std::process::id()));
    let store = clausal::store::Store::open(&dir).unwrap();
    store.record(Record::AgentCreated {
        id: "bench".into(),
        name: None,
        preset: None,
        sweep: None,
        config: Box::new(AgentConfig::clone(trainer.config())),
        created_at: clausal::timestamp::Timestamp::now(),
    });
    bencher.bench_local(|| {
        let data = std::sync::Arc::new(trainer.checkpoint(replay).to_bytes());
        store.record(Record::Checkpoint {
            id: "bench".into(),
            episodes: trainer.episodes(),
            steps: trainer.steps(),
            job: None,
            data,
        });
        store.flush().expect("stored");
    });
    store.close();
    let _ = std::fs::remove_dir_all(dir);
}
