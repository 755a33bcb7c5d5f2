//! Tsetlin-machine core through the public API: learning on a task shaped like the shared benchmark,
//! determinism, serde round trips, and predictions that stay in range.

use clausal::tm::{Literals, MultiOutputRegressor, Regressor, TmConfig};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};

/// The shared benchmark's target: 50·(1 + 0.4 sin πu₀ + 0.3 cos πu₁·u₂ + 0.3(2u₃² − 1)), in [0, 100].
fn target(u: &[f64; 4]) -> f64 {
    use std::f64::consts::PI;
    50.0 * (1.0
        + 0.4 * (PI * u[0]).sin()
        + 0.3 * (PI * u[1]).cos() * u[2]
        + 0.3 * (2.0 * u[3] * u[3] - 1.0))
}

/// Samples of the benchmark task: 4 features in U[-1, 1], each one-hot into 16 bins (64 bits).
fn task(n: usize, seed: u64) -> (Vec<Literals>, Vec<[f64; 4]>) {
    let mut rng = clausal::tm::random::TmRng::seed_from_u64(seed);
    let mut inputs = Vec::with_capacity(n);
    let mut points = Vec::with_capacity(n);
    for _ in 0..n {
        let u: [f64; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let bins: [usize; 4] = u.map(|x| (((x + 1.0) / 2.0 * 16.0) as usize).min(15));
        inputs.push(Literals::from_bits(
            &(0..64).map(|i| bins[i / 16] == i % 16).collect::<Vec<_>>(),
        ));
        points.push(u);
    }
    (inputs, points)
}

fn mae(pred: &[f64], truth: &[f64]) -> f64 {
    pred.iter()
        .zip(truth)
        .map(|(p, y)| (p - y).abs())
        .sum::<f64>()
        / pred.len() as f64
}

fn mean_predictor_mae(train: &[f64], test: &[f64]) -> f64 {
    let mean = train.iter().sum::<f64>() / train.len() as f64;
    mae(&vec![mean; test.len()], test)
}

fn config(clauses: usize, threshold: u32, weighted: bool, seed: u64) -> TmConfig {
    TmConfig {
        clauses,
        threshold,
        s: 3.0,
        weighted,
        y_min: 0.0,
        y_max: 100.0,
        seed,
        ..TmConfig::default()
    }
}

#[test]
fn plain_weighted_and_multi_output_machines_beat_the_mean_predictor() {
    let (train_x, train_u) = task(3000, 11);
    let (test_x, test_u) = task(1000, 12);
    let train_y: Vec<f64> = train_u.iter().map(target).collect();
    let test_y: Vec<f64> = test_u.iter().map(target).collect();
    // A second output: the mirror image of the first, so the shared bank must serve both.
    let train_y2: Vec<f64> = train_y.iter().map(|y| 100.0 - y).collect();
    let test_y2: Vec<f64> = test_y.iter().map(|y| 100.0 - y).collect();
    let baseline = mean_predictor_mae(&train_y, &test_y);

    let mut plain = Regressor::new(config(600, 300, false, 1), 64).unwrap();
    let mut weighted = Regressor::new(config(500, 2500, true, 2), 64).unwrap();
    let mut multi = MultiOutputRegressor::new(config(800, 2500, true, 3), 64, 2).unwrap();
    for _ in 0..5 {
        for (i, x) in train_x.iter().enumerate() {
            plain.fit(x, train_y[i]);
            weighted.fit(x, train_y[i]);
            multi.fit(x, 0, train_y[i]);
            multi.fit(x, 1, train_y2[i]);
        }
    }
    let mut out = Vec::new();
    plain.predict_batch(&test_x, &mut out);
    let plain_mae = mae(&out, &test_y);
    out.clear();
    weighted.predict_batch(&test_x, &mut out);
    let weighted_mae = mae(&out, &test_y);
    let multi0: Vec<f64> = test_x.iter().map(|x| multi.predict(x, 0)).collect();
    let multi1: Vec<f64> = test_x.iter().map(|x| multi.predict(x, 1)).collect();
    let (m0, m1) = (mae(&multi0, &test_y), mae(&multi1, &test_y2));
    eprintln!(
        "mean {baseline:.2} plain {plain_mae:.2} weighted {weighted_mae:.2} multi {m0:.2}/{m1:.2}"
    );
    // For scale: least squares on these bits reaches about 0.35× the mean predictor's error. Measured
    // over two data/machine seed sets, the plain RTM reached 0.53–0.58×, the weighted and multi-output
    // machines 0.43–0.47×; the bounds leave a margin for other seeds while still demanding that each
    // machine has learnt most of the task's structure.
    assert!(
        plain_mae < 0.7 * baseline,
        "plain: MAE {plain_mae:.2} vs mean predictor {baseline:.2}"
    );
    for (name, err) in [("weighted", weighted_mae), ("multi 0", m0), ("multi 1", m1)] {
        assert!(
            err < 0.55 * baseline,
            "{name}: MAE {err:.2} vs mean predictor {baseline:.2}"
        );
    }
}

fn trained_pair(seed: u64) -> (Regressor, MultiOutputRegressor, Vec<Literals>) {
    let (xs, us) = task(300, seed);
    let mut single = Regressor::new(config(50, 300, true, seed), 64).unwrap();
    let mut multi = MultiOutputRegressor::new(config(50, 300, true, seed), 64, 3).unwrap();
    for (x, u) in xs.iter().zip(&us) {
        single.fit(x, target(u));
        multi.fit(x, (u[0] > 0.0) as usize, target(u));
    }
    (single, multi, xs)
}

#[test]
fn same_seed_and_data_give_identical_machines_and_other_seeds_do_not() {
    let (a, ma, _) = trained_pair(5);
    let (b, mb, _) = trained_pair(5);
    assert_eq!(a, b);
    assert_eq!(ma, mb);
    let (c, _, _) = trained_pair(6);
    assert_ne!(a, c);
}

#[test]
fn serde_round_trip_gives_an_identical_machine() {
    let (single, multi, xs) = trained_pair(9);
    let text = serde_json::to_string(&single).unwrap();
    let back: Regressor = serde_json::from_str(&text).unwrap();
    assert_eq!(back, single);
    assert!(xs.iter().all(|x| back.predict(x) == single.predict(x)));
    let text = serde_json::to_string(&multi).unwrap();
    let back: MultiOutputRegressor = serde_json::from_str(&text).unwrap();
    assert_eq!(back, multi);
    // The restored machine keeps learning exactly as the original would.
    let (mut a, mut b) = (
        single.clone(),
        serde_json::from_str::<Regressor>(&serde_json::to_string(&single).unwrap()).unwrap(),
    );
    for x in &xs[..50] {
        a.fit(x, 70.0);
        b.fit(x, 70.0);
    }
    assert_eq!(a, b);
}

#[test]
fn corrupt_serialized_banks_are_errors_not_panics() {
    let (single, _, _) = trained_pair(3);
    let mut value = serde_json::to_value(&single).unwrap();
    value["bank"]["planes"] = serde_json::json!("AAAA");
    assert!(serde_json::from_value::<Regressor>(value.clone()).is_err());
    value["bank"]["planes"] = serde_json::json!("not base64!");
    assert!(serde_json::from_value::<Regressor>(value).is_err());
}

#[test]
fn explanations_list_fired_clauses_with_shares_summing_to_one() {
    let (single, multi, xs) = trained_pair(4);
    for x in &xs[..20] {
        let e = single.explain(x);
        assert_eq!(e.value, single.predict(x));
        if !e.fired.is_empty() {
            let total: f64 = e.fired.iter().map(|c| c.share.abs()).sum();
            assert!((total - 1.0).abs() < 1e-9);
            let votes: i64 = e.fired.iter().map(|c| c.weight).sum();
            assert_eq!(votes.min(300), e.votes);
        }
        for c in &e.fired {
            assert!(
                !c.literals.is_empty(),
                "empty clauses never fire when predicting"
            );
            assert!(single.bank().fires_predicting(c.clause, x.words()));
        }
        let m = multi.explain(x, 2);
        assert_eq!(m.output, 2);
        assert_eq!(m.value, multi.predict(x, 2));
    }
    let importance = single.literal_importance();
    assert_eq!(importance.len(), 128);
    assert!(importance.iter().any(|&v| v > 0.0));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Whatever the targets (even far outside the range) and hyperparameters, predictions stay in
    /// [y_min, y_max].
    #[test]
    fn predictions_stay_in_range(
        seed in any::<u64>(),
        clauses in 1usize..40,
        threshold in 1u32..200,
        weighted in any::<bool>(),
        y_min in -50.0f64..0.0,
        span in 0.5f64..100.0,
        targets in proptest::collection::vec(-500.0f64..500.0, 1..80),
    ) {
        let config = TmConfig { clauses, threshold, weighted, y_min, y_max: y_min + span, seed, ..TmConfig::default() };
        let mut single = Regressor::new(config.clone(), 16).unwrap();
        let mut multi = MultiOutputRegressor::new(config, 16, 2).unwrap();
        let (xs, _) = task(targets.len(), seed);
        let xs: Vec<Literals> = xs.iter().map(|x| Literals::from_bits(&(0..16).map(|i| x.bit(i * 4)).collect::<Vec<_>>())).collect();
        for (x, &y) in xs.iter().zip(&targets) {
            single.fit(x, y);
            multi.fit(x, 1, y);
            let p = single.predict(x);
            prop_assert!(p >= y_min && p <= y_min + span);
            for o in 0..2 {
                let q = multi.predict(x, o);
                prop_assert!(q >= y_min && q <= y_min + span);
            }
        }
    }
}
