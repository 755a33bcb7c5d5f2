//! Environment steps per second for each embedded environment (a fixed alternating policy, resetting
//! whenever an episode ends, as a trainer would).

use clausal::env;
use divan::{Bencher, counter::ItemsCount};

fn main() {
    divan::main();
}

const STEPS: usize = 10_000;

#[divan::bench(args = ["CartPole-v1", "CartPole-v0", "MountainCar-v0"])]
fn steps(bencher: Bencher, name: &str) {
    let mut environment = env::make(name).unwrap();
    let n_actions = environment.spec().n_actions();
    environment.reset(Some(0));
    bencher.counter(ItemsCount::new(STEPS)).bench_local(|| {
        for i in 0..STEPS {
            let action = (i / 3) % n_actions;
            let outcome = environment.step(action).unwrap();
            if outcome.done() {
                environment.reset(None);
            }
        }
        divan::black_box(environment.observation()[0])
    });
}
