//! Thermometer thresholds: evenly spaced, or at the quantiles of observed values.

/// `n` thresholds splitting [lo, hi] into n + 1 equal parts (the interior edges).
pub fn even_thresholds(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| lo + (hi - lo) * i as f64 / (n + 1) as f64)
        .collect()
}

/// `n` thresholds at the i/(n+1) quantiles of `values` (clamped into [lo, hi]); repeated quantiles
/// (a feature that takes few values) are spread apart so every threshold is distinct. With no
/// values, falls back to evenly spaced thresholds.
pub fn quantile_thresholds(values: &[f64], n: usize, lo: f64, hi: f64) -> Vec<f64> {
    let mut sorted: Vec<f64> = values
        .iter()
        .filter(|v| v.is_finite())
        .map(|v| v.clamp(lo, hi))
        .collect();
    if sorted.is_empty() {
        return even_thresholds(lo, hi, n);
    }
    sorted.sort_by(f64::total_cmp);
    let mut thresholds: Vec<f64> = (1..=n)
        .map(|i| {
            let rank = (i as f64 / (n + 1) as f64 * (sorted.len() - 1) as f64).round() as usize;
            sorted[rank]
        })
        .collect();
    let min_gap = (hi - lo) * 1e-6;
    for i in 1..thresholds.len() {
        if thresholds[i] <= thresholds[i - 1] {
            thresholds[i] = thresholds[i - 1] + min_gap;
        }
    }
    thresholds
}
