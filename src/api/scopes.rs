//! What every route needs of a key: the action it must grant, and whether the request changes
//! anything (and so goes into the audit trail). `docs/api.md`'s scope table is checked against this
//! one, and so is every route of the router.

use std::collections::HashMap;
use std::sync::OnceLock;

use axum::http::Method;

use crate::hub::access::scope::Action;

/// What a route asks of the caller.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Need {
    /// Nothing: open to anyone.
    Open,
    /// Any token the server takes (the catalogues of environments and presets).
    AnyKey,
    /// A key granting this action (the master token grants all).
    Action(Action),
}

/// One route's row of the scope table.
#[derive(Debug, Clone)]
pub struct RouteScope {
    /// The method.
    pub method: Method,
    /// The path template, as the router names it.
    pub route: &'static str,
    /// What the caller needs.
    pub need: Need,
    /// Whether it changes state, so that it is audited.
    pub changes: bool,
}

const fn row(method: Method, route: &'static str, need: Need, changes: bool) -> RouteScope {
    RouteScope {
        method,
        route,
        need,
        changes,
    }
}

use Action::*;
use Need::{AnyKey, Open};

const fn read(route: &'static str, action: Action) -> RouteScope {
    row(Method::GET, route, Need::Action(action), false)
}

const fn change(method: Method, route: &'static str, action: Action) -> RouteScope {
    row(method, route, Need::Action(action), true)
}

/// A `POST` that changes nothing (evaluate, act, verify: a body is its question).
const fn ask(route: &'static str, action: Action) -> RouteScope {
    row(Method::POST, route, Need::Action(action), false)
}

/// The scope of every route.
pub const SCOPES: &[RouteScope] = &[
    row(Method::GET, "/v1/health", Open, false),
    row(Method::GET, "/v1/environments", AnyKey, false),
    row(Method::GET, "/v1/presets", AnyKey, false),
    change(Method::POST, "/v1/agents", AgentsWrite),
    read("/v1/agents", AgentsRead),
    read("/v1/agents/{id}", AgentsRead),
    change(Method::DELETE, "/v1/agents/{id}", AgentsWrite),
    change(Method::POST, "/v1/agents/{id}/train", AgentsTrain),
    change(Method::POST, "/v1/agents/{id}/pause", AgentsTrain),
    change(Method::POST, "/v1/agents/{id}/resume", AgentsTrain),
    change(Method::POST, "/v1/agents/{id}/stop", AgentsTrain),
    read("/v1/agents/{id}/episodes", AgentsRead),
    read("/v1/agents/{id}/evaluations", AgentsRead),
    ask("/v1/agents/{id}/evaluate", AgentsRead),
    ask("/v1/agents/{id}/act", AgentsAct),
    read("/v1/agents/{id}/clauses", AgentsRead),
    read("/v1/agents/{id}/rollout", AgentsRead),
    read("/v1/agents/{id}/policy-map.svg", AgentsRead),
    change(Method::POST, "/v1/agents/{id}/prune", AgentsWrite),
    change(Method::POST, "/v1/agents/{id}/policy", AgentsWrite),
    read("/v1/agents/{id}/policy", AgentsRead),
    read("/v1/agents/{id}/policy/export", AgentsRead),
    ask("/v1/agents/{id}/verify", AgentsRead),
    read("/v1/agents/{id}/stream", AgentsRead),
    row(
        Method::GET,
        "/v1/agents/{id}/env",
        Need::Action(EnvConnect),
        true,
    ),
    read("/v1/agents/{id}/export", AgentsRead),
    change(Method::POST, "/v1/agents/import", AgentsWrite),
    change(Method::POST, "/v1/sweeps", SweepsWrite),
    read("/v1/sweeps", SweepsRead),
    read("/v1/sweeps/{id}", SweepsRead),
    change(Method::DELETE, "/v1/sweeps/{id}", SweepsWrite),
    change(Method::POST, "/v1/sweeps/{id}/cancel", SweepsWrite),
    read("/v1/stream", AgentsRead),
    change(Method::POST, "/v1/keys", KeysAdmin),
    read("/v1/keys", KeysAdmin),
    read("/v1/keys/{id}", KeysAdmin),
    change(Method::PATCH, "/v1/keys/{id}", KeysAdmin),
    change(Method::DELETE, "/v1/keys/{id}", KeysAdmin),
    read("/v1/audit", KeysAdmin),
    read("/metrics", MetricsRead),
];

/// The row of `method` on `route`, if the route has one (HEAD is GET's).
pub fn find(method: &Method, route: &str) -> Option<&'static RouteScope> {
    static INDEX: OnceLock<HashMap<(&'static str, Method), &'static RouteScope>> = OnceLock::new();
    let index = INDEX.get_or_init(|| {
        SCOPES
            .iter()
            .map(|s| ((s.route, s.method.clone()), s))
            .collect()
    });
    let method = if *method == Method::HEAD {
        Method::GET
    } else {
        method.clone()
    };
    index.get(&(route, method)).copied()
}

/// What a route names, when its template has `{id}`: which kind of thing and the id in `path`.
pub fn named_resource(route: &str, path: &str) -> Option<(Resource, String)> {
    let kind = if route.starts_with("/v1/agents/{id}") {
        Resource::Agent
    } else if route.starts_with("/v1/sweeps/{id}") {
        Resource::Sweep
    } else if route.starts_with("/v1/keys/{id}") {
        Resource::Key
    } else {
        return None;
    };
    let id = path.split('/').nth(3)?;
    // A path segment's percent-decoding, as the router's `Path` gives it (`+` is a plus here, not
    // the space it is in a query).
    let id = percent_encoding::percent_decode_str(id).decode_utf8_lossy();
    Some((kind, id.into_owned()))
}

/// The kind of thing a route's `{id}` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resource {
    /// An agent.
    Agent,
    /// A sweep.
    Sweep,
    /// An API key.
    Key,
}

/// The scope table as `docs/api.md` prints it: one row per route and method.
pub fn markdown_table() -> String {
    let mut text = String::from("| Method | Route | Needs | Audited |\n|---|---|---|---|\n");
    for scope in SCOPES {
        let need = match scope.need {
            Open => "nothing (open)".to_string(),
            AnyKey => "any key".to_string(),
            Need::Action(action) => format!("`{action}`"),
        };
        let audited = if scope.changes { "yes" } else { "no" };
        text.push_str(&format!(
            "| {} | `{}` | {need} | {audited} |\n",
            scope.method, scope.route
        ));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_route_and_method_of_the_router_has_one_scope_and_no_scope_names_nothing() {
        let mut routed = Vec::new();
        for (path, _) in super::super::routes() {
            for scope in SCOPES.iter().filter(|s| s.route == path) {
                routed.push((scope.method.clone(), path));
            }
            assert!(
                SCOPES.iter().any(|s| s.route == path),
                "{path} has no scope"
            );
        }
        for scope in SCOPES {
            let twins = SCOPES
                .iter()
                .filter(|s| s.route == scope.route && s.method == scope.method)
                .count();
            assert_eq!(twins, 1, "{} {} twice", scope.method, scope.route);
        }
        assert_eq!(routed.len(), SCOPES.len());
    }

    #[test]
    fn the_docs_print_the_scope_table_as_the_code_has_it() {
        let docs = include_str!("../../docs/api.md");
        assert!(
            docs.contains(&markdown_table()),
            "docs/api.md's scope table differs from src/api/scopes.rs; paste:\n{}",
            markdown_table()
        );
    }

    #[test]
    fn resources_come_from_the_id_segment() {
        assert_eq!(
            named_resource("/v1/agents/{id}/train", "/v1/agents/ab%2Dc/train"),
            Some((Resource::Agent, "ab-c".into()))
        );
        assert_eq!(
            named_resource("/v1/sweeps/{id}", "/v1/sweeps/s-1"),
            Some((Resource::Sweep, "s-1".into()))
        );
        assert_eq!(
            named_resource("/v1/keys/{id}", "/v1/keys/a+b"),
            Some((Resource::Key, "a+b".into()))
        );
        assert_eq!(named_resource("/v1/agents", "/v1/agents"), None);
        assert_eq!(
            named_resource("/v1/agents/import", "/v1/agents/import"),
            None
        );
    }
}
