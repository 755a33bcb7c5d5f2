//! The catalogue of error codes the API answers with: every `error.code` a client can meet, what it
//! means, and (in `openapi.yaml` and `docs/api.md`, which a test holds to this list) the same names.

use axum::http::StatusCode;
use serde::Serialize;

/// A machine-readable error code (`error.code` of every error body).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// 400: a query string or path that does not parse.
    BadRequest,
    /// 413: a body over the server's limit.
    BodyTooLarge,
    /// 500: an agent's stored checkpoint does not decode.
    CorruptCheckpoint,
    /// 409: a well-formed value that does not fit the agent's environment.
    EnvMismatch,
    /// 409: a remote environment already has a client connected.
    EnvironmentConnected,
    /// 403: the request's key does not grant what the route does.
    Forbidden,
    /// 429: the key already holds as many agents or training jobs as its limits allow.
    KeyLimitReached,
    /// 422: a sweep asks for an executor the server was not started with.
    ExecutorUnavailable,
    /// 422: an `Idempotency-Key` already used with another request body.
    IdempotencyKeyReused,
    /// 500: the server failed (details are in its log only).
    Internal,
    /// 422: a configuration that is not valid.
    InvalidConfig,
    /// 422: an export file that cannot be imported.
    InvalidImport,
    /// 409: the agent's status does not allow the command.
    InvalidState,
    /// 422: a sweep specification that is not valid.
    InvalidSweep,
    /// 422: a value out of its range, or a body that does not fit the route's schema.
    InvalidValue,
    /// 400: a body that is not JSON.
    MalformedJson,
    /// 405: the path exists, the method does not.
    MethodNotAllowed,
    /// 409: episodes were asked of a remote agent with no client connected.
    NoEnvironment,
    /// 409: the route needs a compact policy and the agent has none.
    NoPolicy,
    /// 404: no such agent, sweep or route.
    NotFound,
    /// 409: the route needs clauses and the agent is an MLP.
    NotInterpretable,
    /// 409: the environment route of an agent whose environment is embedded.
    NotRemote,
    /// 409: the agent has learned nothing yet.
    NothingLearned,
    /// 409: the first request with this `Idempotency-Key` is still being answered.
    RequestInFlight,
    /// 503: what was asked could not be stored, so it was not done.
    StorageFailed,
    /// 429: the key sent more requests than its rate allows; `Retry-After` says when to retry.
    RateLimited,
    /// 408: the request took longer than the server's request timeout.
    Timeout,
    /// 429: the server hosts as many agents as it may.
    TooManyAgents,
    /// 401: a missing or wrong token, or a revoked or expired key.
    Unauthorized,
    /// 422: no preset has this name.
    UnknownPreset,
    /// 503: too many CPU-heavy requests at once, or shutting down.
    Unavailable,
    /// 415: a body that is not `application/json`.
    UnsupportedMediaType,
    /// 400: a WebSocket route asked without a handshake.
    WebsocketRequired,
}

impl ErrorCode {
    /// Every code, in the catalogue's order.
    pub const ALL: [ErrorCode; 33] = [
        ErrorCode::BadRequest,
        ErrorCode::BodyTooLarge,
        ErrorCode::CorruptCheckpoint,
        ErrorCode::EnvMismatch,
        ErrorCode::EnvironmentConnected,
        ErrorCode::ExecutorUnavailable,
        ErrorCode::Forbidden,
        ErrorCode::IdempotencyKeyReused,
        ErrorCode::Internal,
        ErrorCode::InvalidConfig,
        ErrorCode::InvalidImport,
        ErrorCode::InvalidState,
        ErrorCode::InvalidSweep,
        ErrorCode::InvalidValue,
        ErrorCode::KeyLimitReached,
        ErrorCode::MalformedJson,
        ErrorCode::MethodNotAllowed,
        ErrorCode::NoEnvironment,
        ErrorCode::NoPolicy,
        ErrorCode::NotFound,
        ErrorCode::NotInterpretable,
        ErrorCode::NotRemote,
        ErrorCode::NothingLearned,
        ErrorCode::RateLimited,
        ErrorCode::RequestInFlight,
        ErrorCode::StorageFailed,
        ErrorCode::Timeout,
        ErrorCode::TooManyAgents,
        ErrorCode::Unauthorized,
        ErrorCode::UnknownPreset,
        ErrorCode::Unavailable,
        ErrorCode::UnsupportedMediaType,
        ErrorCode::WebsocketRequired,
    ];

    /// The HTTP status every answer with this code has (the number each variant's comment names).
    pub fn status(self) -> StatusCode {
        match self {
            ErrorCode::BadRequest | ErrorCode::MalformedJson | ErrorCode::WebsocketRequired => {
                StatusCode::BAD_REQUEST
            }
            ErrorCode::Unauthorized => StatusCode::UNAUTHORIZED,
            ErrorCode::Forbidden => StatusCode::FORBIDDEN,
            ErrorCode::NotFound => StatusCode::NOT_FOUND,
            ErrorCode::MethodNotAllowed => StatusCode::METHOD_NOT_ALLOWED,
            ErrorCode::Timeout => StatusCode::REQUEST_TIMEOUT,
            ErrorCode::EnvMismatch
            | ErrorCode::EnvironmentConnected
            | ErrorCode::InvalidState
            | ErrorCode::NoEnvironment
            | ErrorCode::NoPolicy
            | ErrorCode::NotInterpretable
            | ErrorCode::NotRemote
            | ErrorCode::NothingLearned
            | ErrorCode::RequestInFlight => StatusCode::CONFLICT,
            ErrorCode::BodyTooLarge => StatusCode::PAYLOAD_TOO_LARGE,
            ErrorCode::UnsupportedMediaType => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ErrorCode::ExecutorUnavailable
            | ErrorCode::IdempotencyKeyReused
            | ErrorCode::InvalidConfig
            | ErrorCode::InvalidImport
            | ErrorCode::InvalidSweep
            | ErrorCode::InvalidValue
            | ErrorCode::UnknownPreset => StatusCode::UNPROCESSABLE_ENTITY,
            ErrorCode::KeyLimitReached | ErrorCode::RateLimited | ErrorCode::TooManyAgents => {
                StatusCode::TOO_MANY_REQUESTS
            }
            ErrorCode::CorruptCheckpoint | ErrorCode::Internal => StatusCode::INTERNAL_SERVER_ERROR,
            ErrorCode::StorageFailed | ErrorCode::Unavailable => StatusCode::SERVICE_UNAVAILABLE,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_serializes_as_its_name_once() {
        let mut seen = std::collections::HashSet::new();
        for code in ErrorCode::ALL {
            let name = serde_json::to_value(code).unwrap();
            assert!(name.as_str().is_some_and(|n| !n.is_empty()), "{code:?}");
            assert!(seen.insert(name), "{code:?} twice");
            assert!(code.status().is_client_error() || code.status().is_server_error());
        }
    }
}
