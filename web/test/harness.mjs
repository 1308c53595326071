// The server the browser tests talk to. By default the Node Range server in
// server.mjs (in this process, with switchable delays and misbehaving
// routes). OSPLAT_WEB_SERVER switches the well-behaved routes to another
// server command, e.g. `octaplay serve`: a command line whose words `{files}`
// and `{port}` are replaced by the files to serve and a free port, which
// must serve the page at / and each file at /files/NAME (the misbehaving
// routes, /norange/, /close/ and /delay/, stay on the Node server).
import { spawn } from "node:child_process";
import { createServer } from "node:net";
import { startNodeServer } from "./server.mjs";

async function freePort() {
  return new Promise((resolve) => {
    const s = createServer().listen(0, "127.0.0.1", () => {
      const p = s.address().port;
      s.close(() => resolve(p));
    });
  });
}

/** Start the server for `files` (name → path). Resolves to { url, log, setDelay, close }. */
export async function startServer({ files, delayMs = 0 }) {
  const node = await startNodeServer({ files, delayMs });
  const cmd = process.env.OSPLAT_WEB_SERVER;
  if (!cmd) return { ...node, nodeUrl: node.url };
  const port = await freePort();
  const words = cmd
    .split(/\s+/)
    .filter(Boolean)
    .flatMap((w) => (w === "{files}" ? Object.values(files) : [w.replace("{port}", String(port))]));
  const child = spawn(words[0], words.slice(1), { stdio: ["ignore", "pipe", "inherit"] });
  await new Promise((resolve, reject) => {
    const t = setTimeout(() => reject(new Error(`${cmd}: printed no URL within 30 s`)), 30000);
    child.stdout.on("data", (d) => {
      if (/http:\/\//.test(String(d))) {
        clearTimeout(t);
        resolve();
      }
    });
    child.on("exit", (c) => reject(new Error(`${cmd} exited with ${c}`)));
  });
  return {
    ...node,
    nodeUrl: node.url,
    url: `http://127.0.0.1:${port}`,
    close: async () => {
      child.kill();
      await node.close();
    },
  };
}
