//! The OpenIGTLink server: every connected client (3D Slicer, PLUS-style consumers, pyigtl) gets
//! each message the edge broadcasts, and none of them can hold the pipeline back.
//!
//! Each client has its own writer thread behind a short queue. [`IgtlServer::broadcast`] only
//! offers the message to the queues: a client whose queue is full (a slow reader, a stalled
//! network) misses that message, counted; a client whose socket fails is dropped, counted. The
//! server binds to loopback unless told otherwise: a pose stream is not for the whole network.

use std::io::Write;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{sync_channel, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// Messages a client may fall behind by before it starts missing them.
const CLIENT_QUEUE: usize = 16;

#[derive(Debug, thiserror::Error)]
pub enum IgtlError {
    #[error("OpenIGTLink server on {addr}: {source}")]
    Bind { addr: String, source: std::io::Error },
}

/// What the server has done since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct IgtlStats {
    pub clients_accepted: u64,
    pub clients_dropped: u64,
    /// Messages a client missed because its queue was full.
    pub messages_skipped: u64,
    pub messages_queued: u64,
}

struct Client {
    peer: SocketAddr,
    queue: SyncSender<Arc<Vec<u8>>>,
    alive: Arc<AtomicBool>,
    /// Messages queued and not yet written.
    pending: Arc<AtomicUsize>,
    /// Fell behind while [`IgtlServer::offer`] waited: not waited for again until it catches up.
    lagging: bool,
}

#[derive(Default)]
struct Counters {
    accepted: AtomicU64,
    dropped: AtomicU64,
    skipped: AtomicU64,
    queued: AtomicU64,
}

/// A running server.
pub struct IgtlServer {
    addr: SocketAddr,
    clients: Arc<Mutex<Vec<Client>>>,
    counters: Arc<Counters>,
    stop: Arc<AtomicBool>,
    acceptor: Option<JoinHandle<()>>,
}

impl IgtlServer {
    /// Listens on `addr` (port 0 picks a free one; see [`IgtlServer::local_addr`]).
    pub fn bind(addr: SocketAddr) -> Result<Self, IgtlError> {
        let listener = TcpListener::bind(addr).map_err(|source| IgtlError::Bind { addr: addr.to_string(), source })?;
        let local = listener.local_addr().map_err(|source| IgtlError::Bind { addr: addr.to_string(), source })?;
        listener.set_nonblocking(true).map_err(|source| IgtlError::Bind { addr: addr.to_string(), source })?;
        let clients: Arc<Mutex<Vec<Client>>> = Arc::default();
        let counters: Arc<Counters> = Arc::default();
        let stop = Arc::new(AtomicBool::new(false));
        let acceptor = {
            let (clients, counters, stop) = (clients.clone(), counters.clone(), stop.clone());
            std::thread::spawn(move || accept_loop(listener, clients, counters, stop))
        };
        tracing::info!(%local, "OpenIGTLink server listening");
        Ok(IgtlServer { addr: local, clients, counters, stop, acceptor: Some(acceptor) })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        let mut clients = self.clients.lock().expect("client list");
        clients.retain(|c| c.alive.load(Ordering::Relaxed));
        clients.len()
    }

    /// Offers one encoded message to every client; never waits for any of them (the live
    /// pipeline's way: a client that is behind misses the message).
    pub fn broadcast(&self, message: Vec<u8>) {
        self.offer(message, Duration::ZERO);
    }

    /// Offers one message, waiting up to `patience` for a client whose queue is full to make
    /// room: a replay as fast as the clients take it. A client that does not make room in time
    /// is lagging: it misses messages and is not waited for until it has caught up.
    pub fn offer(&self, message: Vec<u8>, patience: Duration) {
        let message = Arc::new(message);
        let mut clients = self.clients.lock().expect("client list");
        clients.retain_mut(|c| {
            if !c.alive.load(Ordering::Relaxed) {
                return false;
            }
            if c.lagging && c.pending.load(Ordering::Relaxed) == 0 {
                c.lagging = false;
            }
            if !c.lagging && !patience.is_zero() {
                let begun = std::time::Instant::now();
                while c.pending.load(Ordering::Relaxed) >= CLIENT_QUEUE && begun.elapsed() < patience {
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
            c.pending.fetch_add(1, Ordering::Relaxed);
            match c.queue.try_send(message.clone()) {
                Ok(()) => {
                    self.counters.queued.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(TrySendError::Full(_)) => {
                    c.pending.fetch_sub(1, Ordering::Relaxed);
                    c.lagging = !patience.is_zero();
                    self.counters.skipped.fetch_add(1, Ordering::Relaxed);
                    true
                }
                Err(TrySendError::Disconnected(_)) => false,
            }
        });
    }

    pub fn stats(&self) -> IgtlStats {
        let c = &self.counters;
        IgtlStats {
            clients_accepted: c.accepted.load(Ordering::Relaxed),
            clients_dropped: c.dropped.load(Ordering::Relaxed),
            messages_skipped: c.skipped.load(Ordering::Relaxed),
            messages_queued: c.queued.load(Ordering::Relaxed),
        }
    }

    /// Waits until every client's queue is written out (or its socket failed), at most `limit`.
    pub fn flush(&self, limit: Duration) {
        let begun = std::time::Instant::now();
        while begun.elapsed() < limit {
            let pending = {
                let clients = self.clients.lock().expect("client list");
                clients.iter().any(|c| c.alive.load(Ordering::Relaxed) && c.pending.load(Ordering::Relaxed) > 0)
            };
            if !pending {
                return;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl Drop for IgtlServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        // Dropping the queues ends the writer threads, which close their sockets.
        self.clients.lock().map(|mut c| c.clear()).ok();
        if let Some(a) = self.acceptor.take() {
            a.join().ok();
        }
    }
}

fn accept_loop(listener: TcpListener, clients: Arc<Mutex<Vec<Client>>>, counters: Arc<Counters>, stop: Arc<AtomicBool>) {
    while !stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, peer)) => {
                counters.accepted.fetch_add(1, Ordering::Relaxed);
                tracing::info!(%peer, "OpenIGTLink client connected");
                let (queue, rx) = sync_channel::<Arc<Vec<u8>>>(CLIENT_QUEUE);
                let alive = Arc::new(AtomicBool::new(true));
                let pending = Arc::new(AtomicUsize::new(0));
                let (alive_w, pending_w, counters_w) = (alive.clone(), pending.clone(), counters.clone());
                std::thread::spawn(move || write_loop(stream, peer, rx, alive_w, pending_w, counters_w));
                clients.lock().expect("client list").push(Client { peer, queue, alive, pending, lagging: false });
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(10)),
            Err(e) => {
                tracing::warn!(error = %e, "OpenIGTLink accept failed");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

fn write_loop(
    mut stream: TcpStream,
    peer: SocketAddr,
    rx: std::sync::mpsc::Receiver<Arc<Vec<u8>>>,
    alive: Arc<AtomicBool>,
    pending: Arc<AtomicUsize>,
    counters: Arc<Counters>,
) {
    stream.set_nodelay(true).ok();
    // A client that takes no bytes for this long is gone.
    stream.set_write_timeout(Some(Duration::from_secs(2))).ok();
    for message in rx {
        let written = stream.write_all(&message);
        pending.fetch_sub(1, Ordering::Relaxed);
        if let Err(e) = written {
            tracing::info!(%peer, error = %e, "OpenIGTLink client dropped");
            counters.dropped.fetch_add(1, Ordering::Relaxed);
            break;
        }
    }
    alive.store(false, Ordering::Relaxed);
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client").field("peer", &self.peer).finish()
    }
}
