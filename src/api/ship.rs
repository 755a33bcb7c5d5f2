//! Shipping routes: `GET …/policy/export` writes the served, compact or full policy as a C, Rust or
//! Python source file; `POST …/verify` checks a property of it over a box of observations, exactly
//! (on the blocking pool). Parsing and rendering only; the hub does the work.

use std::collections::BTreeMap;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::header;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;
use serde_json::{Value, json};

use super::AppState;
use super::errors::{ApiError, ApiJson};
use super::extract::ApiQuery;
use crate::hub::Agent;
use crate::hub::job::Whole;
use crate::hub::serving::PolicyChoice;
use crate::rl::program;
use crate::rl::verify::{DEFAULT_MAX_CELLS, MAX_CELLS, Property, Region, VerifyError};

/// The language of an exported policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(super) enum Language {
    C,
    Rust,
    Python,
}

/// Query of `GET …/policy/export`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ExportQuery {
    format: Language,
    #[serde(default)]
    policy: PolicyChoice,
}

/// The policy `choice` names as a source file in `language`, with its content type and a file name.
pub(super) fn source_file(
    agent: &Agent,
    choice: PolicyChoice,
    language: Language,
) -> Result<Response, ApiError> {
    let (program, about) = agent.program(choice)?;
    let (text, content_type, extension) = match language {
        Language::C => (program::c::source(&program, &about), "text/x-c", "c"),
        Language::Rust => (program::rust::source(&program, &about), "text/x-rust", "rs"),
        Language::Python => (
            program::python::source(&program, &about),
            "text/x-python",
            "py",
        ),
    };
    let file = format!(
        "attachment; filename=\"clausal_{}.{extension}\"",
        agent.id().replace('-', "_")
    );
    Ok((
        [
            (
                header::CONTENT_TYPE,
                format!("{content_type}; charset=utf-8"),
            ),
            (header::CONTENT_DISPOSITION, file),
        ],
        text,
    )
        .into_response())
}

pub(super) async fn export(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiQuery(query): ApiQuery<ExportQuery>,
) -> Result<Response, ApiError> {
    let agent = state.hub.get(&id)?;
    // Writing out even a full machine is milliseconds; it stays on the blocking pool all the same.
    state
        .blocking(move || source_file(&agent, query.policy, query.format))
        .await?
}

/// The property of `POST …/verify`: exactly one of its fields.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PropertyBody {
    never: Option<Vec<Value>>,
    always: Option<Value>,
    q_margin_at_least: Option<f64>,
}

/// Body of `POST …/verify`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct VerifyBody {
    #[serde(default)]
    region: BTreeMap<String, Vec<Option<f64>>>,
    property: PropertyBody,
    #[serde(default)]
    policy: PolicyChoice,
    #[serde(default, deserialize_with = "crate::hub::job::not_null")]
    max_cells: Option<Whole>,
}

fn invalid(e: VerifyError) -> ApiError {
    ApiError::invalid(e.message).at(e.field)
}

/// An action given by name or index, as `field` of the request.
fn action(agent: &Agent, value: &Value, field: &str) -> Result<usize, ApiError> {
    let text = match value {
        Value::String(s) => s.clone(),
        Value::Number(n) if n.is_u64() => n.to_string(),
        other => {
            return Err(
                ApiError::invalid(format!("must be an action name or index, got {other}"))
                    .at(field),
            );
        }
    };
    agent
        .parse_action(&text)
        .map_err(|e| ApiError::invalid(e.to_string()).at(field))
}

fn property(agent: &Agent, body: &PropertyBody) -> Result<Property, ApiError> {
    match (&body.never, &body.always, body.q_margin_at_least) {
        (Some(never), None, None) => {
            if never.is_empty() {
                return Err(ApiError::invalid("must name at least one action").at("property.never"));
            }
            let actions = never
                .iter()
                .enumerate()
                .map(|(i, a)| action(agent, a, &format!("property.never[{i}]")))
                .collect::<Result<_, _>>()?;
            Ok(Property::Never(actions))
        }
        (None, Some(always), None) => {
            Ok(Property::Always(action(agent, always, "property.always")?))
        }
        (None, None, Some(x)) if x.is_finite() => Ok(Property::QMarginAtLeast(x)),
        (None, None, Some(_)) => {
            Err(ApiError::invalid("must be a finite number").at("property.q_margin_at_least"))
        }
        _ => Err(ApiError::invalid(
            "must have exactly one of never (a list of actions), always (an action) or \
             q_margin_at_least (a number)",
        )
        .at("property")),
    }
}

pub(super) async fn verify(
    State(state): State<AppState>,
    Path(id): Path<String>,
    ApiJson(body): ApiJson<VerifyBody>,
) -> Result<Json<Value>, ApiError> {
    let agent = state.hub.get(&id)?;
    let named: Vec<(String, Vec<Option<f64>>)> = body.region.into_iter().collect();
    let region = Region::parse(agent.spec(), &named, "region").map_err(invalid)?;
    let property = property(&agent, &body.property)?;
    let max_cells = match body.max_cells {
        None => DEFAULT_MAX_CELLS,
        Some(Whole(n)) if (1..=MAX_CELLS).contains(&n) => n,
        Some(Whole(n)) => {
            return Err(
                ApiError::invalid(format!("must be in 1..={MAX_CELLS}, got {n}")).at("max_cells"),
            );
        }
    };
    let policy = body.policy;
    let report = state
        .cancellable(move |cancelled| {
            agent.verify(policy, &region, &property, max_cells, cancelled)
        })
        .await??;
    let mut value = json!(report);
    value["agent"] = json!(id);
    Ok(Json(value))
}
