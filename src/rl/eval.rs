//! The one episode runner: every greedy episode (evaluations, keep-best confirmations, rollouts,
//! policy builds, warm-up) runs through [`run_episode`], on an environment made by the agent's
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
            let spec = env.spec();
            let win = spec
                .win
                .is_win(spec, outcome.terminated, outcome.truncated, total);
            return Ok(Some(EpisodeEnd { total, steps, win }));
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

/// Runs `episodes` greedy episodes of `approximator`, episode i reset with `first_seed + i`.
pub fn evaluate(
    approximator: &Approximator,
    source: &EnvSource,
    episodes: u32,
    first_seed: u64,
    cancelled: &dyn Fn() -> bool,
) -> Result<Evaluation, EnvError> {
    run_episodes(
        source,
        episodes,
        first_seed,
        &mut Greedy::new(approximator),
        cancelled,
    )
}

/// What a keep-best confirmation found: the mean return when it is above the bar, and the environment
/// steps it took.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Confirmation {
    /// The mean return of every episode, when above the bar; `None` when it is not.
    pub mean_return: Option<f64>,
    /// Environment steps of the episodes run.
    pub steps: u64,
}

/// A keep-best confirmation of `episodes` greedy episodes from `first_seed` against `bar`. Stops as
/// soon as the episodes left cannot lift the mean above `bar` even at the environment's best possible
/// return, so a policy that fails early costs few episodes; the decision is the one the full run would
/// make.
pub fn confirm(
    approximator: &Approximator,
    source: &EnvSource,
    episodes: u32,
    first_seed: u64,
    bar: Option<f64>,
) -> Result<Confirmation, EnvError> {
    let mut env = source.make(Slot::Greedy)?;
    let mut actor = Greedy::new(approximator);
    let best = source.spec().best_episode_return();
    confirm_by(episodes, best, bar, |i| {
        let seed = first_seed.wrapping_add(u64::from(i));
        let end = run_episode(env.as_mut(), Some(seed), &mut actor, &|| false)?;
        Ok(end.map_or((0.0, 0), |e| (e.total, u64::from(e.steps))))
    })
}

/// [`confirm`] over the episodes `episode(i)` (return, steps), i in `0..episodes`, none returning
/// above `best_episode`.
fn confirm_by<E>(
    episodes: u32,
    best_episode: f64,
    bar: Option<f64>,
    mut episode: impl FnMut(u32) -> Result<(f64, u64), E>,
) -> Result<Confirmation, E> {
    let mut total = 0.0;
    let mut steps = 0;
    for i in 0..episodes {
        let (episode_return, episode_steps) = episode(i)?;
        total += episode_return;
        steps += episode_steps;
        let left = f64::from(episodes - i - 1);
        let best_mean = (total + left * best_episode) / f64::from(episodes);
        if bar.is_some_and(|bar| bar >= best_mean) {
            return Ok(Confirmation {
                mean_return: None,
                steps,
            });
        }
    }
    Ok(Confirmation {
        mean_return: Some(total / f64::from(episodes)),
        steps,
    })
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
    fn a_confirmation_stops_at_the_first_episode_after_which_the_bar_is_out_of_reach() {
        // 100 episodes of at most 500 against a bar of 490: a shortfall of 1000 in all is allowed, so
        // two episodes returning 0 settle it, and a policy returning 500 runs all 100.
        let mut run = 0;
        let failing = confirm_by::<()>(100, 500.0, Some(490.0), |_| {
            run += 1;
            Ok((0.0, 9))
        });
        let failed = Confirmation {
            mean_return: None,
            steps: 18,
        };
        assert_eq!((failing, run), (Ok(failed), 2));
        let mut run = 0;
        let passing = confirm_by::<()>(100, 500.0, Some(490.0), |_| {
            run += 1;
            Ok((500.0, 500))
        });
        let passed = Confirmation {
            mean_return: Some(500.0),
            steps: 50_000,
        };
        assert_eq!((passing, run), (Ok(passed), 100));
    }
}
