//! Where an agent's episodes run: an embedded simulator made fresh for each use, or the agent's remote
//! link, where each use gets a slot of its own on the client.

use std::sync::Arc;

use super::acrobot::Acrobot;
use super::cartpole::CartPole;
use super::mountain_car::MountainCar;
use super::remote::{RemoteEnv, RemoteLink};
use super::remote_vector::RemoteVector;
use super::{EnvError, EnvKind, EnvSpec, Environment};

/// Which of an agent's environments a use takes. Embedded environments are made fresh either way; a
/// remote client keeps one environment per slot, so training's random reset stream is never
/// disturbed by evaluations, rollouts or policy builds (which always reset with a seed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// The training episodes (slot 0).
    Training,
    /// Greedy episodes: rollouts, policy builds, warm-up (slot 1).
    Greedy,
    /// Lane `i` of the greedy episodes that evaluations and confirmations step side by side (slot
    /// 2 + i), so that a remote client has several of their steps to answer at once.
    Lane(u32),
}

impl Slot {
    /// The slot's number on the wire.
    pub fn number(self) -> u32 {
        match self {
            Slot::Training => 0,
            Slot::Greedy => 1,
            Slot::Lane(i) => 2 + i,
        }
    }
}

/// Makes instances of an agent's environment.
#[derive(Debug, Clone)]
pub enum EnvSource {
    /// A simulator compiled into Clausal.
    Embedded(&'static EnvSpec),
    /// The user's environment, stepped by the client attached to this link.
    Remote(Arc<RemoteLink>),
}

impl EnvSource {
    /// The environment's description.
    pub fn spec(&self) -> &'static EnvSpec {
        match self {
            EnvSource::Embedded(spec) => spec,
            EnvSource::Remote(link) => link.spec(),
        }
    }

    /// An environment for `slot`; it must be reset before the first step. Making one never needs a
    /// client: a remote environment without one fails at its first reset.
    pub fn make(&self, slot: Slot) -> Result<Box<dyn Environment>, EnvError> {
        let spec = self.spec();
        Ok(match (spec.kind, self) {
            (EnvKind::CartPole, _) => Box::new(CartPole::new(spec)),
            (EnvKind::MountainCar, _) => Box::new(MountainCar::new()),
            (EnvKind::Acrobot, _) => Box::new(Acrobot::new()),
            (EnvKind::Remote, EnvSource::Remote(link)) => {
                Box::new(RemoteEnv::new(link.clone(), slot))
            }
            (EnvKind::Remote, EnvSource::Embedded(_)) => {
                return Err(super::remote::RemoteFault::NotConnected.into());
            }
        })
    }

    /// The environments of `width` training lanes: `width` instances, or for a remote environment
    /// stepped as a vector (`width` > 1), the sub-environments of one [`RemoteVector`].
    pub fn make_training(&self, width: usize) -> Result<Vec<Box<dyn Environment>>, EnvError> {
        match self {
            EnvSource::Remote(link) if width > 1 => {
                Ok(RemoteVector::new(link.clone(), width).lanes())
            }
            _ => (0..width).map(|_| self.make(Slot::Training)).collect(),
        }
    }

    /// Runs `f`; the calls it sends to a remote client reach it as one batch when `f` returns (see
    /// [`RemoteLink::together`]). Embedded environments step in place: `f` just runs.
    pub fn together<R>(&self, f: impl FnOnce() -> R) -> R {
        match self {
            EnvSource::Embedded(_) => f(),
            EnvSource::Remote(link) => link.together(f),
        }
    }

    /// Whether episodes can run now (always for embedded environments; with a client attached for
    /// remote ones).
    pub fn available(&self) -> bool {
        match self {
            EnvSource::Embedded(_) => true,
            EnvSource::Remote(link) => link.connected(),
        }
    }
}
