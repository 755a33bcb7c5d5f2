//! The episode runners: greedy episodes of rollouts, policy builds and warm-up run one at a time
//! through [`run_episode`]; those of evaluations and keep-best confirmations run side by side (a
//! remote client then answers many steps at once, while the machine acts for the other half of the
//! lanes), each exactly as it would alone. Every episode runs on an environment made by the agent's
//! [`EnvSource`], embedded or remote, with an [`Actor`] choosing the actions. Training steps are the
//! trainer's own (it can stop between any two), but its environment comes from the same source.

use serde::{Deserialize, Serialize};

use super::approximator::{Approximator, greedy};
use crate::env::{EnvError, EnvSource, Environment, Slot, StepOutcome};
use crate::timestamp::Timestamp;
use crate::tm::Literals;

/// Greedy evaluation results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationReport {
    /// Training episodes completed before the evaluation.
    pub after_episode: u64,
    /// Environment steps completed before the evaluation.
    pub total_steps: u64,
    /// Mean return.
    pub mean_return: f64,
    /// Population standard deviation of the returns.
    pub std_return: f64,
    /// Fraction of episodes won.
    pub win_rate: f64,
    /// Episodes run.
    pub episodes: u32,
    /// When the evaluation finished (absent in records from before timestamps were kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<Timestamp>,
}

/// The outcome of greedy episodes, before it is tied to a point in training.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// Return of each episode.
    pub returns: Vec<f64>,
    /// Wins.
    pub wins: u32,
    /// Environment steps of all the episodes.
    pub steps: u64,
}

impl EvaluationReport {
    /// A report of no episodes (a placeholder until one is run).
    pub fn empty() -> Self {
        Self {
            after_episode: 0,
            total_steps: 0,
            mean_return: 0.0,
            std_return: 0.0,
            win_rate: 0.0,
            episodes: 0,
            time: None,
        }
    }
}

impl Evaluation {
    /// The mean return (0 for no episodes).
    pub fn mean(&self) -> f64 {
        self.returns.iter().sum::<f64>() / self.returns.len().max(1) as f64
    }

    /// The report at a point in training.
    pub fn report(&self, after_episode: u64, total_steps: u64) -> EvaluationReport {
        let n = self.returns.len().max(1) as f64;
        let mean = self.returns.iter().sum::<f64>() / n;
        let var = self
            .returns
            .iter()
            .map(|r| (r - mean) * (r - mean))
            .sum::<f64>()
            / n;
        EvaluationReport {
            after_episode,
            total_steps,
            mean_return: mean,
            std_return: var.sqrt(),
            win_rate: f64::from(self.wins) / n,
            episodes: self.returns.len() as u32,
            time: Some(Timestamp::now()),
        }
    }
}

/// Chooses the actions of an episode and sees what each did.
pub trait Actor {
    /// The action to take in the environment's current state.
    fn act(&mut self, env: &dyn Environment) -> usize;
    /// What the action taken did (called after every step).
    fn observe(&mut self, _action: usize, _outcome: &StepOutcome) {}
}

/// An [`Actor`] from a function of the observation.
pub struct ByObservation<F>(pub F);

impl<F: FnMut(&[f32]) -> usize> Actor for ByObservation<F> {
    fn act(&mut self, env: &dyn Environment) -> usize {
        (self.0)(env.observation())
    }
}

/// The greedy policy of an approximator, with its buffers.
pub struct Greedy<'a> {
    approximator: &'a Approximator,
    scratch: Literals,
    q: Vec<f64>,
}

impl<'a> Greedy<'a> {
    /// The greedy policy of `approximator`.
    pub fn new(approximator: &'a Approximator) -> Self {
        Self {
            approximator,
            scratch: approximator.scratch(),
            q: vec![0.0; approximator.n_actions()],
        }
    }

    /// The Q-values of an observation (checked by the environment that produced it).
    pub fn q_values(&mut self, obs: &[f32]) -> &[f64] {
        self.approximator
            .q_values_with(obs, &mut self.scratch, &mut self.q)
            .expect("environment observations have the environment's length");
        &self.q
    }

    /// The greedy action for an observation.
    pub fn action(&mut self, obs: &[f32]) -> usize {
        greedy(self.q_values(obs))
    }
}

impl Actor for Greedy<'_> {
    fn act(&mut self, env: &dyn Environment) -> usize {
        self.action(env.observation())
    }
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EpisodeEnd {
    /// Sum of rewards.
    pub total: f64,
    /// Steps taken.
    pub steps: u32,
    /// Whether it counts as a win for its environment.
    pub win: bool,
}

impl EpisodeEnd {
    /// The end of an episode of `env` whose last step had `outcome`, `total` and `steps` in all.
    fn of(env: &dyn Environment, outcome: &StepOutcome, total: f64, steps: u32) -> Self {
        let spec = env.spec();
        let win = spec
            .win
            .is_win(spec, outcome.terminated, outcome.truncated, total);
        Self { total, steps, win }
    }
}

/// Runs one episode of `actor` from `reset(seed)`; `None` when `cancelled` turned true first (checked
/// before every step; the episode under way is dropped).
pub fn run_episode(
    env: &mut dyn Environment,
    seed: Option<u64>,
    actor: &mut dyn Actor,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<EpisodeEnd>, EnvError> {
    env.try_reset(seed)?;
    let mut total = 0.0;
    let mut steps = 0u32;
    loop {
        if cancelled() {
            return Ok(None);
        }
        let action = actor.act(env);
        let outcome = env.step(action)?;
        actor.observe(action, &outcome);
        total += outcome.reward;
        steps += 1;
        if outcome.done() {
            return Ok(Some(EpisodeEnd::of(env, &outcome, total, steps)));
        }
    }
}

/// Runs `episodes` episodes of `actor` on the source's greedy slot, episode i reset with
/// `first_seed + i`; stops early (with the episodes so far) once `cancelled` turns true.
pub fn run_episodes(
    source: &EnvSource,
    episodes: u32,
    first_seed: u64,
    actor: &mut dyn Actor,
    cancelled: &dyn Fn() -> bool,
) -> Result<Evaluation, EnvError> {
    let mut env = source.make(Slot::Greedy)?;
    let mut evaluation = Evaluation {
        returns: Vec::with_capacity(episodes as usize),
        wins: 0,
        steps: 0,
    };
    for i in 0..episodes {
        let seed = first_seed.wrapping_add(u64::from(i));
        match run_episode(env.as_mut(), Some(seed), actor, cancelled)? {
            Some(end) => {
                evaluation.returns.push(end.total);
                evaluation.wins += u32::from(end.win);
                evaluation.steps += u64::from(end.steps);
            }
            None => break,
        }
    }
    Ok(evaluation)
}

/// Most greedy episodes an evaluation steps side by side.
pub const LANES: u32 = 16;
/// Greedy episodes a confirmation that may settle early steps side by side: it may settle after its
/// first few episodes, and every lane plays as many steps as the first episode before it can, so fewer
/// lanes waste fewer. One that cannot (the best possible return is not known) takes [`LANES`].
const SETTLING_LANES: u32 = 4;

/// One of the environments [`run_side_by_side`] steps, with the episode it plays.
struct Lane {
    env: Box<dyn Environment>,
    episode: u32,
    total: f64,
    steps: u32,
    action: usize,
    ended: bool,
}

impl Lane {
    /// Lane `i` of `source`, started on episode `i`.
    fn open(source: &EnvSource, i: u32, first_seed: u64) -> Result<Self, EnvError> {
        let mut lane = Lane {
            env: source.make(Slot::Lane(i))?,
            episode: i,
            total: 0.0,
            steps: 0,
            action: 0,
            ended: false,
        };
        lane.start(i, first_seed)?;
        Ok(lane)
    }

    /// Resets the lane's environment for `episode`, seeded `first_seed + episode`.
    fn start(&mut self, episode: u32, first_seed: u64) -> Result<(), EnvError> {
        self.env
            .try_reset(Some(first_seed.wrapping_add(u64::from(episode))))?;
        self.episode = episode;
        self.total = 0.0;
        self.steps = 0;
        self.ended = false;
        Ok(())
    }
}

/// What [`run_side_by_side`] played: each episode's end (by index; `None` for one it did not
/// finish) and every step it took, finished or not.
struct SideBySide {
    ends: Vec<Option<EpisodeEnd>>,
    steps: u64,
}

impl SideBySide {
    /// The returns of the episodes that ended one after the other from the first: (count, sum).
    fn first_returns(ends: &[Option<EpisodeEnd>]) -> (u32, f64) {
        ends.iter()
            .map_while(|e| e.map(|e| e.total))
            .fold((0, 0.0), |(n, total), r| (n + 1, total + r))
    }
}

/// Greedy episodes `0..episodes` of `approximator`, episode i reset with `first_seed + i`, on up to
/// `lanes` environments (slots [`Slot::Lane`]) side by side, and a lane whose episode ended starts
/// the next one. Each episode plays exactly as it would alone (the policy is fixed, and every episode
/// has its own environment and seed). The lanes step in two halves, in turn: a half's steps all start
/// before any is awaited (they reach a remote client as one batch), and the machine acts for one half
/// while the client steps the other. `settled(ends)`, asked after every round (each lane one step)
/// with each episode's end so far (by index), stops the run there when true.
fn run_side_by_side(
    approximator: &Approximator,
    source: &EnvSource,
    (episodes, lanes): (u32, u32),
    first_seed: u64,
    mut settled: impl FnMut(&[Option<EpisodeEnd>]) -> bool,
) -> Result<SideBySide, EnvError> {
    let mut actor = Greedy::new(approximator);
    let mut played = SideBySide {
        ends: vec![None; episodes as usize],
        steps: 0,
    };
    let opened = episodes.min(lanes);
    let mut first = (0..opened)
        .map(|i| Lane::open(source, i, first_seed))
        .collect::<Result<Vec<_>, _>>()?;
    let second = first.split_off(first.len().div_ceil(2));
    let mut halves = [first, second];
    let mut next = opened;
    for half in &mut halves {
        begin_round(&mut actor, source, half);
    }
    while halves.iter().any(|half| !half.is_empty()) {
        for h in 0..2 {
            finish_round(&mut halves[h], &mut played)?;
            // A round is over once the second half (or the first, if the second has no lanes left)
            // has stepped: the first half's next steps may be under way by then.
            let round_over = h == 1 || halves[1].is_empty();
            if round_over && settled(&played.ends) {
                if h == 1 {
                    for lane in &mut halves[0] {
                        lane.env.step(lane.action)?;
                    }
                }
                return Ok(played);
            }
            for lane in halves[h].iter_mut().filter(|l| l.ended) {
                if next < episodes {
                    lane.start(next, first_seed)?;
                    next += 1;
                }
            }
            halves[h].retain(|l| !l.ended);
            begin_round(&mut actor, source, &mut halves[h]);
        }
    }
    Ok(played)
}

/// Starts a step of every lane of `half` (their calls reach a remote client together).
fn begin_round(actor: &mut Greedy<'_>, source: &EnvSource, half: &mut [Lane]) {
    source.together(|| {
        for lane in half.iter_mut() {
            lane.action = actor.act(lane.env.as_ref());
            lane.env.begin_step(lane.action);
        }
    });
}

/// Completes the step every lane of `half` started, noting the episodes that ended.
fn finish_round(half: &mut [Lane], played: &mut SideBySide) -> Result<(), EnvError> {
    for lane in half.iter_mut() {
        let outcome = lane.env.step(lane.action)?;
        played.steps += 1;
        lane.total += outcome.reward;
        lane.steps += 1;
        if outcome.done() {
            let end = EpisodeEnd::of(lane.env.as_ref(), &outcome, lane.total, lane.steps);
            played.ends[lane.episode as usize] = Some(end);
            lane.ended = true;
        }
    }
    Ok(())
}

/// Runs `episodes` greedy episodes of `approximator`, episode i reset with `first_seed + i`, side by
/// side ([`run_side_by_side`]); once `cancelled` turns true it stops with the episodes that ended.
pub fn evaluate(
    approximator: &Approximator,
    source: &EnvSource,
    episodes: u32,
    first_seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<Evaluation, EnvError> {
    let played = run_side_by_side(approximator, source, (episodes, LANES), first_seed, |_| {
        cancelled()
    })?;
    let ends: Vec<EpisodeEnd> = played.ends.into_iter().flatten().collect();
    Ok(Evaluation {
        returns: ends.iter().map(|e| e.total).collect(),
        wins: ends.iter().map(|e| u32::from(e.win)).sum(),
        steps: played.steps,
    })
}

/// What a keep-best confirmation found: the mean return when it is above the bar, and the environment
/// steps it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Confirmation {
    /// The mean return of every episode, when above the bar; `None` when it is not.
    pub mean_return: Option<f64>,
    /// Environment steps it played.
    pub steps: u64,
}

/// A keep-best confirmation of `episodes` greedy episodes from `first_seed` against `bar`, side by
/// side ([`run_side_by_side`]). Stops as soon as the first episodes known cannot lift the mean above
/// `bar` even with the environment's best possible return on every other, so a policy that fails
/// early costs few episodes; the decision is the one the full run would make.
pub fn confirm(
    approximator: &Approximator,
    source: &EnvSource,
    episodes: u32,
    first_seed: u64,
    bar: Option<f64>,
) -> Result<Confirmation, EnvError> {
    let best = source.spec().best_episode_return();
    let lanes = if best.is_finite() {
        SETTLING_LANES
    } else {
        LANES
    };
    let out_of_reach =
        |n: u32, total: f64| bar.is_some_and(|bar| bar >= best_mean(total, n, episodes, best));
    let played = run_side_by_side(
        approximator,
        source,
        (episodes, lanes),
        first_seed,
        |ends| {
            let (n, total) = SideBySide::first_returns(ends);
            out_of_reach(n, total)
        },
    )?;
    let (n, total) = SideBySide::first_returns(&played.ends);
    let mean_return =
        (n == episodes && !out_of_reach(n, total)).then(|| total / f64::from(episodes));
    Ok(Confirmation {
        mean_return,
        steps: played.steps,
    })
}

/// The highest mean `episodes` episodes can reach when the first `known` returned `total` in all and
/// every other returns `best_episode`.
fn best_mean(total: f64, known: u32, episodes: u32, best_episode: f64) -> f64 {
    (total + f64::from(episodes - known) * best_episode) / f64::from(episodes)
}

/// Observations of a uniformly random policy, for fitting quantile encoders: `steps` steps from
/// resets seeded `seed`, `seed + 1`, ….
pub fn warmup_observations(
    source: &EnvSource,
    steps: usize,
    seed: u64,
) -> Result<Vec<Vec<f32>>, EnvError> {
    use rand::{Rng, SeedableRng};

    /// Uniformly random actions, noting every observation.
    struct Random<'a> {
        rng: crate::tm::random::TmRng,
        out: Vec<Vec<f32>>,
        seen: &'a std::cell::Cell<usize>,
    }
    impl Actor for Random<'_> {
        fn act(&mut self, env: &dyn Environment) -> usize {
            self.out.push(env.observation().to_vec());
            self.seen.set(self.out.len());
            self.rng.random_range(0..env.spec().n_actions())
        }
    }
    let seen = std::cell::Cell::new(0);
    let mut random = Random {
        rng: crate::tm::random::TmRng::seed_from_u64(seed ^ 0x5eed),
        out: Vec::with_capacity(steps),
        seen: &seen,
    };
    let mut env = source.make(Slot::Greedy)?;
    let enough = || seen.get() >= steps;
    let mut episode = 0;
    while !enough() {
        run_episode(
            env.as_mut(),
            Some(seed.wrapping_add(episode)),
            &mut random,
            &enough,
        )?;
        episode += 1;
    }
    Ok(random.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_mean_still_possible_counts_the_best_return_for_every_episode_left() {
        // 100 episodes of at most 500 against a bar of 490: a shortfall of 1000 in all is allowed, so
        // two episodes returning 0 put it out of reach, one does not.
        assert!(best_mean(0.0, 1, 100, 500.0) > 490.0);
        assert!(best_mean(0.0, 2, 100, 500.0) <= 490.0);
        assert_eq!(best_mean(49_000.0, 100, 100, 500.0), 490.0);
    }
}
