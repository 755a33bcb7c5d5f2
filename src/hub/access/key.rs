//! A key as the registry keeps it and the store stores it: its scopes, expiry, limits and secret
//! digest, and what it may do.

use super::scope::{Action, ActionGrant, AgentPattern};
use super::secret::SecretHash;
use crate::timestamp::Timestamp;

/// Optional limits on what one key may hold and how fast it may ask.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyLimits {
    /// Most agents the key's creates and imports may hold at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_agents: Option<u32>,
    /// Most training jobs the key may have started that run (or wait for a worker) at once.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_training_jobs: Option<u32>,
    /// Requests a minute (a token bucket: a burst of this many, then one every 60/N seconds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub requests_per_minute: Option<u32>,
}

/// A key as stored: everything but its secret, which is kept as a digest.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiKey {
    /// Its id, `k-` and 8 hex digits: the part of a token before the dot.
    pub id: String,
    /// A name for people.
    pub name: String,
    /// What it is for.
    pub description: Option<String>,
    /// The actions it grants.
    pub actions: Vec<ActionGrant>,
    /// The agents it reaches, by id or name.
    pub agents: Vec<AgentPattern>,
    /// When it stops working, if ever.
    pub expires_at: Option<Timestamp>,
    /// When it was made.
    pub created_at: Timestamp,
    /// When it was revoked, if it was.
    pub revoked_at: Option<Timestamp>,
    /// Its limits.
    pub limits: KeyLimits,
    /// The digest of its secret.
    pub hash: SecretHash,
}

impl ApiKey {
    /// Whether it grants `action`.
    pub fn allows(&self, action: Action) -> bool {
        self.actions.iter().any(|g| g.grants(action))
    }

    /// Whether it reaches the agent with `id` and `name`.
    pub fn reaches(&self, id: &str, name: Option<&str>) -> bool {
        self.reaches_name(id) || name.is_some_and(|n| self.reaches_name(n))
    }

    /// Whether one of its patterns matches `text` (an agent's id or name).
    pub fn reaches_name(&self, text: &str) -> bool {
        self.agents.iter().any(|p| p.matches(text))
    }

    /// Whether it reaches every agent, whatever its name.
    pub fn reaches_everything(&self) -> bool {
        self.agents.iter().any(AgentPattern::is_everything)
    }

    /// Why it no longer opens anything at `now`, if it does not.
    pub fn lapse(&self, now: Timestamp) -> Option<Lapse> {
        if self.revoked_at.is_some() {
            Some(Lapse::Revoked)
        } else if self.expires_at.is_some_and(|e| e <= now) {
            Some(Lapse::Expired)
        } else {
            None
        }
    }
}

/// Why a key no longer opens anything.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lapse {
    /// It was revoked.
    Revoked,
    /// It passed its expiry.
    Expired,
}
