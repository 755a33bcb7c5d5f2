//! The tree learner behind compact policies: best-split-first growth over labelled states, by counted
//! errors or Gini impurity, within a policy's rule and condition limits.

use super::Limits;

/// A state the tree learns from: an observation and the full agent's action there.
pub(super) struct Labelled {
    pub(super) obs: Vec<f32>,
    pub(super) label: usize,
}

/// A node's region: per feature the (low, high) bounds its path implies.
pub(super) type Bounds = Vec<(Option<f64>, Option<f64>)>;

/// A leaf of the growing tree: its region, the features its path splits on, and its states.
pub(super) struct Leaf {
    pub(super) bounds: Bounds,
    pub(super) features: Vec<usize>,
    pub(super) samples: Vec<usize>,
    pub(super) label: usize,
}

/// How a tree ranks splits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Criterion {
    /// How many more labels the split gets right.
    Errors,
    /// How much it lowers the Gini impurity (in samples): it also takes splits that fix no label yet
    /// but separate the actions for a later split, which counting errors never takes.
    Gini,
}

/// Gini impurity of a set of `n` labels with these counts, times `n`.
pub(super) fn gini_mass(counts: &[usize]) -> f64 {
    let n: usize = counts.iter().sum();
    if n == 0 {
        return 0.0;
    }
    let squares: f64 = counts.iter().map(|&c| (c * c) as f64).sum();
    n as f64 - squares / n as f64
}

/// The best split of a leaf: feature, threshold, how much better it is by the tree's criterion, and
/// its two sides with their labels.
pub(super) struct Split {
    pub(super) feature: usize,
    pub(super) threshold: f64,
    pub(super) gain: f64,
    pub(super) left: (Vec<usize>, usize),
    pub(super) right: (Vec<usize>, usize),
}

/// Candidate thresholds per feature and leaf.
pub(super) const CANDIDATES: usize = 48;
/// A split must fix at least this share of a leaf's labels (and at least two), against noise.
pub(super) const MIN_GAIN_SHARE: f64 = 0.002;

pub(super) fn label_counts(samples: &[usize], data: &[Labelled], n_actions: usize) -> Vec<usize> {
    let mut counts = vec![0usize; n_actions];
    for &i in samples {
        counts[data[i].label] += 1;
    }
    counts
}

/// The most frequent label of these counts (ties to the lowest action) and its count.
pub(super) fn majority_of(counts: &[usize]) -> (usize, usize) {
    let label = (0..counts.len())
        .max_by_key(|&a| (counts[a], std::cmp::Reverse(a)))
        .unwrap_or(0);
    (label, counts.get(label).copied().unwrap_or(0))
}

pub(super) fn majority(samples: &[usize], data: &[Labelled], n_actions: usize) -> (usize, usize) {
    majority_of(&label_counts(samples, data, n_actions))
}

/// The best split of `leaf` by `criterion`, if it gains enough. Each feature's candidate thresholds
/// (midpoints between at most [`CANDIDATES`] evenly spaced distinct values) are scored in one sweep
/// over the leaf's states sorted by that feature; only the winner's two sides are built.
pub(super) fn best_split(
    leaf: &Leaf,
    data: &[Labelled],
    n_actions: usize,
    limits: Limits,
    criterion: Criterion,
    extent: &[Extent],
) -> Option<Split> {
    let total = label_counts(&leaf.samples, data, n_actions);
    let correct = majority_of(&total).1;
    let impurity = gini_mass(&total);
    if data.is_empty() {
        return None;
    }
    // (gain, feature, threshold) of the best candidate so far.
    let mut best: Option<(f64, usize, f64)> = None;
    let mut sorted: Vec<(f32, usize)> = Vec::with_capacity(leaf.samples.len());
    let mut values: Vec<f32> = Vec::with_capacity(leaf.samples.len());
    let mut left = vec![0usize; n_actions];
    let mut right = vec![0usize; n_actions];
    for (feature, extent) in extent.iter().enumerate() {
        if !leaf.features.contains(&feature) && leaf.features.len() >= limits.max_conditions {
            continue;
        }
        sorted.clear();
        sorted.extend(
            leaf.samples
                .iter()
                .map(|&i| (data[i].obs[feature], data[i].label)),
        );
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
        values.clear();
        values.extend(sorted.iter().map(|s| s.0));
        values.dedup();
        if values.len() < 2 {
            continue;
        }
        let step = (values.len() - 1).div_ceil(CANDIDATES).max(1);
        left.fill(0);
        let mut next = 0;
        let (low, high) = leaf.bounds[feature];
        let low = low.unwrap_or(extent.low);
        let high = high.unwrap_or(extent.high);
        for k in (0..values.len() - 1).step_by(step) {
            let threshold = (f64::from(values[k]) + f64::from(values[k + 1])) / 2.0;
            while next < sorted.len() && f64::from(sorted[next].0) < threshold {
                left[sorted[next].1] += 1;
                next += 1;
            }
            // Neither side may be a sliver of the feature's range.
            let narrowest = extent.min_width;
            if threshold - low < narrowest || high - threshold < narrowest {
                continue;
            }
            for (r, (t, l)) in right.iter_mut().zip(total.iter().zip(&left)) {
                *r = t - l;
            }
            let gain = match criterion {
                Criterion::Errors => {
                    (majority_of(&left).1 + majority_of(&right).1).saturating_sub(correct) as f64
                }
                Criterion::Gini => impurity - gini_mass(&left) - gini_mass(&right),
            };
            if best.is_none_or(|(g, _, _)| gain > g) {
                best = Some((gain, feature, threshold));
            }
        }
    }
    let floor = (leaf.samples.len() as f64 * MIN_GAIN_SHARE).ceil().max(2.0);
    let (gain, feature, threshold) = best.filter(|&(gain, _, _)| gain >= floor)?;
    let (left, right): (Vec<usize>, Vec<usize>) = leaf
        .samples
        .iter()
        .partition(|&&i| f64::from(data[i].obs[feature]) < threshold);
    let left_label = majority(&left, data, n_actions).0;
    let right_label = majority(&right, data, n_actions).0;
    Some(Split {
        feature,
        threshold,
        gain,
        left: (left, left_label),
        right: (right, right_label),
    })
}

/// A feature's range over the states a tree learns from, and the narrowest interval a rule may give
/// it there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Extent {
    pub(super) low: f64,
    pub(super) high: f64,
    pub(super) min_width: f64,
}

/// Every feature's extent over `data`, with `share` of its range as the narrowest interval.
pub(super) fn extents(data: &[Labelled], share: f64) -> Vec<Extent> {
    let dim = data.first().map_or(0, |d| d.obs.len());
    (0..dim)
        .map(|f| {
            let (low, high) = data
                .iter()
                .map(|d| f64::from(d.obs[f]))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            Extent {
                low,
                high,
                min_width: share.max(0.0) * (high - low).max(0.0),
            }
        })
        .collect()
}

/// Grows a tree on `data` within `limits` and returns its leaves; `default` is the action whose
/// leaves need no rule. No leaf's interval of a feature is narrower than `limits.min_interval_share`
/// of the feature's range over `data` (the rollouts it learns from).
pub(super) fn grow(
    data: &[Labelled],
    n_actions: usize,
    limits: Limits,
    default: usize,
    criterion: Criterion,
) -> Vec<Leaf> {
    let extent = extents(data, limits.min_interval_share);
    let dim = data.first().map_or(0, |d| d.obs.len());
    let all: Vec<usize> = (0..data.len()).collect();
    let (label, _) = majority(&all, data, n_actions);
    let root = Leaf {
        bounds: vec![(None, None); dim],
        features: Vec::new(),
        samples: all,
        label,
    };
    // Each leaf with its best split, found once when the leaf is made.
    let split_of = |leaf: &Leaf| best_split(leaf, data, n_actions, limits, criterion, &extent);
    let mut leaves = vec![(split_of(&root), root)];
    loop {
        // The split that gains most by the criterion without pushing an action past its rule limit.
        let leaves_per_action: Vec<usize> = (0..n_actions)
            .map(|a| leaves.iter().filter(|(_, l)| l.label == a).count())
            .collect();
        let mut chosen: Option<(usize, f64)> = None;
        for (i, (split, leaf)) in leaves.iter().enumerate() {
            let Some(split) = split else {
                continue;
            };
            let mut counts = leaves_per_action.clone();
            counts[leaf.label] -= 1;
            counts[split.left.1] += 1;
            counts[split.right.1] += 1;
            let fits =
                (0..n_actions).all(|a| a == default || counts[a] <= limits.max_rules_per_action);
            if fits && chosen.is_none_or(|(_, gain)| split.gain > gain) {
                chosen = Some((i, split.gain));
            }
        }
        let Some((i, _)) = chosen else {
            return leaves.into_iter().map(|(_, leaf)| leaf).collect();
        };
        let (split, leaf) = leaves.swap_remove(i);
        let split = split.expect("the chosen leaf has a split");
        let mut features = leaf.features.clone();
        if !features.contains(&split.feature) {
            features.push(split.feature);
        }
        let mut left_bounds = leaf.bounds.clone();
        left_bounds[split.feature].1 = Some(
            left_bounds[split.feature]
                .1
                .map_or(split.threshold, |h| h.min(split.threshold)),
        );
        let mut right_bounds = leaf.bounds;
        right_bounds[split.feature].0 = Some(
            right_bounds[split.feature]
                .0
                .map_or(split.threshold, |l| l.max(split.threshold)),
        );
        for child in [
            Leaf {
                bounds: left_bounds,
                features: features.clone(),
                samples: split.left.0,
                label: split.left.1,
            },
            Leaf {
                bounds: right_bounds,
                features,
                samples: split.right.0,
                label: split.right.1,
            },
        ] {
            leaves.push((split_of(&child), child));
        }
    }
}
