//! The service's routes.
//!
//! | route | does |
//! |---|---|
//! | `POST /v1/generate` | multipart fields (see [`crate::service`]) → BVH text or JSON frames |
//! | `GET /v1/health` | `{ ok, model, variant, encoder, fps, emotions, queue: { depth, capacity } }` |
//! | `WS /v1/stream` | audio chunks in, motion frames out window by window (see [`crate::stream`]) |
//! | `GET /` | the viewer with the upload form |

use crate::service::{generate, health, not_found, Service};
use crate::{assets, App};
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};
use axum::Json;
use serde_json::json;
use std::sync::Arc;

impl Service {
    /// The routes, with the body limit applied to every request, and the head timeout.
    pub fn app(self) -> App {
        let (body_limit, head_timeout) = (self.limits.max_body_bytes, self.limits.head_timeout);
        let emotions = self.generator.config().emotions.clone();
        // The form starts from the steps a request without them gets.
        let steps = crate::request::Sampling::default().steps;
        let config = json!({
            "motion": null, "compare": null, "audio": null, "emotion": null,
            "upload": true, "emotions": emotions, "steps": steps,
        });
        let router = assets::router()
            .route("/config.json", get(move || async move { Json(config) }))
            .route("/v1/health", get(health))
            .route("/v1/generate", post(generate))
            .route("/v1/stream", get(crate::stream::upgrade))
            .fallback(not_found)
            .with_state(Arc::new(self))
            .layer(DefaultBodyLimit::max(body_limit))
            .layer(tower_http::trace::TraceLayer::new_for_http());
        App { router, head_timeout }
    }
}
