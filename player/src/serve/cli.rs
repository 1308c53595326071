//! The `octaplay serve` and `octaplay export-web` subcommands' arguments and
//! entry point. `octaplay`'s `main` hands its arguments here when the first one
//! is `serve` or `export-web` ([`subcommand`]); any other first argument is a file
//! for the player (a file literally named `serve` is `./serve`).

use super::{
    Cors, DEFAULT_MAX_CONNECTIONS, DEFAULT_TIMEOUT_S, ServeOptions, Server,
    export::HOST_REQUIREMENTS, export::export_web,
};
use anyhow::{Context, Result};
use clap::Parser;
use std::ffi::OsString;
use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Serve the web player and the named .osplat files over HTTP (Range requests).
///
/// Prints the page's URL for the first file (then one for each further file) and
/// answers until Ctrl-C. Serves only the page's files (/, /index.html, ...) and the
/// named files at /files/NAME: no directory listing, nothing else. Bound to
/// 127.0.0.1 unless --bind says otherwise. Needs no GPU.
#[derive(Parser, Debug)]
#[command(name = "octaplay serve", bin_name = "octaplay serve", version)]
pub struct ServeArgs {
    /// The .osplat files to serve (each at /files/NAME; names must differ).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// TCP port (0: any free port; the URL printed has the real one).
    #[arg(long, value_name = "P", default_value_t = 8080)]
    pub port: u16,
    /// Address to listen on. Anything but loopback (127.0.0.1, ::1) exposes the
    /// files to the network: name it explicitly, e.g. --bind 0.0.0.0. On loopback,
    /// only requests for a loopback host name (localhost, 127.0.0.1, [::1]) are
    /// answered, so no other site can reach the files through a browser (DNS
    /// rebinding).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    pub bind: IpAddr,
    /// Send Access-Control-Allow-Origin: ORIGIN (or *) and expose Content-Range and
    /// ETag, so a page on another origin can read the files. Default: no CORS
    /// headers (the page is served from here, same origin).
    #[arg(long, value_name = "ORIGIN|*")]
    pub cors: Option<String>,
    /// Most connections at once; further ones wait until one closes.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_MAX_CONNECTIONS as u32,
          value_parser = clap::value_parser!(u32).range(1..=65536))]
    pub max_connections: u32,
    /// Seconds for a request's headers to arrive, for an idle keep-alive
    /// connection, and for a stalled connection (no byte read or written) before
    /// it is closed.
    #[arg(long, value_name = "SECS", default_value_t = DEFAULT_TIMEOUT_S, value_parser = parse_timeout)]
    pub timeout: f64,
}

/// Write the web player's files into DIR, for a static host (nginx, object
/// storage, a static site host), and print what the host must send.
///
/// Put the .osplat files beside them (or anywhere reachable) and open
/// index.html?file=NAME.osplat. Each file is written atomically; existing files are
/// refused (nothing is written) unless --force.
#[derive(Parser, Debug)]
#[command(
    name = "octaplay export-web",
    bin_name = "octaplay export-web",
    version
)]
pub struct ExportArgs {
    /// The directory to write into (created if missing).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Replace existing files of the page.
    #[arg(long)]
    pub force: bool,
}

fn parse_timeout(s: &str) -> Result<f64, String> {
    s.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite() && *v >= 0.05 && *v <= 86400.0)
        .ok_or_else(|| format!("wants seconds between 0.05 and 86400, got `{s}`"))
}

/// Run `octaplay serve` / `octaplay export-web` when `args` (the whole command
/// line, program name first) names one; `None` otherwise (the player's own form).
pub fn subcommand(args: &[OsString]) -> Option<ExitCode> {
    let name = args.get(1)?.to_str()?;
    let rest = args[1..].iter().cloned();
    let result = match name {
        "serve" => run_serve(ServeArgs::parse_from(rest)),
        "export-web" => run_export(ExportArgs::parse_from(rest)),
        _ => return None,
    };
    Some(match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("octaplay {name}: error: {e:#}");
            ExitCode::FAILURE
        }
    })
}

fn run_serve(args: ServeArgs) -> Result<()> {
    let cors = match &args.cors {
        Some(c) => Cors::parse(c)?,
        None => Cors::Off,
    };
    let opts = ServeOptions {
        files: args.files.clone(),
        addr: SocketAddr::new(args.bind, args.port),
        cors,
        max_connections: args.max_connections as usize,
        timeout: Duration::from_secs_f64(args.timeout),
        worker_threads: 2,
    };
    let server = Server::bind(&opts).context("starting the server")?;
    let addr = server.local_addr();
    let urls = server.page_urls();
    let files = server.files();
    server
        .run_until_signal(|| {
            if !addr.ip().is_loopback() {
                eprintln!(
                    "octaplay serve: warning: listening on {addr}, not loopback: anyone who \
                     can reach this address can read the served files"
                );
            }
            for (path, url_path) in &files {
                eprintln!("octaplay serve: {} at {url_path}", path.display());
            }
            for u in &urls {
                crate::print_line(u);
            }
            eprintln!("octaplay serve: listening on http://{addr}/ (Ctrl-C stops)");
        })
        .context("serving")?;
    eprintln!("octaplay serve: stopped");
    Ok(())
}

fn run_export(args: ExportArgs) -> Result<()> {
    let written = export_web(&args.dir, args.force)
        .with_context(|| format!("exporting the web page to {}", args.dir.display()))?;
    for p in &written {
        crate::print_line(&p.display().to_string());
    }
    eprintln!("{HOST_REQUIREMENTS}");
    Ok(())
}
