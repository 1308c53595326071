// The servers the browser tests talk to:
// - `startOctaplay`: the real `octaplay serve FILE... --port 0` (the binary
//   cargo built, OSPLAT_OCTAPLAY), at the URL it prints;
// - `startDelayProxy`: a delaying HTTP proxy in front of any server (every
//   request waits `delayMs`, then is forwarded as it is, Range and If-Range
//   included; the answer comes back as the server sent it), which logs each
//   request (path, Range, status, body bytes);
// - `startServer`: both of the above for `files`, and the Node Range server
//   of server.mjs for the routes that misbehave on purpose (/norange/,
//   /close/), which `octaplay serve` never does.
import { spawn } from "node:child_process";
import { request, createServer } from "node:http";
import { startNodeServer } from "./server.mjs";

/**
 * Run `octaplay serve ...files --port 0 ...extra`; resolves to
 * { url: origin, printed: [the URLs it printed], close } once it printed a URL.
 */
export async function startOctaplay(octaplay, files, extra = []) {
  const child = spawn(octaplay, ["serve", ...files, "--port", "0", ...extra], {
    stdio: ["ignore", "pipe", "pipe"],
  });
  let out = "";
  let err = "";
  child.stderr.on("data", (d) => (err += d));
  const printed = await new Promise((resolve, reject) => {
    const t = setTimeout(
      () => reject(new Error(`octaplay serve printed no URL within 30 s; stderr: ${err}`)),
      30000,
    );
    child.stdout.on("data", (d) => {
      out += d;
      const lines = out.split("\n");
      const urls = lines.slice(0, -1).filter((l) => /^http:\/\//.test(l));
      if (urls.length >= files.length) {
        clearTimeout(t);
        resolve(urls);
      }
    });
    child.on("exit", (c) => {
      clearTimeout(t);
      reject(new Error(`octaplay serve exited with ${c}; stderr: ${err}`));
    });
  });
  child.removeAllListeners("exit");
  return {
    url: new URL(printed[0]).origin,
    printed,
    stderr: () => err,
    close: () =>
      new Promise((r) => {
        if (child.exitCode !== null) return r();
        child.once("exit", () => r());
        child.kill("SIGTERM");
      }),
  };
}

/** A proxy on 127.0.0.1 that delays every request by `delayMs` and forwards it to `target` (an origin). */
export function startDelayProxy(target, delayMs) {
  const t = new URL(target);
  const log = [];
  const server = createServer((req, res) => {
    const entry = {
      path: req.url.split("?")[0],
      range: req.headers.range ?? null,
      status: 0,
      bytes: 0,
      t: Date.now(),
    };
    log.push(entry);
    setTimeout(() => {
      const headers = { ...req.headers, host: t.host };
      const up = request(
        { host: t.hostname, port: t.port, method: req.method, path: req.url, headers },
        (ur) => {
          entry.status = ur.statusCode;
          res.writeHead(ur.statusCode, ur.headers);
          ur.on("data", (d) => (entry.bytes += d.length));
          ur.pipe(res);
          ur.on("error", () => res.destroy());
        },
      );
      up.on("error", (e) => {
        entry.status = 502;
        res.writeHead(502, { "Content-Type": "text/plain" });
        res.end(`proxy: ${e.message}\n`);
      });
      req.pipe(up);
    }, delayMs);
  });
  return new Promise((resolve) => {
    server.listen(0, "127.0.0.1", () => {
      resolve({
        url: `http://127.0.0.1:${server.address().port}`,
        log,
        close: () =>
          new Promise((r) => {
            server.closeAllConnections();
            server.close(r);
          }),
      });
    });
  });
}

/**
 * `octaplay serve` for `files` (name → path; each served at /files/NAME, so a
 * name must be its path's file name) and the Node server for the misbehaving
 * routes. Resolves to { url (octaplay), nodeUrl, printed, delayed(ms), close }.
 */
export async function startServer({ files, octaplay }) {
  for (const [name, path] of Object.entries(files)) {
    if (!path.endsWith(`/${name}`)) throw new Error(`${path} is served as ${name}: rename it`);
  }
  const node = await startNodeServer({ files });
  const real = await startOctaplay(octaplay, Object.values(files));
  const proxies = [];
  return {
    url: real.url,
    nodeUrl: node.url,
    printed: real.printed,
    /** A delaying proxy in front of `octaplay serve` (closed with the rest). */
    delayed: async (ms) => {
      const p = await startDelayProxy(real.url, ms);
      proxies.push(p);
      return p;
    },
    close: async () => {
      for (const p of proxies) await p.close();
      await real.close();
      await node.close();
    },
  };
}
