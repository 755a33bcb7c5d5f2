//! Prometheus metrics in a `prometheus-client` registry of the server's own (no global recorder, so
//! servers in one process do not mix their counts): requests by method, route and status with a
//! latency histogram, counted outside the request deadline and the panic guard so that 408s and
//! 500s are in it; and, read at each scrape, agents by status, each agent's steps, episodes, steps
//! per second and latest evaluation return, environment steps, store failures and queued writes,
//! and blocking-slot usage.

use std::sync::Arc;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::HeaderMap;
use axum::http::header::{ACCEPT, CONTENT_TYPE};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeLabelSet, EncodeMetric};
use prometheus_client::metrics::MetricType;
use prometheus_client::metrics::counter::{ConstCounter, Counter};
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::metrics::histogram::Histogram;
use prometheus_client::registry::Registry;
use tokio::sync::Semaphore;

use super::AppState;
use super::prometheus_text;
use crate::hub::{Hub, Status};

/// Upper bounds of the request latency buckets, in seconds: from an inline `act` to a long evaluation.
const LATENCY_BUCKETS: [f64; 15] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0,
];

/// What a request is counted by.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    method: String,
    route: String,
    status: u16,
}

type LatencyFamily = Family<RequestLabels, Histogram, fn() -> Histogram>;

fn latency_histogram() -> Histogram {
    Histogram::new(LATENCY_BUCKETS)
}

/// The server's metrics registry and its request metrics.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latency: LatencyFamily,
}

impl Metrics {
    /// A registry with the request metrics and a collector reading `hub` and the blocking slots at
    /// each scrape.
    pub fn new(hub: Hub, blocking: Arc<Semaphore>, blocking_slots: usize) -> Self {
        let mut registry = Registry::default();
        let requests = Family::<RequestLabels, Counter>::default();
        registry.register(
            "clausal_http_requests",
            "HTTP requests by method, route template and status",
            requests.clone(),
        );
        let latency = LatencyFamily::new_with_constructor(latency_histogram);
        registry.register(
            "clausal_http_request_duration_seconds",
            "Time from a request's arrival to its response, by method, route template and status",
            latency.clone(),
        );
        registry.register_collector(Box::new(ScrapeCollector {
            hub: HubHandle(hub),
            blocking,
            blocking_slots,
        }));
        Self {
            registry,
            requests,
            latency,
        }
    }

    fn observe(&self, labels: RequestLabels, seconds: f64) {
        self.latency.get_or_create(&labels).observe(seconds);
        self.requests.get_or_create(&labels).inc();
    }

    /// Everything in the OpenMetrics text format.
    fn render(&self) -> String {
        let mut out = String::new();
        prometheus_client::encoding::text::encode(&mut out, &self.registry)
            .expect("writing to a String cannot fail");
        out
    }
}

/// The middleware that counts every request by its route template and times it.
pub async fn count(State(state): State<AppState>, request: Request, next: Next) -> Response {
    let started = Instant::now();
    let route = request
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let method = request.method().to_string();
    let response = next.run(request).await;
    let labels = RequestLabels {
        method,
        route,
        status: response.status().as_u16(),
    };
    state
        .metrics
        .observe(labels, started.elapsed().as_secs_f64());
    response
}

/// `GET /metrics`: OpenMetrics to a scraper that prefers it (Prometheus does), else the classic
/// Prometheus text format.
pub async fn render(State(state): State<AppState>, headers: HeaderMap) -> impl IntoResponse {
    let openmetrics = state.metrics.render();
    let accept = headers.get(ACCEPT).and_then(|v| v.to_str().ok());
    if prometheus_text::wants_openmetrics(accept) {
        ([(CONTENT_TYPE, prometheus_text::OPENMETRICS)], openmetrics)
    } else {
        (
            [(CONTENT_TYPE, prometheus_text::TEXT)],
            prometheus_text::from_openmetrics(&openmetrics),
        )
    }
}

/// The hub, for a collector (which must be `Debug`).
struct HubHandle(Hub);

impl std::fmt::Debug for HubHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Hub")
    }
}

/// Values read from the hub and the blocking slots when scraped.
#[derive(Debug)]
struct ScrapeCollector {
    hub: HubHandle,
    blocking: Arc<Semaphore>,
    blocking_slots: usize,
}

/// Writes one metric without labels.
fn single(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    metric: &impl EncodeMetric,
) -> Result<(), std::fmt::Error> {
    metric.encode(encoder.encode_descriptor(name, help, None, metric.metric_type())?)
}

/// Writes one metric with a value per label set.
fn per_label<L: EncodeLabelSet, M: EncodeMetric>(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    kind: MetricType,
    values: impl IntoIterator<Item = (L, M)>,
) -> Result<(), std::fmt::Error> {
    let mut family = encoder.encode_descriptor(name, help, None, kind)?;
    for (labels, metric) in values {
        metric.encode(family.encode_family(&labels)?)?;
    }
    Ok(())
}

impl Collector for ScrapeCollector {
    fn encode(&self, mut encoder: DescriptorEncoder) -> Result<(), std::fmt::Error> {
        let hub = &self.hub.0;
        let agents: Vec<_> = hub
            .list()
            .iter()
            .map(|agent| (agent.id().to_string(), agent.state()))
            .collect();
        per_label(
            &mut encoder,
            "clausal_agents",
            "Agents by status",
            MetricType::Gauge,
            Status::ALL.map(|status| {
                let n = agents.iter().filter(|(_, s)| s.status == status).count();
                ([("status", status.name())], ConstGauge::new(n as i64))
            }),
        )?;
        single(
            &mut encoder,
            "clausal_env_steps",
            "Environment steps taken by all agents since the server started",
            &ConstCounter::new(hub.env_steps()),
        )?;
        let by_agent = |f: fn(&crate::hub::AgentState) -> u64| {
            agents
                .iter()
                .map(move |(id, s)| ([("agent", id.as_str())], ConstCounter::new(f(s))))
        };
        per_label(
            &mut encoder,
            "clausal_agent_steps",
            "Environment steps each agent has trained",
            MetricType::Counter,
            by_agent(|s| s.steps),
        )?;
        per_label(
            &mut encoder,
            "clausal_agent_episodes",
            "Training episodes each agent has completed",
            MetricType::Counter,
            by_agent(|s| s.episodes),
        )?;
        per_label(
            &mut encoder,
            "clausal_agent_evaluation_return",
            "Mean return of each agent's latest greedy evaluation",
            MetricType::Gauge,
            agents.iter().filter_map(|(id, s)| {
                let report = s.last_evaluation.as_ref()?;
                Some((
                    [("agent", id.as_str())],
                    ConstGauge::new(report.mean_return),
                ))
            }),
        )?;
        per_label(
            &mut encoder,
            "clausal_trainer_steps_per_second",
            "Environment steps per second of each training agent",
            MetricType::Gauge,
            agents
                .iter()
                .filter(|(_, s)| s.status == Status::Training)
                .map(|(id, s)| ([("agent", id.as_str())], ConstGauge::new(s.steps_per_s))),
        )?;
        type Scalar = fn(&(f64, crate::rl::LearningStats)) -> Option<f64>;
        let learning: [(&str, &str, Scalar); 5] = [
            (
                "clausal_agent_epsilon",
                "Exploration rate of each agent's latest training episode",
                |(e, _)| Some(*e),
            ),
            (
                "clausal_agent_td_error",
                "Mean |TD error| of the updates of each agent's latest training episode",
                |(_, l)| l.td_error,
            ),
            (
                "clausal_agent_mean_max_q",
                "Mean max-Q at the states where each agent acted greedily in its latest episode",
                |(_, l)| l.mean_max_q,
            ),
            (
                "clausal_agent_literals_per_clause",
                "Mean literals per clause of each Tsetlin agent after its latest episode",
                |(_, l)| l.literals_per_clause,
            ),
            (
                "clausal_agent_clause_firing_share",
                "Share of each Tsetlin agent's clauses firing on its latest observations",
                |(_, l)| l.firing_share,
            ),
        ];
        for (name, help, scalar) in learning {
            per_label(
                &mut encoder,
                name,
                help,
                MetricType::Gauge,
                agents.iter().filter_map(|(id, s)| {
                    let value = scalar(s.last_episode.as_ref()?)?;
                    Some(([("agent", id.as_str())], ConstGauge::new(value)))
                }),
            )?;
        }
        let storage = hub.storage_health();
        single(
            &mut encoder,
            "clausal_store_failed_writes",
            "Writes the store could not commit",
            &ConstCounter::new(storage.failed_writes),
        )?;
        single(
            &mut encoder,
            "clausal_store_queued_writes",
            "Writes waiting for the store's writer",
            &ConstGauge::new(storage.queued_writes as i64),
        )?;
        let free = self.blocking.available_permits().min(self.blocking_slots);
        single(
            &mut encoder,
            "clausal_blocking_slots",
            "Slots for CPU-heavy requests",
            &ConstGauge::new(self.blocking_slots as i64),
        )?;
        single(
            &mut encoder,
            "clausal_blocking_slots_in_use",
            "Slots for CPU-heavy requests in use",
            &ConstGauge::new((self.blocking_slots - free) as i64),
        )
    }
}
