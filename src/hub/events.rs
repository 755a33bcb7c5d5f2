//! The event bus: what workers announce (episodes, evaluations, status changes, clause summaries),
//! serialized once and fanned out to every subscriber through a broadcast channel.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

use serde::Serialize;
use tokio::sync::broadcast;

/// One event, already rendered as the JSON text subscribers receive.
#[derive(Debug, Clone)]
pub struct BusEvent {
    /// The agent it is about.
    pub agent: String,
    /// The event type (`episode`, `evaluation`, `status`, `clauses`).
    pub kind: &'static str,
    /// The JSON object sent to subscribers.
    pub json: Arc<str>,
}

/// The sending side of the bus, shared by the hub and its workers.
#[derive(Debug, Clone)]
pub struct EventBus {
    sender: broadcast::Sender<BusEvent>,
    /// The last sequence number given; numbering and sending happen under `order`, so subscribers
    /// see `seq` increase by one from event to event (a gap is what a lagged subscriber missed).
    seq: Arc<AtomicU64>,
    order: Arc<Mutex<()>>,
}

impl EventBus {
    /// A bus that keeps up to `capacity` events for slow subscribers before they lag.
    pub fn new(capacity: usize) -> Self {
        Self {
            sender: broadcast::channel(capacity).0,
            seq: Arc::new(AtomicU64::new(0)),
            order: Arc::new(Mutex::new(())),
        }
    }

    /// A new subscription receiving every event from now on.
    pub fn subscribe(&self) -> broadcast::Receiver<BusEvent> {
        self.sender.subscribe()
    }

    /// Publishes `payload` (a struct serializing to a JSON object) as event `kind` about `agent`,
    /// adding the `type` and `agent` fields.
    pub fn publish(&self, agent: &str, kind: &'static str, payload: &impl Serialize) {
        self.send(Some(agent), kind, payload);
    }

    /// Publishes an event about no agent (a sweep's progress): only `/v1/stream` carries it.
    pub fn publish_detached(&self, kind: &'static str, payload: &impl Serialize) {
        self.send(None, kind, payload);
    }

    fn send(&self, agent: Option<&str>, kind: &'static str, payload: &impl Serialize) {
        let mut value = serde_json::to_value(payload).unwrap_or_else(|_| serde_json::json!({}));
        let _in_order = self.order.lock().unwrap_or_else(PoisonError::into_inner);
        let seq = self.seq.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(object) = value.as_object_mut() {
            object.insert("type".into(), kind.into());
            if let Some(agent) = agent {
                object.insert("agent".into(), agent.into());
            }
            object.insert("seq".into(), seq.into());
            object.insert(
                "time".into(),
                serde_json::to_value(crate::timestamp::Timestamp::now())
                    .unwrap_or(serde_json::Value::Null),
            );
        }
        let agent = agent.unwrap_or_default();
        // No subscribers is fine: the event is simply not delivered.
        let _ = self.sender.send(BusEvent {
            agent: agent.to_string(),
            kind,
            json: value.to_string().into(),
        });
    }
}
