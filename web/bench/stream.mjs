// Streaming benchmark of the web player through the real `octaplay serve` on
// loopback, in headless Chromium (WebGL2 on SwiftShader), per file:
// time to the first frame, bytes fetched for it (and the first request's),
// bytes and requests to converge, bytes per request; and the frame time at
// a fixed splat budget in SwiftShader (WebGL2 and WebGPU) against native
// lavapipe (`octaplay --png --frames`-free: the median of timed
// `octaplay --png` runs minus a 1-splat-budget run of the same file).
//
//   node bench/stream.mjs --octaplay PATH [--budget N] [--runs R] [--frame-file F] [FILE.osplat...]
//
// (With only --frame-file, only the frame time; player/tests/web_bench.rs's
// web_frame_time_bench runs it so and times the native renderer on lavapipe
// in the same run.)
//
// Requests go through a zero-delay logging proxy in front of octaplay serve
// (web/test/harness.mjs) to count bytes per request. Prints a JSON line per
// file and a Markdown table.
import { execFileSync } from "node:child_process";
import { existsSync, statSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";
import { startDelayProxy, startOctaplay } from "../test/harness.mjs";

const args = process.argv.slice(2);
let octaplay = null;
let budget = 10000;
let runs = 3;
let frameFile = null;
const files = [];
for (let i = 0; i < args.length; i++) {
  if (args[i] === "--octaplay") octaplay = args[++i];
  else if (args[i] === "--budget") budget = Number(args[++i]);
  else if (args[i] === "--runs") runs = Number(args[++i]);
  else if (args[i] === "--frame-file") frameFile = args[++i];
  else files.push(args[i]);
}
if (!octaplay || (files.length === 0 && !frameFile)) {
  console.error(
    "usage: node bench/stream.mjs --octaplay PATH [--budget N] [--runs R] [--frame-file F] [FILE.osplat...]",
  );
  process.exit(2);
}
const chromiumPath = [process.env.CHROMIUM, "/usr/lib/chromium/chromium", "/usr/bin/chromium"]
  .filter(Boolean)
  .find((p) => existsSync(p));
if (!chromiumPath) throw new Error("no Chromium: apt-get install -y chromium (or set CHROMIUM)");
const SIZE = 512;
const FLAGS = {
  webgpu: ["--enable-unsafe-webgpu"],
  webgl2: ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
};
const median = (v) => [...v].sort((a, b) => a - b)[Math.floor(v.length / 2)];

async function openPage(browser, url) {
  const page = await browser.newPage({
    viewport: { width: SIZE, height: SIZE },
    deviceScaleFactor: 1,
  });
  await page.goto(url);
  await page.waitForFunction(
    () => ["converged", "error"].includes(document.documentElement.dataset.state),
    null,
    { timeout: 600000 },
  );
  return page;
}

const rows = [];
const browser =
  files.length === 0
    ? null
    : await chromium.launch({
        executablePath: chromiumPath,
        headless: true,
        args: FLAGS.webgl2,
      });
for (const file of files) {
  const size = statSync(file).size;
  const served = await startOctaplay(octaplay, [file]);
  const samples = [];
  try {
    for (let r = 0; r < runs; r++) {
      const proxy = await startDelayProxy(served.url, 0);
      const path = new URL(served.printed[0]).searchParams.get("file");
      const t0 = Date.now();
      const page = await openPage(
        browser,
        `${proxy.url}/?file=${path}&renderer=webgl2&budget=${budget}`,
      );
      const wall = Date.now() - t0;
      const st = await page.evaluate(() => ({
        state: document.documentElement.dataset.state,
        messages: window.osplatViewer.messages,
        ...window.osplatViewer.stats,
      }));
      if (st.state !== "converged") throw new Error(`${file}: ${st.messages.join("; ")}`);
      const reqs = proxy.log.filter((e) => e.path === path);
      samples.push({
        first_frame_ms: st.firstFrameMs,
        first_frame_bytes: st.firstFrameBytes,
        first_frame_responses: st.firstFrameResponses,
        first_request_bytes: reqs[0].bytes,
        converge_bytes: st.bytesFetched,
        converge_ms: wall,
        requests: reqs.length,
        bytes_per_request_mean: Math.round(st.bytesFetched / reqs.length),
        bytes_per_request_max: Math.max(...reqs.map((e) => e.bytes)),
        nodes: st.nodes,
        drawn_nodes: st.drawnNodes,
        drawn_splats: st.drawnSplats,
      });
      await page.close();
      await proxy.close();
    }
  } finally {
    await served.close();
  }
  const m = {};
  for (const k of Object.keys(samples[0])) m[k] = median(samples.map((s) => s[k]));
  const row = { file, file_bytes: size, runs, budget, ...m };
  rows.push(row);
  console.log(JSON.stringify(row));
}
await browser?.close();

if (rows.length > 0) {
  console.log(
    "\n| file | file bytes | nodes | first frame (ms) | bytes for first frame | responses | bytes to converge | requests | bytes/request mean / max | converge (ms) |",
  );
  console.log("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
}
for (const r of rows) {
  console.log(
    `| ${r.file.split("/").pop()} | ${r.file_bytes} | ${r.nodes} | ${r.first_frame_ms.toFixed(0)} | ${r.first_frame_bytes} (${((100 * r.first_frame_bytes) / r.file_bytes).toFixed(3)} %) | ${r.first_frame_responses} | ${r.converge_bytes} | ${r.requests} | ${r.bytes_per_request_mean} / ${r.bytes_per_request_max} | ${r.converge_ms} |`,
  );
}

// Frame time at a fixed budget: browser (SwiftShader) against native lavapipe.
if (frameFile) {
  const frames = {};
  for (const kind of ["webgl2", "webgpu"]) {
    const b = await chromium.launch({
      executablePath: chromiumPath,
      headless: true,
      args: FLAGS[kind],
    });
    const served = await startOctaplay(octaplay, [frameFile]);
    try {
      const path = new URL(served.printed[0]).searchParams.get("file");
      const page = await openPage(
        b,
        `${served.url}/?file=${path}&renderer=${kind}&budget=${budget}${kind === "webgpu" ? "&present=0" : ""}`,
      );
      frames[kind] = await page.evaluate(async () => {
        const v = window.osplatViewer;
        await v.readPixels();
        const t = [];
        for (let i = 0; i < 5; i++) {
          const t0 = performance.now();
          await v.readPixels();
          t.push(performance.now() - t0);
        }
        t.sort((a, c) => a - c);
        return { ms: t[2], splats: v.stats.drawnSplats, info: v.rendererInfo };
      });
      await page.close();
    } finally {
      await served.close();
      await b.close();
    }
  }
  // Native: octaplay --png at the budget vs at a 1-splat budget (the root only), median of 3 each.
  const png = join(tmpdir(), `osplat-bench-${process.pid}.png`);
  const time = (bud) =>
    median(
      [0, 1, 2].map(() => {
        const t0 = process.hrtime.bigint();
        execFileSync(
          octaplay,
          [frameFile, "--png", png, "--size", `${SIZE}x${SIZE}`, "--budget", String(bud)],
          {
            stdio: "ignore",
          },
        );
        return Number(process.hrtime.bigint() - t0) / 1e6;
      }),
    );
  const full = time(budget);
  const base = time(1);
  frames.native = { png_ms: full, png_root_only_ms: base, frame_ms_est: full - base };
  console.log(JSON.stringify({ frame_time: frames, budget }));
  console.log(`\n| renderer | splats drawn | ms per frame (draw + readback, ${SIZE}²) |`);
  console.log("|---|---:|---:|");
  for (const kind of ["webgl2", "webgpu"])
    console.log(
      `| Chromium ${kind} (${frames[kind].info.description || frames[kind].info.architecture}) | ${frames[kind].splats} | ${frames[kind].ms.toFixed(1)} |`,
    );
  console.log(
    `| native lavapipe (octaplay --png, budget ${budget} minus budget 1) | ≤ ${budget} | ${frames.native.frame_ms_est.toFixed(1)} (whole run ${full.toFixed(0)} ms) |`,
  );
}
