//! The HTTP side of idempotent creates (`POST /v1/agents`, `POST /v1/sweeps`): the `Idempotency-Key`
//! header a request may carry, and the `Idempotent-Replayed` mark on an answer repeated under it.
//! What a key allows is the hub's ([`crate::hub::idempotency`]).

use axum::http::{HeaderMap, HeaderName, HeaderValue};
use axum::response::Response;

use super::ApiError;
use crate::hub::idempotency::{MAX_KEY_LEN, is_valid_key};

/// The header that makes a create idempotent.
pub const IDEMPOTENCY_KEY: &str = "Idempotency-Key";

/// The request's `Idempotency-Key`, if it has one: 1 to 255 visible ASCII characters, else 422.
pub(super) fn key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(value) = headers.get(IDEMPOTENCY_KEY) else {
        return Ok(None);
    };
    match value.to_str() {
        Ok(key) if is_valid_key(key) => Ok(Some(key.to_string())),
        _ => Err(ApiError::invalid(format!(
            "{IDEMPOTENCY_KEY} must be 1 to {MAX_KEY_LEN} visible ASCII characters"
        ))
        .at(IDEMPOTENCY_KEY)),
    }
}

/// Marks the answer to a create repeated under its idempotency key.
pub(super) fn replayed(mut response: Response) -> Response {
    response.headers_mut().insert(
        HeaderName::from_static("idempotent-replayed"),
        HeaderValue::from_static("true"),
    );
    response
}
