//! Who is asking: the server's master token (or anyone, on a server without one), the metrics
//! token, or a scoped key. The auth middleware puts a [`Caller`] on every request; handlers that list,
//! create or start things ask it what the key reaches and what its limits leave.

use std::convert::Infallible;
use std::sync::Arc;

use axum::extract::FromRequestParts;
use axum::extract::ws::{CloseFrame, Utf8Bytes};
use axum::http::request::Parts;

use super::errors::{ApiError, ErrorCode};
use crate::hub::access::{ApiKey, Lapse};
use crate::hub::agent::Agent;
use crate::hub::{Hub, Status};

/// The caller of a request.
#[derive(Debug, Clone)]
pub enum Caller {
    /// The master token, or anyone on a server without a token: everything is allowed.
    Admin {
        /// `master` when the master token was given; nothing on a server without one.
        audited_as: Option<&'static str>,
    },
    /// The metrics token, which opens `/metrics` only.
    Metrics,
    /// A scoped key.
    Key(Arc<ApiKey>),
}

impl<S: Send + Sync> FromRequestParts<S> for Caller {
    type Rejection = Infallible;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Infallible> {
        Ok(parts
            .extensions
            .get::<Caller>()
            .cloned()
            .unwrap_or(Caller::Admin { audited_as: None }))
    }
}

/// The close frame of a stream whose key lapsed: 4401 when it expired (authenticate again), 4403
/// when it was revoked (access is withdrawn).
pub fn lapse_close(lapse: Lapse) -> CloseFrame {
    match lapse {
        Lapse::Expired => CloseFrame {
            code: 4401,
            reason: Utf8Bytes::from_static("the key expired"),
        },
        Lapse::Revoked => CloseFrame {
            code: 4403,
            reason: Utf8Bytes::from_static("the key was revoked"),
        },
    }
}

impl Caller {
    /// The key, for a scoped caller.
    pub fn key(&self) -> Option<&Arc<ApiKey>> {
        match self {
            Caller::Key(key) => Some(key),
            _ => None,
        }
    }

    /// The key id and name the audit trail records.
    pub fn audited_as(&self) -> (Option<String>, Option<String>) {
        match self {
            Caller::Admin { audited_as } => (audited_as.map(str::to_string), None),
            Caller::Metrics => (Some("metrics".into()), None),
            Caller::Key(key) => (Some(key.id.clone()), Some(key.name.clone())),
        }
    }

    /// Whether the caller reaches `agent`.
    pub fn reaches(&self, agent: &Agent) -> bool {
        self.key()
            .is_none_or(|key| key.reaches(agent.id(), agent.name()))
    }

    /// Whether the caller reaches the agent with id `id` (events of agents gone are not shown to
    /// scoped keys, nor events about no agent unless the key reaches every agent).
    pub fn reaches_id(&self, hub: &Hub, id: &str) -> bool {
        self.key().is_none_or(|key| {
            key.reaches_everything() || hub.get(id).is_ok_and(|agent| self.reaches(&agent))
        })
    }

    /// Whether the caller sees the sweep `id`: a key sees the sweeps it made, and every sweep when it
    /// reaches every agent.
    pub fn sees_sweep(&self, hub: &Hub, id: &str) -> bool {
        self.key().is_none_or(|key| {
            key.reaches_everything() || hub.access().owner(id).is_some_and(|k| k == key.id)
        })
    }

    /// Refuses a create or import the key may not make: a key that does not reach every agent must
    /// name the agent with a name it reaches, and a key at its `max_agents` makes no more.
    pub fn may_create(&self, hub: &Hub, name: Option<&str>) -> Result<(), ApiError> {
        let Some(key) = self.key() else {
            return Ok(());
        };
        if !key.reaches_everything() && !name.is_some_and(|n| key.reaches_name(n)) {
            let patterns: Vec<&str> = key.agents.iter().map(|p| p.as_str()).collect();
            return Err(ApiError::new(
                ErrorCode::Forbidden,
                format!(
                    "this key reaches only agents named {}: name the new agent so",
                    patterns.join(", ")
                ),
            )
            .at("name"));
        }
        if let Some(max) = key.limits.max_agents {
            let agents = hub.list();
            if hub
                .access()
                .owned_by(&key.id, agents.iter().map(|a| a.id()))
                >= max as usize
            {
                return Err(ApiError::new(
                    ErrorCode::KeyLimitReached,
                    format!("this key holds {max} agents, its max_agents; delete one first"),
                ));
            }
        }
        Ok(())
    }

    /// Refuses a training job over the key's `max_training_jobs`.
    pub fn may_start_job(&self, hub: &Hub) -> Result<(), ApiError> {
        let Some((key, max)) = self
            .key()
            .and_then(|key| Some((key, key.limits.max_training_jobs?)))
        else {
            return Ok(());
        };
        let agents = hub.list();
        let running = agents
            .iter()
            .filter(|a| matches!(a.state().status, Status::Queued | Status::Training))
            .map(|a| a.id());
        if hub.access().jobs_started_by(&key.id, running) >= max as usize {
            return Err(ApiError::new(
                ErrorCode::KeyLimitReached,
                format!(
                    "this key has {max} training jobs running, its max_training_jobs; wait for one to end"
                ),
            ));
        }
        Ok(())
    }

    /// Records that the caller made `resource` (an agent or a sweep).
    pub fn made(&self, hub: &Hub, resource: &str) {
        if let Some(key) = self.key() {
            hub.access().set_owner(resource, &key.id);
        }
    }

    /// Records that the caller started agent `agent`'s job.
    pub fn started(&self, hub: &Hub, agent: &str) {
        if let Some(key) = self.key() {
            hub.access().set_job_starter(agent, &key.id);
        }
    }

    /// Resolves when the caller's key lapses, with the close frame to send; never for other callers.
    pub async fn lapsed(&self, hub: &Hub) -> CloseFrame {
        match self.key() {
            Some(key) => lapse_close(hub.access().lapsed(key).await),
            None => std::future::pending().await,
        }
    }
}
