//! `clausal bench rtm` (and `learning`, in its own module): `rtm` trains a Regression Tsetlin Machine on a CSV regression task (the format of
//! `../shared/bench/rtm_task/`) and prints one JSON line per epoch with the fields of the peer script,
//! so Clausal's figures can be set beside pyTsetlinMachine's and TMU's from the same run.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Subcommand};
use clausal::tm::{Literals, Regressor, TmConfig};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde_json::json;

use super::CliError;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Fit and evaluate an RTM on CSV files with a `y` column and bit columns named `x…`.
    Rtm(RtmArgs),
    /// Train a preset on many seeds and evaluate the policies the agents serve on unseen seeds.
    Learning(super::learning_cmd::LearningArgs),
}

#[derive(Debug, Args)]
pub struct RtmArgs {
    /// Training CSV.
    #[arg(long)]
    train: PathBuf,
    /// Test CSV.
    #[arg(long)]
    test: PathBuf,
    #[arg(long, default_value_t = 2000)]
    clauses: usize,
    /// Vote threshold T.
    #[arg(long = "T", default_value_t = 10000)]
    threshold: u32,
    /// Specificity.
    #[arg(long, default_value_t = 5.0)]
    s: f64,
    /// Integer-weighted clauses.
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    weighted: bool,
    #[arg(long, default_value_t = 3)]
    epochs: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// A regression data set: targets and input bits.
struct Dataset {
    y: Vec<f64>,
    inputs: Vec<Literals>,
}

/// Reads a CSV whose header names a `y` column and bit columns starting with `x`; other columns are
/// ignored.
fn read_csv(path: &Path) -> Result<Dataset, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or("empty CSV file")?.split(',').collect();
    let y_col = header
        .iter()
        .position(|h| h.trim() == "y")
        .ok_or("CSV header has no `y` column")?;
    let x_cols: Vec<usize> = (0..header.len())
        .filter(|&i| header[i].trim().starts_with('x'))
        .collect();
    if x_cols.is_empty() {
        return Err("CSV header has no bit columns (named x…)".into());
    }
    let mut data = Dataset {
        y: Vec::new(),
        inputs: Vec::new(),
    };
    let mut bits = vec![false; x_cols.len()];
    for (n, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split(',').collect();
        let bad = || format!("{}: line {} is malformed", path.display(), n + 2);
        if fields.len() != header.len() {
            return Err(bad().into());
        }
        data.y
            .push(fields[y_col].trim().parse().map_err(|_| bad())?);
        for (bit, &c) in bits.iter_mut().zip(&x_cols) {
            *bit = match fields[c].trim() {
                "0" => false,
                "1" => true,
                _ => return Err(bad().into()),
            };
        }
        data.inputs.push(Literals::from_bits(&bits));
    }
    Ok(data)
}

pub fn run(cmd: BenchCommand) -> Result<(), CliError> {
    match cmd {
        BenchCommand::Rtm(args) => rtm(args),
        BenchCommand::Learning(args) => super::learning_cmd::run(args),
    }
}

fn rtm(args: RtmArgs) -> Result<(), CliError> {
    let train = read_csv(&args.train)?;
    let test = read_csv(&args.test)?;
    let n_features = train.inputs[0].n_features();
    if test.inputs.first().map(Literals::n_features) != Some(n_features) {
        return Err("train and test files have different bit columns".into());
    }
    let (y_min, y_max) = train
        .y
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &y| {
            (lo.min(y), hi.max(y))
        });
    let config = TmConfig {
        clauses: args.clauses,
        threshold: args.threshold,
        s: args.s,
        weighted: args.weighted,
        y_min,
        y_max,
        seed: args.seed,
        ..TmConfig::default()
    };
    let mut machine = Regressor::new(config, n_features)?;
    let mut order: Vec<usize> = (0..train.y.len()).collect();
    let mut shuffle_rng = clausal::tm::random::TmRng::seed_from_u64(args.seed);
    let mut predictions = Vec::with_capacity(test.y.len());
    for epoch in 1..=args.epochs {
        order.shuffle(&mut shuffle_rng);
        let start = Instant::now();
        for &i in &order {
            machine.fit(&train.inputs[i], train.y[i]);
        }
        let fit_s = start.elapsed().as_secs_f64();

        predictions.clear();
        let start = Instant::now();
        machine.predict_batch(&test.inputs, &mut predictions);
        let batch_s = start.elapsed().as_secs_f64();

        let start = Instant::now();
        let single_sum: f64 = test.inputs.iter().map(|x| machine.predict(x)).sum();
        let single_s = start.elapsed().as_secs_f64();
        let batch_sum: f64 = predictions.iter().sum();
        if (single_sum - batch_sum).abs() > 1e-6 * batch_sum.abs().max(1.0) {
            return Err("batched and single predictions disagree".into());
        }

        let n = test.y.len() as f64;
        let (abs, sq) = predictions
            .iter()
            .zip(&test.y)
            .fold((0.0, 0.0), |(a, s), (p, y)| {
                (a + (p - y).abs(), s + (p - y) * (p - y))
            });
        let line = json!({
            "library": "clausal",
            "weighted": args.weighted,
            "clauses": args.clauses,
            "T": args.threshold,
            "s": args.s,
            "epoch": epoch,
            "fit_s": round(fit_s, 4),
            "fit_samples_per_s": (train.y.len() as f64 / fit_s).round(),
            "predict_us_per_sample": round(1e6 * batch_s / n, 3),
            "predict_single_us_per_sample": round(1e6 * single_s / n, 3),
            "test_mae": round(abs / n, 3),
            "test_rmse": round((sq / n).sqrt(), 3),
        });
        println!("{line}");
    }
    Ok(())
}

fn round(x: f64, digits: i32) -> f64 {
    let f = 10f64.powi(digits);
    (x * f).round() / f
}
