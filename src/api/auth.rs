//! Authentication and authorization of every request, and the audit trail.
//!
//! With a master token set (`--token`), every `/v1` route but `/v1/health` needs
//! `Authorization: Bearer <token>`: the master token (all-powerful, compared in constant time), or a
//! scoped key's token `<key id>.<secret>` (its secret's digest compared in constant time). A key must
//! grant the route's action ([`super::scopes`]); a route about an agent the key does not reach
//! answers 404, as for an agent that does not exist, so ids do not leak. A key over its request rate
//! gets 429 with `Retry-After`. Without a master token everything is open, as it always was, but a
//! key given is still held to its scopes.
//!
//! The WebSocket routes (whose browser clients cannot set headers) also take the token as a
//! percent-encoded `token` query parameter; no other route does. `/metrics` takes the master token,
//! a key granting `metrics.read`, or a metrics token of its own (which opens nothing else), and is
//! open when the server says so (`--public-metrics`) or has no token at all.
//!
//! Every request a route marks as changing state is appended to the audit trail with its caller and
//! outcome, refused ones too.

use axum::extract::{MatchedPath, Request, State};
use axum::http::header::{AUTHORIZATION, HeaderValue, LOCATION, RETRY_AFTER};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::caller::Caller;
use super::scopes::{self, Need, Resource, RouteScope};
use super::{ApiError, AppState};
use crate::api::errors::ErrorCode;
use crate::hub::HubError;
use crate::hub::access::audit::AuditEntry;
use crate::hub::access::{Lapse, Refusal};
use crate::timestamp::Timestamp;

/// Compares two byte strings in time that depends only on their lengths.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Whether `route` is a WebSocket route (an event stream or a remote environment's).
fn is_stream(route: &str) -> bool {
    route == "/v1/stream" || route == "/v1/agents/{id}/stream" || route == "/v1/agents/{id}/env"
}

/// The percent-decoded `token` parameter of a query string.
fn query_token(query: &str) -> Option<String> {
    form_urlencoded::parse(query.as_bytes())
        .find(|(key, _)| key == "token")
        .map(|(_, value)| value.into_owned())
}

/// The token a request carries: its bearer header, or on a stream route its `token` parameter.
fn given_token(request: &Request, route: &str) -> Option<String> {
    let header = request
        .headers()
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::to_string);
    header.or_else(|| {
        is_stream(route)
            .then(|| query_token(request.uri().query()?))
            .flatten()
    })
}

/// The middleware: who calls, whether they may, within their rate; then the audit entry.
pub async fn authorize(
    State(state): State<AppState>,
    mut request: Request,
    next: Next,
) -> Response {
    let route = request.extensions().get::<MatchedPath>().cloned();
    let scope = route
        .as_ref()
        .and_then(|r| scopes::find(request.method(), r.as_str()));
    let need = match scope {
        Some(scope) => scope.need,
        // Unknown /v1 paths and methods answer 404 or 405 to callers with a token only.
        None if request.uri().path().starts_with("/v1/") => Need::AnyKey,
        None => Need::Open,
    };
    let route_name = route.as_ref().map_or(request.uri().path(), |r| r.as_str());
    let token = given_token(&request, route_name);
    let audited = scope.filter(|s| s.changes);
    // An open route, or a server without a token asked without one, with nothing to audit: as before
    // keys existed, nothing to check.
    if audited.is_none()
        && (need == Need::Open || (state.options.token.is_none() && token.is_none()))
    {
        return next.run(request).await;
    }
    let route_name = route_name.to_string();
    let path = request.uri().path().to_string();
    let outcome = match identify(&state, need, &route_name, token.as_deref()) {
        Ok(caller) => permit(&state, &caller, need, &route_name, &path).map(|()| caller),
        Err(refusal) => Err(refusal),
    };
    let (caller, response) = match outcome {
        Ok(caller) => {
            request.extensions_mut().insert(caller.clone());
            (Some(caller), next.run(request).await)
        }
        Err((caller, response)) => (caller, response),
    };
    if let Some(scope) = audited {
        audit(&state, scope, caller.as_ref(), &path, &response);
    }
    response
}

/// A refusal, with the caller when it is known.
type Refused = (Option<Caller>, Response);

/// The caller a token makes, or 401.
fn identify(
    state: &AppState,
    need: Need,
    route: &str,
    token: Option<&str>,
) -> Result<Caller, Refused> {
    let options = &state.options;
    let open = Caller::Admin { audited_as: None };
    if need == Need::Open || (route == "/metrics" && options.public_metrics) {
        return Ok(open);
    }
    let Some(master) = options.token.as_deref() else {
        // A server without a token is open; a key given is still held to its scopes.
        return Ok(token
            .and_then(|t| state.hub.access().authenticate(t).ok())
            .map_or(open, Caller::Key));
    };
    let Some(token) = token else {
        return Err((
            None,
            unauthorized("this server needs an Authorization: Bearer <token> header"),
        ));
    };
    if constant_time_eq(token.as_bytes(), master.as_bytes()) {
        return Ok(Caller::Admin {
            audited_as: Some("master"),
        });
    }
    if route == "/metrics"
        && let Some(metrics) = options.metrics_token.as_deref()
        && constant_time_eq(token.as_bytes(), metrics.as_bytes())
    {
        return Ok(Caller::Metrics);
    }
    match state.hub.access().authenticate(token) {
        Ok(key) => Ok(Caller::Key(key)),
        Err(Refusal::Unknown) => Err((None, unauthorized("the bearer token is wrong"))),
        Err(Refusal::Lapsed(Lapse::Revoked)) => Err((None, unauthorized("this key was revoked"))),
        Err(Refusal::Lapsed(Lapse::Expired)) => Err((None, unauthorized("this key has expired"))),
    }
}

fn unauthorized(message: &str) -> Response {
    ApiError::new(ErrorCode::Unauthorized, message).into_response()
}

/// Whether `caller` may take this route: the action, the agent or sweep it names, the rate.
fn permit(
    state: &AppState,
    caller: &Caller,
    need: Need,
    route: &str,
    path: &str,
) -> Result<(), Refused> {
    let refuse = |error: ApiError| (Some(caller.clone()), error.into_response());
    let key = match caller {
        Caller::Admin { .. } => return Ok(()),
        Caller::Metrics if route == "/metrics" => return Ok(()),
        Caller::Metrics => {
            return Err(refuse(ApiError::new(
                ErrorCode::Unauthorized,
                "the metrics token opens /metrics only",
            )));
        }
        Caller::Key(key) => key,
    };
    if let Need::Action(action) = need
        && !key.allows(action)
    {
        return Err(refuse(ApiError::new(
            ErrorCode::Forbidden,
            format!("this key does not grant {action}"),
        )));
    }
    let hub = &state.hub;
    match scopes::named_resource(route, path) {
        Some((Resource::Agent, id)) if hub.get(&id).is_ok_and(|a| !caller.reaches(&a)) => {
            return Err(refuse(HubError::NotFound(id).into()));
        }
        Some((Resource::Sweep, id)) if hub.sweep(&id).is_ok() && !caller.sees_sweep(hub, &id) => {
            return Err(refuse(crate::hub::sweep::SweepError::NotFound(id).into()));
        }
        _ => {}
    }
    if let Err(wait) = hub.access().admit(key) {
        let seconds = wait.as_secs_f64().ceil().max(1.0) as u64;
        let mut response = ApiError::new(
            ErrorCode::RateLimited,
            format!(
                "this key may send {} requests a minute; retry in {seconds} s",
                key.limits.requests_per_minute.unwrap_or_default()
            ),
        )
        .into_response();
        response.headers_mut().insert(
            RETRY_AFTER,
            HeaderValue::from_str(&seconds.to_string()).expect("digits are a header value"),
        );
        return Err((Some(caller.clone()), response));
    }
    Ok(())
}

/// The id of what a create made, from its `Location` header (`/v1/agents/{id}`, `/v1/sweeps/{id}`,
/// `/v1/keys/{id}`).
fn made_resource(response: &Response) -> Option<String> {
    let location = response.headers().get(LOCATION)?.to_str().ok()?;
    location.rsplit('/').next().map(str::to_string)
}

/// Appends the audit entry of a state-changing request.
fn audit(
    state: &AppState,
    scope: &RouteScope,
    caller: Option<&Caller>,
    path: &str,
    response: &Response,
) {
    let (key, key_name) = caller.map(Caller::audited_as).unwrap_or_default();
    let error = response
        .extensions()
        .get::<ErrorCode>()
        .map(|code| serde_json::to_value(code).ok())
        .and_then(|v| v?.as_str().map(str::to_string));
    state.hub.access().audit(AuditEntry {
        id: String::new(),
        at: Timestamp::now(),
        key,
        key_name,
        method: scope.method.to_string(),
        route: scope.route.to_string(),
        resource: scopes::named_resource(scope.route, path)
            .map(|(_, id)| id)
            .or_else(|| made_resource(response)),
        status: response.status().as_u16(),
        error,
    });
}
