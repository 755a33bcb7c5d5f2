//! `GET /v1/agents/{id}/policy-map.svg`: a policy map of the served, full or compact policy as an SVG
//! image (for papers, notebooks and the dashboard), computed on the blocking pool.

use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use super::AppState;
use super::errors::ApiError;
use super::extract::ApiQuery;
use crate::hub::serving::PolicyChoice;
use crate::rl::policy_map::DEFAULT_RESOLUTION;
use crate::rl::policy_svg;

/// Query of `GET …/policy-map.svg`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MapQuery {
    /// The horizontal feature (with `y`; both absent: the two the policy is most sensitive to).
    x: Option<String>,
    /// The vertical feature.
    y: Option<String>,
    #[serde(default)]
    policy: PolicyChoice,
    resolution: Option<usize>,
    seed: Option<u64>,
}

pub(super) async fn svg(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<MapQuery>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    let title = format!(
        "{} · {} policy of {}",
        agent.name().unwrap_or(id.as_str()),
        agent.resolve(query.policy).name(),
        agent.spec().name
    );
    let (map, spec) = state
        .cancellable(move |cancelled| {
            let map = agent.policy_map(
                (query.x.as_deref(), query.y.as_deref()),
                query.policy,
                query.resolution.unwrap_or(DEFAULT_RESOLUTION),
                query.seed,
                cancelled,
            );
            map.map(|m| (m, agent.spec()))
        })
        .await??;
    let svg = policy_svg::render(&map, spec, &title);
    Ok(([(header::CONTENT_TYPE, "image/svg+xml")], svg).into_response())
}
