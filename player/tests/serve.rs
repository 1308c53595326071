//! `octaplay serve` and `octaplay export-web`: real sockets on 127.0.0.1, the
//! binary as a user runs it. No GPU. Every loop is bounded in count and time.

use octasplat_player::serve::assets::{ASSETS, content_type};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_octaplay");

/// A running `octaplay serve`, killed when dropped.
struct Srv {
    child: Child,
    addr: SocketAddr,
    urls: Vec<String>,
    stderr: std::sync::Arc<std::sync::Mutex<String>>,
}

impl Srv {
    fn start(files: &[&Path], extra: &[&str]) -> Srv {
        let mut cmd = Command::new(BIN);
        cmd.arg("serve")
            .args(files)
            .args(["--port", "0"])
            .args(extra);
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("run octaplay serve");
        let (tx, rx) = mpsc::channel();
        let out = child.stdout.take().unwrap();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let stderr = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
        let err = child.stderr.take().unwrap();
        let log = stderr.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let mut l = log.lock().unwrap();
                l.push_str(&line);
                l.push('\n');
            }
        });
        let mut urls = Vec::new();
        for _ in 0..files.len() {
            match rx.recv_timeout(Duration::from_secs(30)) {
                Ok(u) => urls.push(u),
                Err(_) => panic!(
                    "no URL printed within 30 s; stderr: {}",
                    stderr.lock().unwrap()
                ),
            }
        }
        let host = urls[0]
            .strip_prefix("http://")
            .and_then(|r| r.split('/').next())
            .unwrap_or_else(|| panic!("URL `{}`", urls[0]));
        Srv {
            child,
            addr: host.parse().unwrap(),
            urls,
            stderr,
        }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// A field of /proc/PID/status (e.g. `Threads`, `VmRSS` in kB).
    fn proc_status(&self, field: &str) -> u64 {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).unwrap();
        s.lines()
            .find_map(|l| l.strip_prefix(&format!("{field}:")))
            .and_then(|v| v.split_whitespace().next()?.parse().ok())
            .unwrap_or_else(|| panic!("{field} in /proc/PID/status"))
    }
}

impl Drop for Srv {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[derive(Debug)]
struct Resp {
    status: u16,
    headers: BTreeMap<String, String>,
    body: Vec<u8>,
}

impl Resp {
    fn h(&self, name: &str) -> Option<&str> {
        self.headers
            .get(&name.to_ascii_lowercase())
            .map(String::as_str)
    }
}

/// Send `raw` (a whole request) and read the answer to EOF (10 s at most).
fn raw(addr: SocketAddr, raw: &[u8]) -> Resp {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    s.write_all(raw).unwrap();
    let mut buf = Vec::new();
    let _ = s.read_to_end(&mut buf);
    parse(&buf)
}

fn parse(buf: &[u8]) -> Resp {
    let end = buf
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .unwrap_or_else(|| panic!("no response head in {:?}", String::from_utf8_lossy(buf)));
    let head = String::from_utf8_lossy(&buf[..end]).into_owned();
    let mut lines = head.split("\r\n");
    let status = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let mut headers = BTreeMap::new();
    for l in lines {
        let (k, v) = l.split_once(':').unwrap();
        let prev = headers.insert(k.trim().to_ascii_lowercase(), v.trim().to_owned());
        assert!(prev.is_none(), "header {k} twice");
    }
    Resp {
        status,
        headers,
        body: buf[end + 4..].to_vec(),
    }
}

fn request(addr: SocketAddr, method: &str, path: &str, headers: &[(&str, &str)]) -> Resp {
    let mut r = format!("{method} {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n");
    for (k, v) in headers {
        r.push_str(&format!("{k}: {v}\r\n"));
    }
    r.push_str("\r\n");
    raw(addr, r.as_bytes())
}

fn get(addr: SocketAddr, path: &str, headers: &[(&str, &str)]) -> Resp {
    request(addr, "GET", path, headers)
}

/// Deterministic bytes (xorshift).
fn pattern(n: usize, seed: u64) -> Vec<u8> {
    let mut x = seed | 1;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x as u8
        })
        .collect()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

fn web_dist() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../web/dist")
}

fn dist_files(dir: &Path, rel: &str, out: &mut BTreeMap<String, Vec<u8>>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let name = format!("{rel}{}", e.file_name().to_str().unwrap());
        if e.path().is_dir() {
            dist_files(&e.path(), &format!("{name}/"), out);
        } else {
            out.insert(name, std::fs::read(e.path()).unwrap());
        }
    }
}

const LEN: usize = 300_000;
const F: &str = "/files/scan.osplat";

#[test]
fn prints_the_page_url_binds_loopback_and_opens_no_gpu() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "scan.osplat", &pattern(LEN, 1));
    let b = write(dir.path(), "my scan&1.osplat", &pattern(1000, 2));
    let srv = Srv::start(&[&a, &b], &[]);
    let port = srv.addr.port();
    assert_eq!(srv.addr.ip().to_string(), "127.0.0.1");
    assert_eq!(
        srv.urls,
        [
            format!("http://127.0.0.1:{port}/?file=/files/scan.osplat"),
            format!("http://127.0.0.1:{port}/?file=/files/my%2520scan%25261.osplat"),
        ]
    );
    // The page is at the URL, and the second file at its (once-decoded) path.
    let page = get(srv.addr, &format!("/?file={F}"), &[]);
    assert_eq!(page.status, 200);
    assert_eq!(
        page.body,
        std::fs::read(web_dist().join("index.html")).unwrap()
    );
    assert_eq!(page.h("content-type"), Some("text/html; charset=utf-8"));
    let second = get(srv.addr, "/files/my%20scan%261.osplat", &[]);
    assert_eq!((second.status, second.body), (200, pattern(1000, 2)));

    // Listening on 127.0.0.1 only: /proc/net/tcp has the socket at 0100007F:PORT,
    // and another loopback address (127.0.0.2) is refused.
    let tcp = std::fs::read_to_string("/proc/net/tcp").unwrap();
    let listen: Vec<&str> = tcp
        .lines()
        .skip(1)
        .filter(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            f[1].ends_with(&format!(":{port:04X}")) && f[3] == "0A"
        })
        .collect();
    assert_eq!(listen.len(), 1, "{listen:?}");
    assert!(
        listen[0]
            .split_whitespace()
            .nth(1)
            .unwrap()
            .starts_with("0100007F:")
    );
    let other: SocketAddr = format!("127.0.0.2:{port}").parse().unwrap();
    assert!(TcpStream::connect_timeout(&other, Duration::from_secs(2)).is_err());

    // No GPU: no Vulkan, EGL or GL library mapped after serving.
    let maps = std::fs::read_to_string(format!("/proc/{}/maps", srv.pid())).unwrap();
    for lib in ["libvulkan", "libEGL", "libGL", "lvp_icd", "libvulkan_lvp"] {
        assert!(!maps.contains(lib), "octaplay serve mapped {lib}");
    }
}

#[test]
fn range_requests() {
    let dir = tempfile::tempdir().unwrap();
    let data = pattern(LEN, 3);
    let f = write(dir.path(), "scan.osplat", &data);
    let empty = write(dir.path(), "empty.osplat", b"");
    let srv = Srv::start(&[&f, &empty], &[]);
    let a = srv.addr;
    let n = LEN as u64;

    let full = get(a, F, &[]);
    assert_eq!(full.status, 200);
    assert_eq!(full.body, data);
    assert_eq!(full.h("accept-ranges"), Some("bytes"));
    assert_eq!(full.h("content-length"), Some(LEN.to_string().as_str()));
    assert_eq!(full.h("content-type"), Some("application/octet-stream"));
    let etag = full.h("etag").unwrap().to_owned();
    assert!(etag.starts_with('"') && etag.ends_with('"') && !etag.starts_with("W/"));
    assert!(full.h("last-modified").is_some());
    assert_eq!(
        full.h("access-control-allow-origin"),
        None,
        "no CORS unless asked"
    );

    // (Range, expected first..=last)
    let cases: &[(&str, u64, u64)] = &[
        ("bytes=0-0", 0, 0),
        ("bytes=10-19", 10, 19),
        ("bytes=1000-", 1000, n - 1),
        ("bytes=-500", n - 500, n - 1),
        ("bytes=-999999999", 0, n - 1),
        ("bytes=299990-400000", 299_990, n - 1),
        ("bytes=0-99999999999999999999999", 0, n - 1),
        // Overlapping and adjacent ranges coalesce into one part.
        ("bytes=100-199,150-249", 100, 249),
        ("bytes=100-199,200-299", 100, 299),
        ("bytes=0-,0-,0-", 0, n - 1),
        // Unsatisfiable ranges among satisfiable ones are dropped.
        ("bytes=999999-,5-9", 5, 9),
    ];
    for &(range, first, last) in cases {
        let r = get(a, F, &[("Range", range)]);
        assert_eq!(r.status, 206, "{range}");
        assert_eq!(
            r.h("content-range"),
            Some(format!("bytes {first}-{last}/{n}").as_str()),
            "{range}"
        );
        assert_eq!(r.body, &data[first as usize..=last as usize], "{range}");
        assert_eq!(
            r.h("content-length"),
            Some((last - first + 1).to_string().as_str())
        );
        assert_eq!(r.h("etag"), Some(etag.as_str()));
    }

    // Unsatisfiable: 416 with bytes */LEN.
    for range in [
        "bytes=300000-",
        "bytes=400000-500000",
        "bytes=-0",
        "bytes=300000-,-0",
    ] {
        let r = get(a, F, &[("Range", range)]);
        assert_eq!(r.status, 416, "{range}");
        assert_eq!(r.h("content-range"), Some(format!("bytes */{n}").as_str()));
        assert!(r.body.is_empty());
    }
    let r = get(a, "/files/empty.osplat", &[("Range", "bytes=0-")]);
    assert_eq!((r.status, r.h("content-range")), (416, Some("bytes */0")));
    let r = get(a, "/files/empty.osplat", &[]);
    assert_eq!((r.status, r.body.len()), (200, 0));

    // Invalid syntax, another unit, too many ranges, two Range fields: ignored (200).
    let many: Vec<String> = (0..33).map(|i| format!("{}-{}", i * 10, i * 10)).collect();
    let many = format!("bytes={}", many.join(","));
    for range in [
        "bytes=abc",
        "bytes=20-10",
        "bytes=",
        "bytes=1-2-3",
        "items=0-10",
        "0-10",
        many.as_str(),
    ] {
        let r = get(a, F, &[("Range", range)]);
        assert_eq!(r.status, 200, "{range}");
        assert_eq!(r.body.len(), LEN, "{range}");
        assert_eq!(r.h("content-range"), None);
    }
    let r = get(a, F, &[("Range", "bytes=0-1"), ("Range", "bytes=5-6")]);
    assert_eq!((r.status, r.body.len()), (200, LEN));

    // Multi-range: one multipart/byteranges in request order.
    let r = get(a, F, &[("Range", "bytes=5000-5099,10-19,-5")]);
    assert_eq!(r.status, 206);
    let ct = r.h("content-type").unwrap();
    let boundary = ct
        .strip_prefix("multipart/byteranges; boundary=")
        .unwrap_or_else(|| panic!("{ct}"));
    assert_eq!(
        r.h("content-length"),
        Some(r.body.len().to_string().as_str())
    );
    assert_eq!(r.h("content-range"), None);
    let parts = multipart(&r.body, boundary);
    let want = [(5000u64, 5099u64), (10, 19), (n - 5, n - 1)];
    assert_eq!(parts.len(), want.len());
    for ((cr, ctype, body), (first, last)) in parts.iter().zip(want) {
        assert_eq!(cr, &format!("bytes {first}-{last}/{n}"));
        assert_eq!(ctype, "application/octet-stream");
        assert_eq!(body.as_slice(), &data[first as usize..=last as usize]);
    }

    // HEAD: the same headers, no body.
    for range in [
        None,
        Some("bytes=10-19"),
        Some("bytes=0-1,10-11"),
        Some("bytes=999999-"),
    ] {
        let hdrs: Vec<(&str, &str)> = range.map(|r| ("Range", r)).into_iter().collect();
        let g = get(a, F, &hdrs);
        let h = request(a, "HEAD", F, &hdrs);
        assert_eq!(h.status, g.status, "{range:?}");
        assert!(h.body.is_empty(), "{range:?}");
        for k in ["content-length", "content-range", "etag", "accept-ranges"] {
            assert_eq!(h.h(k), g.h(k), "{k} {range:?}");
        }
        if g.status != 206 || range.is_some_and(|r| !r.contains(',')) {
            assert_eq!(h.h("content-type"), g.h("content-type"));
        }
    }

    // If-Range: the current ETag honours the Range, a stale or weak one does not.
    let r = get(a, F, &[("Range", "bytes=10-19"), ("If-Range", &etag)]);
    assert_eq!((r.status, r.body.as_slice()), (206, &data[10..20]));
    let weak = format!("W/{etag}");
    for stale in [
        "\"0-0-0-0\"",
        weak.as_str(),
        "Mon, 01 Jan 2001 00:00:00 GMT",
        "junk",
    ] {
        let r = get(a, F, &[("Range", "bytes=10-19"), ("If-Range", stale)]);
        assert_eq!((r.status, r.body.len()), (200, LEN), "{stale}");
    }
    // If-None-Match: 304 on the current tag.
    let r = get(a, F, &[("If-None-Match", &etag)]);
    assert_eq!((r.status, r.body.len()), (304, 0));
    assert_eq!(r.h("etag"), Some(etag.as_str()));
}

/// The parts of a multipart/byteranges body: (Content-Range, Content-Type, bytes).
fn multipart(body: &[u8], boundary: &str) -> Vec<(String, String, Vec<u8>)> {
    let delim = format!("\r\n--{boundary}");
    let mut parts = Vec::new();
    let mut rest = body;
    let find = |hay: &[u8], needle: &[u8]| hay.windows(needle.len()).position(|w| w == needle);
    assert!(
        rest.starts_with(delim.as_bytes()),
        "body starts with a delimiter"
    );
    for _ in 0..100 {
        rest = &rest[delim.len()..];
        if rest.starts_with(b"--\r\n") {
            assert_eq!(rest.len(), 4, "nothing after the close delimiter");
            return parts;
        }
        let head_end = find(rest, b"\r\n\r\n").unwrap();
        let head = String::from_utf8_lossy(&rest[2..head_end]).into_owned();
        let mut cr = String::new();
        let mut ct = String::new();
        for l in head.split("\r\n") {
            let (k, v) = l.split_once(": ").unwrap();
            match k.to_ascii_lowercase().as_str() {
                "content-range" => cr = v.to_owned(),
                "content-type" => ct = v.to_owned(),
                other => panic!("part header {other}"),
            }
        }
        // The part's length comes from its Content-Range, not from a search.
        let (a, b) = cr
            .strip_prefix("bytes ")
            .and_then(|s| s.split_once('/'))
            .and_then(|(r, _)| r.split_once('-'))
            .map(|(a, b)| (a.parse::<usize>().unwrap(), b.parse::<usize>().unwrap()))
            .unwrap();
        let data = &rest[head_end + 4..head_end + 4 + (b - a + 1)];
        parts.push((cr, ct, data.to_vec()));
        rest = &rest[head_end + 4 + data.len()..];
        assert!(rest.starts_with(delim.as_bytes()));
    }
    panic!("no close delimiter");
}

#[test]
fn a_file_changed_while_serving_gets_a_new_etag() {
    let dir = tempfile::tempdir().unwrap();
    let v1 = pattern(LEN, 4);
    let f = write(dir.path(), "scan.osplat", &v1);
    let srv = Srv::start(&[&f], &[]);
    let a = srv.addr;
    let e1 = get(a, F, &[("Range", "bytes=0-9")])
        .h("etag")
        .unwrap()
        .to_owned();

    // Rewritten in place (same size, new bytes).
    std::thread::sleep(Duration::from_millis(30));
    let v2 = pattern(LEN, 5);
    std::fs::write(&f, &v2).unwrap();
    let r = get(a, F, &[("Range", "bytes=0-9"), ("If-Range", &e1)]);
    assert_eq!(r.status, 200, "a stale If-Range answers the whole new file");
    assert_eq!(r.body, v2);
    let e2 = r.h("etag").unwrap().to_owned();
    assert_ne!(e1, e2);
    let r = get(a, F, &[("Range", "bytes=0-9"), ("If-Range", &e2)]);
    assert_eq!((r.status, r.body.as_slice()), (206, &v2[..10]));

    // Replaced by a rename (as the project's atomic writers do), shorter.
    let v3 = pattern(LEN / 2, 6);
    let tmp = write(dir.path(), ".scan.tmp", &v3);
    std::fs::rename(&tmp, &f).unwrap();
    let r = get(a, F, &[("Range", "bytes=0-9"), ("If-Range", &e2)]);
    assert_eq!((r.status, r.body.clone()), (200, v3.clone()));
    assert_ne!(r.h("etag"), Some(e2.as_str()));
    let r = get(a, F, &[("Range", &format!("bytes={}-", LEN / 2))]);
    assert_eq!(r.status, 416);
    assert_eq!(
        r.h("content-range"),
        Some(format!("bytes */{}", LEN / 2).as_str())
    );

    // Deleted: 404; back: served again.
    std::fs::remove_file(&f).unwrap();
    assert_eq!(get(a, F, &[]).status, 404);
    std::fs::write(&f, &v1).unwrap();
    assert_eq!(get(a, F, &[]).body, v1);
}

#[test]
fn nothing_outside_the_named_files_is_served() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("data");
    std::fs::create_dir(&dir).unwrap();
    let data = pattern(1000, 7);
    let f = write(&dir, "scan.osplat", &data);
    const SECRET: &[u8] = b"SECRET-SECRET-SECRET";
    write(&dir, "secret.txt", SECRET);
    write(root.path(), "secret.txt", SECRET);
    write(&dir, "other.osplat", SECRET);
    let srv = Srv::start(&[&f], &[]);
    let a = srv.addr;
    let no_secret = |r: &Resp, what: &str| {
        assert!(matches!(r.status, 400 | 404), "{what}: status {}", r.status);
        assert!(
            !r.body.windows(SECRET.len()).any(|w| w == SECRET),
            "{what}: served the secret"
        );
    };
    for path in [
        "/files/other.osplat",
        "/files/secret.txt",
        "/files/../secret.txt",
        "/files/../data/secret.txt",
        "/files/%2e%2e/secret.txt",
        "/files/%2E%2E/secret.txt",
        "/files/..%2fsecret.txt",
        "/files/%2e%2e%2fsecret.txt",
        "/files/%2e%2e%2f%2e%2e%2fsecret.txt",
        "/files/%252e%252e/secret.txt",
        "/files/..%5csecret.txt",
        "/%2e%2e/secret.txt",
        "/files/scan.osplat/../secret.txt",
        "/files/scan.osplat/",
        "/files/scan.osplat%00",
        "/files/./scan.osplat",
        "//files/scan.osplat",
        "/files//scan.osplat",
        "/files/",
        "/files",
        "/secret.txt",
        "/data/secret.txt",
        "/etc/passwd",
        "//etc/passwd",
        "/..%2f..%2f..%2fetc%2fpasswd",
        &format!("/files/{}", dir.join("secret.txt").display()),
        &format!("/{}", root.path().join("secret.txt").display()),
        "/%",
        "/%zz",
    ] {
        let r = get(a, path, &[]);
        no_secret(&r, path);
    }
    // Absolute-form request targets: only the path counts.
    let r = raw(
        a,
        b"GET http://127.0.0.1/../data/secret.txt HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n",
    );
    no_secret(&r, "absolute-form");
    // Raw dot segments a client would normally collapse.
    let r = raw(
        a,
        b"GET /files/../../secret.txt HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n",
    );
    no_secret(&r, "raw ..");

    // The named file is served; a symlink swapped in for it after start is not.
    assert_eq!(get(a, F, &[]).body, data);
    let moved = dir.join("scan.moved");
    std::fs::rename(&f, &moved).unwrap();
    std::os::unix::fs::symlink(dir.join("secret.txt"), &f).unwrap();
    let r = get(a, F, &[]);
    no_secret(&r, "symlink swapped in");
    assert_eq!(r.status, 404);
    std::fs::remove_file(&f).unwrap();
    std::fs::rename(&moved, &f).unwrap();
    assert_eq!(get(a, F, &[]).body, data);

    // The directory swapped for a symlink to another one: still the original
    // directory's file (it was opened at start), never the other's.
    let evil = root.path().join("evil");
    std::fs::create_dir(&evil).unwrap();
    write(&evil, "scan.osplat", SECRET);
    let kept = root.path().join("data.kept");
    std::fs::rename(&dir, &kept).unwrap();
    std::os::unix::fs::symlink(&evil, &dir).unwrap();
    let r = get(a, F, &[]);
    assert_eq!((r.status, r.body.clone()), (200, data.clone()));
    // A FIFO put in the file's place is refused without hanging.
    std::fs::remove_file(kept.join("scan.osplat")).unwrap();
    let made = Command::new("mkfifo")
        .arg(kept.join("scan.osplat"))
        .status()
        .expect("mkfifo");
    assert!(made.success());
    let t = Instant::now();
    assert_eq!(get(a, F, &[]).status, 404);
    assert!(t.elapsed() < Duration::from_secs(5));
}

#[test]
fn methods_headers_and_cors() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "scan.osplat", &pattern(1000, 8));
    let srv = Srv::start(&[&f], &[]);
    let a = srv.addr;
    let r = request(a, "POST", F, &[("Content-Length", "0")]);
    assert_eq!(r.status, 405);
    assert_eq!(r.h("allow"), Some("GET, HEAD, OPTIONS"));
    assert_eq!(request(a, "DELETE", F, &[]).status, 405);
    // Request headers beyond the limit: 431, and the server goes on.
    let big = "x".repeat(20_000);
    let r = get(a, F, &[("X-Big", &big)]);
    assert_eq!(r.status, 431);
    assert_eq!(get(a, F, &[]).status, 200);
    assert_eq!(
        request(a, "OPTIONS", F, &[]).h("access-control-allow-origin"),
        None
    );
    drop(srv);

    for (cors, want) in [
        ("*", "*"),
        ("https://viewer.example", "https://viewer.example"),
    ] {
        let srv = Srv::start(&[&f], &["--cors", cors]);
        let r = get(
            srv.addr,
            F,
            &[("Origin", "https://viewer.example"), ("Range", "bytes=0-1")],
        );
        assert_eq!(r.status, 206);
        assert_eq!(r.h("access-control-allow-origin"), Some(want));
        let exposed = r.h("access-control-expose-headers").unwrap();
        assert!(
            exposed.contains("Content-Range") && exposed.contains("ETag"),
            "{exposed}"
        );
        let p = request(
            srv.addr,
            "OPTIONS",
            F,
            &[
                ("Origin", "https://viewer.example"),
                ("Access-Control-Request-Method", "GET"),
                ("Access-Control-Request-Headers", "range"),
            ],
        );
        assert_eq!(p.status, 204);
        assert_eq!(p.h("access-control-allow-origin"), Some(want));
        assert!(
            p.h("access-control-allow-headers")
                .unwrap()
                .contains("Range")
        );
        // Errors carry it too, so a page elsewhere can tell a 404.
        let r = get(srv.addr, "/files/nope", &[]);
        assert_eq!(
            (r.status, r.h("access-control-allow-origin")),
            (404, Some(want))
        );
    }
}

#[test]
fn bad_arguments_fail_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "scan.osplat", b"x");
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let g = write(&sub, "scan.osplat", b"y");
    let missing = dir.path().join("missing.osplat");
    let run = |args: &[&str]| {
        Command::new(BIN)
            .arg("serve")
            .args(args)
            .output()
            .expect("run octaplay serve")
    };
    let (fs, gs, ms, ds) = (
        f.to_str().unwrap(),
        g.to_str().unwrap(),
        missing.to_str().unwrap(),
        sub.to_str().unwrap(),
    );
    for (args, expect) in [
        (vec![ms], "missing.osplat"),
        (vec![ds], "not a regular file"),
        (vec![fs, gs], "two files named `scan.osplat`"),
        (vec![fs, "--cors", "example.org"], "--cors"),
        (vec![fs, "--bind", "localhost"], "--bind"),
        (vec![fs, "--timeout", "0"], "--timeout"),
        (vec![fs, "--max-connections", "0"], "--max-connections"),
        (vec![], "FILE"),
    ] {
        let out = run(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?}: printed a URL");
    }
    // A port in use.
    let srv = Srv::start(&[&f], &[]);
    let port = srv.addr.port().to_string();
    let out = run(&[fs, "--port", &port]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("binding 127.0.0.1:"),
        "{err}"
    );
}

/// Connections held open without a request, then a fresh client.
fn hold(addr: SocketAddr, n: usize) -> Vec<TcpStream> {
    (0..n)
        .map(|i| {
            TcpStream::connect_timeout(&addr, Duration::from_secs(5))
                .unwrap_or_else(|e| panic!("connection {i}: {e}"))
        })
        .collect()
}

#[test]
fn a_thousand_connections_stay_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let data = pattern(LEN, 9);
    let f = write(dir.path(), "scan.osplat", &data);
    let srv = Srv::start(&[&f], &["--timeout", "5"]);
    let a = srv.addr;
    assert_eq!(get(a, F, &[("Range", "bytes=0-9")]).status, 206);
    let rss0 = srv.proc_status("VmRSS");

    // 1000 idle connections (no request): the server accepts them all (the
    // default limit is 1024) and still answers a fresh client at once.
    let idle = hold(a, 1000);
    let t = Instant::now();
    let r = get(a, F, &[("Range", "bytes=100-199")]);
    let fresh = t.elapsed();
    assert_eq!((r.status, r.body.as_slice()), (206, &data[100..200]));
    assert!(fresh < Duration::from_secs(2), "answered after {fresh:?}");
    let threads = srv.proc_status("Threads");
    let rss1 = srv.proc_status("VmRSS");
    drop(idle);

    // 1000 connections each with a request sent at once, answers read afterwards.
    let t = Instant::now();
    let mut conns = hold(a, 1000);
    for (i, c) in conns.iter_mut().enumerate() {
        let start = (i * 97) % (LEN - 64);
        let req = format!(
            "GET {F} HTTP/1.1\r\nHost: localhost\r\nRange: bytes={start}-{}\r\nConnection: close\r\n\r\n",
            start + 63
        );
        c.write_all(req.as_bytes()).unwrap();
    }
    let mut peak_threads = threads;
    let mut peak_rss = rss1;
    for (i, c) in conns.iter_mut().enumerate() {
        if i % 100 == 0 {
            peak_threads = peak_threads.max(srv.proc_status("Threads"));
            peak_rss = peak_rss.max(srv.proc_status("VmRSS"));
        }
        c.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
        let mut buf = Vec::new();
        c.read_to_end(&mut buf).unwrap();
        let r = parse(&buf);
        let start = (i * 97) % (LEN - 64);
        assert_eq!(r.status, 206, "connection {i}");
        assert_eq!(r.body, &data[start..start + 64], "connection {i}");
    }
    let all = t.elapsed();
    assert!(all < Duration::from_secs(30), "1000 requests took {all:?}");
    eprintln!(
        "1000 connections: fresh client answered in {fresh:?} beside 1000 idle ones; \
         1000 requests in {all:?}; threads {peak_threads}; RSS {rss0} kB idle, \
         {rss1} kB with 1000 idle connections, peak {peak_rss} kB"
    );
    // main + 2 workers + at most 8 blocking readers (+ slack for the runtime's own).
    assert!(peak_threads <= 14, "{peak_threads} threads");
    assert!(
        peak_rss < rss0 + 64 * 1024,
        "RSS grew from {rss0} kB to {peak_rss} kB"
    );
}

#[test]
fn the_connection_limit_makes_others_wait_and_timeouts_free_it() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "scan.osplat", &pattern(1000, 10));
    let srv = Srv::start(&[&f], &["--max-connections", "8", "--timeout", "1.5"]);
    let a = srv.addr;
    let hogs = hold(a, 8);
    std::thread::sleep(Duration::from_millis(200));
    // The ninth waits (in the backlog) ...
    let mut c = TcpStream::connect(a).unwrap();
    c.write_all(
        format!("GET {F} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .unwrap();
    c.set_read_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    let mut byte = [0u8; 1];
    let early = c.read(&mut byte);
    assert!(early.is_err(), "answered beyond the limit: {early:?}");
    // ... and is served once the idle hogs are dropped by the timeout.
    c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
    let t = Instant::now();
    let mut buf = Vec::new();
    c.read_to_end(&mut buf).unwrap();
    assert_eq!(parse(&buf).status, 200);
    assert!(t.elapsed() < Duration::from_secs(4), "{:?}", t.elapsed());
    // The hogs were closed by the server.
    for mut h in hogs {
        h.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut b = [0u8; 16];
        assert!(matches!(h.read(&mut b), Ok(0) | Err(_)));
    }
}

#[test]
fn slow_clients_are_dropped_while_others_are_served() {
    let dir = tempfile::tempdir().unwrap();
    let big = pattern(32 << 20, 11);
    let f = write(dir.path(), "scan.osplat", &big);
    let srv = Srv::start(&[&f], &["--timeout", "1"]);
    let a = srv.addr;

    // Slowloris: a header byte every 200 ms never completes the request head.
    let mut slow = TcpStream::connect(a).unwrap();
    slow.write_all(b"GET / HTTP/1.1\r\nHost: localhost\r\n")
        .unwrap();
    let t = Instant::now();
    let mut closed_after = None;
    for _ in 0..50 {
        if slow.write_all(b"X").is_err() {
            closed_after = Some(t.elapsed());
            break;
        }
        // Someone else is served meanwhile.
        assert_eq!(get(a, F, &[("Range", "bytes=0-99")]).body, &big[..100]);
        std::thread::sleep(Duration::from_millis(200));
        let mut b = [0u8; 256];
        slow.set_read_timeout(Some(Duration::from_millis(1)))
            .unwrap();
        if slow.read(&mut b).is_ok() {
            closed_after = Some(t.elapsed());
            break;
        }
    }
    let closed_after = closed_after.expect("the slowloris client was never dropped");
    assert!(closed_after < Duration::from_secs(3), "{closed_after:?}");

    // A client that stops reading a large response is dropped.
    let mut stuck = TcpStream::connect(a).unwrap();
    stuck
        .write_all(format!("GET {F} HTTP/1.1\r\nHost: localhost\r\n\r\n").as_bytes())
        .unwrap();
    let t = Instant::now();
    while t.elapsed() < Duration::from_secs(3) {
        assert_eq!(
            get(a, F, &[("Range", "bytes=-10")]).body,
            &big[big.len() - 10..]
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    stuck
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut got = Vec::new();
    let _ = stuck.read_to_end(&mut got);
    assert!(
        got.len() < big.len() / 2,
        "the stalled client still got {} of {} bytes",
        got.len(),
        big.len()
    );
    assert!(got.starts_with(b"HTTP/1.1 200"));

    // An idle keep-alive connection is closed after the timeout.
    let mut ka = TcpStream::connect(a).unwrap();
    ka.write_all(
        format!("GET {F} HTTP/1.1\r\nHost: localhost\r\nRange: bytes=0-0\r\n\r\n").as_bytes(),
    )
    .unwrap();
    ka.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let t = Instant::now();
    let mut all = Vec::new();
    let _ = ka.read_to_end(&mut all);
    assert!(all.starts_with(b"HTTP/1.1 206"));
    let e = t.elapsed();
    assert!(
        e > Duration::from_millis(700) && e < Duration::from_secs(3),
        "{e:?}"
    );
}

#[test]
fn ctrl_c_stops_the_server_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "scan.osplat", &pattern(1000, 12));
    let mut srv = Srv::start(&[&f], &[]);
    assert_eq!(get(srv.addr, F, &[]).status, 200);
    let _idle = hold(srv.addr, 3);
    let kill = Command::new("kill")
        .args(["-INT", &srv.pid().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let t = Instant::now();
    let status = loop {
        if let Some(s) = srv.child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "still running 10 s after SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success(), "{status:?}");
    std::thread::sleep(Duration::from_millis(100));
    assert!(srv.stderr.lock().unwrap().contains("stopped"));
    assert!(TcpStream::connect(srv.addr).is_err(), "still listening");
}

#[test]
fn embedded_assets_equal_web_dist() {
    let mut on_disk = BTreeMap::new();
    dist_files(&web_dist(), "", &mut on_disk);
    let embedded: BTreeMap<String, Vec<u8>> = ASSETS
        .iter()
        .map(|a| (a.path.to_owned(), a.bytes.to_vec()))
        .collect();
    assert_eq!(
        on_disk.keys().collect::<Vec<_>>(),
        embedded.keys().collect::<Vec<_>>()
    );
    for (k, v) in &on_disk {
        assert!(
            embedded[k] == *v,
            "{k}: the embedded bytes differ from web/dist/{k}"
        );
    }
    // And the server sends those bytes, with their types.
    let dir = tempfile::tempdir().unwrap();
    let f = write(dir.path(), "scan.osplat", b"x");
    let srv = Srv::start(&[&f], &[]);
    for (k, v) in &on_disk {
        let r = get(srv.addr, &format!("/{k}"), &[]);
        assert_eq!(r.status, 200, "{k}");
        assert!(r.body == *v, "{k}: served bytes differ");
        assert_eq!(r.h("content-type"), Some(content_type(k)), "{k}");
        let etag = r.h("etag").unwrap().to_owned();
        let part = get(
            srv.addr,
            &format!("/{k}"),
            &[("Range", "bytes=0-0"), ("If-Range", &etag)],
        );
        assert_eq!((part.status, part.body.as_slice()), (206, &v[..1]), "{k}");
    }
}

#[test]
fn export_web_writes_the_page_and_refuses_to_overwrite() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("site");
    let run = |extra: &[&str]| {
        Command::new(BIN)
            .arg("export-web")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    for must in [
        "Range",
        "206",
        "Access-Control-Allow-Origin",
        "index.html?file=",
    ] {
        assert!(
            err.contains(must),
            "the host requirements lack {must}: {err}"
        );
    }
    let mut written = BTreeMap::new();
    dist_files(&out, "", &mut written);
    let mut dist = BTreeMap::new();
    dist_files(&web_dist(), "", &mut dist);
    assert_eq!(written, dist, "export-web wrote exactly web/dist/");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(stdout.lines().count(), dist.len(), "{stdout}");

    // Again: refused, naming the file, nothing changed (a local edit survives).
    let index = out.join("index.html");
    std::fs::write(&index, b"edited").unwrap();
    let o = run(&[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("index.html") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read(&index).unwrap(), b"edited");
    // --force replaces; no temporary file is left.
    let o = run(&["--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(&index).unwrap(), dist["index.html"]);
    let names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{names:?}");
    // A file where the directory should be: a clean error.
    let blocked = root.path().join("blocked");
    std::fs::write(&blocked, b"").unwrap();
    let o = Command::new(BIN)
        .args(["export-web"])
        .arg(blocked.join("sub"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("blocked") && !err.contains("panicked"),
        "{err}"
    );
}

/// A connection to `addr` that has sent `GET F` (closing after the response), reads
/// timing out after `timeout_secs`.
fn get_file(addr: SocketAddr, timeout_secs: u64) -> TcpStream {
    let mut c = TcpStream::connect(addr).unwrap();
    c.write_all(
        format!("GET {F} HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n").as_bytes(),
    )
    .unwrap();
    c.set_read_timeout(Some(Duration::from_secs(timeout_secs)))
        .unwrap();
    c
}

#[test]
fn a_file_truncated_mid_response_ends_it_without_wrong_bytes() {
    let dir = tempfile::tempdir().unwrap();
    let big = pattern(32 << 20, 13);
    let f = write(dir.path(), "scan.osplat", &big);
    let srv = Srv::start(&[&f], &[]);
    let mut c = get_file(srv.addr, 10);
    let mut first = vec![0u8; 4096];
    c.read_exact(&mut first).unwrap();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&f)
        .unwrap()
        .set_len(1 << 20)
        .unwrap();
    let mut rest = Vec::new();
    let _ = c.read_to_end(&mut rest);
    first.extend(rest);
    let r = parse(&first);
    assert_eq!(r.status, 200);
    assert_eq!(r.h("content-length"), Some(big.len().to_string().as_str()));
    assert!(
        r.body.len() < big.len(),
        "the whole {} bytes arrived from a truncated file",
        r.body.len()
    );
    assert!(
        r.body == big[..r.body.len()],
        "bytes past the truncation were sent"
    );
}

#[test]
fn a_large_file_is_streamed_in_bounded_memory() {
    let (_dir, f) = octasplat_testkit::temp_path("scan.osplat");
    // 1 GiB, sparse: the server reads it like any file, the disk holds nothing.
    let len: u64 = 1 << 30;
    std::fs::File::create(&f).unwrap().set_len(len).unwrap();
    let srv = Srv::start(&[&f], &[]);
    let mut c = get_file(srv.addr, 20);
    let t = Instant::now();
    let mut buf = vec![0u8; 1 << 20];
    let mut total = 0u64;
    let mut nonzero_body = false;
    let mut head_len = None;
    while t.elapsed() < Duration::from_secs(120) {
        let n = c.read(&mut buf).unwrap();
        if n == 0 {
            break;
        }
        let mut chunk = &buf[..n];
        if head_len.is_none() {
            let end = chunk.windows(4).position(|w| w == b"\r\n\r\n").unwrap() + 4;
            head_len = Some(end);
            assert!(chunk.starts_with(b"HTTP/1.1 200"));
            chunk = &chunk[end..];
        }
        nonzero_body |= chunk.iter().any(|&b| b != 0);
        total += chunk.len() as u64;
    }
    let secs = t.elapsed().as_secs_f64();
    assert_eq!(total, len, "the whole file arrived");
    assert!(!nonzero_body);
    let peak = srv.proc_status("VmHWM");
    eprintln!(
        "1 GiB streamed in {secs:.2} s ({:.0} MB/s), server peak RSS {peak} kB",
        len as f64 / secs / 1e6
    );
    assert!(peak < 64 * 1024, "peak RSS {peak} kB while streaming 1 GiB");
}
