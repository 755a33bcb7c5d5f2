//! The one error shape of the API, `{"error": {"code", "message"}}`, with the status codes of the
//! design: 400 malformed, 401 unauthorized, 404 unknown, 409 wrong state, 413 too big, 422 invalid
//! value, 429 over capacity, 503 unavailable. Also a JSON body extractor whose rejections use it.

use axum::extract::rejection::JsonRejection;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde_json::json;

pub use super::error_codes::ErrorCode;
use crate::hub::HubError;

/// An error response.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// Machine-readable code, e.g. `invalid_config`.
    pub code: ErrorCode,
    /// What went wrong, for people.
    pub message: String,
}

impl ApiError {
    /// An error with a code (which decides the status) and a message.
    pub fn new(code: ErrorCode, message: impl Into<String>) -> Self {
        Self {
            status: code.status(),
            code,
            message: message.into(),
        }
    }

    /// 422 with code `invalid_value`.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::InvalidValue, message)
    }

    /// 409 with code `env_mismatch`: a well-formed value that does not fit the agent's environment
    /// (an observation of another length, an action it does not have).
    pub fn env_mismatch(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::EnvMismatch, message)
    }

    /// 400 with code `bad_request`.
    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::BadRequest, message)
    }

    /// 404 with code `not_found`.
    pub fn not_found(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::NotFound, message)
    }

    /// 500 with code `internal` (details go to the log only).
    pub fn internal() -> Self {
        Self::new(
            ErrorCode::Internal,
            "the server failed to handle the request; see its log",
        )
    }

    /// 503 with code `unavailable`.
    pub fn unavailable(message: impl Into<String>) -> Self {
        Self::new(ErrorCode::Unavailable, message)
    }
}

/// `Retry-After` on 429 and 503 answers, in seconds.
pub const RETRY_AFTER_SECONDS: &str = "5";

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = json!({"error": {"code": self.code, "message": self.message}});
        let mut response = (self.status, axum::Json(body)).into_response();
        if matches!(
            self.status,
            StatusCode::TOO_MANY_REQUESTS | StatusCode::SERVICE_UNAVAILABLE
        ) {
            // Capacity and availability pass: a client may try again (the server does not know
            // when, so it names a short, fixed wait).
            response.headers_mut().insert(
                axum::http::header::RETRY_AFTER,
                axum::http::HeaderValue::from_static(RETRY_AFTER_SECONDS),
            );
        }
        response
    }
}

impl From<HubError> for ApiError {
    fn from(e: HubError) -> Self {
        let message = e.to_string();
        match e {
            HubError::NotFound(_) => Self::not_found(message),
            HubError::Refused { .. } => Self::new(ErrorCode::InvalidState, message),
            HubError::InvalidConfig(_) => Self::new(ErrorCode::InvalidConfig, message),
            HubError::TooManyAgents(_) => Self::new(ErrorCode::TooManyAgents, message),
            HubError::ShuttingDown | HubError::NoWorker(_) => Self::unavailable(message),
            HubError::NothingLearned(_) => Self::new(ErrorCode::NothingLearned, message),
            HubError::Cancelled => Self::new(ErrorCode::Timeout, message),
            HubError::Storage(_) => Self::new(ErrorCode::StorageFailed, message),
            HubError::NoPolicy(_) => Self::new(ErrorCode::NoPolicy, message),
            HubError::NoEnvironment(_) => Self::new(ErrorCode::NoEnvironment, message),
            HubError::Environment(_) => {
                tracing::error!(error = %message, "an environment refused the engine's call");
                Self::internal()
            }
            HubError::EnvMismatch(_) => Self::env_mismatch(message),
            HubError::InvalidInput(_) => Self::invalid(message),
            HubError::NotInterpretable { .. } => Self::new(ErrorCode::NotInterpretable, message),
        }
    }
}

/// A body that is empty (then `T::default()`) or JSON that deserializes into `T`: 400 when it is not
/// JSON, 422 when it does not fit `T`.
pub fn json_or_default<T: DeserializeOwned + Default>(body: &[u8]) -> Result<T, ApiError> {
    if body.iter().all(u8::is_ascii_whitespace) {
        return Ok(T::default());
    }
    serde_json::from_slice(body).map_err(|e| {
        if e.is_syntax() || e.is_eof() {
            ApiError::new(ErrorCode::MalformedJson, e.to_string())
        } else {
            ApiError::invalid(e.to_string())
        }
    })
}

/// A JSON body that must deserialize into `T`; every rejection is an [`ApiError`].
pub struct ApiJson<T>(pub T);

impl<S, T> FromRequest<S> for ApiJson<T>
where
    T: DeserializeOwned,
    S: Send + Sync,
{
    type Rejection = ApiError;

    async fn from_request(req: Request, state: &S) -> Result<Self, Self::Rejection> {
        match axum::Json::<T>::from_request(req, state).await {
            Ok(axum::Json(value)) => Ok(ApiJson(value)),
            Err(rejection) => Err(match rejection {
                JsonRejection::JsonDataError(e) => ApiError::invalid(e.body_text()),
                JsonRejection::JsonSyntaxError(e) => {
                    ApiError::new(ErrorCode::MalformedJson, e.body_text())
                }
                JsonRejection::MissingJsonContentType(e) => {
                    ApiError::new(ErrorCode::UnsupportedMediaType, e.body_text())
                }
                JsonRejection::BytesRejection(e) if e.status() == StatusCode::PAYLOAD_TOO_LARGE => {
                    ApiError::new(ErrorCode::BodyTooLarge, e.body_text())
                }
                other => ApiError::new(ErrorCode::BadRequest, other.body_text()),
            }),
        }
    }
}
