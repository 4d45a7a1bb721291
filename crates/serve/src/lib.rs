//! The browser viewer and the gesture service (DESIGN.md §5: axum, tokio, tower-http).
//!
//! * [`view`]: `ohgesture view`, the viewer page on one generated motion (and optionally its speech and
//!   a reference motion), every file read into memory at start: no request path reaches the file system.
//!   [`ViewFiles::standalone_html`] writes the same page as one file that opens from disk.
//! * [`service`]: `ohgesture serve`, `POST /v1/generate`, `GET /v1/health`, `WS /v1/stream` and the
//!   viewer with an upload form, over one loaded [`generate::Generator`].
//! * [`queue`]: the bounded job queue (503 with `Retry-After` when full); generation runs on tokio's
//!   blocking thread pool, never on the async workers.
//! * [`listen`]: binding, loopback only unless asked otherwise.

mod assets;
mod error;
pub mod listen;
mod motion_json;
mod page;
pub mod queue;
mod request;
mod routes;
pub mod service;
mod stream;
pub mod view;

pub use error::ApiError;
pub use listen::{bind, serve, serve_blocking, App, ListenError, HEAD_TIMEOUT};
pub use service::{Limits, Service};
pub use view::ViewFiles;
