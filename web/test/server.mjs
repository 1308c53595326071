// A small HTTP server for the web tests: the built page (web/dist) at /,
// named files at /files/NAME with single-range Range support (206, 416,
// HEAD), and misbehaving variants for the hostile tests:
//   /delay/MS/files/NAME   waits MS ms before answering (a slow link)
//   /norange/files/NAME    ignores Range (200 and the whole file)
//   /close/files/NAME      sends the headers and half the body, then closes
// A global per-request delay (`delayMs`) can be switched at run time with
// `server.setDelay(ms)`. Every request is logged (`server.log`).
// With `root`, it is a plain static host instead: any file under that
// directory at its path (/ is index.html), with the same Range support.
//
// Run alone: node test/server.mjs [--port P] [--delay MS] NAME=PATH...
import { createServer } from "node:http";
import { readFileSync, statSync } from "node:fs";
import { extname, join, resolve, sep } from "node:path";
import { WEB } from "./env.mjs";

const TYPES = {
  ".html": "text/html; charset=utf-8",
  ".js": "text/javascript; charset=utf-8",
  ".png": "image/png",
};

/** Start the server on 127.0.0.1; resolves to { url, log, setDelay, close }. */
export function startNodeServer({
  files = {},
  port = 0,
  delayMs = 0,
  dist = join(WEB, "dist"),
  root = null,
} = {}) {
  let delay = delayMs;
  const log = [];
  const server = createServer(async (req, res) => {
    const u = new URL(req.url, "http://x");
    let path = decodeURIComponent(u.pathname);
    let mode = "range";
    let wait = delay;
    for (;;) {
      const m = /^\/delay\/(\d+)(\/.*)$/.exec(path);
      if (m) {
        wait += Number(m[1]);
        path = m[2];
        continue;
      }
      if (path.startsWith("/norange/")) {
        mode = "norange";
        path = path.slice(8);
        continue;
      }
      if (path.startsWith("/close/")) {
        mode = "close";
        path = path.slice(6);
        continue;
      }
      break;
    }
    const entry = {
      path: u.pathname,
      range: req.headers.range ?? null,
      status: 0,
      bytes: 0,
      t: Date.now(),
    };
    log.push(entry);
    if (wait > 0) await new Promise((r) => setTimeout(r, wait));
    let file = null;
    if (root) {
      const p = resolve(root, `.${path === "/" ? "/index.html" : path}`);
      file = p.startsWith(resolve(root) + sep) ? p : null;
    } else if (path.startsWith("/files/")) file = files[path.slice(7)] ?? null;
    else if (path === "/" || path === "/index.html") file = join(dist, "index.html");
    else if (path === "/osplat-viewer.js") file = join(dist, "osplat-viewer.js");
    else if (path === "/embed.html") file = join(WEB, "test/embed.html");
    let size;
    try {
      size = file && statSync(file).isFile() ? statSync(file).size : -1;
    } catch {
      size = -1;
    }
    const send = (status, headers, body) => {
      entry.status = status;
      entry.bytes = body ? body.length : 0;
      res.writeHead(status, {
        "Access-Control-Allow-Origin": "*",
        "Cache-Control": "no-store",
        ...headers,
      });
      res.end(req.method === "HEAD" ? undefined : body);
    };
    if (size < 0) return send(404, { "Content-Type": "text/plain" }, Buffer.from("not found\n"));
    const type = TYPES[extname(file)] ?? "application/octet-stream";
    const all = readFileSync(file);
    const range = req.headers.range;
    const m = range && /^bytes=(\d+)-(\d*)$/.exec(range);
    if (!m || mode === "norange")
      return send(200, { "Content-Type": type, "Accept-Ranges": "none" }, all);
    const start = Number(m[1]);
    const end = Math.min(m[2] === "" ? size - 1 : Number(m[2]), size - 1);
    if (start >= size || end < start) {
      return send(416, { "Content-Range": `bytes */${size}` }, Buffer.alloc(0));
    }
    const body = all.subarray(start, end + 1);
    const headers = {
      "Content-Type": type,
      "Content-Range": `bytes ${start}-${end}/${size}`,
      "Accept-Ranges": "bytes",
    };
    if (mode === "close") {
      entry.status = 206;
      entry.bytes = body.length >> 1;
      res.writeHead(206, {
        ...headers,
        "Access-Control-Allow-Origin": "*",
        "Content-Length": String(body.length),
      });
      res.write(body.subarray(0, body.length >> 1), () => res.destroy());
      return;
    }
    send(206, headers, body);
  });
  return new Promise((resolve) => {
    server.listen(port, "127.0.0.1", () => {
      const url = `http://127.0.0.1:${server.address().port}`;
      resolve({
        url,
        log,
        setDelay: (ms) => (delay = ms),
        close: () => new Promise((r) => server.close(r)),
      });
    });
  });
}

if (process.argv[1] && process.argv[1].endsWith("server.mjs")) {
  const args = process.argv.slice(2);
  const files = {};
  let port = 8000;
  let delayMs = 0;
  for (let i = 0; i < args.length; i++) {
    if (args[i] === "--port") port = Number(args[++i]);
    else if (args[i] === "--delay") delayMs = Number(args[++i]);
    else {
      const [name, p] = args[i].split("=");
      files[name] = p;
    }
  }
  const s = await startNodeServer({ files, port, delayMs });
  for (const name of Object.keys(files)) console.log(`${s.url}/?file=/files/${name}`);
}
