//! The Q-learning engine through its public API: encoders, configuration validation, targets at
//! episode ends, determinism of training.

use clausal::encode::{Encoder, EncoderConfig, RangeSpec};
use clausal::env;
use clausal::rl::{AgentConfig, Trainer, presets};
use serde_json::json;

use crate::support::{clausal, stdout_json_lines};

fn encoder(config: serde_json::Value, env_name: &str) -> Encoder {
    let config: EncoderConfig = serde_json::from_value(config).unwrap();
    Encoder::build(&config, env::spec(env_name).unwrap(), &[]).unwrap()
}

fn ones(bits: &[bool]) -> Vec<usize> {
    bits.iter()
        .enumerate()
        .filter(|(_, b)| **b)
        .map(|(i, _)| i)
        .collect()
}

/// The embedded CartPole-v1, where the checkpoints of these tests run.
fn source() -> clausal::env::EnvSource {
    clausal::env::EnvSource::Embedded(env::spec("CartPole-v1").unwrap())
}

#[test]
fn thesis_unsigned_binning_is_algorithm_3() {
    // MountainCar with explicit ranges [0, 1] and [-0.1, 0.1], 4 bins: δ = 0.25 and 0.05.
    let e = encoder(
        json!({"kind": "thesis_unsigned", "bins": 4, "ranges": {"explicit": [[0.0, 1.0], [-0.1, 0.1]]}}),
        "MountainCar-v0",
    );
    assert_eq!(e.n_bits(), 8);
    // 0.3 → bin 1 ([0.25, 0.5]); velocity −0.03: |x| = 0.03 lies in [−0.05, 0.0]? no; in [0.0, 0.05] → bin 2.
    assert_eq!(ones(&e.bits(&[0.3, -0.03]).unwrap()), vec![1, 6]);
    // An interior edge is in two closed bins: 0.5 sets bins 1 and 2.
    assert_eq!(ones(&e.bits(&[0.5, 0.06]).unwrap()), vec![1, 2, 7]);
    // Out of range clamps: 2.0 → 1.0 → the last bin.
    assert_eq!(ones(&e.bits(&[2.0, 0.06]).unwrap())[0], 3);
    assert_eq!(e.meanings()[1].when_set, "|position| in [0.25, 0.5]");
}

#[test]
fn thesis_sign_bit_greater_than_and_less_than_binarizers() {
    let ranges = json!({"explicit": [[0.0, 1.0], [0.0, 0.1]]});
    let signed = encoder(
        json!({"kind": "thesis_signed_bins", "bins": 4, "ranges": ranges}),
        "MountainCar-v0",
    );
    assert_eq!(signed.n_bits(), 10);
    // 0.3 → sign bit 0 clear, magnitude bin 1 (bit 2); 0.0 → not negative, magnitude bin 0 (bit 6).
    assert_eq!(ones(&signed.bits(&[0.3, 0.0]).unwrap()), vec![2, 6]);
    let greater = encoder(
        json!({"kind": "thesis_greater_than", "bins": 4, "ranges": {"explicit": [[-1.0, 1.0], [-0.1, 0.1]]}}),
        "MountainCar-v0",
    );
    // x = −0.6: sign bit 1; |x| = 0.6 ≥ −1, −0.5, 0, 0.5 → all four thresholds.
    let bits = greater.bits(&[-0.6, 0.0]).unwrap();
    assert_eq!(ones(&bits[..5]), vec![0, 1, 2, 3, 4]);
    // x = 0: not negative; |x| ≥ −0.1, −0.05, 0 but not 0.05.
    assert_eq!(ones(&bits[5..]), vec![1, 2, 3]);
    let less = encoder(
        json!({"kind": "thesis_less_than", "bins": 4, "ranges": {"explicit": [[-1.0, 1.0], [-0.1, 0.1]]}}),
        "MountainCar-v0",
    );
    // Thresholds −1, −0.5, 0, 0.5: −0.6 ≤ −0.5, 0, 0.5.
    assert_eq!(ones(&less.bits(&[-0.6, 0.1]).unwrap()), vec![1, 2, 3]);
    assert_eq!(less.meanings()[2].when_set, "position ≤ 0");
    assert_eq!(less.meanings()[2].when_clear, "position > 0");
}

#[test]
fn thermometer_onehot_and_quantile_encoders() {
    let thermo = encoder(
        json!({"kind": "thermometer", "bins": 3, "ranges": {"explicit": [[-1.0, 1.0], [0.0, 0.04]]}}),
        "MountainCar-v0",
    );
    // Thresholds −0.5, 0, 0.5 and 0.01, 0.02, 0.03.
    assert_eq!(ones(&thermo.bits(&[0.1, 0.025]).unwrap()), vec![0, 1, 3, 4]);
    assert_eq!(thermo.meanings()[2].when_set, "position ≥ 0.5");
    assert_eq!(thermo.meanings()[2].when_clear, "position < 0.5");
    let onehot = encoder(
        json!({"kind": "onehot", "bins": 4, "ranges": {"explicit": [[0.0, 1.0], [0.0, 1.0]]}}),
        "MountainCar-v0",
    );
    // Half-open bins, exactly one bit per feature, the top value in the last bin.
    assert_eq!(ones(&onehot.bits(&[0.5, 1.0]).unwrap()), vec![2, 7]);
    let spec = env::spec("CartPole-v1").unwrap();
    let warmup: Vec<Vec<f32>> = (0..1000).map(|i| vec![i as f32 / 1000.0; 4]).collect();
    let config = EncoderConfig::QuantileThermometer {
        bins: 3,
        warmup_steps: 1000,
    };
    let quantile = Encoder::build(&config, spec, &warmup).unwrap();
    let t: f64 = quantile.meanings()[1]
        .when_set
        .rsplit(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(
        (t - 0.5).abs() < 0.01,
        "the median of the warm-up values, got {t}"
    );
}

#[test]
fn encoders_reject_nan_and_wrong_lengths() {
    let e = encoder(json!({"kind": "thermometer", "bins": 4}), "CartPole-v1");
    assert!(e.bits(&[0.0, f32::NAN, 0.0, 0.0]).is_err());
    assert!(e.bits(&[0.0, 0.0]).is_err());
    let bad = EncoderConfig::Thermometer {
        bins: 0,
        ranges: RangeSpec::Default,
    };
    assert!(Encoder::build(&bad, env::spec("CartPole-v1").unwrap(), &[]).is_err());
}

#[test]
fn a_thermometer_read_back_with_thresholds_out_of_order_is_refused() {
    let spec = env::spec("CartPole-v1").unwrap();
    let e = encoder(json!({"kind": "thermometer", "bins": 4}), "CartPole-v1");
    assert!(e.check_integrity(spec).is_ok());
    let mut value = serde_json::to_value(&e).unwrap();
    let text = value.to_string();
    let thresholds = value
        .pointer_mut("/rules/0/thresholds")
        .unwrap_or_else(|| panic!("no thresholds in {text}"));
    thresholds.as_array_mut().unwrap().swap(0, 3);
    let swapped: Encoder = serde_json::from_value(value).unwrap();
    assert!(swapped.check_integrity(spec).is_err());
}

/// A small per-action IW-RTM agent with 1-step returns, written out so that tuning the presets does not
/// change what these tests exercise.
fn small_config() -> AgentConfig {
    serde_json::from_value(json!({
        "env": "CartPole-v1",
        "approximator": {
            "kind": "iw_rtm",
            "encoder": {"kind": "thermometer", "bins": 8},
            "tm": {"clauses": 50, "T": 100}
        },
        "training": {"learning_starts": 100, "n_step": 1, "target_sync_every": 250}
    }))
    .unwrap()
}

#[test]
fn the_same_config_and_seed_give_identical_episodes() {
    let run = |seed: u64| -> Vec<f64> {
        let mut config = small_config();
        config.seed = seed;
        let mut trainer = Trainer::new(config).unwrap();
        (0..15)
            .map(|_| trainer.run_episode().unwrap().episode_return)
            .collect()
    };
    let a = run(3);
    assert_eq!(a, run(3));
    assert_ne!(a, run(4));
    let mut dqn = presets::get("cartpole-dqn").unwrap().config;
    dqn.training.learning_starts = 200;
    dqn.training.train_every = 16;
    dqn.training.updates_per_train = 2;
    let dqn_run = || {
        let mut trainer = Trainer::new(dqn.clone()).unwrap();
        (0..15)
            .map(|_| trainer.run_episode().unwrap().episode_return)
            .collect::<Vec<_>>()
    };
    assert_eq!(dqn_run(), dqn_run());
}

#[test]
fn configuration_errors_name_the_field() {
    let base = serde_json::to_value(small_config()).unwrap();
    let cases = [
        (
            "/approximator/tm/clauses",
            json!(0),
            "approximator.tm.clauses",
        ),
        ("/approximator/tm/s", json!(0.5), "approximator.tm.s"),
        (
            "/approximator/encoder/bins",
            json!(0),
            "approximator.encoder",
        ),
        ("/gamma", json!(1.5), "gamma"),
        ("/training/batch_size", json!(0), "training.batch_size"),
        ("/training/n_step", json!(0), "training.n_step"),
        ("/training/action_gap", json!(1.0), "training.action_gap"),
        ("/training/action_gap", json!(-0.1), "training.action_gap"),
        (
            "/training/terminal_share",
            json!(1.0),
            "training.terminal_share",
        ),
        (
            "/training/terminal_share",
            json!(0.25),
            "training.terminal_share",
        ),
        (
            "/training/terminal_reservoir",
            json!(10_000_001),
            "training.terminal_reservoir",
        ),
        ("/env", json!("Pong-v5"), "env"),
        (
            "/selection/average_snapshots",
            json!(17),
            "selection.average_snapshots",
        ),
        ("/exploration/end", json!(2.0), "exploration.end"),
        ("/replay/capacity", json!(0), "replay.capacity"),
        (
            "/approximator/tm/clauses",
            json!(100_001),
            "approximator.tm.clauses",
        ),
    ];
    for (pointer, value, field) in cases {
        let mut v = base.clone();
        *v.pointer_mut(pointer).unwrap() = value;
        let config: AgentConfig = serde_json::from_value(v).unwrap();
        let err = config.validate().expect_err(pointer);
        assert_eq!(err.field, field, "{pointer}: {err}");
        assert!(!err.message.is_empty());
    }
    // 70 000 clauses per action are fine alone, but not for MountainCar's three machines.
    let mut v = base.clone();
    v["env"] = json!("MountainCar-v0");
    *v.pointer_mut("/approximator/tm/clauses").unwrap() = json!(70_000);
    let err = serde_json::from_value::<AgentConfig>(v)
        .unwrap()
        .validate()
        .unwrap_err();
    assert!(err.message.contains("clauses × machines"), "{err}");
    // Policy averaging: snapshots at some cadence, pooled within the machine limits, of Tsetlin
    // machines only.
    let averaging = |mut config: AgentConfig, k: u32, every: u64| {
        config.selection.keep_best = false;
        config.selection.average_snapshots = k;
        config.selection.snapshot_every = every;
        config.validate().map_err(|e| e.field)
    };
    assert_eq!(averaging(small_config(), 16, 1), Ok(()));
    assert_eq!(
        averaging(small_config(), 2, 0),
        Err("selection.snapshot_every".to_string())
    );
    assert_eq!(averaging(small_config(), 1, 0), Ok(()), "1 snapshot: off");
    let mut kept = presets::get("cartpole-dqn").unwrap().config;
    kept.selection.keep_best = true;
    kept.selection.average_snapshots = 10;
    assert!(kept.validate().is_ok(), "a kept best pools nothing");
    let mut large = small_config();
    large.approximator.tm_params_mut().unwrap().clauses = 20_000;
    // Two machines of 20 000 clauses: five copies are the 200 000 an agent may hold, six are more.
    assert_eq!(averaging(large.clone(), 5, 5), Ok(()));
    assert_eq!(
        averaging(large, 6, 5),
        Err("selection.average_snapshots".to_string())
    );
    let dqn = presets::get("cartpole-dqn").unwrap().config;
    assert_eq!(
        averaging(dqn, 2, 5),
        Err("selection.average_snapshots".to_string())
    );
    let mut v = base.clone();
    v["surprise"] = json!(1);
    assert!(
        serde_json::from_value::<AgentConfig>(v)
            .unwrap_err()
            .to_string()
            .contains("unknown field")
    );
}

#[test]
fn drift_counts_what_training_changed_and_nothing_else() {
    use clausal::rl::drift::drift;
    let mut config = small_config();
    config.training.learning_starts = 20;
    config.training.action_gap = 0.5;
    let mut trainer = Trainer::new(config).unwrap();
    trainer.run_episode().unwrap();
    let before = trainer.online().clone();
    assert_eq!(
        drift(&before, &before).map(|d| (d.automata, d.weights)),
        Some((0.0, 0.0))
    );
    for _ in 0..5 {
        trainer.run_episode().unwrap();
    }
    let moved = drift(&before, trainer.online()).expect("two copies of one machine");
    assert!(moved.automata > 0.0 && moved.automata < 1.0, "{moved:?}");
    assert!((0.0..=1.0).contains(&moved.weights), "{moved:?}");
    // Every weight of the first of two machines raised by one, automata untouched: half the weights.
    let mut reweighted = before.clone();
    let clausal::rl::Approximator::PerAction { machines, .. } = &mut reweighted else {
        panic!("small_config is per-action");
    };
    let first = &machines[0];
    let raised: Vec<(usize, u32)> = (0..first.bank().n_clauses())
        .map(|j| (j, first.weights()[j] + 1))
        .collect();
    machines[0] = first
        .pruned(&raised, first.config().threshold, 1_000_000)
        .unwrap();
    let changed = drift(&before, &reweighted).unwrap();
    assert_eq!((changed.automata, changed.weights), (0.0, 0.5));
    // A DQN has no automata to compare.
    let dqn = Trainer::new(presets::get("cartpole-dqn").unwrap().config).unwrap();
    assert_eq!(drift(dqn.online(), dqn.online()), None);
}

#[test]
fn the_terminal_reservoir_keeps_falls_through_training_and_checkpoints() {
    use clausal::rl::trainer::Checkpoint;
    let mut config = small_config();
    config.training.n_step = 3;
    config.training.learning_starts = 50;
    config.training.terminal_reservoir = 4;
    config.training.terminal_share = 0.25;
    let mut trainer = Trainer::new(config.clone()).unwrap();
    // One fall: its last three transitions end in the termination.
    let first = trainer.run_episode().unwrap();
    assert!(!first.win);
    assert_eq!(trainer.replay().reservoir_len(), 3);
    for _ in 0..3 {
        trainer.run_episode().unwrap();
    }
    assert_eq!(
        trainer.replay().reservoir_len(),
        4,
        "full, oldest overwritten"
    );
    let saved = trainer.checkpoint(true);
    let bytes = saved.to_bytes();
    let mut resumed = Trainer::from_checkpoint(Checkpoint::from_bytes(&bytes).unwrap(), source())
        .expect("a checkpoint with a reservoir restores");
    assert_eq!(resumed.replay(), trainer.replay());
    assert_eq!(
        resumed.run_episode().unwrap().episode_return,
        trainer.run_episode().unwrap().episode_return,
        "resuming changes nothing"
    );
    // A stored memory whose reservoir is not the configured one is refused.
    let mut v = serde_json::to_value(trainer.checkpoint(true)).unwrap();
    *v.pointer_mut("/config/training/terminal_reservoir")
        .unwrap() = json!(5);
    let c: Checkpoint = serde_json::from_value(v).unwrap();
    assert!(Trainer::from_checkpoint(c, source()).is_err());
    // A truncated episode's last steps bootstrap and stay out of it: a random MountainCar episode
    // runs into the 200-step limit.
    config.env = "MountainCar-v0".into();
    config.training.learning_starts = u64::MAX;
    let mut car = Trainer::new(config).unwrap();
    assert_eq!(car.run_episode().unwrap().steps, 200);
    assert_eq!(car.replay().reservoir_len(), 0);
}

#[test]
fn policy_averaging_acts_with_the_pool_of_the_last_snapshots_across_checkpoints() {
    use clausal::rl::Approximator;
    use clausal::rl::eval;
    use clausal::rl::trainer::Checkpoint;
    let clauses = |a: &Approximator| match a {
        Approximator::PerAction { machines, .. } => machines
            .iter()
            .map(|m| m.config().clauses)
            .collect::<Vec<_>>(),
        other => panic!("per-action machines, got {}", other.kind()),
    };
    let mut config = small_config();
    config.selection.average_snapshots = 3;
    config.selection.snapshot_every = 2;
    let mut trainer = Trainer::new(config).unwrap();
    trainer.run_episode().unwrap();
    assert_eq!(trainer.acting(), trainer.online(), "no snapshot yet");
    trainer.run_episode().unwrap();
    assert_eq!(clauses(trainer.acting()), [50, 50], "one snapshot");
    for _ in 0..6 {
        trainer.run_episode().unwrap();
    }
    // Snapshots after episodes 2, 4, 6 and 8: the last three are pooled.
    let saved = trainer.checkpoint(true);
    assert_eq!(saved.snapshots.len(), 3);
    assert_eq!(clauses(trainer.acting()), [150, 150]);
    let members: Vec<&Approximator> = saved.snapshots.iter().collect();
    assert_eq!(
        Approximator::pooled(&members).as_ref(),
        Some(trainer.acting())
    );
    assert_ne!(trainer.acting(), trainer.online());
    assert_eq!(
        trainer.served(),
        trainer.acting(),
        "served without keep_best"
    );
    // What is evaluated is the pool, not the learner.
    let pooled = eval::evaluate(trainer.acting(), trainer.source(), 3, 1_000_000, &|| false)
        .unwrap()
        .mean();
    assert_eq!(trainer.evaluate(3).unwrap().mean_return, pooled);
    // A checkpoint keeps the snapshots: resuming acts with the same pool and goes on identically.
    let bytes = saved.to_bytes();
    let mut resumed = Trainer::from_checkpoint(Checkpoint::from_bytes(&bytes).unwrap(), source())
        .expect("a checkpoint with snapshots restores");
    assert_eq!(resumed.acting(), trainer.acting());
    for _ in 0..2 {
        assert_eq!(
            resumed.run_episode().unwrap().episode_return,
            trainer.run_episode().unwrap().episode_return
        );
    }
    assert_eq!(resumed.acting(), trainer.acting());
    // Restored with averaging turned off (1 snapshot), the learner acts itself, not its last
    // snapshot (an episode old after an odd episode).
    trainer.run_episode().unwrap();
    let mut v = serde_json::to_value(trainer.checkpoint(false)).unwrap();
    *v.pointer_mut("/config/selection/average_snapshots")
        .unwrap() = json!(1);
    let off = Trainer::from_checkpoint(serde_json::from_value(v).unwrap(), source()).unwrap();
    assert_eq!(off.acting(), off.online());
    // A snapshot of other machines is refused.
    let mut other = small_config();
    other.approximator.tm_params_mut().unwrap().clauses = 40;
    let mut stray = saved.clone();
    stray.snapshots[0] = Trainer::new(other).unwrap().online().clone();
    assert!(Trainer::from_checkpoint(stray, source()).is_err());
}

#[test]
fn a_kept_best_agent_takes_no_snapshots_and_learns_and_serves_as_without_averaging() {
    let mut plain = small_config();
    plain.selection.keep_best = true;
    plain.selection.eval_every = 2;
    let mut averaged = plain.clone();
    averaged.selection.average_snapshots = 3;
    averaged.selection.snapshot_every = 2;
    let (mut a, mut b) = (
        Trainer::new(plain).unwrap(),
        Trainer::new(averaged).unwrap(),
    );
    for episode in 1..=8 {
        let (ra, rb) = (a.run_episode().unwrap(), b.run_episode().unwrap());
        assert_eq!((ra.episode_return, ra.steps), (rb.episode_return, rb.steps));
        if episode % 2 == 0 {
            let (ea, eb) = (a.evaluate(3).unwrap(), b.evaluate(3).unwrap());
            assert_eq!(ea.mean_return, eb.mean_return);
            assert_eq!(a.consider(&ea).unwrap(), b.consider(&eb).unwrap());
        }
        assert_eq!(b.acting(), b.online(), "the learner acts");
        assert_eq!(a.served(), b.served());
    }
    assert!(b.best().is_some());
    let saved = b.checkpoint(true);
    assert!(saved.snapshots.is_empty(), "a kept best takes no snapshots");
    // Turned off on a restore, averaging starts from the learner and pools from the next snapshot.
    let mut v = serde_json::to_value(saved).unwrap();
    *v.pointer_mut("/config/selection/keep_best").unwrap() = json!(false);
    let mut off = Trainer::from_checkpoint(serde_json::from_value(v).unwrap(), source()).unwrap();
    assert_eq!(off.served(), off.online());
    off.run_episode().unwrap();
    off.run_episode().unwrap();
    assert_ne!(off.acting(), off.online(), "a snapshot after episode 10");
    assert_eq!(off.served(), off.acting());
}

#[test]
fn a_pool_of_copies_of_one_approximator_acts_as_it_does_for_every_machine_kind() {
    use clausal::rl::Approximator;
    let mut shared = presets::get("auto-tm").unwrap().config;
    shared.approximator = serde_json::from_value(json!({
        "kind": "multi_output",
        "encoder": {"kind": "thermometer", "bins": 8},
        "tm": {"clauses": 40, "T": 200}
    }))
    .unwrap();
    for (name, mut config) in [
        ("cartpole-tm", presets::get("cartpole-tm").unwrap().config),
        (
            "mountaincar-tm",
            presets::get("mountaincar-tm").unwrap().config,
        ),
        ("multi_output", shared),
    ] {
        config.approximator.tm_params_mut().unwrap().clauses = 40;
        config.training.learning_starts = 100;
        let mut trainer = Trainer::new(config).unwrap();
        while trainer.steps() < 800 {
            trainer.step().unwrap();
        }
        let one = trainer.online();
        let pooled = Approximator::pooled(&[one, one, one]).expect(name);
        assert_eq!(pooled.kind(), one.kind());
        assert_eq!(pooled.inference_cost(), 3 * one.inference_cost(), "{name}");
        for obs in trainer.replay().recent_obs(50) {
            let (a, b) = (one.q_values(obs).unwrap(), pooled.q_values(obs).unwrap());
            assert!(
                a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9),
                "{name}: {a:?} {b:?}"
            );
        }
    }
    let dqn = Trainer::new(presets::get("cartpole-dqn").unwrap().config).unwrap();
    assert!(
        Approximator::pooled(&[dqn.online()]).is_none(),
        "an MLP has no clauses to pool"
    );
}

#[test]
fn terminal_steps_do_not_bootstrap_but_truncated_ones_do() {
    // Learning is off, so replay holds exactly the episode's 1-step transitions.
    let mut config = small_config();
    config.training.learning_starts = u64::MAX;
    let mut cart = Trainer::new(config.clone()).unwrap();
    let report = cart.run_episode().unwrap();
    assert!(!report.win, "a random CartPole episode falls");
    let replay = cart.replay();
    let n = replay.len();
    assert_eq!(n, report.steps as usize);
    assert_eq!(
        replay.discount(n - 1),
        0.0,
        "the step where the pole fell does not bootstrap"
    );
    assert!((0..n - 1).all(|i| replay.discount(i) == config.gamma));
    assert!((0..n).all(|i| replay.ret(i) == 1.0));
    // MountainCar under a random policy runs into the 200-step limit: every step bootstraps.
    config.env = "MountainCar-v0".into();
    let mut car = Trainer::new(config.clone()).unwrap();
    let report = car.run_episode().unwrap();
    assert_eq!(report.steps, 200);
    assert!(!report.win);
    assert!((0..200).all(|i| car.replay().discount(i) == config.gamma));
    // With 3-step returns, the last steps before a truncation bootstrap with γ² and γ.
    config.training.n_step = 3;
    let mut car = Trainer::new(config.clone()).unwrap();
    car.run_episode().unwrap();
    let g = config.gamma;
    assert_eq!(car.replay().discount(0), g * g * g);
    assert_eq!(car.replay().discount(198), g * g);
    assert_eq!(car.replay().discount(199), g);
    assert_eq!(car.replay().ret(0), -1.0 - g - g * g);
}

/// A short `clausal train` run.
const TRAIN_BRIEFLY: [&str; 7] = [
    "train",
    "--preset",
    "cartpole-tm",
    "--episodes",
    "3",
    "--eval-episodes",
    "2",
];

#[test]
fn train_cli_prints_json_lines_and_a_final_evaluation() {
    let out = clausal(
        &[&TRAIN_BRIEFLY[..], &["--json", "--seed", "5"]].concat(),
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines = stdout_json_lines(&out);
    let kinds: Vec<&str> = lines.iter().map(|l| l["type"].as_str().unwrap()).collect();
    assert_eq!(
        kinds,
        vec!["episode", "episode", "episode", "evaluation", "summary"]
    );
    for field in [
        "episode",
        "return",
        "steps",
        "total_steps",
        "epsilon",
        "win",
        "wall_s",
    ] {
        assert!(lines[0].get(field).is_some(), "episode line has {field}");
    }
    for field in [
        "after_episode",
        "total_steps",
        "mean_return",
        "std_return",
        "win_rate",
        "episodes",
    ] {
        assert!(lines[3].get(field).is_some(), "evaluation line has {field}");
    }
    assert_eq!(lines[3]["episodes"], 2);
    // cartpole-tm keeps its best policy: the summary names the served policy's evaluation beside the
    // learner's last one.
    let summary = &lines[4];
    assert_eq!(summary["serves_best"], true, "{summary}");
    assert!(
        summary["served_evaluation"]["mean_return"].is_f64(),
        "{summary}"
    );
    assert!(
        summary["final_evaluation"]["mean_return"].is_f64(),
        "{summary}"
    );
    // Without --json, a stdout that is not a terminal (this pipe) still gets the summary as JSON.
    let piped = clausal(&TRAIN_BRIEFLY, None);
    assert!(piped.status.success());
    let piped: serde_json::Value = serde_json::from_slice(&piped.stdout).expect("a JSON summary");
    assert_eq!(
        (&piped["type"], &piped["episodes"]),
        (&json!("summary"), &json!(3)),
        "{piped}"
    );
    let list = clausal(&["train", "--list-presets"], None);
    let text = String::from_utf8_lossy(&list.stdout);
    assert!(text.lines().all(|l| l.split('\t').count() == 2));
    assert!(text.contains("cartpole-dqn\t"));
    let wrong_family = clausal(
        &[
            "train",
            "--preset",
            "cartpole-tm",
            "--env",
            "MountainCar-v0",
        ],
        None,
    );
    assert!(!wrong_family.status.success());
    assert!(String::from_utf8_lossy(&wrong_family.stderr).contains("not a version"));
}

#[test]
fn a_trainer_restored_from_a_checkpoint_continues_exactly() {
    use clausal::rl::trainer::Checkpoint;
    for preset in ["cartpole-tm", "cartpole-dqn"] {
        let mut config = presets::get(preset).unwrap().config;
        config.training.learning_starts = 200;
        if let Some(tm) = config.approximator.tm_params_mut() {
            tm.clauses = 60;
        }
        config.training.train_every = config.training.train_every.min(8);
        config.training.updates_per_train = config.training.updates_per_train.min(2);
        let mut straight = Trainer::new(config.clone()).unwrap();
        let all: Vec<f64> = (0..24)
            .map(|_| straight.run_episode().unwrap().episode_return)
            .collect();

        let mut first = Trainer::new(config).unwrap();
        let mut resumed: Vec<f64> = (0..12)
            .map(|_| first.run_episode().unwrap().episode_return)
            .collect();
        // Stop mid-episode too: a few steps into episode 13.
        let mut partial = None;
        for _ in 0..5 {
            partial = partial.or(first.step().unwrap());
        }
        assert!(partial.is_none(), "episode 13 lasts more than 5 steps");
        // The greedy steps of evaluations (what `selection.eval_share` counts) carry over too.
        first.evaluate(2).unwrap();
        assert!(first.greedy_steps() > 0);
        // Stored as binary; as JSON (export files, and checkpoints stored by earlier versions) it
        // reads back the same, and the binary form is smaller.
        let saved = first.checkpoint(true);
        let bytes = saved.to_bytes();
        let text = serde_json::to_vec(&saved).unwrap();
        assert_eq!(Checkpoint::from_bytes(&text).unwrap(), saved);
        assert!(
            bytes.len() * 5 < text.len() * 4,
            "{} vs {}",
            bytes.len(),
            text.len()
        );
        let checkpoint = Checkpoint::from_bytes(&bytes).unwrap();
        assert_eq!(checkpoint, saved);
        let mut second = Trainer::from_checkpoint(checkpoint, source()).unwrap();
        assert_eq!(second.greedy_steps(), first.greedy_steps());
        resumed.extend((0..12).map(|_| second.run_episode().unwrap().episode_return));
        assert_eq!(
            resumed, all,
            "{preset}: resuming from a checkpoint changes nothing"
        );
    }
}

#[test]
fn corrupt_checkpoints_are_errors() {
    use clausal::rl::trainer::Checkpoint;
    let trainer = Trainer::new(small_config()).unwrap();
    let good = serde_json::to_value(trainer.checkpoint(true)).unwrap();
    let mutations: Vec<(&str, serde_json::Value)> = vec![
        ("/obs", json!([0.0, 0.0])),
        ("/env/env", json!("MountainCar-v0")),
        ("/env/state", json!([0.0, 1.0])),
        ("/replay/len", json!(999_999_999)),
        ("/online/machines", json!([])),
        ("/nstep/n", json!(7)),
        ("/config/approximator/tm/clauses", json!(51)),
        // An encoder range that cannot clamp (found by the fuzz tests: it panicked in encode).
        ("/online/encoder/rules/0/lo", json!(5.6e18)),
        ("/online/encoder/rules/1/hi", json!(-1e308)),
    ];
    for (pointer, value) in mutations {
        let mut v = good.clone();
        *v.pointer_mut(pointer)
            .unwrap_or_else(|| panic!("{pointer} exists")) = value;
        let result = serde_json::from_value::<Checkpoint>(v)
            .map_err(|e| e.to_string())
            .and_then(|c| {
                Trainer::from_checkpoint(c, source())
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            });
        assert!(result.is_err(), "{pointer} should be rejected");
    }
}

#[test]
fn rules_merge_thermometer_bits_into_intervals() {
    use clausal::rl::interpret::rule_text;
    use clausal::tm::LiteralRef;
    let e = encoder(
        json!({"kind": "thermometer", "bins": 3, "ranges": {"explicit": [[-1.0, 1.0], [-1.0, 1.0], [-0.2, 0.2], [-1.0, 1.0]]}}),
        "CartPole-v1",
    );
    let lit = |feature, negated| LiteralRef { feature, negated };
    // Bits 0..3 are cart_position ≥ -0.5, ≥ 0, ≥ 0.5; bits 6..9 pole_angle ≥ -0.1, ≥ 0, ≥ 0.1.
    assert_eq!(
        rule_text(&e, &[lit(0, false), lit(1, false), lit(2, true)]),
        "0 ≤ cart_position < 0.5"
    );
    assert_eq!(
        rule_text(&e, &[lit(7, true), lit(0, false)]),
        "cart_position ≥ -0.5 AND pole_angle < 0"
    );
    assert_eq!(
        rule_text(&e, &[lit(8, true), lit(6, true)]),
        "pole_angle < -0.1"
    );
    assert!(rule_text(&e, &[lit(2, false), lit(0, true)]).ends_with("(never true)"));
    let onehot = encoder(
        json!({"kind": "onehot", "bins": 2, "ranges": {"explicit": [[0.0, 1.0], [0.0, 1.0]]}}),
        "MountainCar-v0",
    );
    assert_eq!(
        rule_text(&onehot, &[lit(0, false), lit(3, true)]),
        "position in [0, 0.5) AND NOT velocity in [0.5, 1]"
    );
}

#[test]
fn a_confirmation_that_stops_early_decides_as_the_full_run_would() {
    use clausal::rl::eval::evaluate;
    let trainer = Trainer::new(small_config()).unwrap();
    let (online, env) = (trainer.online(), trainer.source());
    let confirm = |bar| {
        clausal::rl::eval::confirm(online, env, 20, 7, bar)
            .unwrap()
            .mean_return
    };
    let full = evaluate(online, env, 20, 7, &|| false).unwrap();
    let mean = full.mean();
    assert_eq!(confirm(None), Some(mean));
    // A confirmation that runs every episode took the steps the evaluation did.
    let whole = clausal::rl::eval::confirm(online, env, 20, 7, None).unwrap();
    assert_eq!(whole.steps, full.steps);
    assert_eq!(confirm(Some(mean - 1.0)), Some(mean));
    assert_eq!(confirm(Some(mean)), None, "equal is not better");
    // A bar that only a perfect run could pass: the first episode short of the best possible return
    // decides it, and so would the full run.
    let best = trainer.spec().best_episode_return();
    assert!(full.returns.iter().any(|r| *r < best));
    assert_eq!(confirm(Some(best - 1e-9)), None);
}

#[test]
fn a_keep_best_confirmation_judges_by_its_own_episodes_not_the_lucky_evaluation() {
    let mut config = small_config();
    config.selection.keep_best = true;
    config.selection.confirm_episodes = 20;
    let mut trainer = Trainer::new(config.clone()).unwrap();
    let lucky = clausal::rl::EvaluationReport {
        mean_return: 1e9,
        ..clausal::rl::EvaluationReport::empty()
    };
    assert!(
        trainer.consider(&lucky).unwrap(),
        "the first evaluation becomes the best"
    );
    let confirmed = clausal::rl::eval::evaluate(
        trainer.online(),
        trainer.source(),
        20,
        config.eval_seed + clausal::rl::config::CONFIRM_SEED_OFFSET,
        &|| false,
    )
    .unwrap()
    .mean();
    let best = trainer.checkpoint(false).best.unwrap();
    assert_eq!(best.confirmed_return, Some(confirmed));
    // An even luckier evaluation of the same policy is confirmed again, and the same policy does not
    // beat its own confirmation; without confirmation it would replace the best.
    let luckier = clausal::rl::EvaluationReport {
        mean_return: 2e9,
        ..lucky.clone()
    };
    assert!(!trainer.consider(&luckier).unwrap());
    config.selection.confirm_episodes = 0;
    let mut unconfirmed = Trainer::new(config).unwrap();
    assert!(unconfirmed.consider(&lucky).unwrap());
    assert!(unconfirmed.consider(&luckier).unwrap());
}

#[test]
fn a_small_tsetlin_agent_learns_cartpole_within_10_000_steps() {
    // Deterministic (fixed seed), so it depends on no machine's speed: 40-clause machines, cartpole-tm
    // otherwise, its best evaluated policy served as the preset does. A random policy returns about 22.
    let patch = json!({"seed": 3, "selection": {"keep_best": true, "confirm_episodes": 0},
                       "approximator": {"tm": {"clauses": 40, "T": 80}, "value": {"clauses": 40, "T": 80}}});
    let config = presets::resolve(Some("cartpole-tm"), Some(&patch))
        .unwrap()
        .into_inner();
    let mut trainer = Trainer::new(config).unwrap();
    while trainer.steps() < 10_000 {
        trainer.step().unwrap();
        if trainer.steps().is_multiple_of(2_500) {
            let evaluation = trainer.evaluate(10).unwrap();
            trainer.consider(&evaluation).unwrap();
        }
    }
    let served =
        clausal::rl::eval::evaluate(trainer.served(), trainer.source(), 20, 5_000_000, &|| false)
            .unwrap();
    eprintln!("served policy on 20 fresh episodes: {:.1}", served.mean());
    assert!(
        served.mean() >= 100.0,
        "the served policy returns {:.1} on fresh episodes",
        served.mean()
    );
}
