//! Reading a request's parts in the API's error shape: query strings ([`ApiQuery`]) and count
//! fields ([`count`]), shared by every route module.

use axum::extract::{FromRequestParts, Query};
use axum::http::request::Parts;
use serde::de::DeserializeOwned;

use super::errors::ApiError;
use crate::count::Count;

/// Query parameters whose rejections use the API's error shape.
pub struct ApiQuery<T>(pub T);

impl<S: Send + Sync, T: DeserializeOwned> FromRequestParts<S> for ApiQuery<T> {
    type Rejection = ApiError;

    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, ApiError> {
        Query::<T>::from_request_parts(parts, state)
            .await
            .map(|Query(q)| ApiQuery(q))
            .map_err(|e| ApiError::invalid(e.body_text()))
    }
}

/// A [`Count`] of `field`, or 422 naming it.
pub(super) fn count(field: &str, n: u64) -> Result<usize, ApiError> {
    Count::parse(field, n)
        .map(Count::get)
        .map_err(|e| ApiError::invalid(e.to_string()))
}
