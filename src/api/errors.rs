//! The one error shape of the API, `{"error": {"code", "message"}}`, with the status codes of the
//! design: 400 malformed, 401 unauthorized, 404 unknown, 409 wrong state, 413 too big, 422 invalid
//! value, 429 over capacity, 503 unavailable. Also a JSON body extractor whose rejections use it.

use axum::extract::rejection::JsonRejection;
use axum::extract::{FromRequest, Request};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::de::DeserializeOwned;
use serde_json::json;

use crate::hub::HubError;

/// An error response.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// Machine-readable code, e.g. `invalid_config`.
    pub code: &'static str,
    /// What went wrong, for people.
    pub message: String,
}

impl ApiError {
    /// An error with a status, code and message.
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        Self {
            status,
            code,
            message: message.into(),
        }
    }

    /// 422 with code `invalid_value`.
    pub fn invalid(message: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_value", message)
    }

    /// 409 with code `env_mismatch`: a well-formed value that does not fit the agent's environment
    /// (an observation of another length, an action it does not have).
    pub fn env_mismatch(message: impl Into<String>) -> Self {
        Self::new(StatusCode::CONFLICT, "env_mismatch", message)
    }

    /// 400 with code `bad_request`.
    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, "bad_request", message)
    }

    /// 404 with code `not_found`.
    pub fn not_found(message: impl Into<String>) -> Self {
        Self::new(StatusCode::NOT_FOUND, "not_found", message)
    }

    /// 500 with code `internal` (details go to the log only).
    pub fn internal() -> Self {
        Self::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "the server failed to handle the request; see its log",
        )
    }

    /// 503 with code `unavailable`.
    pub fn unavailable(message: impl Into<String>) -> Self {
        Self::new(StatusCode::SERVICE_UNAVAILABLE, "unavailable", message)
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
            HubError::Refused { .. } => Self::new(StatusCode::CONFLICT, "invalid_state", message),
            HubError::InvalidConfig(_) => {
                Self::new(StatusCode::UNPROCESSABLE_ENTITY, "invalid_config", message)
            }
            HubError::TooManyAgents(_) => {
                Self::new(StatusCode::TOO_MANY_REQUESTS, "too_many_agents", message)
            }
            HubError::ShuttingDown | HubError::NoWorker(_) => Self::unavailable(message),
            HubError::NothingLearned(_) => {
                Self::new(StatusCode::CONFLICT, "nothing_learned", message)
            }
            HubError::Cancelled => Self::new(StatusCode::REQUEST_TIMEOUT, "timeout", message),
            HubError::Storage(_) => {
                Self::new(StatusCode::SERVICE_UNAVAILABLE, "storage_failed", message)
            }
            HubError::NoPolicy(_) => Self::new(StatusCode::CONFLICT, "no_policy", message),
            HubError::NoEnvironment(_) => {
                Self::new(StatusCode::CONFLICT, "no_environment", message)
            }
            HubError::Environment(_) => {
                tracing::error!(error = %message, "an environment refused the engine's call");
                Self::internal()
            }
            HubError::EnvMismatch(_) => Self::env_mismatch(message),
            HubError::InvalidInput(_) => Self::invalid(message),
            HubError::NotInterpretable { .. } => {
                Self::new(StatusCode::CONFLICT, "not_interpretable", message)
            }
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
            ApiError::new(StatusCode::BAD_REQUEST, "malformed_json", e.to_string())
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
                    ApiError::new(StatusCode::BAD_REQUEST, "malformed_json", e.body_text())
                }
                JsonRejection::MissingJsonContentType(e) => ApiError::new(
                    StatusCode::UNSUPPORTED_MEDIA_TYPE,
                    "unsupported_media_type",
                    e.body_text(),
                ),
                JsonRejection::BytesRejection(e) if e.status() == StatusCode::PAYLOAD_TOO_LARGE => {
                    ApiError::new(
                        StatusCode::PAYLOAD_TOO_LARGE,
                        "body_too_large",
                        e.body_text(),
                    )
                }
                other => ApiError::new(other.status(), "bad_request", other.body_text()),
            }),
        }
    }
}
