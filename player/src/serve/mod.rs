//! `octaplay serve` and `octaplay export-web`: the web page and the named `.osplat`
//! files over HTTP/1.1 with Range requests, and the page written out for a static
//! host. No GPU: nothing here touches wgpu.
//!
//! - [`range`], [`validate`]: `Range`, `ETag`, `If-Range`, `If-None-Match` as pure
//!   functions.
//! - [`assets`]: the page's files, embedded from `web/dist/` by `build.rs`.
//! - [`files`]: the exact table of what is served and the no-follow opens.
//! - `http` (private): the hyper service, the streamed bodies, the connection limit
//!   and the timeouts; [`Server`] is its handle.
//! - [`export`]: `export-web DIR`. [`cli`]: both subcommands' arguments.

pub mod assets;
pub mod cli;
pub mod export;
pub mod files;
mod http;
pub mod range;
pub mod validate;

pub use http::Server;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// Errors of `serve` and `export-web`.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    /// A named file could not be opened or read.
    #[error("{}: {source}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A named path is not a regular file.
    #[error("{}: not a regular file; name .osplat files to serve", .0.display())]
    NotRegular(PathBuf),
    /// A named file's name is not UTF-8 (it is part of its URL).
    #[error("{}: the file name is not UTF-8; rename it to serve it", .0.display())]
    NotUtf8(PathBuf),
    /// Two named files have the same file name (their URLs would be the same).
    #[error(
        "{} and {}: two files named `{name}`; files are served by name (/files/NAME), rename one",
        first.display(), second.display()
    )]
    DuplicateName {
        /// The name.
        name: String,
        /// The first file with it.
        first: PathBuf,
        /// The second one.
        second: PathBuf,
    },
    /// No file named.
    #[error("no file to serve")]
    NoFiles,
    /// `--cors` is neither `*` nor an origin.
    #[error(
        "--cors `{0}`: wants `*` or an origin like https://example.org (scheme://host[:port], no path)"
    )]
    BadCors(String),
    /// The address could not be bound.
    #[error("binding {addr}: {source}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// An I/O error of the server itself (the runtime, the listener).
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// `export-web`: outputs that exist, without `--force`.
    #[error(
        "{}: exists; export-web does not overwrite without --force (nothing was written)",
        .0.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    )]
    Exists(Vec<PathBuf>),
    /// `export-web`: writing an output failed.
    #[error(transparent)]
    Format(#[from] octasplat_format::FormatError),
}

/// What `Access-Control-Allow-Origin` to send (`--cors`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Cors {
    /// No CORS headers (the default: the page is served from the same origin).
    Off,
    /// `Access-Control-Allow-Origin: *`.
    Any,
    /// `Access-Control-Allow-Origin: ORIGIN` (one origin, sent as is).
    Origin(String),
}

impl Cors {
    /// Parse a `--cors` value: `*` or `scheme://host[:port]`.
    pub fn parse(s: &str) -> Result<Self, ServeError> {
        if s == "*" {
            return Ok(Cors::Any);
        }
        let bad = || ServeError::BadCors(s.to_owned());
        let rest = s
            .strip_prefix("https://")
            .or_else(|| s.strip_prefix("http://"))
            .ok_or_else(bad)?;
        let ok = !rest.is_empty()
            && rest
                .bytes()
                .all(|b| b.is_ascii_alphanumeric() || b"-.:[]".contains(&b));
        ok.then(|| Cors::Origin(s.to_owned())).ok_or_else(bad)
    }
}

/// The server's settings.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The files to serve (at `/files/NAME`).
    pub files: Vec<PathBuf>,
    /// The address to bind (port 0: any free port).
    pub addr: SocketAddr,
    /// CORS headers.
    pub cors: Cors,
    /// Most connections open at once; further ones wait in the listen backlog
    /// until one closes (none is refused, none costs memory meanwhile).
    pub max_connections: usize,
    /// A request's headers must arrive within this (slowloris), an idle keep-alive
    /// connection is closed after it, and a connection that makes no progress
    /// reading or writing for this long (a client that stops reading) is dropped.
    pub timeout: Duration,
    /// Worker threads of the runtime (the blocking file reads get at most
    /// [`BLOCKING_THREADS`] more).
    pub worker_threads: usize,
}

/// Most threads doing blocking file reads at once.
pub const BLOCKING_THREADS: usize = 8;

/// Default `--max-connections`.
pub const DEFAULT_MAX_CONNECTIONS: usize = 1024;

/// Default `--timeout`, in seconds.
pub const DEFAULT_TIMEOUT_S: f64 = 10.0;

/// Most bytes of a request's start line and headers (larger: `431`).
pub const MAX_HEADER_BYTES: usize = 16 * 1024;

/// Bytes read from a file per chunk of a response body.
pub const CHUNK_BYTES: usize = 64 * 1024;

/// The page's URL for a file's URL path (`/files/NAME`) on a server at `addr`:
/// `http://ADDR/?file=/files/NAME` (the page resolves `file` against itself). An
/// unspecified bind address (`0.0.0.0`, `::`) is written as loopback.
pub fn page_url(addr: SocketAddr, file_url_path: &str) -> String {
    let ip = match addr.ip() {
        std::net::IpAddr::V4(v) if v.is_unspecified() => std::net::Ipv4Addr::LOCALHOST.into(),
        std::net::IpAddr::V6(v) if v.is_unspecified() => std::net::Ipv6Addr::LOCALHOST.into(),
        ip => ip,
    };
    let host = SocketAddr::new(ip, addr.port());
    format!(
        "http://{host}/?file={}",
        files::encode(file_url_path, files::QUERY_SAFE)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cors_values() {
        assert_eq!(Cors::parse("*").unwrap(), Cors::Any);
        assert_eq!(
            Cors::parse("https://a.example:8443").unwrap(),
            Cors::Origin("https://a.example:8443".into())
        );
        for bad in [
            "",
            "a.example",
            "https://",
            "https://a.example/path",
            "https://a b",
            "http://x\r\nSet-Cookie: y",
        ] {
            assert!(Cors::parse(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn page_urls() {
        let a: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        assert_eq!(
            page_url(a, "/files/scan.osplat"),
            "http://127.0.0.1:8080/?file=/files/scan.osplat"
        );
        // A percent-encoded name is encoded again inside the query value.
        assert_eq!(
            page_url(a, "/files/my%20scan.osplat"),
            "http://127.0.0.1:8080/?file=/files/my%2520scan.osplat"
        );
        let any: SocketAddr = "[::]:9".parse().unwrap();
        assert_eq!(page_url(any, "/files/a"), "http://[::1]:9/?file=/files/a");
    }
}
