//! A vector of the user's environments that one client steps together (a remote agent with
//! `training.envs` K > 1): each vector step is one `vector_step` call for all K sub-environments,
//! one frame each way, and resets are one `vector_reset` call for the sub-environments that need one.
//!
//! The trainer keeps a lane per sub-environment, each with an [`Environment`]; here every lane's
//! environment is a [`VectorLane`] over one shared [`RemoteVector`]. A lane's `begin_reset` and
//! `begin_step` only record what it asks; the first lane that then needs its answer sends the call
//! for every lane that asked, and each lane takes its own part of the answer. How the client's vector
//! starts the next episode of a sub-environment whose episode ended is its [`Autoreset`] mode, which
//! the client states at the handshake.

use std::sync::{Arc, Mutex, PoisonError};

use serde::Deserialize;

use super::remote::{
    Autoreset, Call, PendingCall, RemoteEpisode, RemoteFault, RemoteLink, Reply, ReplyError,
};
use super::{EnvError, EnvSnapshot, EnvSpec, Environment, Slot, StepOutcome};

/// First seed of the resets a remote vector seeds itself (after a reconnection, when the client's
/// random streams are not the ones the episodes ran on); sub-environment `i` gets this plus `i`,
/// plus K for every vector reset before. Apart from a single remote environment's range.
const FALLBACK_SEED: u64 = 3_500_000_000;

/// A client's answer to a vector call, as it arrives: one entry per sub-environment.
#[derive(Debug, Deserialize)]
pub struct VectorAnswer {
    /// The observation of every sub-environment after the call.
    pub observations: Vec<Vec<f64>>,
    /// For a step, the last observation of each episode it ended (`same_step`), `null` elsewhere.
    #[serde(default)]
    pub final_observations: Vec<Option<Vec<f64>>>,
    /// For a step, each sub-environment's reward.
    #[serde(default)]
    pub rewards: Vec<f64>,
    /// For a step, whether each sub-environment's episode ended in a terminal state.
    #[serde(default)]
    pub terminated: Vec<bool>,
    /// For a step, whether each sub-environment's episode was cut short.
    #[serde(default)]
    pub truncated: Vec<bool>,
}

impl RemoteLink {
    /// Checks a client's answer to the vector call `call` from a client whose vector resets as
    /// `autoreset` says: an entry per sub-environment in every list, each observation fitting the
    /// declaration, each reward finite, and (`same_step`) the last observation of every episode a
    /// step ended. Returns a reply per sub-environment.
    pub fn check_vector_reply(
        &self,
        call: &Call,
        autoreset: Autoreset,
        answer: VectorAnswer,
    ) -> Result<Vec<Reply>, ReplyError> {
        let width = call.width();
        let count = |name: &str, len: usize| {
            if len == width {
                Ok(())
            } else {
                Err(ReplyError(format!(
                    "{name} must have {width} entries, one per sub-environment, got {len}"
                )))
            }
        };
        let at = |i: usize, e: ReplyError| ReplyError(format!("sub-environment {i}: {}", e.0));
        count("observations", answer.observations.len())?;
        if !matches!(call, Call::VectorStep { .. }) {
            return answer
                .observations
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    self.check_reply(call, o, 0.0, false, false)
                        .map_err(|e| at(i, e))
                })
                .collect();
        }
        count("rewards", answer.rewards.len())?;
        count("terminated", answer.terminated.len())?;
        count("truncated", answer.truncated.len())?;
        let ended = |i: usize| answer.terminated[i] || answer.truncated[i];
        let finals = autoreset == Autoreset::SameStep && (0..width).any(ended);
        if finals {
            count("final_observations", answer.final_observations.len())?;
        }
        (0..width)
            .map(|i| {
                let (terminated, truncated) = (answer.terminated[i], answer.truncated[i]);
                let reward = answer.rewards[i];
                if !(finals && ended(i)) {
                    return self
                        .check_reply(call, &answer.observations[i], reward, terminated, truncated)
                        .map_err(|e| at(i, e));
                }
                let last = answer.final_observations[i].as_deref().ok_or_else(|| {
                    ReplyError(format!(
                        "sub-environment {i}'s episode ended, so final_observations[{i}] must be \
                         its last observation (same_step autoreset)"
                    ))
                })?;
                let mut reply = self
                    .check_reply(call, last, reward, terminated, truncated)
                    .map_err(|e| at(i, e))?;
                reply.next = Some(
                    self.check_observation(&answer.observations[i])
                        .map_err(|e| at(i, e))?,
                );
                Ok(reply)
            })
            .collect()
    }
}

/// A sub-environment's part of the answer to the last vector call, until its lane takes it.
type Part = Result<(Reply, u64), RemoteFault>;

/// A call sent ahead: its kind, the call awaiting its answer, and which sub-environments it is for.
type Sent = (&'static str, Result<PendingCall, RemoteFault>, Vec<bool>);

/// Which sub-environments take their part of the answer to `call`: those a reset's mask marks,
/// every one of a step.
fn answered_by(call: &Call) -> Vec<bool> {
    match call {
        Call::VectorReset { mask, .. } => mask.clone(),
        other => vec![true; other.width()],
    }
}

/// What the lanes of a vector have asked for and not had answered.
#[derive(Debug)]
struct Round {
    /// The seed of each sub-environment's reset asked for (`Some`) and not sent yet.
    resets: Vec<Option<Option<u64>>>,
    /// The action of each sub-environment's step asked for and not sent yet.
    actions: Vec<Option<usize>>,
    /// The last call's kind and each sub-environment's part of its answer, not taken yet.
    parts: Vec<Option<(&'static str, Part)>>,
    /// A call sent before any lane awaited it (a vector step whose every action was begun), with
    /// its kind and which sub-environments it is for.
    sent: Option<Sent>,
    /// Vector resets sent so far (numbering the seeds of [`FALLBACK_SEED`]).
    resets_sent: u64,
}

impl Round {
    /// The vector step of the actions begun, once every sub-environment's is.
    fn take_step(&mut self) -> Option<Call> {
        if self.actions.iter().any(Option::is_none) {
            return None;
        }
        let actions = self.actions.iter_mut().filter_map(Option::take).collect();
        Some(Call::VectorStep { actions })
    }
}

/// The client's vector, shared by the lanes of its sub-environments.
#[derive(Debug)]
pub struct RemoteVector {
    link: Arc<RemoteLink>,
    round: Mutex<Round>,
}

impl RemoteVector {
    /// A vector of `width` sub-environments behind `link`, stepped on the training slot.
    pub fn new(link: Arc<RemoteLink>, width: usize) -> Arc<Self> {
        Arc::new(Self {
            link,
            round: Mutex::new(Round {
                resets: vec![None; width],
                actions: vec![None; width],
                parts: vec![None; width],
                sent: None,
                resets_sent: 0,
            }),
        })
    }

    /// The lanes' environments, one per sub-environment.
    pub fn lanes(self: &Arc<Self>) -> Vec<Box<dyn Environment>> {
        let width = self.lock().actions.len();
        let dim = self.link.spec().obs_dim();
        (0..width)
            .map(|index| {
                Box::new(VectorLane {
                    vector: self.clone(),
                    index,
                    episode: RemoteEpisode::new(dim),
                    next: None,
                    resets_at_next_step: false,
                }) as Box<dyn Environment>
            })
            .collect()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Round> {
        self.round.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Sub-environment `index`'s part of the answer to a call of `kind`: the one waiting if there
    /// is one, else the answer of the call of that kind sent already, else of the call `make`
    /// builds from the round, sent now. The round stays locked while the answer is awaited: only
    /// the trainer's thread steps the lanes, one after another.
    fn part(
        &self,
        index: usize,
        kind: &'static str,
        make: impl FnOnce(&mut Round) -> Result<Call, EnvError>,
    ) -> Result<(Reply, u64), EnvError> {
        let mut round = self.lock();
        if let Some((was, part)) = round.parts[index].take()
            && was == kind
        {
            return part.map_err(EnvError::from);
        }
        round.parts.iter_mut().for_each(|p| *p = None);
        let (sent, answered) = match round.sent.take() {
            Some((was, sent, answered)) if was == kind => (sent, answered),
            _ => {
                let call = make(&mut round)?;
                let answered = answered_by(&call);
                (self.link.send(Slot::Training, call), answered)
            }
        };
        let lanes = round.parts.iter_mut().zip(answered).filter(|(_, a)| *a);
        match sent.and_then(|pending| pending.wait(&self.link)) {
            Ok((replies, connection)) => {
                for ((part, _), reply) in lanes.zip(replies) {
                    *part = Some((kind, Ok((reply, connection))));
                }
            }
            Err(fault) => {
                for (part, _) in lanes {
                    *part = Some((kind, Err(fault.clone())));
                }
            }
        }
        let (_, part) = round.parts[index].take().ok_or(RemoteFault::Disconnected)?;
        part.map_err(EnvError::from)
    }
}

/// One sub-environment of a [`RemoteVector`] seen as an [`Environment`].
pub struct VectorLane {
    vector: Arc<RemoteVector>,
    index: usize,
    episode: RemoteEpisode,
    /// The next episode's first observation, when the client's vector reset it already
    /// (`same_step`).
    next: Option<Vec<f32>>,
    /// The client's vector resets this sub-environment at the next vector step (`next_step`).
    resets_at_next_step: bool,
}

impl VectorLane {
    fn link(&self) -> &RemoteLink {
        &self.vector.link
    }

    /// Whether the episode the client started on its own (`next`, or at the next step) is on the
    /// connection attached now, so that an unseeded reset can take it.
    fn same_connection(&self) -> bool {
        self.episode.on_attached(self.link())
    }

    /// Whether an unseeded reset takes the episode the client's vector started itself.
    fn adopts(&self, seed: Option<u64>) -> bool {
        seed.is_none() && self.next.is_some() && self.same_connection()
    }

    /// The seed a reset sends: the one asked for, or on a connection the episodes did not run on,
    /// one of the vector's own (consecutive across its sub-environments, as Gymnasium seeds a
    /// vector).
    fn resolve_seed(&self, seed: Option<u64>, round: &Round) -> Option<u64> {
        match seed {
            None if !self.same_connection() => {
                let width = round.actions.len() as u64;
                Some(
                    FALLBACK_SEED
                        .wrapping_add(round.resets_sent * width)
                        .wrapping_add(self.index as u64),
                )
            }
            seed => seed,
        }
    }
}

impl Environment for VectorLane {
    fn spec(&self) -> &'static EnvSpec {
        self.link().spec()
    }

    fn reset(&mut self, seed: Option<u64>) {
        let _ = self.try_reset(seed);
    }

    fn begin_reset(&mut self, seed: Option<u64>) {
        // An episode the client's vector started, or starts in the next step, needs no call.
        if self.adopts(seed) || (seed.is_none() && self.resets_with_next_step()) {
            return;
        }
        let mut round = self.vector.lock();
        let seed = self.resolve_seed(seed, &round);
        round.resets[self.index] = Some(seed);
    }

    fn try_reset(&mut self, seed: Option<u64>) -> Result<(), EnvError> {
        self.episode.running = false;
        self.resets_at_next_step = false;
        if self.adopts(seed)
            && let Some(next) = self.next.take()
        {
            let connection = self.episode.connection;
            self.episode.start(&next, connection);
            return Ok(());
        }
        self.next = None;
        let index = self.index;
        let own = {
            let round = self.vector.lock();
            self.resolve_seed(seed, &round)
        };
        let (reply, connection) = self.vector.part(index, "reset", |round| {
            if round.resets[index].is_none() {
                round.resets[index] = Some(own);
            }
            let mask: Vec<bool> = round.resets.iter().map(Option::is_some).collect();
            let seeds = round
                .resets
                .iter_mut()
                .map(|r| r.take().flatten())
                .collect();
            round.resets_sent += 1;
            Ok(Call::VectorReset { seeds, mask })
        })?;
        self.episode.start(&reply.observation, Some(connection));
        Ok(())
    }

    fn reset_to(&mut self, _state: &[f64]) -> Result<(), EnvError> {
        Err(RemoteEpisode::reset_to_refused(self.spec()))
    }

    /// Records the action; the lane that records the last one sends the vector step, so the
    /// client steps while the trainer trains (`overlap_env_step`).
    fn begin_step(&mut self, action: usize) {
        if !(self.episode.running || self.resets_at_next_step) {
            return;
        }
        let mut round = self.vector.lock();
        round.actions[self.index] = Some(action);
        if let Some(call) = round.take_step() {
            let answered = answered_by(&call);
            let sent = self.link().send(Slot::Training, call);
            round.sent = Some(("step", sent, answered));
        }
    }

    fn resets_with_next_step(&self) -> bool {
        self.resets_at_next_step && self.same_connection()
    }

    fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError> {
        let spec = self.spec();
        let resetting = self.resets_with_next_step();
        if !resetting {
            super::check_step(spec, self.episode.running, action)?;
        }
        let index = self.index;
        let result = self.vector.part(index, "step", |round| {
            round.actions[index].get_or_insert(action);
            round.take_step().ok_or_else(|| {
                round.actions.iter_mut().for_each(|a| *a = None);
                EnvError::InvalidState {
                    env: spec.name,
                    reason: "a remote vector steps all its sub-environments together".into(),
                }
            })
        });
        let accepted = self.episode.accept(result);
        self.resets_at_next_step = false;
        let reply = accepted?;
        if resetting {
            // The client's vector ignored the action and started the next episode.
            let connection = self.episode.connection;
            self.episode.start(&reply.observation, connection);
            return Ok(StepOutcome {
                reward: 0.0,
                terminated: false,
                truncated: false,
            });
        }
        let outcome = self.episode.advance(&reply, spec);
        self.next = reply.next;
        self.resets_at_next_step = (reply.terminated || reply.truncated)
            && self.next.is_none()
            && self.link().autoreset() == self.episode.connection.map(|c| (c, Autoreset::NextStep));
        Ok(outcome)
    }

    fn state(&self) -> &[f64] {
        &self.episode.state
    }

    fn observation(&self) -> &[f32] {
        &self.episode.obs
    }

    fn elapsed_steps(&self) -> u32 {
        self.episode.elapsed
    }

    fn snapshot(&self) -> EnvSnapshot {
        RemoteEpisode::snapshot(self.spec())
    }

    fn restore(&mut self, snapshot: &EnvSnapshot) -> Result<(), EnvError> {
        // The client's vector cannot be restored: the episodes under way are over.
        self.next = None;
        self.resets_at_next_step = false;
        self.episode.restore(self.spec(), snapshot)
    }

    fn is_running(&self) -> bool {
        self.episode.running && self.same_connection()
    }
}
