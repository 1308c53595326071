// The page in Debian's headless Chromium (playwright-core), WebGPU and
// WebGL2 in separate launches (SwiftShader both): the bunny at fixed world
// cameras against `octaplay --png` of the same camera (PSNR >= 35 dB), the
// adapter asserted real; streaming with a delay per request (every frame a
// hole-free cut of the tree, the first frame from the first response);
// hostile files and servers (truncated, a bad node checksum, a node table
// that lies, a 404, a server that ignores Range, one that closes mid-body).
// The page and the files come from the real `octaplay serve` (OSPLAT_OCTAPLAY),
// the streaming test through a delaying proxy in front of it; only the
// misbehaving servers (Range ignored, closed mid-body) are the Node server's.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { OUTPUT, REPO, bigTable, bunny, octaplay } from "./env.mjs";
import { startServer } from "./harness.mjs";
import { bunnyCameras, cameraFlags, launch, open as openPage } from "./browser.mjs";
import {
  parsePrefix,
  prefixNeeded,
  xxh3,
  frustumPlanes,
  aabbInFrustum,
} from "../.test-build/lib.mjs";

const SIZE = 512;
/** Splat budget of every rendered view: SwiftShader draws about 10 k splats a second. */
const BUDGET = 10000;
const out = join(OUTPUT, "browser");
let server;
let h;
let cams;
let vectorCam;
const COLORS = ["rgb", "intensity", "classification", "elevation", "normal", "none"];
const figures = {};

const csv = (v) => v.map((x) => String(x)).join(",");

before(async () => {
  mkdirSync(out, { recursive: true });
  const file = bunny();
  const bytes = new Uint8Array(readFileSync(file));
  h = parsePrefix(bytes.subarray(0, prefixNeeded(bytes.subarray(0, 65536))));
  cams = bunnyCameras(h);
  const files = { "bunny.osplat": file };
  cams.forEach((cam, k) => {
    const flags = cameraFlags(cam, SIZE, BUDGET);
    const png = join(out, `native${k}.png`);
    execFileSync(octaplay(), [file, "--png", png, ...flags], {
      stdio: ["ignore", "ignore", "inherit"],
    });
    const sel = join(out, `native${k}.json`);
    execFileSync(octaplay(), [file, "--dump-selection", sel, ...flags], {
      stdio: ["ignore", "ignore", "inherit"],
    });
    cam.native = JSON.parse(readFileSync(sel, "utf8")).selection;
    files[`native${k}.png`] = png;
  });
  // The format's test vector carries rgba8, intensity and classification: each colour mode against native.
  const vector = join(REPO, "format/tests/data/vector.osplat");
  files["vector.osplat"] = vector;
  const vb = new Uint8Array(readFileSync(vector));
  const vh = parsePrefix(vb);
  const vc = [0, 1, 2].map((a) => (vh.boundsMin[a] + vh.boundsMax[a]) / 2 + vh.origin[a]);
  vectorCam = { eye: [vc[0] + 0.3, vc[1] - 0.6, vc[2] + 0.9], target: vc, up: [0, 0, 1], fov: 45 };
  for (const color of COLORS) {
    const png = join(out, `vector_${color}.png`);
    execFileSync(
      octaplay(),
      [
        vector,
        "--png",
        png,
        "--size",
        `${SIZE}x${SIZE}`,
        "--eye",
        csv(vectorCam.eye),
        "--target",
        csv(vectorCam.target),
        "--up",
        csv(vectorCam.up),
        "--fov",
        String(vectorCam.fov),
        "--color",
        color,
      ],
      { stdio: ["ignore", "ignore", "inherit"] },
    );
    files[`vector_${color}.png`] = png;
  }
  // Hostile files, from the bunny.
  const drawn = cams[0].native.draw.filter((i) => i !== 0);
  assert.ok(drawn.length >= 2, `camera 0 draws ${cams[0].native.draw}`);
  const victim = drawn[drawn.length - 1];
  figures.victim = victim;
  const bad = bytes.slice();
  const vn = h.nodes[victim];
  bad[vn.dataOffset + (vn.blockBytes >> 1)] ^= 0x40;
  writeFileSync(join(out, "badnode.osplat"), bad);
  files["badnode.osplat"] = join(out, "badnode.osplat");
  // Truncated just after the prefix's nodes: the drawn nodes beyond it are missing.
  const cut = h.nodes[Math.min(...drawn)].dataOffset + 100;
  writeFileSync(join(out, "truncated.osplat"), bytes.subarray(0, cut));
  files["truncated.osplat"] = join(out, "truncated.osplat");
  // A node table that lies, with every checksum made to match: node 1 claims to start one splat late.
  files["liar.osplat"] = join(out, "liar.osplat");
  writeFileSync(
    files["liar.osplat"],
    lie(bytes, (v, table) =>
      v.setBigUint64(table + 96 + 64, v.getBigUint64(table + 96 + 64, true) + 1n, true),
    ),
  );
  // A node table whose checksum field for a drawn node lies (consistent tables, wrong node hash).
  files["liarsum.osplat"] = join(out, "liarsum.osplat");
  writeFileSync(
    files["liarsum.osplat"],
    lie(bytes, (v, table) => v.setBigUint64(table + 96 * victim + 80, 12345n, true)),
  );
  files["bigtable.osplat"] = bigTable();
  server = await startServer({ files, octaplay: octaplay() });
});

/** `bytes` with the node table changed by `edit`, then its section checksum and the header checksum recomputed. */
function lie(bytes, edit) {
  const b = bytes.slice();
  const v = new DataView(b.buffer);
  const count = v.getUint32(20, true);
  let entry = -1;
  for (let i = 0; i < count; i++) if (v.getUint32(128 + 32 * i, true) === 1) entry = 128 + 32 * i;
  const table = Number(v.getBigUint64(entry + 8, true));
  const len = Number(v.getBigUint64(entry + 16, true));
  edit(v, table);
  v.setBigUint64(entry + 24, xxh3(b.subarray(table, table + len)), true);
  const head = b.slice(0, 128 + 32 * count);
  head.fill(0, 120, 128);
  v.setBigUint64(120, xxh3(head), true);
  return b;
}

after(async () => {
  await server?.close();
  writeFileSync(join(out, "figures.json"), JSON.stringify(figures, null, 2));
  console.log("web figures:", JSON.stringify(figures));
});

function pageUrl(file, cam, kind, extra = "") {
  // WebGPU draws offscreen and copies in 2D: headless Chromium cannot present WebGPU to a canvas with these flags.
  const q =
    `file=${file}&renderer=${kind}&budget=${BUDGET}${kind === "webgpu" ? "&present=0" : ""}` +
    (cam ? `&eye=${csv(cam.eye)}&target=${csv(cam.target)}&up=${csv(cam.up)}&fov=${cam.fov}` : "");
  // Misbehaving routes are the Node server's (a cross-origin file: the page is octaplay serve's).
  if (/^\/(norange|close)\//.test(file)) {
    return `${server.url}/?${q.replace(`file=${file}`, `file=${server.nodeUrl}${file}`)}${extra}`;
  }
  return `${server.url}/?${q}${extra}`;
}

const open = (browser, url) => openPage(browser, url, SIZE);

/** PSNR of the viewer's offscreen frame against a PNG on the server, and the share of non-background pixels. */
async function compare(page, png) {
  return page.evaluate(async (png) => {
    const v = window.osplatViewer;
    const px = await v.readPixels();
    const blob = await (await fetch(png)).blob();
    const bmp = await createImageBitmap(blob, {
      colorSpaceConversion: "none",
      premultiplyAlpha: "none",
    });
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const g = c.getContext("2d");
    g.drawImage(bmp, 0, 0);
    const ref = g.getImageData(0, 0, bmp.width, bmp.height).data;
    if (ref.length !== px.length) return { error: `sizes ${ref.length} vs ${px.length}` };
    let se = 0;
    let fg = 0;
    let fgRef = 0;
    let differ = 0;
    for (let i = 0; i < px.length; i += 4) {
      let d2 = 0;
      for (let k = 0; k < 3; k++) {
        const d = px[i + k] - ref[i + k];
        se += d * d;
        d2 += Math.abs(d);
      }
      if (d2 > 0) differ++;
      if (px[i] < 250 || px[i + 1] < 250 || px[i + 2] < 250) fg++;
      if (ref[i] < 250 || ref[i + 1] < 250 || ref[i + 2] < 250) fgRef++;
    }
    const mse = se / ((px.length / 4) * 3);
    const psnr = mse === 0 ? Infinity : 10 * Math.log10((255 * 255) / mse);
    return {
      psnr,
      fg: fg / (px.length / 4),
      fgRef: fgRef / (px.length / 4),
      differ,
      stats: { ...v.stats },
      draw: v.selection.draw,
    };
  }, png);
}

for (const kind of ["webgpu", "webgl2"]) {
  test(`${kind}: the bunny at fixed world cameras matches octaplay --png (PSNR >= 35 dB)`, async () => {
    const browser = await launch(kind);
    try {
      for (let k = 0; k < cams.length; k++) {
        const t0 = Date.now();
        const { page, state, logs } = await open(
          browser,
          pageUrl("/files/bunny.osplat", cams[k], kind),
        );
        assert.equal(state, "converged", `camera ${k}: ${logs.join("\n")}`);
        const info = await page.evaluate(() => window.osplatViewer.rendererInfo);
        // A real adapter: the backend asked for, with a named device.
        assert.equal(info.kind, kind);
        assert.ok(info.vendor.length > 0, JSON.stringify(info));
        if (kind === "webgpu") assert.ok(info.architecture.length > 0, JSON.stringify(info));
        else assert.match(info.description, /\w/);
        const r = await compare(page, `${server.url}/files/native${k}.png`);
        assert.ok(!r.error, r.error);
        assert.deepEqual(
          r.draw,
          cams[k].native.draw,
          `camera ${k}: the nodes drawn are the native's`,
        );
        assert.ok(r.stats.drawnSplats <= BUDGET, `${r.stats.drawnSplats} splats drawn`);
        assert.ok(r.fgRef > 0.05, `camera ${k}: the native image shows the bunny (${r.fgRef})`);
        assert.ok(r.fg > 0.05, `camera ${k}: the web image shows the bunny (${r.fg})`);
        assert.ok(
          r.psnr >= 35,
          `camera ${k} ${kind}: PSNR ${r.psnr.toFixed(2)} dB (${r.differ} pixels differ)`,
        );
        figures[`${kind}_camera${k}`] = {
          adapter: info,
          psnr_db: Number(r.psnr.toFixed(2)),
          pixels_differing: r.differ,
          first_frame_ms: Math.round(r.stats.firstFrameMs),
          first_frame_bytes: r.stats.firstFrameBytes,
          first_frame_responses: r.stats.firstFrameResponses,
          bytes_fetched: r.stats.bytesFetched,
          requests: r.stats.requests,
          converged_s: (Date.now() - t0) / 1000,
          file_bytes: h.fileLength,
        };
        if (kind === "webgl2" && k === 1) {
          await page.screenshot({ path: join(out, "web_bunny.png") });
        }
        await page.close();
      }
      // Every colour mode over the attributes of the format's test vector.
      for (const color of COLORS) {
        const { page, state } = await open(
          browser,
          pageUrl("/files/vector.osplat", vectorCam, kind, `&color=${color}`),
        );
        assert.equal(state, "converged", color);
        const r = await compare(page, `${server.url}/files/vector_${color}.png`);
        assert.ok(r.fgRef > 0.01 && r.fg > 0.01, `${color}: ${JSON.stringify(r)}`);
        assert.ok(r.psnr >= 35, `${kind} --color ${color}: PSNR ${r.psnr.toFixed(2)} dB`);
        figures[`${kind}_vector_${color}_psnr_db`] = Number(r.psnr.toFixed(2));
        await page.close();
      }
    } finally {
      await browser.close();
    }
  });
}

/** Whether the draw list is a cut of the visible tree: no node with an ancestor, every refined parent's visible children all drawn or refined. */
function checkCut(draw, viewProj) {
  const parent = new Int32Array(h.nodes.length).fill(-1);
  h.nodes.forEach((n, i) => {
    for (let c = n.firstChild; c < n.firstChild + n.childCount; c++) parent[c] = i;
  });
  const drawn = new Set(draw);
  const covered = new Set();
  for (const i of draw) {
    for (let p = parent[i]; p >= 0; p = parent[p]) {
      if (drawn.has(p)) return `node ${i} drawn with its ancestor ${p}`;
      covered.add(p);
    }
  }
  const planes = frustumPlanes(viewProj);
  for (const p of covered) {
    const n = h.nodes[p];
    for (let c = n.firstChild; c < n.firstChild + n.childCount; c++) {
      const cn = h.nodes[c];
      if (!aabbInFrustum(planes, cn.boundsMin, cn.boundsMax)) continue;
      if (!drawn.has(c) && !covered.has(c))
        return `node ${p} is refined but its visible child ${c} is not drawn: a hole`;
    }
  }
  return null;
}

/** A frame's foreground (not the white background) as a bit mask, packed and base64-encoded in the page. */
function unpack(b64) {
  const bits = Buffer.from(b64, "base64");
  const m = new Uint8Array(SIZE * SIZE);
  for (let i = 0; i < m.length; i++) m[i] = (bits[i >> 3] >> (i & 7)) & 1;
  return m;
}

/** `m` eroded by a (2r+1)² square: set where every pixel within r is set. */
function erode(m, r) {
  const rows = new Uint8Array(m.length);
  for (let y = 0; y < SIZE; y++)
    for (let x = 0; x < SIZE; x++) {
      let all = 1;
      for (let d = -r; d <= r && all; d++) {
        const xx = x + d;
        all = xx >= 0 && xx < SIZE && m[y * SIZE + xx] ? 1 : 0;
      }
      rows[y * SIZE + x] = all;
    }
  const out = new Uint8Array(m.length);
  for (let y = 0; y < SIZE; y++)
    for (let x = 0; x < SIZE; x++) {
      let all = 1;
      for (let d = -r; d <= r && all; d++) {
        const yy = y + d;
        all = yy >= 0 && yy < SIZE && rows[yy * SIZE + x] ? 1 : 0;
      }
      out[y * SIZE + x] = all;
    }
  return out;
}

/**
 * Pixels of a hole where a parent was drawn: covered well inside (2 px from
 * any edge) the previous frame's picture and in the converged picture, but
 * background in this frame. (The converged picture's own gaps are the
 * native's, checked against it elsewhere; a child drawn before its siblings
 * are resident would show here as the siblings' area gone.)
 */
function holePixels(prev, cur, last) {
  const inner = erode(prev, 2);
  let holes = 0;
  let area = 0;
  for (let i = 0; i < cur.length; i++) {
    if (!inner[i] || !last[i]) continue;
    area++;
    if (!cur[i]) holes++;
  }
  return { holes, area };
}

test("webgl2: streaming from octaplay serve with 150 ms per request: the first frame from the first response, within the prefix, no frame with a hole where a parent was drawn", async () => {
  const DELAY = 150;
  const proxy = await server.delayed(DELAY);
  const browser = await launch("webgl2");
  try {
    const page = await browser.newPage({
      viewport: { width: SIZE, height: SIZE },
      deviceScaleFactor: 1,
    });
    await page.addInitScript(() => {
      window.__frames = [];
      const poll = setInterval(() => {
        const v = window.osplatViewer;
        if (!v) return;
        clearInterval(poll);
        // The WebGL2 canvas keeps its drawing buffer: read each frame as it is drawn.
        const o = new OffscreenCanvas(v.canvas.width, v.canvas.height);
        const g = o.getContext("2d", { willReadFrequently: true });
        v.addEventListener("frame", (e) => {
          g.clearRect(0, 0, o.width, o.height);
          g.drawImage(v.canvas, 0, 0);
          const px = g.getImageData(0, 0, o.width, o.height).data;
          const bits = new Uint8Array(Math.ceil(px.length / 32));
          for (let i = 0; i < px.length / 4; i++) {
            const fg = px[4 * i] < 250 || px[4 * i + 1] < 250 || px[4 * i + 2] < 250;
            if (fg) bits[i >> 3] |= 1 << (i & 7);
          }
          let s = "";
          for (let i = 0; i < bits.length; i += 8192)
            s += String.fromCharCode(...bits.subarray(i, i + 8192));
          window.__frames.push({ ...e.detail, mask: btoa(s), w: o.width });
        });
      }, 1);
    });
    await page.goto(
      pageUrl("/files/bunny.osplat", cams[1], "webgl2").replace(server.url, proxy.url),
    );
    await page.waitForFunction(
      () => ["converged", "error"].includes(document.documentElement.dataset.state),
      null,
      {
        timeout: 240000,
      },
    );
    const { state, frames, stats } = await page.evaluate(() => ({
      state: document.documentElement.dataset.state,
      frames: window.__frames,
      stats: window.osplatViewer.stats,
    }));
    assert.equal(state, "converged");
    assert.ok(frames.length >= 2, `${frames.length} frames`);
    for (const [k, f] of frames.entries()) {
      const bad = checkCut(f.draw, f.viewProj);
      assert.equal(bad, null, `frame ${k} (${f.draw}): ${bad}`);
    }
    const reqs = proxy.log.filter((e) => e.path.endsWith("bunny.osplat"));
    assert.ok(
      reqs.every((e) => e.status === 206 && /^bytes=\d+-\d+$/.test(e.range)),
      JSON.stringify(reqs),
    );
    // The first request is the prefix; the first frame was drawn from it alone.
    assert.equal(reqs[0].range, "bytes=0-262143");
    assert.equal(stats.firstFrameResponses, 1, "the first frame comes from the first response");
    assert.ok(
      stats.firstFrameBytes <= reqs[0].bytes && reqs[0].bytes <= 262144,
      `${stats.firstFrameBytes} bytes for the first frame, a prefix of ${reqs[0].bytes}`,
    );
    assert.ok(frames[0].draw.length > 0, "the first frame draws");
    assert.ok(frames[0].bytesFetched <= reqs[0].bytes, `${frames[0].bytesFetched} bytes`);
    // The page took at least one delayed round trip before its first frame: the delay was real.
    assert.ok(stats.firstFrameMs >= DELAY, `first frame after ${stats.firstFrameMs} ms`);
    assert.deepEqual(frames.at(-1).draw, cams[1].native.draw);
    // In pixels: nothing a parent drew disappears while its children stream in.
    assert.ok(frames.every((f) => f.w === SIZE));
    const masks = frames.map((f) => unpack(f.mask));
    const last = masks.at(-1);
    const fg0 = masks[0].reduce((a, b) => a + b, 0);
    assert.ok(fg0 > 0.05 * SIZE * SIZE, `the first frame shows the bunny (${fg0} pixels)`);
    const holes = [];
    for (let k = 1; k < masks.length; k++) {
      const { holes: n, area } = holePixels(masks[k - 1], masks[k], last);
      holes.push(n);
      assert.ok(
        n <= 0.002 * area,
        `frame ${k}: ${n} of ${area} pixels a parent drew are background`,
      );
    }
    // The check sees a hole: the last frame with a 24-pixel square cleared in the bunny's middle.
    const cut = last.slice();
    let cleared = 0;
    const [cx, cy] = centroid(last);
    for (let y = cy - 12; y < cy + 12; y++)
      for (let x = cx - 12; x < cx + 12; x++)
        if (cut[y * SIZE + x]) ((cut[y * SIZE + x] = 0), cleared++);
    assert.ok(cleared > 300, `${cleared} pixels cleared`);
    const seen = holePixels(last, cut, last);
    assert.ok(seen.holes > 0.002 * seen.area, `a cleared square: ${seen.holes} of ${seen.area}`);
    // Adjacent nodes come coalesced: some request spans whole blocks of two or more nodes.
    const spans = reqs.slice(1).map((e) => {
      const [a, b] = e.range.slice(6).split("-").map(Number);
      return h.nodes.filter((n) => n.dataOffset >= a && n.dataOffset + n.blockBytes <= b + 1)
        .length;
    });
    assert.ok(Math.max(...spans) >= 2, `nodes per request: ${spans}`);
    assert.ok(
      reqs.every((e) => e.bytes <= 4 << 20),
      "requests stay within 4 MiB",
    );
    // No cross-origin isolation (no COOP/COEP from octaplay serve), so no SharedArrayBuffer either.
    assert.equal(await page.evaluate(() => window.crossOriginIsolated), false);
    figures.streaming = {
      server: "octaplay serve + delay proxy",
      delay_ms: DELAY,
      frames: frames.length,
      hole_pixels_per_frame: holes,
      requests: reqs.length,
      bytes_per_request: reqs.map((e) => e.bytes),
      nodes_per_request: spans,
      first_frame_bytes: stats.firstFrameBytes,
      first_frame_ms: Math.round(stats.firstFrameMs),
    };
    await page.close();
  } finally {
    await browser.close();
  }
});

test("webgl2: a node table longer than the first request: the second request reads the rest of the tables and the root, the first frame from those 2 responses", async () => {
  const DELAY = 100;
  const proxy = await server.delayed(DELAY);
  const bytes = new Uint8Array(readFileSync(bigTable()));
  const bh = parsePrefix(bytes);
  const v = new DataView(bytes.buffer);
  const count = v.getUint32(20, true);
  let tablesEnd = 0;
  for (let i = 0; i < count; i++) {
    const o = 128 + 32 * i;
    if (v.getUint32(o, true) === 2) continue; // node data
    tablesEnd = Math.max(
      tablesEnd,
      Number(v.getBigUint64(o + 8, true) + v.getBigUint64(o + 16, true)),
    );
  }
  const root = bh.nodes[0];
  const rootEnd = root.dataOffset + root.blockBytes;
  assert.ok(tablesEnd > 262144, `the tables end at ${tablesEnd}: longer than the first request`);
  assert.ok(rootEnd > tablesEnd, `the root (${root.dataOffset}..${rootEnd}) lies after the tables`);
  const browser = await launch("webgl2");
  try {
    const { page, state, logs } = await open(
      browser,
      pageUrl("/files/bigtable.osplat", null, "webgl2").replace(server.url, proxy.url),
    );
    assert.equal(state, "converged", logs.join("\n"));
    const st = await page.evaluate(() => ({ ...window.osplatViewer.stats }));
    const reqs = proxy.log.filter((e) => e.path.endsWith("bigtable.osplat"));
    assert.ok(reqs.length >= 2, JSON.stringify(reqs));
    assert.equal(reqs[0].range, "bytes=0-262143");
    assert.equal(reqs[0].bytes, 262144);
    // One range for the rest of the tables and the whole root.
    assert.equal(reqs[1].range, `bytes=262144-${rootEnd - 1}`);
    assert.equal(reqs[1].bytes, rootEnd - 262144);
    assert.equal(st.firstFrameResponses, 2, "the first frame comes from 2 responses");
    assert.equal(st.firstFrameBytes, rootEnd, "the first frame's bytes: the tables and the root");
    assert.ok(st.firstFrameMs >= 2 * DELAY, `first frame after ${st.firstFrameMs} ms`);
    figures.big_table = {
      file_bytes: bytes.length,
      nodes: bh.nodes.length,
      tables_end: tablesEnd,
      root_end: rootEnd,
      first_frame_responses: st.firstFrameResponses,
      first_frame_bytes: st.firstFrameBytes,
      first_frame_ms: Math.round(st.firstFrameMs),
      requests: reqs.length,
      first_requests: reqs.slice(0, 3).map((e) => `${e.range} ${e.status} ${e.bytes}`),
    };
    await page.close();
  } finally {
    await browser.close();
  }
});

/** The centre of a mask's set pixels, rounded. */
function centroid(m) {
  let sx = 0;
  let sy = 0;
  let n = 0;
  for (let i = 0; i < m.length; i++)
    if (m[i]) {
      sx += i % SIZE;
      sy += Math.floor(i / SIZE);
      n++;
    }
  return [Math.round(sx / n), Math.round(sy / n)];
}

test("webgl2: hostile files and servers show a message and draw nothing garbage", async () => {
  const browser = await launch("webgl2");
  const text = (page) => page.evaluate(() => document.getElementById("osplat-errors").textContent);
  const cam = cams[0];
  try {
    // Fatal: nothing drawn, the page says why.
    const fatal = [
      ["/files/missing.osplat", /HTTP 404/],
      ["/norange/files/bunny.osplat", /ignores Range/],
      ["/files/liar.osplat", /node 1: first splat/],
      ["/close/files/bunny.osplat", /cannot (fetch|read)/],
      ["/files/truncated.osplat", /truncated/],
    ];
    for (const [file, re] of fatal) {
      const { page, state } = await open(browser, pageUrl(file, cam, "webgl2"));
      assert.equal(state, "error", file);
      assert.match(await text(page), re, file);
      const st = await page.evaluate(async () => {
        const v = window.osplatViewer;
        let fg = 0;
        if (v.renderer && v.header) {
          const px = await v.readPixels();
          for (let i = 0; i < px.length; i += 4)
            if (px[i] < 250 || px[i + 1] < 250 || px[i + 2] < 250) fg++;
        }
        return { ...v.stats, fg };
      });
      assert.equal(st.fg, 0, `${file}: nothing drawn once stopped`);
      if (file.startsWith("/norange"))
        assert.equal(st.bytesFetched, 0, "the whole file was not read");
      await page.close();
    }
    // A bad node (its data, or its table entry's checksum): skipped with a message, its parent drawn instead.
    for (const file of ["/files/badnode.osplat", "/files/liarsum.osplat"]) {
      const { page, state } = await open(browser, pageUrl(file, cam, "webgl2"));
      assert.equal(state, "converged", file);
      const msg = await text(page);
      assert.match(msg, new RegExp(`node ${figures.victim}\\b.*checksum mismatch`), file);
      const r = await compare(page, `${server.url}/files/native0.png`);
      assert.ok(
        !r.draw.some((i) => r.stats.damagedNodes > 0 && msg.includes(`node ${i} `)),
        `${file}: a damaged node drawn`,
      );
      assert.ok(r.stats.damagedNodes >= 1);
      assert.ok(
        r.fg > 0.05 && r.psnr >= 20,
        `${file}: the parents drawn instead (PSNR ${r.psnr.toFixed(1)}, fg ${r.fg})`,
      );
      figures[`hostile_${file.split("/").pop()}`] = {
        psnr_db: Number(r.psnr.toFixed(2)),
        damaged: r.stats.damagedNodes,
        draw: r.draw,
      };
      await page.close();
    }
  } finally {
    await browser.close();
  }
});
