//! The viewer's static files, embedded in the binary (no build step, no CDN).

use axum::http::header;
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;

/// (URL path, content type, body) of every static file.
const FILES: [(&str, &str, &str); 10] = [
    ("/", "text/html; charset=utf-8", include_str!("../assets/index.html")),
    ("/viewer.js", "text/javascript; charset=utf-8", include_str!("../assets/viewer.js")),
    (
        "/vendor/three/three.module.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/three.module.js"),
    ),
    (
        "/vendor/three/three.core.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/three.core.js"),
    ),
    (
        "/vendor/three/BVHLoader.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/BVHLoader.js"),
    ),
    (
        "/vendor/three/OrbitControls.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/OrbitControls.js"),
    ),
    (
        "/vendor/three/loaders/GLTFLoader.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/loaders/GLTFLoader.js"),
    ),
    (
        "/vendor/three/utils/BufferGeometryUtils.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/utils/BufferGeometryUtils.js"),
    ),
    (
        "/vendor/three/utils/SkeletonUtils.js",
        "text/javascript; charset=utf-8",
        include_str!("../assets/vendor/three/utils/SkeletonUtils.js"),
    ),
    ("/vendor/three/LICENSE", "text/plain; charset=utf-8", include_str!("../assets/vendor/three/LICENSE")),
];

/// The text of the static file served at `path` (empty for an unknown path).
pub fn source(path: &str) -> &'static str {
    FILES.iter().find(|f| f.0 == path).map_or("", |f| f.2)
}

/// The routes of the static files.
pub fn router<S: Clone + Send + Sync + 'static>() -> Router<S> {
    FILES.iter().fold(Router::new(), |router, &(path, content_type, body)| {
        router.route(path, get(move || async move { file(content_type, body.as_bytes().to_vec()) }))
    })
}

/// A body with its content type, never cached stale: the files change with the binary.
pub fn file(content_type: &'static str, body: Vec<u8>) -> Response {
    ([(header::CONTENT_TYPE, content_type), (header::CACHE_CONTROL, "no-cache")], body).into_response()
}
