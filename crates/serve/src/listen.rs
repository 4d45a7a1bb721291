//! Binding the listener (loopback addresses only, unless the user says `--public`) and the accept loop.
//!
//! The loop is ours, not `axum::serve`, for one limit axum does not set: a client must send a request's
//! head (request line and headers) within `head_timeout` of the connection opening or of its previous
//! response, or the connection is closed. Without it a client that opens connections and sends nothing,
//! or one header byte a minute, holds each socket forever.

use std::net::SocketAddr;
use std::time::Duration;
use tokio::net::{TcpListener, TcpStream};

#[derive(Debug, thiserror::Error)]
pub enum ListenError {
    /// Other interfaces are served only when the `public` setting says so.
    #[error("{0} is not a loopback address, and listening on other interfaces was not asked for")]
    NotLoopback(SocketAddr),
    #[error("binding {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("serving: {0}")]
    Io(#[from] std::io::Error),
}

impl ListenError {
    /// The setting that would resolve this error (`public`, for another interface).
    pub fn setting(&self) -> Option<&'static str> {
        match self {
            ListenError::NotLoopback(_) => Some("public"),
            _ => None,
        }
    }
}

/// Time a client has to send a request's head, unless told otherwise.
pub const HEAD_TIMEOUT: Duration = Duration::from_secs(30);

/// What a listener serves: the routes, and the time a client has to send each request's head.
pub struct App {
    pub router: axum::Router,
    pub head_timeout: Duration,
}

/// Binds `addr` (port 0 picks a free port), refusing non-loopback addresses unless `public`.
pub async fn bind(addr: SocketAddr, public: bool) -> Result<TcpListener, ListenError> {
    if !addr.ip().is_loopback() && !public {
        return Err(ListenError::NotLoopback(addr));
    }
    TcpListener::bind(addr).await.map_err(|source| ListenError::Bind { addr, source })
}

/// Serves `app` over HTTP/1.1 (WebSocket upgrades included) on `listener`, forever; each connection
/// runs on a task of its own and is closed when a request head takes longer than `app.head_timeout`.
pub async fn serve(listener: TcpListener, app: App) {
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(hyper_util::rt::TokioTimer::new()).header_read_timeout(app.head_timeout);
    loop {
        let Some(stream) = accept(&listener).await else { continue };
        let service = hyper_util::service::TowerToHyperService::new(app.router.clone());
        let connection = http.serve_connection(hyper_util::rt::TokioIo::new(stream), service).with_upgrades();
        tokio::spawn(async move {
            if let Err(e) = connection.await {
                tracing::debug!("connection ended: {e}");
            }
        });
    }
}

/// The next connection; `None` after an error, having waited out one that is not the client's fault
/// (out of file descriptors: retrying at once would spin).
async fn accept(listener: &TcpListener) -> Option<TcpStream> {
    use std::io::ErrorKind::{ConnectionAborted, ConnectionRefused, ConnectionReset};
    match listener.accept().await {
        Ok((stream, _peer)) => {
            // Stream frames are small and latency matters more than packet count.
            let _ = stream.set_nodelay(true);
            Some(stream)
        }
        Err(e) if matches!(e.kind(), ConnectionAborted | ConnectionRefused | ConnectionReset) => None,
        Err(e) => {
            tracing::warn!("accepting a connection: {e}; retrying in 1 s");
            tokio::time::sleep(Duration::from_secs(1)).await;
            None
        }
    }
}

/// Serves `app` on `addr` until the process ends, on a runtime of its own; `on_bound` gets the
/// address bound (the real port when `addr` asks for port 0).
pub fn serve_blocking(
    addr: SocketAddr,
    public: bool,
    app: App,
    on_bound: impl FnOnce(SocketAddr),
) -> Result<(), ListenError> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async move {
        let listener = bind(addr, public).await?;
        on_bound(listener.local_addr()?);
        serve(listener, app).await;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;
    use tokio::io::{AsyncReadExt, AsyncWriteExt};

    #[tokio::test]
    async fn only_loopback_without_public() {
        let any: SocketAddr = "0.0.0.0:0".parse().unwrap();
        assert!(matches!(bind(any, false).await, Err(ListenError::NotLoopback(_))));
        let local = bind("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
        assert_ne!(local.local_addr().unwrap().port(), 0);
    }

    /// A listener on a free loopback port serving one route, with a head timeout of `timeout`.
    async fn start(timeout: Duration) -> SocketAddr {
        let listener = bind("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
        let addr = listener.local_addr().unwrap();
        let router = axum::Router::new().route("/", axum::routing::get(|| async { "hello" }));
        tokio::spawn(serve(listener, App { router, head_timeout: timeout }));
        addr
    }

    /// Reads until the server closes the connection (or 10 s pass), returning what came and when.
    async fn read_to_close(stream: &mut TcpStream) -> (String, Duration) {
        let start = Instant::now();
        let mut got = Vec::new();
        let read = tokio::time::timeout(Duration::from_secs(10), stream.read_to_end(&mut got)).await;
        assert!(read.is_ok(), "the server kept a stalled connection open for 10 s");
        (String::from_utf8_lossy(&got).into_owned(), start.elapsed())
    }

    #[tokio::test]
    async fn a_client_stalling_in_its_headers_is_cut_off() {
        let addr = start(Duration::from_millis(300)).await;
        let mut stream = TcpStream::connect(addr).await.unwrap();
        stream.write_all(b"GET / HTTP/1.1\r\nHost: x\r\nX-Slow: ").await.unwrap();
        let (got, waited) = read_to_close(&mut stream).await;
        assert!(!got.contains("hello"), "{got}");
        assert!(waited < Duration::from_secs(5), "closed after {waited:?}");
    }

    #[tokio::test]
    async fn a_silent_connection_is_closed_and_an_idle_keep_alive_too() {
        let addr = start(Duration::from_millis(300)).await;
        let mut silent = TcpStream::connect(addr).await.unwrap();
        read_to_close(&mut silent).await;

        let mut idle = TcpStream::connect(addr).await.unwrap();
        idle.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").await.unwrap();
        let (got, _) = read_to_close(&mut idle).await;
        assert!(got.starts_with("HTTP/1.1 200") && got.ends_with("hello"), "{got}");
    }

    #[tokio::test]
    async fn a_prompt_client_is_served_on_one_connection_many_times() {
        let addr = start(Duration::from_millis(500)).await;
        let mut stream = TcpStream::connect(addr).await.unwrap();
        for _ in 0..3 {
            stream.write_all(b"GET / HTTP/1.1\r\nHost: x\r\n\r\n").await.unwrap();
            let mut buf = vec![0u8; 1024];
            let n = stream.read(&mut buf).await.unwrap();
            let got = String::from_utf8_lossy(&buf[..n]);
            assert!(got.starts_with("HTTP/1.1 200") && got.ends_with("hello"), "{got}");
        }
    }
}
