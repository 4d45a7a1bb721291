//! Binding the listener: loopback addresses only, unless the user says `--public`.

use std::net::SocketAddr;
use tokio::net::TcpListener;

#[derive(Debug, thiserror::Error)]
pub enum ListenError {
    #[error("{0} is not a loopback address; pass --public to listen on other interfaces")]
    NotLoopback(SocketAddr),
    #[error("binding {addr}: {source}")]
    Bind { addr: SocketAddr, source: std::io::Error },
    #[error("serving: {0}")]
    Io(#[from] std::io::Error),
}

/// Binds `addr` (port 0 picks a free port), refusing non-loopback addresses unless `public`.
pub async fn bind(addr: SocketAddr, public: bool) -> Result<TcpListener, ListenError> {
    if !addr.ip().is_loopback() && !public {
        return Err(ListenError::NotLoopback(addr));
    }
    TcpListener::bind(addr).await.map_err(|source| ListenError::Bind { addr, source })
}

/// Serves `router` on `addr` until the process ends, on a runtime of its own; `on_bound` gets the
/// address bound (the real port when `addr` asks for port 0).
pub fn serve_blocking(
    addr: SocketAddr,
    public: bool,
    router: axum::Router,
    on_bound: impl FnOnce(SocketAddr),
) -> Result<(), ListenError> {
    let runtime = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    runtime.block_on(async move {
        let listener = bind(addr, public).await?;
        on_bound(listener.local_addr()?);
        axum::serve(listener, router).await?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn only_loopback_without_public() {
        let any: SocketAddr = "0.0.0.0:0".parse().unwrap();
        assert!(matches!(bind(any, false).await, Err(ListenError::NotLoopback(_))));
        let local = bind("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
        assert_ne!(local.local_addr().unwrap().port(), 0);
    }
}
