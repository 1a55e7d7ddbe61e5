//! The HTTP listener's connections, each on hyper's HTTP/1 with limits
//! that a slow or hostile client cannot outlast: a connection that has not
//! sent a whole request head within the header timeout is closed
//! (slowloris), at most `max_connections` are open at once (the rest wait
//! in the kernel's backlog), and every request is answered within the
//! request timeout (408 otherwise; a WebSocket's upgrade is answered at
//! once, so its connection is not cut).

use std::sync::Arc;
use std::time::Duration;

use axum::Router;
use axum::http::StatusCode;
use hyper::server::conn::http1;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::service::TowerToHyperService;
use tokio::net::TcpListener;
use tokio::sync::Semaphore;
use tower_http::timeout::TimeoutLayer;

#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub header_timeout: Duration,
    pub request_timeout: Duration,
    pub max_connections: usize,
    /// The kernel's send buffer per connection, bytes (as for clients).
    pub send_buffer: usize,
}

/// Serves `app` on `listener` for the daemon's life.
pub async fn serve(listener: TcpListener, app: Router, limits: Limits) {
    let app = app.layer(TimeoutLayer::with_status_code(
        StatusCode::REQUEST_TIMEOUT,
        limits.request_timeout,
    ));
    let slots = Arc::new(Semaphore::new(limits.max_connections));
    loop {
        let Ok(slot) = slots.clone().acquire_owned().await else {
            return;
        };
        let (stream, peer) = match listener.accept().await {
            Ok(accepted) => accepted,
            Err(e) => {
                // Out of descriptors, say: wait, do not spin.
                tracing::warn!("http accept: {e}");
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        crate::daemon::limit_send_buffer(&stream, limits.send_buffer);
        let service = TowerToHyperService::new(app.clone());
        tokio::spawn(async move {
            let connection = http1::Builder::new()
                .timer(TokioTimer::new())
                .header_read_timeout(limits.header_timeout)
                .serve_connection(TokioIo::new(stream), service)
                .with_upgrades();
            if let Err(e) = connection.await {
                tracing::debug!("http {peer}: {e}");
            }
            drop(slot);
        });
    }
}
