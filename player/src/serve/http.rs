//! The server: hyper's HTTP/1.1 connections on a small tokio runtime.
//!
//! Bounds, each one a constant or a [`ServeOptions`] field:
//! - connections: a semaphore of `max_connections` permits is taken *before*
//!   `accept`, so further clients wait in the kernel's listen backlog (no thread,
//!   no memory here) until one closes;
//! - threads: `worker_threads` + at most [`BLOCKING_THREADS`] for file reads;
//! - memory per connection: hyper's read and write buffers (at most
//!   [`MAX_HEADER_BYTES`] of headers, `431` beyond) and one [`CHUNK_BYTES`] read of
//!   the file in flight; hyper asks the body for the next chunk only once it has
//!   written the last one, so a 10 GB file is streamed, never held;
//! - time: hyper's header read timeout (the whole request head within `timeout`,
//!   and idle keep-alive connections closed after it) and [`Guarded`], which drops a
//!   connection that makes no progress reading or writing for `timeout` (a client
//!   that stops reading its response).
//!
//! Bound to loopback, it answers only requests whose host is a loopback name
//! (`421` otherwise), against DNS rebinding.

use super::assets::{ASSETS, Asset, INDEX, content_type};
use super::files::{NamedFile, decode_path};
use super::range::{ByteRange, RangeRequest, parse_range};
use super::validate::{
    bytes_etag, file_etag, if_none_match_matches, if_range_matches, truncate_to_seconds,
};
use super::{
    BLOCKING_THREADS, CHUNK_BYTES, Cors, MAX_HEADER_BYTES, ServeError, ServeOptions, page_url,
};
use hyper::body::{Bytes, Frame, Incoming, SizeHint};
use hyper::header::{self, HeaderMap, HeaderValue};
use hyper::{Method, Request, Response, StatusCode};
use hyper_util::rt::{TokioIo, TokioTimer};
use std::collections::{HashMap, VecDeque};
use std::convert::Infallible;
use std::future::Future;
use std::io;
use std::net::SocketAddr;
use std::os::unix::fs::{FileExt, MetadataExt};
use std::pin::Pin;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::task::{Context, Poll, ready};
use std::time::{Duration, SystemTime};
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::time::{Instant, Sleep};

/// How long in-flight responses may go on after Ctrl-C.
const SHUTDOWN_GRACE: Duration = Duration::from_secs(2);

/// File descriptors kept besides the connections' (listener, files, runtime).
const SPARE_FDS: u64 = 64;

#[derive(Debug, Clone, Copy)]
enum Route {
    Asset(usize),
    File(usize),
}

struct State {
    files: Vec<NamedFile>,
    routes: HashMap<String, Route>,
    asset_etags: Vec<String>,
    cors: Cors,
    /// Bound to a loopback address: only loopback `Host`s are answered.
    loopback: bool,
}

/// A bound server, not yet answering: [`Server::bind`], then
/// [`Server::run_until_signal`].
pub struct Server {
    runtime: tokio::runtime::Runtime,
    listener: TcpListener,
    addr: SocketAddr,
    state: Arc<State>,
    max_connections: usize,
    timeout: Duration,
}

impl Server {
    /// Check the files, build the runtime and bind the address.
    pub fn bind(opts: &ServeOptions) -> Result<Server, ServeError> {
        if opts.files.is_empty() {
            return Err(ServeError::NoFiles);
        }
        let mut files: Vec<NamedFile> = Vec::new();
        for p in &opts.files {
            let f = NamedFile::new(p)?;
            if let Some(prev) = files.iter().find(|g| g.name == f.name) {
                return Err(ServeError::DuplicateName {
                    name: f.name.clone(),
                    first: prev.given.clone(),
                    second: f.given.clone(),
                });
            }
            files.push(f);
        }
        let mut routes = HashMap::new();
        for (i, a) in ASSETS.iter().enumerate() {
            routes.insert(format!("/{}", a.path), Route::Asset(i));
            if a.path == INDEX {
                routes.insert("/".to_owned(), Route::Asset(i));
            }
        }
        for (i, f) in files.iter().enumerate() {
            let decoded = decode_path(&f.url_path()).expect("an encoded name decodes");
            routes.insert(decoded, Route::File(i));
        }
        let state = Arc::new(State {
            files,
            routes,
            asset_etags: ASSETS.iter().map(|a| bytes_etag(a.bytes)).collect(),
            cors: opts.cors.clone(),
            loopback: opts.addr.ip().is_loopback(),
        });
        let max_connections = fd_limited(opts.max_connections.max(1));
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(opts.worker_threads.max(1))
            .max_blocking_threads(BLOCKING_THREADS)
            .thread_name("octaplay-serve")
            .enable_io()
            .enable_time()
            .build()?;
        let listener = runtime.block_on(async {
            let sock = match opts.addr {
                SocketAddr::V4(_) => tokio::net::TcpSocket::new_v4(),
                SocketAddr::V6(_) => tokio::net::TcpSocket::new_v6(),
            }?;
            sock.set_reuseaddr(true)?;
            sock.bind(opts.addr)?;
            sock.listen(1024)
        });
        let listener = listener.map_err(|source| ServeError::Bind {
            addr: opts.addr,
            source,
        })?;
        let addr = listener.local_addr()?;
        Ok(Server {
            runtime,
            listener,
            addr,
            state,
            max_connections,
            timeout: opts.timeout,
        })
    }

    /// The bound address (the real port when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The connection limit in force (`max_connections`, lowered when the process's
    /// file descriptor limit cannot hold that many).
    pub fn max_connections(&self) -> usize {
        self.max_connections
    }

    /// The page's URL for each named file, in order.
    pub fn page_urls(&self) -> Vec<String> {
        self.state
            .files
            .iter()
            .map(|f| page_url(self.addr, &f.url_path()))
            .collect()
    }

    /// The named files: (the path as given, its URL path).
    pub fn files(&self) -> Vec<(std::path::PathBuf, String)> {
        self.state
            .files
            .iter()
            .map(|f| (f.given.clone(), f.url_path()))
            .collect()
    }

    /// Answer until SIGINT (Ctrl-C) or SIGTERM; `ready` runs once the signal handlers
    /// are in place, just before the first `accept`. Then stop accepting, give
    /// in-flight responses [`SHUTDOWN_GRACE`], and return.
    pub fn run_until_signal(self, ready: impl FnOnce()) -> Result<(), ServeError> {
        let Server {
            runtime,
            listener,
            state,
            max_connections,
            timeout,
            ..
        } = self;
        let result = runtime.block_on(async move {
            use tokio::signal::unix::{SignalKind, signal};
            let mut int = signal(SignalKind::interrupt())?;
            let mut term = signal(SignalKind::terminate())?;
            ready();
            let stop = async move {
                tokio::select! {
                    _ = int.recv() => {},
                    _ = term.recv() => {},
                }
            };
            serve(listener, state, max_connections, timeout, stop).await;
            Ok::<(), ServeError>(())
        });
        runtime.shutdown_timeout(Duration::from_secs(1));
        result
    }
}

/// `wanted`, or fewer when RLIMIT_NOFILE cannot be raised to hold that many
/// connections (the soft limit is raised towards the hard one when needed).
fn fd_limited(wanted: usize) -> usize {
    use rustix::process::{Resource, getrlimit, setrlimit};
    let need = wanted as u64 + SPARE_FDS;
    let mut lim = getrlimit(Resource::Nofile);
    let soft = lim.current.unwrap_or(u64::MAX);
    if soft >= need {
        return wanted;
    }
    let hard = lim.maximum.unwrap_or(u64::MAX);
    lim.current = Some(need.min(hard));
    let got = match setrlimit(Resource::Nofile, lim) {
        Ok(()) => need.min(hard),
        Err(_) => soft,
    };
    let usable = got.saturating_sub(SPARE_FDS).max(1) as usize;
    if usable < wanted {
        eprintln!(
            "octaplay serve: warning: the file descriptor limit ({got}) holds {usable} \
             connections, not {wanted}; raise it (ulimit -n) for more"
        );
    }
    usable.min(wanted)
}

async fn serve(
    listener: TcpListener,
    state: Arc<State>,
    max_connections: usize,
    timeout: Duration,
    stop: impl Future<Output = ()>,
) {
    let permits = Arc::new(tokio::sync::Semaphore::new(max_connections));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(timeout)
        .max_buf_size(MAX_HEADER_BYTES.max(8192) * 2)
        .max_header_size(MAX_HEADER_BYTES)
        .max_headers(64)
        .keep_alive(true);
    tokio::pin!(stop);
    let mut accept_errors = 0u64;
    loop {
        let permit = tokio::select! {
            p = permits.clone().acquire_owned() => p.expect("the semaphore is never closed"),
            _ = &mut stop => break,
        };
        let stream = tokio::select! {
            r = listener.accept() => match r {
                Ok((s, _)) => s,
                Err(e) => {
                    // EMFILE and the like: wait instead of spinning; others (a
                    // connection reset before accept) are the client's.
                    accept_errors += 1;
                    if accept_errors.is_power_of_two() {
                        eprintln!("octaplay serve: accept: {e} ({accept_errors} so far)");
                    }
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = &mut stop => break,
        };
        let _ = stream.set_nodelay(true);
        let io = TokioIo::new(Guarded::new(stream, timeout));
        let st = state.clone();
        let svc = hyper::service::service_fn(move |req| {
            let st = st.clone();
            async move { Ok::<_, Infallible>(handle(st, req).await) }
        });
        let conn = graceful.watch(http.serve_connection(io, svc));
        tokio::spawn(async move {
            let _ = conn.await;
            drop(permit);
        });
    }
    drop(listener);
    eprintln!("octaplay serve: stopping");
    tokio::select! {
        _ = graceful.shutdown() => {},
        _ = tokio::time::sleep(SHUTDOWN_GRACE) => {},
    }
}

/// What a response's body is read from.
enum Source {
    Asset(&'static Asset),
    File(Arc<std::fs::File>),
}

/// A response body: pieces of memory and ranges of a file, read in
/// [`CHUNK_BYTES`] chunks on the blocking pool, one at a time.
pub(super) struct Body {
    pieces: VecDeque<Piece>,
    file: Option<Arc<std::fs::File>>,
    pending: Option<tokio::task::JoinHandle<io::Result<Bytes>>>,
    remaining: u64,
}

enum Piece {
    Bytes(Bytes),
    File { offset: u64, len: u64 },
}

impl Body {
    fn empty() -> Self {
        Body {
            pieces: VecDeque::new(),
            file: None,
            pending: None,
            remaining: 0,
        }
    }

    fn text(s: &'static str) -> Self {
        let mut b = Body::empty();
        b.push(Piece::Bytes(Bytes::from_static(s.as_bytes())));
        b
    }

    fn push(&mut self, p: Piece) {
        self.remaining += match &p {
            Piece::Bytes(b) => b.len() as u64,
            Piece::File { len, .. } => *len,
        };
        self.pieces.push_back(p);
    }

    /// The bytes `r` of `src`.
    fn push_range(&mut self, src: &Source, r: ByteRange) {
        match src {
            Source::Asset(a) => {
                let bytes: &'static [u8] = a.bytes;
                self.push(Piece::Bytes(Bytes::from_static(
                    &bytes[r.start as usize..=r.end as usize],
                )));
            }
            Source::File(f) => {
                self.file = Some(f.clone());
                self.push(Piece::File {
                    offset: r.start,
                    len: r.len(),
                });
            }
        }
    }
}

impl hyper::body::Body for Body {
    type Data = Bytes;
    type Error = io::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, io::Error>>> {
        let this = &mut *self;
        loop {
            if let Some(h) = &mut this.pending {
                let r = ready!(Pin::new(h).poll(cx));
                this.pending = None;
                return Poll::Ready(Some(match r {
                    Ok(Ok(b)) => {
                        this.remaining -= b.len() as u64;
                        Ok(Frame::data(b))
                    }
                    Ok(Err(e)) => Err(e),
                    Err(e) => Err(io::Error::other(e)),
                }));
            }
            match this.pieces.pop_front() {
                None => return Poll::Ready(None),
                Some(Piece::Bytes(b)) if b.is_empty() => continue,
                Some(Piece::Bytes(b)) => {
                    this.remaining -= b.len() as u64;
                    return Poll::Ready(Some(Ok(Frame::data(b))));
                }
                Some(Piece::File { len: 0, .. }) => continue,
                Some(Piece::File { offset, len }) => {
                    let n = len.min(CHUNK_BYTES as u64);
                    if len > n {
                        this.pieces.push_front(Piece::File {
                            offset: offset + n,
                            len: len - n,
                        });
                    }
                    let f = this.file.clone().expect("a file piece has its file");
                    this.pending = Some(tokio::task::spawn_blocking(move || {
                        let mut buf = vec![0u8; n as usize];
                        // A file that shrank while serving ends the response with an
                        // error (the connection is closed), never with wrong bytes.
                        f.read_exact_at(&mut buf, offset)?;
                        Ok(Bytes::from(buf))
                    }));
                }
            }
        }
    }

    fn is_end_stream(&self) -> bool {
        self.pending.is_none() && self.remaining == 0
    }

    fn size_hint(&self) -> SizeHint {
        SizeHint::with_exact(self.remaining)
    }
}

type Resp = Response<Body>;

fn set(h: &mut HeaderMap, name: header::HeaderName, value: &str) {
    if let Ok(v) = HeaderValue::from_str(value) {
        h.insert(name, v);
    }
}

/// The headers every response gets: CORS when asked for, nosniff.
fn common(state: &State, mut resp: Resp) -> Resp {
    let h = resp.headers_mut();
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    let origin = match &state.cors {
        Cors::Off => return resp,
        Cors::Any => "*",
        Cors::Origin(o) => o.as_str(),
    };
    set(h, header::ACCESS_CONTROL_ALLOW_ORIGIN, origin);
    h.insert(
        header::ACCESS_CONTROL_EXPOSE_HEADERS,
        HeaderValue::from_static("Content-Range, Content-Length, Accept-Ranges, ETag"),
    );
    resp
}

fn status(code: StatusCode, text: &'static str, head: bool) -> Resp {
    let mut r = Response::new(if head {
        Body::empty()
    } else {
        Body::text(text)
    });
    *r.status_mut() = code;
    let h = r.headers_mut();
    h.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/plain; charset=utf-8"),
    );
    set(h, header::CONTENT_LENGTH, &text.len().to_string());
    r
}

async fn handle(state: Arc<State>, req: Request<Incoming>) -> Resp {
    // The request body (none is expected) is not read; hyper discards it.
    let (req, _body) = req.into_parts();
    let resp = answer(&state, &req).await;
    common(&state, resp)
}

async fn answer(state: &Arc<State>, req: &hyper::http::request::Parts) -> Resp {
    let head = req.method == Method::HEAD;
    if req.method == Method::OPTIONS {
        let mut r = Response::new(Body::empty());
        *r.status_mut() = StatusCode::NO_CONTENT;
        let h = r.headers_mut();
        h.insert(
            header::ALLOW,
            HeaderValue::from_static("GET, HEAD, OPTIONS"),
        );
        if state.cors != Cors::Off {
            h.insert(
                header::ACCESS_CONTROL_ALLOW_METHODS,
                HeaderValue::from_static("GET, HEAD, OPTIONS"),
            );
            h.insert(
                header::ACCESS_CONTROL_ALLOW_HEADERS,
                HeaderValue::from_static("Range, If-Range, If-None-Match"),
            );
            h.insert(
                header::ACCESS_CONTROL_MAX_AGE,
                HeaderValue::from_static("86400"),
            );
        }
        return r;
    }
    if !head && req.method != Method::GET {
        let mut r = status(StatusCode::METHOD_NOT_ALLOWED, "only GET and HEAD\n", false);
        r.headers_mut().insert(
            header::ALLOW,
            HeaderValue::from_static("GET, HEAD, OPTIONS"),
        );
        return r;
    }
    if state.loopback && !host_allowed(req) {
        return status(
            StatusCode::MISDIRECTED_REQUEST,
            "this server answers loopback host names only (localhost, 127.0.0.1, [::1])\n",
            head,
        );
    }
    let Some(path) = decode_path(req.uri.path()) else {
        return status(StatusCode::BAD_REQUEST, "bad request path\n", head);
    };
    let Some(&route) = state.routes.get(&path) else {
        return status(StatusCode::NOT_FOUND, "not found\n", head);
    };
    let now = SystemTime::now();
    match route {
        Route::Asset(i) => {
            let a = &ASSETS[i];
            let meta = Meta {
                len: a.bytes.len() as u64,
                etag: state.asset_etags[i].clone(),
                last_modified: None,
                content_type: a.content_type(),
            };
            respond(&req.headers, Source::Asset(a), &meta, head, now)
        }
        Route::File(i) => {
            let f = &state.files[i];
            // The open and fstat run on the blocking pool: a slow disk or NFS must
            // not stall the workers.
            let st = state.clone();
            let opened = tokio::task::spawn_blocking(move || st.files[i].open())
                .await
                .map_err(io::Error::other)
                .and_then(|r| r);
            match opened {
                Ok((file, m)) => {
                    let mtime_ns =
                        i128::from(m.mtime()) * 1_000_000_000 + i128::from(m.mtime_nsec());
                    let meta = Meta {
                        len: m.len(),
                        etag: file_etag(m.dev(), m.ino(), m.len(), mtime_ns),
                        last_modified: m.modified().ok(),
                        content_type: content_type(&f.name),
                    };
                    respond(&req.headers, Source::File(Arc::new(file)), &meta, head, now)
                }
                Err(e) => {
                    eprintln!("octaplay serve: {}: {e}", f.given.display());
                    status(StatusCode::NOT_FOUND, "not found\n", head)
                }
            }
        }
    }
}

/// Whether the request's host (the absolute-form target's, else the `Host`
/// header's) names loopback: `localhost`, `*.localhost`, `127.x.y.z`, `[::1]`, any
/// port; a request without one (HTTP/1.0) too. A server bound to loopback refuses
/// other names, so a web page whose domain is re-bound to 127.0.0.1 (DNS
/// rebinding) cannot read the served files through the visitor's browser.
fn host_allowed(req: &hyper::http::request::Parts) -> bool {
    let host = match req.uri.host() {
        Some(h) => h.to_owned(),
        None => match req.headers.get(header::HOST).map(|v| v.to_str()) {
            None => return true,
            Some(Err(_)) => return false,
            Some(Ok(h)) => h.to_owned(),
        },
    };
    is_loopback_host(&host)
}

/// `host[:port]` names loopback (see [`host_allowed`]).
fn is_loopback_host(host: &str) -> bool {
    let name = if let Some(rest) = host.strip_prefix('[') {
        match rest.split_once(']') {
            Some((ip, _)) => ip,
            None => return false,
        }
    } else {
        host.rsplit_once(':').map_or(host, |(h, _)| h)
    };
    let name = name.trim_end_matches('.').to_ascii_lowercase();
    name == "localhost"
        || name.ends_with(".localhost")
        || name
            .parse::<std::net::IpAddr>()
            .is_ok_and(|ip| ip.is_loopback())
}

struct Meta {
    len: u64,
    etag: String,
    last_modified: Option<SystemTime>,
    content_type: &'static str,
}

static BOUNDARIES: AtomicU64 = AtomicU64::new(0);

fn respond(headers: &HeaderMap, src: Source, m: &Meta, head: bool, now: SystemTime) -> Resp {
    let mut h = HeaderMap::new();
    h.insert(header::ACCEPT_RANGES, HeaderValue::from_static("bytes"));
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    set(&mut h, header::ETAG, &m.etag);
    if let Some(lm) = m.last_modified {
        set(
            &mut h,
            header::LAST_MODIFIED,
            &httpdate::fmt_http_date(truncate_to_seconds(lm)),
        );
    }
    let text = |v: &HeaderValue| v.to_str().ok().map(str::to_owned);
    if let Some(inm) = headers.get(header::IF_NONE_MATCH).and_then(text)
        && if_none_match_matches(&inm, &m.etag)
    {
        let mut r = Response::new(Body::empty());
        *r.status_mut() = StatusCode::NOT_MODIFIED;
        *r.headers_mut() = h;
        return r;
    }
    let ranges: Vec<&HeaderValue> = headers.get_all(header::RANGE).iter().collect();
    let if_range_ok = headers.get(header::IF_RANGE).is_none_or(|v| {
        text(v).is_some_and(|v| if_range_matches(&v, &m.etag, m.last_modified, now))
    });
    let request = match ranges.as_slice() {
        // Two Range fields are not valid syntax: ignored, like any invalid Range.
        [one] if if_range_ok => one
            .to_str()
            .map_or(RangeRequest::Full, |v| parse_range(v, m.len)),
        _ => RangeRequest::Full,
    };
    let mut body = Body::empty();
    let (code, length) = match request {
        RangeRequest::Full => {
            set(&mut h, header::CONTENT_TYPE, m.content_type);
            if m.len > 0 {
                body.push_range(
                    &src,
                    ByteRange {
                        start: 0,
                        end: m.len - 1,
                    },
                );
            }
            (StatusCode::OK, m.len)
        }
        RangeRequest::Unsatisfiable => {
            set(&mut h, header::CONTENT_RANGE, &format!("bytes */{}", m.len));
            (StatusCode::RANGE_NOT_SATISFIABLE, 0)
        }
        RangeRequest::Partial(rs) if rs.len() == 1 => {
            set(&mut h, header::CONTENT_TYPE, m.content_type);
            set(&mut h, header::CONTENT_RANGE, &rs[0].content_range(m.len));
            body.push_range(&src, rs[0]);
            (StatusCode::PARTIAL_CONTENT, rs[0].len())
        }
        RangeRequest::Partial(rs) => {
            let n = BOUNDARIES.fetch_add(1, Ordering::Relaxed);
            let seed = format!("{}{n}{:?}", m.etag, now);
            let boundary = format!(
                "octaplay-{:016x}",
                xxhash_rust::xxh3::xxh3_64(seed.as_bytes())
            );
            set(
                &mut h,
                header::CONTENT_TYPE,
                &format!("multipart/byteranges; boundary={boundary}"),
            );
            for r in &rs {
                let part = format!(
                    "\r\n--{boundary}\r\nContent-Type: {}\r\nContent-Range: {}\r\n\r\n",
                    m.content_type,
                    r.content_range(m.len)
                );
                body.push(Piece::Bytes(Bytes::from(part)));
                body.push_range(&src, *r);
            }
            body.push(Piece::Bytes(Bytes::from(format!("\r\n--{boundary}--\r\n"))));
            (StatusCode::PARTIAL_CONTENT, body.remaining)
        }
    };
    set(&mut h, header::CONTENT_LENGTH, &length.to_string());
    let mut r = Response::new(if head { Body::empty() } else { body });
    *r.status_mut() = code;
    *r.headers_mut() = h;
    r
}

/// A connection that errors when it has made no progress (no byte read or
/// written) for `timeout` while an operation waits: a client that stops reading
/// its response, or stops sending, is dropped.
struct Guarded {
    inner: TcpStream,
    timeout: Duration,
    last: Instant,
    sleep: Pin<Box<Sleep>>,
}

impl Guarded {
    fn new(inner: TcpStream, timeout: Duration) -> Self {
        let now = Instant::now();
        Guarded {
            inner,
            timeout,
            last: now,
            sleep: Box::pin(tokio::time::sleep_until(now + timeout)),
        }
    }

    /// Whether the connection has stalled; otherwise the timer is armed for the
    /// current deadline (waking this task).
    fn stalled(&mut self, cx: &mut Context<'_>) -> bool {
        let deadline = self.last + self.timeout;
        if self.sleep.deadline() != deadline {
            self.sleep.as_mut().reset(deadline);
        }
        self.sleep.as_mut().poll(cx).is_ready()
    }

    /// The outcome of a write: progress when it wrote anything, [`Self::pending`]
    /// while it waits.
    fn wrote(
        &mut self,
        cx: &mut Context<'_>,
        r: Poll<io::Result<usize>>,
    ) -> Poll<io::Result<usize>> {
        match r {
            Poll::Pending => self.pending(cx),
            Poll::Ready(r) => {
                if matches!(r, Ok(n) if n > 0) {
                    self.last = Instant::now();
                }
                Poll::Ready(r)
            }
        }
    }

    fn pending<T>(&mut self, cx: &mut Context<'_>) -> Poll<io::Result<T>> {
        if self.stalled(cx) {
            Poll::Ready(Err(io::Error::new(
                io::ErrorKind::TimedOut,
                "no progress within the timeout",
            )))
        } else {
            Poll::Pending
        }
    }
}

impl AsyncRead for Guarded {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        let before = buf.filled().len();
        match Pin::new(&mut this.inner).poll_read(cx, buf) {
            Poll::Pending => this.pending(cx),
            Poll::Ready(r) => {
                if buf.filled().len() > before {
                    this.last = Instant::now();
                }
                Poll::Ready(r)
            }
        }
    }
}

impl AsyncWrite for Guarded {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_write(cx, buf);
        this.wrote(cx, r)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[io::IoSlice<'_>],
    ) -> Poll<io::Result<usize>> {
        let this = self.get_mut();
        let r = Pin::new(&mut this.inner).poll_write_vectored(cx, bufs);
        this.wrote(cx, r)
    }

    fn is_write_vectored(&self) -> bool {
        self.inner.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        match Pin::new(&mut this.inner).poll_flush(cx) {
            Poll::Pending => this.pending(cx),
            r => r,
        }
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let this = self.get_mut();
        match Pin::new(&mut this.inner).poll_shutdown(cx) {
            Poll::Pending => this.pending(cx),
            r => r,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::is_loopback_host;

    #[test]
    fn loopback_hosts() {
        for h in [
            "localhost",
            "localhost:8080",
            "LOCALHOST.",
            "a.localhost:1",
            "127.0.0.1",
            "127.0.0.1:80",
            "127.1.2.3:9",
            "[::1]:8080",
            "[::1]",
        ] {
            assert!(is_loopback_host(h), "{h}");
        }
        for h in [
            "",
            "evil.example",
            "evil.example:8080",
            "localhost.evil.example",
            "127.0.0.1.evil.example",
            "10.0.0.1:80",
            "[::2]:80",
            "[::1",
            "0.0.0.0:8080",
        ] {
            assert!(!is_loopback_host(h), "{h}");
        }
    }
}
