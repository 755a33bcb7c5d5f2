//! Optional bearer-token authentication: with a token set, every `/v1` route but `/v1/health` needs
//! `Authorization: Bearer <token>`, compared in constant time. The WebSocket routes (whose browser
//! clients cannot set headers) also take it as a percent-encoded `token` query parameter; no other
//! route does, so a token never has to appear in the URLs of ordinary requests and their logs.
//!
//! `/metrics` lists every agent, so it is protected too: it takes the API token or a metrics token of
//! its own (which opens nothing else), and is open to anyone only when the server says so
//! (`--public-metrics`) or has no token at all.

use axum::extract::{Request, State};
use axum::http::header::AUTHORIZATION;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::{ApiError, AppState};
use crate::api::errors::ErrorCode;

/// Compares two byte strings in time that depends only on their lengths.
fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Whether `path` is a WebSocket route (an event stream or a remote environment's).
fn is_stream(path: &str) -> bool {
    path == "/v1/stream"
        || (path.starts_with("/v1/agents/")
            && (path.ends_with("/stream") || path.ends_with("/env")))
}

/// The percent-decoded `token` parameter of a query string.
fn query_token(query: &str) -> Option<Vec<u8>> {
    form_urlencoded::parse(query.as_bytes())
        .find(|(key, _)| key == "token")
        .map(|(_, value)| value.as_bytes().to_vec())
}

/// The middleware.
pub async fn require_token(
    State(state): State<AppState>,
    request: Request,
    next: Next,
) -> Response {
    let options = &state.options;
    let path = request.uri().path();
    // The tokens that open this route; none: it is open.
    let accepted: [Option<&String>; 2] = if path == "/metrics" && !options.public_metrics {
        [options.token.as_ref(), options.metrics_token.as_ref()]
    } else if path.starts_with("/v1/") && path != "/v1/health" {
        [options.token.as_ref(), None]
    } else {
        [None, None]
    };
    if accepted.iter().all(Option::is_none) {
        return next.run(request).await;
    }
    let given = request
        .headers()
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::as_bytes);
    let from_query = is_stream(path)
        .then(|| query_token(request.uri().query()?))
        .flatten();
    match given
        .map(std::borrow::Cow::Borrowed)
        .or(from_query.map(std::borrow::Cow::Owned))
    {
        Some(given)
            if accepted
                .iter()
                .flatten()
                .any(|t| constant_time_eq(&given, t.as_bytes())) =>
        {
            next.run(request).await
        }
        Some(_) => {
            ApiError::new(ErrorCode::Unauthorized, "the bearer token is wrong").into_response()
        }
        None => ApiError::new(
            ErrorCode::Unauthorized,
            "this server needs an Authorization: Bearer <token> header",
        )
        .into_response(),
    }
}
