//! The bedside view's web server: one page (`host/web/bedside.html`, bundled into the binary) at
//! `/` and a WebSocket at `/ws` that carries the messages of `host/web/PROTOCOL.md`. Plain
//! threads over `std::net`: a thread accepts, and each connection has its own.
//!
//! Nothing a page does can hold the scan back. Every client has a short queue: a status it
//! cannot take is dropped (counted); slices go to a page only once it has drawn the last ones
//! (the others are counted as not sent); a closed tab or a broken socket ends that client alone.
//! The page is served with a Content-Security-Policy that lets it load nothing but itself and
//! its WebSocket, so a browser refuses any outside resource even if one crept into the page.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tungstenite::protocol::Role;
use tungstenite::{Message, WebSocket};

/// The page, as built into the binary.
pub const PAGE: &str = include_str!("../web/bedside.html");

/// Messages a client may fall behind by before its statuses are dropped.
const CLIENT_QUEUE: usize = 8;
/// The longest request head a client may send.
const MAX_REQUEST_HEAD: usize = 16 * 1024;
/// How often a client's thread looks at its socket for the page's requests while it has
/// nothing to send.
const POLL: Duration = Duration::from_millis(5);
/// Pages open at once.
const MAX_PAGES: usize = 16;
/// The longest request a page may send, bytes.
const MAX_REQUEST: usize = 4096;
/// Requests the loop has not answered yet, beyond which a page's are refused.
const MAX_PENDING_REQUESTS: usize = 64;
/// Connections served at once (pages and requests not yet answered).
const MAX_CONNECTIONS: usize = 64;
/// The time a client has to send its request's head.
const HEAD_DEADLINE: Duration = Duration::from_secs(5);

#[derive(Debug, thiserror::Error)]
pub enum WebError {
    #[error("web view on {addr}: {source}")]
    Bind { addr: String, source: std::io::Error },
}

/// What a page asked for.
#[derive(Clone, Debug, PartialEq)]
pub enum Request {
    /// The page drew the slices `id` at `at`.
    Drawn {
        id: u64,
        at: Instant,
    },
    Pick([f64; 3]),
    Record(bool),
    Snapshot {
        client: u64,
    },
}

/// What the server has done since it started.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WebStats {
    pub pages_served: u64,
    pub clients_accepted: u64,
    pub clients_closed: u64,
    /// Statuses a client missed because its queue was full.
    pub status_dropped: u64,
    /// Requests that were not JSON of a known type.
    pub requests_refused: u64,
}

#[derive(Default)]
struct Counters {
    pages: AtomicU64,
    accepted: AtomicU64,
    closed: AtomicU64,
    dropped: AtomicU64,
    refused: AtomicU64,
    /// CPU time of the connection threads, ns.
    cpu_ns: AtomicU64,
}

struct Client {
    id: u64,
    queue: SyncSender<Arc<String>>,
    alive: Arc<AtomicBool>,
    /// The slices sent and not yet drawn.
    awaiting: Option<u64>,
}

struct Shared {
    clients: Mutex<Vec<Client>>,
    requests: Mutex<SyncSender<Request>>,
    /// Pages connected since [`WebServer::new_pages`] was last asked.
    fresh: Mutex<Vec<u64>>,
    /// Connections being served.
    connections: std::sync::atomic::AtomicUsize,
    counters: Counters,
    next_client: AtomicU64,
    hello: String,
}

/// A running web view server.
pub struct WebServer {
    addr: SocketAddr,
    shared: Arc<Shared>,
    requests: Receiver<Request>,
    stop: Arc<AtomicBool>,
    acceptor: Option<JoinHandle<()>>,
}

/// The CPU time the calling thread has used.
pub fn thread_cpu_time() -> Duration {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    Duration::new(t.tv_sec as u64, t.tv_nsec as u32)
}

impl WebServer {
    /// Listens on `addr`; every page that connects is first sent `hello`.
    pub fn bind(addr: SocketAddr, hello: String) -> Result<Self, WebError> {
        let bind_err = |source| WebError::Bind { addr: addr.to_string(), source };
        let listener = TcpListener::bind(addr).map_err(bind_err)?;
        let local = listener.local_addr().map_err(bind_err)?;
        listener.set_nonblocking(true).map_err(bind_err)?;
        let (tx, requests) = sync_channel(MAX_PENDING_REQUESTS);
        let shared = Arc::new(Shared {
            clients: Mutex::new(Vec::new()),
            requests: Mutex::new(tx),
            fresh: Mutex::new(Vec::new()),
            connections: std::sync::atomic::AtomicUsize::new(0),
            counters: Counters::default(),
            next_client: AtomicU64::new(0),
            hello,
        });
        let stop = Arc::new(AtomicBool::new(false));
        let acceptor = {
            let (shared, stop) = (shared.clone(), stop.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    match listener.accept() {
                        // Past the limit a connection is closed at once: no thread for it.
                        Ok((_, peer)) if shared.connections.load(Ordering::Relaxed) >= MAX_CONNECTIONS => {
                            if shared.counters.refused.fetch_add(1, Ordering::Relaxed) < 5 {
                                tracing::warn!("web view: {peer} refused: {MAX_CONNECTIONS} connections already");
                            }
                        }
                        Ok((stream, peer)) => {
                            let (served, stop) = (shared.clone(), stop.clone());
                            shared.connections.fetch_add(1, Ordering::Relaxed);
                            let serve = move || {
                                connection(stream, &served, &stop);
                                served.connections.fetch_sub(1, Ordering::Relaxed);
                            };
                            if let Err(e) = std::thread::Builder::new().name("web-page".into()).spawn(serve) {
                                shared.connections.fetch_sub(1, Ordering::Relaxed);
                                tracing::warn!("web view: no thread for {peer}: {e}");
                            }
                        }
                        Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::sleep(Duration::from_millis(20)),
                        Err(e) => {
                            tracing::warn!("web view: accept: {e}");
                            std::thread::sleep(Duration::from_millis(100));
                        }
                    }
                }
            })
        };
        tracing::info!(%local, "bedside view listening");
        Ok(WebServer { addr: local, shared, requests, stop, acceptor: Some(acceptor) })
    }

    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    fn clients(&self) -> std::sync::MutexGuard<'_, Vec<Client>> {
        let mut c = self.shared.clients.lock().expect("the web view's clients");
        c.retain(|c| c.alive.load(Ordering::Relaxed));
        c
    }

    /// Pages connected now.
    pub fn connected(&self) -> usize {
        self.clients().len()
    }

    /// Offers `text` to every page; one whose queue is full misses it (counted).
    pub fn broadcast(&self, text: String) {
        let text = Arc::new(text);
        for c in self.clients().iter() {
            if let Err(TrySendError::Full(_)) = c.queue.try_send(text.clone()) {
                self.shared.counters.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Pages that have drawn every slices message they were sent.
    pub fn ready(&self) -> Vec<u64> {
        self.clients().iter().filter(|c| c.awaiting.is_none()).map(|c| c.id).collect()
    }

    /// Pages still drawing slices.
    pub fn busy(&self) -> usize {
        self.clients().iter().filter(|c| c.awaiting.is_some()).count()
    }

    /// Sends slices `id` to the pages `to` (those [`WebServer::ready`] named); how many took them.
    pub fn send_slices(&self, id: u64, text: String, to: &[u64]) -> usize {
        let text = Arc::new(text);
        let mut sent = 0;
        for c in self.clients().iter_mut().filter(|c| to.contains(&c.id)) {
            if c.queue.try_send(text.clone()).is_ok() {
                c.awaiting = Some(id);
                sent += 1;
            }
        }
        sent
    }

    /// Pages that connected since the last call.
    pub fn new_pages(&self) -> Vec<u64> {
        std::mem::take(&mut *self.shared.fresh.lock().expect("the web view's new pages"))
    }

    /// Sends `text` to one page.
    pub fn send_to(&self, client: u64, text: String) {
        if let Some(c) = self.clients().iter().find(|c| c.id == client) {
            if c.queue.try_send(Arc::new(text)).is_err() {
                self.shared.counters.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// What the pages asked for since the last call.
    pub fn requests(&self) -> Vec<Request> {
        self.requests.try_iter().collect()
    }

    pub fn stats(&self) -> WebStats {
        let c = &self.shared.counters;
        WebStats {
            pages_served: c.pages.load(Ordering::Relaxed),
            clients_accepted: c.accepted.load(Ordering::Relaxed),
            clients_closed: c.closed.load(Ordering::Relaxed),
            status_dropped: c.dropped.load(Ordering::Relaxed),
            requests_refused: c.refused.load(Ordering::Relaxed),
        }
    }

    /// CPU time the server's connection threads have used.
    pub fn cpu_time(&self) -> Duration {
        Duration::from_nanos(self.shared.counters.cpu_ns.load(Ordering::Relaxed))
    }
}

impl Drop for WebServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(a) = self.acceptor.take() {
            let _ = a.join();
        }
    }
}

/// One connection: a page request or a WebSocket.
fn connection(mut stream: TcpStream, shared: &Shared, stop: &AtomicBool) {
    let started = thread_cpu_time();
    let _ = stream.set_nodelay(true);
    if let Some(head) = read_head(&mut stream) {
        let mut headers = [httparse::EMPTY_HEADER; 32];
        let mut req = httparse::Request::new(&mut headers);
        match req.parse(&head) {
            Ok(httparse::Status::Complete(_)) => {
                let header = |name: &str| {
                    req.headers.iter().find(|h| h.name.eq_ignore_ascii_case(name)).and_then(|h| std::str::from_utf8(h.value).ok())
                };
                let upgrade = header("upgrade").is_some_and(|v| v.eq_ignore_ascii_case("websocket"));
                let host = header("host").filter(|h| h.bytes().all(|b| b.is_ascii_alphanumeric() || b".-:[]".contains(&b)));
                let by_address = host.is_some_and(host_is_an_address);
                // A browser names the page that opens a WebSocket: only the view's own page may
                // (another site open in the tablet's browser must not read the scan or record).
                let foreign = header("origin").is_some_and(|o| host.is_none_or(|h| o != format!("http://{h}")));
                match (req.method, req.path.map(|p| p.split('?').next().unwrap_or(p))) {
                    (Some("GET"), _) if !by_address => respond(
                        &mut stream,
                        "421 Misdirected Request",
                        "text/plain",
                        b"open the bedside view by the unit's address (e.g. http://192.168.1.20:8080/), not by a name\n",
                        None,
                    ),
                    (Some("GET"), Some("/ws")) if upgrade && foreign => respond(
                        &mut stream,
                        "403 Forbidden",
                        "text/plain",
                        b"only the bedside view's own page may open its WebSocket\n",
                        None,
                    ),
                    (Some("GET"), Some("/ws")) if upgrade => match header("sec-websocket-key") {
                        Some(key) => return websocket(stream, key, shared, stop, started),
                        None => {
                            respond(&mut stream, "400 Bad Request", "text/plain", b"a WebSocket upgrade needs Sec-WebSocket-Key\n", None)
                        }
                    },
                    (Some("GET"), Some("/" | "/index.html")) => {
                        shared.counters.pages.fetch_add(1, Ordering::Relaxed);
                        respond(&mut stream, "200 OK", "text/html; charset=utf-8", PAGE.as_bytes(), host);
                    }
                    _ => respond(&mut stream, "404 Not Found", "text/plain", b"the bedside view is at / and its WebSocket at /ws\n", None),
                }
            }
            _ => respond(&mut stream, "400 Bad Request", "text/plain", b"not an HTTP request\n", None),
        }
    }
    shared.counters.cpu_ns.fetch_add((thread_cpu_time().saturating_sub(started)).as_nanos() as u64, Ordering::Relaxed);
}

/// The request's head (through the blank line), or `None` for a client that sends none.
fn read_head(stream: &mut TcpStream) -> Option<Vec<u8>> {
    let mut head = Vec::with_capacity(1024);
    let mut byte = [0u8; 1];
    // The whole head within the deadline: a client that sends a byte now and then holds no
    // thread for long.
    let deadline = Instant::now() + HEAD_DEADLINE;
    // Byte by byte: what follows the head belongs to the WebSocket and must stay in the socket.
    while !head.ends_with(b"\r\n\r\n") {
        let left = deadline.checked_duration_since(Instant::now()).filter(|d| !d.is_zero())?;
        stream.set_read_timeout(Some(left)).ok()?;
        if head.len() >= MAX_REQUEST_HEAD || stream.read(&mut byte).ok()? == 0 {
            return None;
        }
        head.push(byte[0]);
    }
    Some(head)
}

/// Whether a request's `Host` names this machine by address (an IP literal with its port, or
/// `localhost`): a page loaded under another name could be another site's, whose name was made
/// to point here (DNS rebinding), and must not read the scan.
fn host_is_an_address(host: &str) -> bool {
    let name = match host.rsplit_once(':') {
        Some((name, port)) if port.parse::<u16>().is_ok() => name,
        _ => host,
    };
    let name = name.trim_start_matches('[').trim_end_matches(']');
    name.eq_ignore_ascii_case("localhost") || name.parse::<std::net::IpAddr>().is_ok()
}

fn respond(stream: &mut TcpStream, status: &str, kind: &str, body: &[u8], host: Option<&str>) {
    // The page may load nothing but itself (inline script and style, images from data: URLs)
    // and talk only to its own WebSocket.
    let connect = host.map_or("'self'".to_string(), |h| format!("ws://{h}"));
    let policy = format!(
        "Content-Security-Policy: default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:; connect-src {connect}\r\n"
    );
    let head = format!(
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\n{policy}Connection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(head.as_bytes()).and_then(|_| stream.write_all(body)).and_then(|_| stream.flush());
}

/// A page's WebSocket: its queue out, its requests in, until either side closes.
fn websocket(mut stream: TcpStream, key: &str, shared: &Shared, stop: &AtomicBool, cpu_started: Duration) {
    if shared.clients.lock().expect("the web view's clients").iter().filter(|c| c.alive.load(Ordering::Relaxed)).count() >= MAX_PAGES {
        respond(&mut stream, "503 Service Unavailable", "text/plain", b"too many pages are open on the bedside view\n", None);
        return;
    }
    let accept = tungstenite::handshake::derive_accept_key(key.as_bytes());
    let head =
        format!("HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Accept: {accept}\r\n\r\n");
    if stream.write_all(head.as_bytes()).is_err() || stream.set_nonblocking(true).is_err() {
        return;
    }
    // A page sends only short requests: anything longer is not one.
    let config = tungstenite::protocol::WebSocketConfig::default().max_message_size(Some(MAX_REQUEST)).max_frame_size(Some(MAX_REQUEST));
    let mut ws = WebSocket::from_raw_socket(stream, Role::Server, Some(config));
    let id = shared.next_client.fetch_add(1, Ordering::Relaxed);
    let (queue, outgoing) = sync_channel::<Arc<String>>(CLIENT_QUEUE);
    let alive = Arc::new(AtomicBool::new(true));
    shared.clients.lock().expect("the web view's clients").push(Client { id, queue, alive: alive.clone(), awaiting: None });
    shared.fresh.lock().expect("the web view's new pages").push(id);
    shared.counters.accepted.fetch_add(1, Ordering::Relaxed);
    let mut pending = ws.write(Message::text(shared.hello.clone())).is_ok();
    let (mut cpu_at, mut cpu_counted) = (Instant::now(), cpu_started);
    'session: while !stop.load(Ordering::Relaxed) {
        if pending {
            match ws.flush() {
                Ok(()) => pending = false,
                Err(e) if would_block(&e) => {}
                Err(_) => break,
            }
        }
        // A page that does not take what it was sent is given nothing more: its queue fills
        // and the server drops (and counts) what does not fit, instead of buffering it here.
        if pending {
            std::thread::sleep(POLL);
        } else {
            match outgoing.recv_timeout(POLL) {
                Ok(text) => match ws.write(Message::text(text.as_str())) {
                    Ok(()) => pending = true,
                    Err(e) if would_block(&e) => pending = true,
                    Err(_) => break,
                },
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if pending {
                match ws.flush() {
                    Ok(()) => pending = false,
                    Err(e) if would_block(&e) => {}
                    Err(_) => break,
                }
            }
        }
        loop {
            match ws.read() {
                Ok(Message::Text(t)) => request(t.as_str(), id, shared),
                Ok(Message::Close(_)) => break 'session,
                Ok(_) => {}
                Err(e) if would_block(&e) => break,
                Err(_) => break 'session,
            }
        }
        if cpu_at.elapsed() >= Duration::from_millis(250) {
            let now = thread_cpu_time();
            shared.counters.cpu_ns.fetch_add(now.saturating_sub(cpu_counted).as_nanos() as u64, Ordering::Relaxed);
            (cpu_at, cpu_counted) = (Instant::now(), now);
        }
    }
    alive.store(false, Ordering::Relaxed);
    shared.counters.closed.fetch_add(1, Ordering::Relaxed);
    let _ = ws.close(None);
    let _ = ws.flush();
    shared.counters.cpu_ns.fetch_add(thread_cpu_time().saturating_sub(cpu_counted).as_nanos() as u64, Ordering::Relaxed);
}

fn would_block(e: &tungstenite::Error) -> bool {
    matches!(e, tungstenite::Error::Io(io) if io.kind() == std::io::ErrorKind::WouldBlock)
}

/// A page's request: `drawn` frees the page for the next slices here; the rest go to the loop.
fn request(text: &str, client: u64, shared: &Shared) {
    let v: serde_json::Value = serde_json::from_str(text).unwrap_or_default();
    let point = || -> Option<[f64; 3]> {
        let p = v["point"].as_array().filter(|p| p.len() == 3)?;
        let p: Vec<f64> = p.iter().filter_map(|x| x.as_f64()).filter(|x| x.is_finite()).collect();
        (p.len() == 3).then(|| [p[0], p[1], p[2]])
    };
    let r = match v["type"].as_str() {
        // Only the slices this page was sent and has not yet said it drew: no other id is timed.
        Some("drawn") => v["id"].as_u64().and_then(|id| {
            let mut clients = shared.clients.lock().expect("the web view's clients");
            let c = clients.iter_mut().find(|c| c.id == client && c.awaiting == Some(id))?;
            c.awaiting = None;
            Some(Request::Drawn { id, at: Instant::now() })
        }),
        Some("pick") => point().map(Request::Pick),
        Some("record") => v["on"].as_bool().map(Request::Record),
        Some("snapshot") => Some(Request::Snapshot { client }),
        _ => None,
    };
    match r {
        Some(r) => {
            // A page that asks faster than the loop answers is refused, not queued without end.
            if shared.requests.lock().expect("the web view's requests").try_send(r).is_err() {
                shared.counters.refused.fetch_add(1, Ordering::Relaxed);
            }
        }
        None => {
            // The first few are logged; the rest only counted (a page sending garbage in a loop
            // must not fill the log).
            if shared.counters.refused.fetch_add(1, Ordering::Relaxed) < 5 {
                let text: String = text.chars().take(80).collect();
                tracing::warn!("web view: page {client} sent {text:?}, not one of the requests of host/web/PROTOCOL.md; ignored");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(addr: SocketAddr, path: &str) -> String {
        let mut s = TcpStream::connect(addr).unwrap();
        write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\n\r\n").unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        out
    }

    #[test]
    fn the_page_is_served_whole_with_its_policy_and_an_address_in_use_is_named() {
        let server = WebServer::bind("127.0.0.1:0".parse().unwrap(), "{}".into()).unwrap();
        let page = get(server.local_addr(), "/");
        assert!(page.starts_with("HTTP/1.1 200 OK"), "{}", &page[..80.min(page.len())]);
        assert!(page.contains("Content-Security-Policy: default-src 'none'") && page.ends_with(PAGE));
        assert!(get(server.local_addr(), "/elsewhere").starts_with("HTTP/1.1 404"));
        let taken = WebServer::bind(server.local_addr(), "{}".into()).err().unwrap().to_string();
        assert!(taken.starts_with(&format!("web view on {}: ", server.local_addr())), "{taken}");
        assert_eq!(server.stats().pages_served, 1);
        // Another site's page may not open the view's WebSocket; the view's own may.
        let upgrade = |origin: &str| {
            let mut s = TcpStream::connect(server.local_addr()).unwrap();
            let addr = server.local_addr();
            write!(s, "GET /ws HTTP/1.1\r\nHost: {addr}\r\nOrigin: {origin}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n").unwrap();
            let mut head = [0u8; 12];
            s.read_exact(&mut head).unwrap();
            String::from_utf8_lossy(&head).to_string()
        };
        assert_eq!(upgrade("http://elsewhere.example"), "HTTP/1.1 403");
        assert_eq!(upgrade(&format!("http://{}", server.local_addr())), "HTTP/1.1 101");
    }

    #[test]
    fn the_view_is_served_only_by_address() {
        for (host, ok) in [
            ("127.0.0.1:8080", true),
            ("192.168.1.20:8080", true),
            ("[::1]:8080", true),
            ("localhost:8080", true),
            ("evil.example:8080", false),
            ("unit.local", false),
        ] {
            assert_eq!(host_is_an_address(host), ok, "{host}");
        }
        let server = WebServer::bind("127.0.0.1:0".parse().unwrap(), "{}".into()).unwrap();
        let mut s = TcpStream::connect(server.local_addr()).unwrap();
        write!(s, "GET / HTTP/1.1\r\nHost: evil.example:{}\r\n\r\n", server.local_addr().port()).unwrap();
        let mut out = String::new();
        s.read_to_string(&mut out).unwrap();
        assert!(out.starts_with("HTTP/1.1 421") && out.contains("by the unit's address"), "{out}");
        assert_eq!(server.stats().pages_served, 0);
    }

    #[test]
    fn the_page_names_nothing_outside_itself() {
        // The one WebSocket is built from the page's own address (`'ws://' + location.host`).
        assert!(PAGE.contains("new WebSocket('ws://' + location.host + '/ws')"));
        assert_eq!(PAGE.matches("ws://").count(), 2, "the WebSocket and the comment that names it");
        for outside in ["http:", "https:", "wss:", "//cdn", "@import", "url(", "fetch(", "XMLHttpRequest", "import("] {
            assert!(!PAGE.contains(outside), "the page holds {outside:?}");
        }
        for attribute in ["src=\"", "href=\""] {
            for (at, _) in PAGE.match_indices(attribute) {
                assert!(PAGE[at + attribute.len()..].starts_with("data:"), "{}", &PAGE[at..at + 40]);
            }
        }
    }

    /// A connected WebSocket that reads nothing after the upgrade.
    fn stalled(addr: SocketAddr) -> TcpStream {
        let mut s = TcpStream::connect(addr).unwrap();
        let key = "dGhlIHNhbXBsZSBub25jZQ==";
        write!(s, "GET /ws HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").unwrap();
        let mut head = [0u8; 12];
        s.read_exact(&mut head).unwrap();
        assert_eq!(&head, b"HTTP/1.1 101");
        s
    }

    fn until(what: &str, mut cond: impl FnMut() -> bool) {
        let begun = Instant::now();
        while !cond() {
            assert!(begun.elapsed() < Duration::from_secs(20), "{what}");
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    #[test]
    fn a_page_that_reads_nothing_misses_messages_counted_and_a_closed_one_ends_alone() {
        let server = WebServer::bind("127.0.0.1:0".parse().unwrap(), "{}".into()).unwrap();
        let reader = stalled(server.local_addr());
        until("the page connected", || server.connected() == 1);
        // 400 MB offered to a page that reads nothing: what the sockets and the page's queue do
        // not hold is dropped, and the offering never waits.
        let (message, offered) = ("x".repeat(20_000), 20_000);
        for _ in 0..offered {
            server.broadcast(message.clone());
        }
        let dropped = server.stats().status_dropped;
        assert!(dropped > offered / 2 && dropped <= offered - CLIENT_QUEUE as u64, "{dropped} of {offered} dropped");
        // A second page is served as if the first were not there; the first, closed, ends alone.
        let mut second = stalled(server.local_addr());
        until("the second page connected", || server.connected() == 2);
        drop(reader);
        server.broadcast("after".into());
        until("the closed page ended", || server.stats().clients_closed == 1 || server.connected() == 1);
        second.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        until("the second page got the message", || {
            let n = second.read(&mut buf).unwrap();
            got.extend_from_slice(&buf[..n]);
            got.windows(5).any(|w| w == b"after")
        });
        assert_eq!(server.connected(), 1);
    }

    #[test]
    fn garbage_from_a_client_is_refused_and_counted_and_a_page_goes_on() {
        let server = WebServer::bind("127.0.0.1:0".parse().unwrap(), "{}".into()).unwrap();
        let addr = server.local_addr();
        let answer = |bytes: &[u8]| {
            let mut s = TcpStream::connect(addr).unwrap();
            s.write_all(bytes).unwrap();
            let _ = s.shutdown(std::net::Shutdown::Write);
            let mut out = Vec::new();
            let _ = s.read_to_end(&mut out);
            String::from_utf8_lossy(&out).to_string()
        };
        // Not HTTP; a head cut short; a head past the limit: refused or closed, nothing served.
        assert!(answer(b"\x00\xff garbage\r\n\r\n").starts_with("HTTP/1.1 400"));
        assert_eq!(answer(b"GET / HTTP/1.1\r\nHost: 127.0.0.1"), "");
        assert_eq!(answer(&[b'a'; MAX_REQUEST_HEAD + 10]), "");
        // A page's requests that are not JSON, of no known type, or of the wrong shape.
        let mut page = stalled(addr);
        until("the page connected", || server.connected() == 1);
        let frame = |text: &str| {
            // A client's text frame, masked as the protocol wants (mask 0: the bytes as they are).
            let mut f = vec![0x81, 0x80 | text.len() as u8, 0, 0, 0, 0];
            f.extend_from_slice(text.as_bytes());
            f
        };
        for bad in [
            "not json",
            r#"{"type":"fly"}"#,
            r#"{"type":"pick","point":[1,2]}"#,
            r#"{"type":"record","on":"yes"}"#,
            r#"{"type":"drawn","id":7}"#,
        ] {
            page.write_all(&frame(bad)).unwrap();
        }
        page.write_all(&frame(r#"{"type":"pick","point":[1,2,3]}"#)).unwrap();
        until("the good request after the bad", || !server.requests().is_empty());
        // All five refused (a drawn for slices never sent is not one either), the pick taken.
        assert_eq!(server.stats().requests_refused, 5);
        assert_eq!(server.connected(), 1);
        // A request past 4 KiB is no request: that page is closed.
        let mut long = vec![0x81, 0x80 | 126, 0x20, 0x00, 0, 0, 0, 0];
        long.extend(std::iter::repeat_n(b'x', 0x2000));
        page.write_all(&long).unwrap();
        until("the page with a request past the limit closed", || server.connected() == 0);
    }
}
