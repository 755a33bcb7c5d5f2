//! Building a compact policy (issue's bar: at most 10 s on 2 cores for a 1000-clause agent): distils a
//! `cartpole-tm` agent (its preset: a value machine and an advantage bank of 500 clauses each, 1000 in
//! all) trained 50 000 steps on seed 101, with the default limits (10 rules per action, 4 conditions per
//! rule), including both 100-episode evaluations, as `POST /v1/agents/{id}/policy` does.

use clausal::rl::compact::{Limits, distill};
use clausal::rl::{Trainer, presets};
use divan::Bencher;

fn main() {
    divan::main();
}

fn trained() -> Trainer {
    let mut config = presets::get("cartpole-tm").unwrap().config;
    config.seed = 101;
    let mut trainer = Trainer::new(config).unwrap();
    while trainer.steps() < 50_000 {
        trainer.step().expect("an embedded environment steps");
    }
    trainer
}

#[divan::bench(sample_count = 3, sample_size = 1)]
fn build_compact_policy(bencher: Bencher) {
    let trainer = trained();
    let source = trainer.source().clone();
    let limits = Limits::default();
    bencher.bench_local(|| {
        distill(
            trainer.served(),
            &source,
            limits,
            1,
            100,
            4_000_000,
            &|| false,
        )
        .expect("an embedded environment steps")
        .expect("not cancelled")
        .actions
        .len()
    });
}
