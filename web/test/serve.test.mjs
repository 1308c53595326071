// The page as a user gets it from the real server: `octaplay serve
// bunny.osplat --port 0` prints a URL, and exactly that URL opened in
// headless Chromium (WebGL2, SwiftShader) converges and shows the bunny,
// framed; `?file=` is resolved against the page's own URL (a relative
// `files/NAME`, `/files/NAME` and an absolute URL give the same picture);
// `octaplay export-web DIR` with the file copied beside the page, on a plain
// static host, gives the same picture as `octaplay serve`.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { copyFileSync, existsSync, mkdirSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { launch, open as openPage } from "./browser.mjs";
import { OUTPUT, bunny, octaplay } from "./env.mjs";
import { startOctaplay } from "./harness.mjs";
import { startNodeServer } from "./server.mjs";

const SIZE = 384;
const out = join(OUTPUT, "serve");
let browser;
let served;

before(async () => {
  mkdirSync(out, { recursive: true });
  served = await startOctaplay(octaplay(), [bunny()]);
  browser = await launch("webgl2");
});

after(async () => {
  await browser?.close();
  await served?.close();
});

/** Open `url` in a SIZE² page until data-state settles: { page, state, logs }. */
const open = (url) => openPage(browser, url, SIZE);

/** The viewer's frame: RGBA pixels, the share of non-background pixels and the rows/columns they span. */
async function picture(page) {
  const r = await page.evaluate(async () => {
    const v = window.osplatViewer;
    const px = await v.readPixels();
    const w = v.canvas.width;
    const hgt = v.canvas.height;
    let fg = 0;
    let x0 = w;
    let x1 = -1;
    let y0 = hgt;
    let y1 = -1;
    for (let i = 0; i < w * hgt; i++) {
      if (px[4 * i] < 250 || px[4 * i + 1] < 250 || px[4 * i + 2] < 250) {
        fg++;
        const x = i % w;
        const y = Math.floor(i / w);
        x0 = Math.min(x0, x);
        x1 = Math.max(x1, x);
        y0 = Math.min(y0, y);
        y1 = Math.max(y1, y);
      }
    }
    let s = "";
    for (let i = 0; i < px.length; i += 8192) s += String.fromCharCode(...px.subarray(i, i + 8192));
    return {
      b64: btoa(s),
      w,
      h: hgt,
      fg: fg / (w * hgt),
      spanX: (x1 - x0 + 1) / w,
      spanY: (y1 - y0 + 1) / hgt,
      renderer: v.rendererInfo.kind,
      url: v.url,
    };
  });
  return { ...r, px: Buffer.from(r.b64, "base64") };
}

function psnr(a, b) {
  assert.equal(a.length, b.length);
  let se = 0;
  let differ = 0;
  for (let i = 0; i < a.length; i += 4) {
    let d = 0;
    for (let k = 0; k < 3; k++) {
      const e = a[i + k] - b[i + k];
      se += e * e;
      d += Math.abs(e);
    }
    if (d) differ++;
  }
  const mse = se / ((a.length / 4) * 3);
  return { db: mse === 0 ? Infinity : 10 * Math.log10((255 * 255) / mse), differ };
}

test("octaplay serve bunny.osplat --port 0: the printed URL, opened as it is, converges and shows the bunny framed", async () => {
  assert.equal(served.printed.length, 1, served.printed.join("\n"));
  const url = served.printed[0];
  assert.match(url, /^http:\/\/127\.0\.0\.1:\d+\/\?file=\/files\/bunny\.osplat$/);
  assert.notEqual(new URL(url).port, "0", "the URL names the real port");
  const { page, state, logs } = await open(url);
  assert.equal(state, "converged", logs.join("\n"));
  const p = await picture(page);
  assert.equal(p.renderer, "webgl2", "without WebGPU flags the page falls back to WebGL2");
  assert.equal(p.url, `${served.url}/files/bunny.osplat`);
  assert.ok(p.fg > 0.05, `the bunny covers ${p.fg} of the frame`);
  // Framed: the default view fits the projected box, so the bunny spans most of one axis.
  assert.ok(Math.max(p.spanX, p.spanY) > 0.7, `spans ${p.spanX} x ${p.spanY} of the frame`);
  await page.screenshot({ path: join(out, "serve_bunny.png") });
  await page.close();
});

test("?file= resolves against the page's URL, and export-web + a static host give octaplay serve's picture", async () => {
  const q = "&renderer=webgl2&budget=10000";
  const forms = [
    `${served.url}/?file=/files/bunny.osplat${q}`,
    `${served.url}/?file=files/bunny.osplat${q}`,
    `${served.url}/index.html?file=files/bunny.osplat${q}`,
    `${served.url}/?file=${encodeURIComponent(`${served.url}/files/bunny.osplat`)}${q}`,
  ];
  const pics = [];
  for (const u of forms) {
    const { page, state, logs } = await open(u);
    assert.equal(state, "converged", `${u}: ${logs.join("\n")}`);
    const p = await picture(page);
    assert.equal(p.url, `${served.url}/files/bunny.osplat`, u);
    assert.ok(p.fg > 0.05, `${u}: ${p.fg}`);
    pics.push(p);
    await page.close();
  }
  for (let k = 1; k < pics.length; k++) {
    const r = psnr(pics[0].px, pics[k].px);
    assert.equal(r.differ, 0, `${forms[k]}: ${r.differ} pixels differ from ${forms[0]}`);
  }
  // export-web DIR, the file copied beside the page, a static host with Range.
  const dir = mkdtempSync(join(tmpdir(), "osplat-export-"));
  try {
    execFileSync(octaplay(), ["export-web", dir], { stdio: ["ignore", "ignore", "ignore"] });
    assert.ok(existsSync(join(dir, "index.html")), "export-web wrote index.html");
    copyFileSync(bunny(), join(dir, "bunny.osplat"));
    const host = await startNodeServer({ root: dir });
    try {
      const { page, state, logs } = await open(`${host.url}/index.html?file=bunny.osplat${q}`);
      assert.equal(state, "converged", logs.join("\n"));
      const p = await picture(page);
      assert.equal(p.url, `${host.url}/bunny.osplat`);
      const r = psnr(pics[0].px, p.px);
      assert.ok(r.db >= 50, `export-web vs serve: PSNR ${r.db.toFixed(1)} dB, ${r.differ} differ`);
      const fileReqs = host.log.filter((e) => e.path === "/bunny.osplat");
      assert.ok(
        fileReqs.length > 0 && fileReqs.every((e) => e.status === 206),
        JSON.stringify(fileReqs),
      );
      await page.close();
    } finally {
      await host.close();
    }
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
});
