//! Errors as JSON `{ "error": "...", "field": "..." }` with the status code that fits; `field` names
//! the form field or stream setting at fault, when one is.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};

/// An error answer: a status and a message for the client.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    pub status: StatusCode,
    pub message: String,
    /// The request's field at fault (`steps`, `emotion`, …), when one is.
    pub field: Option<String>,
    /// Seconds for a `Retry-After` header (503 only).
    pub retry_after_s: Option<u32>,
}

impl ApiError {
    pub fn new(status: StatusCode, message: impl Into<String>) -> Self {
        Self { status, message: message.into(), field: None, retry_after_s: None }
    }

    pub fn bad_request(message: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, message)
    }

    /// 400 for a bad value of the request's `field`.
    pub fn bad_field(field: &str, message: impl Into<String>) -> Self {
        Self { field: Some(field.to_string()), ..Self::bad_request(message) }
    }

    /// 503: the queue is full, come back in `retry_after_s` seconds.
    pub fn busy(retry_after_s: u32) -> Self {
        Self {
            retry_after_s: Some(retry_after_s),
            ..Self::new(StatusCode::SERVICE_UNAVAILABLE, "the job queue is full; retry later")
        }
    }

    pub fn internal(message: impl Into<String>) -> Self {
        Self::new(StatusCode::INTERNAL_SERVER_ERROR, message)
    }

    /// The error of a generation, by whose fault it is.
    pub fn from_generate(err: generate::Error) -> Self {
        use generate::Error as E;
        if let Some(field) = err.setting() {
            return Self::bad_field(field, err.to_string());
        }
        match err {
            E::Input { .. } | E::Emotion(_) | E::Diffusion(_) | E::Text(_) => {
                Self::bad_request(err.to_string())
            }
            E::Deadline => {
                Self::new(StatusCode::GATEWAY_TIMEOUT, "the generation ran past this server's time limit")
            }
            other => Self::internal(other.to_string()),
        }
    }
}

impl std::fmt::Display for ApiError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.status, self.message)
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let mut body = serde_json::json!({ "error": self.message });
        if let Some(field) = self.field {
            body["field"] = field.into();
        }
        let body = axum::Json(body);
        let mut response = (self.status, body).into_response();
        if let Some(s) = self.retry_after_s {
            response.headers_mut().insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        response
    }
}
