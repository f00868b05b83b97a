//! Accepting and holding connections: a bound on how many at once (in all and per address),
//! the open-file limit raised to allow them, timeouts for headers and for connections on
//! which nothing moves, and a shutdown that gives requests in flight a bounded grace period
//! and then closes whatever is left, stalled clients included.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::net::{IpAddr, SocketAddr};
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::extract::ConnectInfo;
use axum::Router;
use hyper::body::Incoming;
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Semaphore};
use tokio::task::JoinSet;
use tower_service::Service;

use crate::config::Connections;
use crate::net::TrustedProxies;

/// File descriptors kept for the database, its journal, standard streams and the listener.
const RESERVED_FILES: u64 = 64;
/// Largest request head (request line and headers): a browser's is under 2 KiB.
const MAX_HEAD_BYTES: usize = 32 * 1024;

/// Raises the soft open-file limit to the hard one (Linux's usual soft limit, 1024, would
/// otherwise cap the server near 500 connections) and returns the limit in force.
pub fn raise_open_file_limit() -> u64 {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit and setrlimit only read or write the struct passed.
    unsafe {
        if libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) != 0 {
            return 1024;
        }
        if limit.rlim_cur < limit.rlim_max {
            // An unlimited hard limit is still bounded by the kernel's nr_open (2^20 by default).
            let wanted = libc::rlimit {
                rlim_cur: limit.rlim_max.min(1 << 20),
                rlim_max: limit.rlim_max,
            };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &wanted) == 0 {
                limit = wanted;
            }
        }
    }
    limit.rlim_cur
}

/// The connections the open-file limit allows: two files each (the socket, a video).
pub fn connections_allowed(configured: usize, file_limit: u64) -> usize {
    let by_files = file_limit.saturating_sub(RESERVED_FILES) / 2;
    configured.min(by_files.max(1) as usize)
}

/// What a connection may take.
#[derive(Clone)]
pub struct Bounds {
    pub max_connections: usize,
    pub per_address: usize,
    pub header: Duration,
    pub idle: Duration,
    pub grace: Duration,
}

impl Bounds {
    pub fn new(config: &Connections, max_connections: usize) -> Bounds {
        Bounds {
            max_connections,
            per_address: config.max_connections_per_address,
            header: Duration::from_secs_f64(config.header_seconds),
            idle: Duration::from_secs_f64(config.idle_seconds),
            grace: Duration::from_secs_f64(config.shutdown_grace_seconds),
        }
    }
}

/// Open connections per peer address; an entry goes when its last connection closes.
#[derive(Default)]
struct PerAddress(Mutex<HashMap<IpAddr, usize>>);

/// One connection's place in [`PerAddress`], given back on drop.
struct AddressSlot {
    table: Arc<PerAddress>,
    ip: IpAddr,
}

impl PerAddress {
    fn take(table: &Arc<PerAddress>, ip: IpAddr, bound: usize) -> Option<AddressSlot> {
        let mut counts = table.0.lock().unwrap_or_else(|p| p.into_inner());
        let count = counts.entry(ip).or_insert(0);
        if *count >= bound {
            return None;
        }
        *count += 1;
        Some(AddressSlot {
            table: table.clone(),
            ip,
        })
    }
}

impl Drop for AddressSlot {
    fn drop(&mut self) {
        let mut counts = self.table.0.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(count) = counts.get_mut(&self.ip) {
            *count -= 1;
            if *count == 0 {
                counts.remove(&self.ip);
            }
        }
    }
}

/// Serves `router` on `listener` until `stop` resolves, then lets requests in flight finish
/// for the grace period and drops every connection still open. `open` counts the connections
/// being served; `on_over_address_bound` is told of each connection closed at once because
/// its address had too many.
pub async fn serve_connections(
    listener: TcpListener,
    router: Router,
    bounds: Bounds,
    open: Arc<AtomicUsize>,
    proxies: TrustedProxies,
    on_over_address_bound: impl Fn(IpAddr),
    stop: impl Future<Output = ()>,
) {
    let slots = Arc::new(Semaphore::new(bounds.max_connections));
    let per_address = Arc::new(PerAddress::default());
    let (shutdown, shutdown_seen) = watch::channel(false);
    let mut connections = JoinSet::new();
    tokio::pin!(stop);
    loop {
        // A connection is accepted only when a slot is free: meanwhile new ones wait in the
        // kernel's queue, and the timeouts make sure slots come free.
        let slot = tokio::select! {
            slot = slots.clone().acquire_owned() => slot.expect("the semaphore is never closed"),
            () = &mut stop => break,
        };
        let accepted = tokio::select! {
            accepted = listener.accept() => accepted,
            () = &mut stop => break,
        };
        while connections.try_join_next().is_some() {}
        let (stream, peer) = match accepted {
            Ok(accepted) => accepted,
            Err(e) => {
                // Out of files or a connection reset before it was accepted: the next accept may work.
                eprintln!("error: accept: {e}");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let address_slot = if proxies.trusts(peer.ip()) {
            None
        } else {
            match PerAddress::take(&per_address, peer.ip(), bounds.per_address) {
                Some(taken) => Some(taken),
                None => {
                    on_over_address_bound(peer.ip());
                    continue;
                }
            }
        };
        let router = router.clone();
        let bounds = bounds.clone();
        let shutdown_seen = shutdown_seen.clone();
        let open = open.clone();
        open.fetch_add(1, Ordering::Relaxed);
        connections.spawn(async move {
            serve_connection(stream, peer, router, &bounds, shutdown_seen).await;
            open.fetch_sub(1, Ordering::Relaxed);
            drop((slot, address_slot));
        });
    }
    drop(listener);
    let _ = shutdown.send(true);
    let drained = async { while connections.join_next().await.is_some() {} };
    if tokio::time::timeout(bounds.grace, drained).await.is_err() {
        eprintln!(
            "shutdown: {} connections still open after the {:.1} s grace period are closed",
            connections.len(),
            bounds.grace.as_secs_f64()
        );
    }
    connections.abort_all();
}

async fn serve_connection(
    stream: TcpStream,
    peer: SocketAddr,
    router: Router,
    bounds: &Bounds,
    mut shutdown_seen: watch::Receiver<bool>,
) {
    let _ = stream.set_nodelay(true);
    let origin = Instant::now();
    let last_activity = Arc::new(AtomicU64::new(0));
    let io = TokioIo::new(Tracked {
        stream,
        origin,
        last_activity: last_activity.clone(),
    });
    let service = hyper::service::service_fn(move |mut request: hyper::Request<Incoming>| {
        request.extensions_mut().insert(ConnectInfo(peer));
        router.clone().call(request)
    });
    let connection = hyper::server::conn::http1::Builder::new()
        .timer(TokioTimer::new())
        .header_read_timeout(bounds.header)
        .max_buf_size(MAX_HEAD_BYTES)
        .serve_connection(io, service);
    tokio::pin!(connection);
    let mut shutting_down = false;
    loop {
        let idle_until =
            origin + Duration::from_millis(last_activity.load(Ordering::Relaxed)) + bounds.idle;
        tokio::select! {
            _ = connection.as_mut() => return,
            changed = shutdown_seen.changed(), if !shutting_down => {
                shutting_down = true;
                if changed.is_ok() {
                    // Idle keep-alive connections close now, requests in flight finish.
                    connection.as_mut().graceful_shutdown();
                }
            }
            () = tokio::time::sleep_until(idle_until.into()) => {
                let idle = origin.elapsed().saturating_sub(Duration::from_millis(last_activity.load(Ordering::Relaxed)));
                if idle >= bounds.idle {
                    return;
                }
            }
        }
    }
}

/// A socket that notes when a byte last moved, for the idle timeout.
struct Tracked {
    stream: TcpStream,
    origin: Instant,
    last_activity: Arc<AtomicU64>,
}

impl Tracked {
    fn moved(&self) {
        self.last_activity
            .store(self.origin.elapsed().as_millis() as u64, Ordering::Relaxed);
    }
}

impl AsyncRead for Tracked {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let before = buf.filled().len();
        let polled = Pin::new(&mut self.stream).poll_read(cx, buf);
        if buf.filled().len() > before {
            self.moved();
        }
        polled
    }
}

impl AsyncWrite for Tracked {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let polled = Pin::new(&mut self.stream).poll_write(cx, buf);
        if matches!(polled, Poll::Ready(Ok(n)) if n > 0) {
            self.moved();
        }
        polled
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_flush(cx)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let polled = Pin::new(&mut self.stream).poll_write_vectored(cx, bufs);
        if matches!(polled, Poll::Ready(Ok(n)) if n > 0) {
            self.moved();
        }
        polled
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_file_limit_bounds_the_connections() {
        assert_eq!(connections_allowed(4096, 1024), 480);
        assert_eq!(connections_allowed(4096, 1 << 20), 4096);
        assert_eq!(connections_allowed(10, 20), 1);
        assert!(raise_open_file_limit() >= 1024);
    }
}
