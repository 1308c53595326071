// The page's behaviour in headless Chromium (WebGL2): the default view
// fills the frame (the projected box, not the sphere), the copy-view link
// reopens the same view, the keys and the mouse move the camera, LRU
// eviction keeps within the byte budget, and the ES module API and the
// <osplat-viewer> element both play a file in one page.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { OUTPUT, bunny, octaplay } from "./env.mjs";
import { startNodeServer } from "./server.mjs";
import { launch } from "./browser.mjs";

const SIZE = 384;
const out = join(OUTPUT, "page");
let server;
let browser;
const figures = {};

before(async () => {
  mkdirSync(out, { recursive: true });
  // The native home view (bounding sphere) at the same size, to compare the fill with.
  const png = join(out, "native_home.png");
  execFileSync(
    octaplay(),
    [bunny(), "--png", png, "--size", `${SIZE}x${SIZE}`, "--budget", "10000"],
    {
      stdio: ["ignore", "ignore", "inherit"],
    },
  );
  server = await startNodeServer({ files: { "bunny.osplat": bunny(), "native_home.png": png } });
  browser = await launch("webgl2");
});

after(async () => {
  await browser?.close();
  await server?.close();
  writeFileSync(join(out, "figures.json"), JSON.stringify(figures, null, 2));
  console.log("page figures:", JSON.stringify(figures));
});

async function open(url, size = SIZE) {
  const page = await browser.newPage({
    viewport: { width: size, height: size },
    deviceScaleFactor: 1,
  });
  await page.goto(url);
  await settled(page);
  return page;
}

async function settled(page, sel = "document.documentElement.dataset.state") {
  await page.waitForFunction(`["converged", "error"].includes(${sel})`, null, { timeout: 240000 });
  const state = await page.evaluate(sel);
  assert.equal(
    state,
    "converged",
    await page.evaluate(() => window.osplatViewer?.messages?.join("; ") ?? ""),
  );
}

/** The share of the frame's width and height that the non-background pixels span. */
const FILL = `(async (png) => {
  let px, w, h;
  if (png) {
    const bmp = await createImageBitmap(await (await fetch(png)).blob());
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const g = c.getContext("2d");
    g.drawImage(bmp, 0, 0);
    px = g.getImageData(0, 0, bmp.width, bmp.height).data;
    w = bmp.width; h = bmp.height;
  } else {
    px = await window.osplatViewer.readPixels();
    w = window.osplatViewer.canvas.width; h = window.osplatViewer.canvas.height;
  }
  let x0 = w, x1 = -1, y0 = h, y1 = -1;
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) {
    const i = 4 * (y * w + x);
    if (px[i] < 250 || px[i + 1] < 250 || px[i + 2] < 250) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
  }
  return { w: (x1 - x0 + 1) / w, h: (y1 - y0 + 1) / h, x0, x1, y0, y1 };
})`;

test("the default view on the bunny frames it at least as tightly as the native sphere fit, centred", async () => {
  const page = await open(`${server.url}/?file=/files/bunny.osplat&renderer=webgl2&budget=10000`);
  const web = await page.evaluate(`${FILL}(null)`);
  const native = await page.evaluate(`${FILL}("${server.url}/files/native_home.png")`);
  const fill = (f) => Math.max(f.w, f.h);
  figures.default_view_fill = { web, native_sphere: native };
  // A bunny's box is nearly a cube, whose projection is close to its sphere's: no worse, and centred.
  assert.ok(
    fill(web) >= fill(native) * 0.99,
    `web ${fill(web)} vs native sphere fit ${fill(native)}`,
  );
  const tight = web.w >= web.h ? [web.x0, SIZE - 1 - web.x1] : [web.y0, SIZE - 1 - web.y1];
  assert.ok(Math.abs(tight[0] - tight[1]) <= 0.1 * SIZE, `margins ${tight}`);
  await page.close();
});

test("the copy-view link reopens the same view; keys R, T, C and the mouse move as native", async () => {
  const page = await open(
    `${server.url}/?file=/files/bunny.osplat&renderer=webgl2&budget=10000&background=20,30,40&sse=2`,
  );
  const home = await page.evaluate(() => window.osplatViewer.view());
  // Orbit with the mouse and zoom with the wheel.
  await page.mouse.move(200, 200);
  await page.mouse.down();
  await page.mouse.move(260, 230, { steps: 4 });
  await page.mouse.up();
  await page.mouse.wheel(0, -200); // up: towards the target
  await settled(page);
  const moved = await page.evaluate(() => window.osplatViewer.view());
  assert.notDeepEqual(moved.eye, home.eye, "the drag orbits");
  const dist = (v) => Math.hypot(...v.eye.map((e, a) => e - v.target[a]));
  assert.ok(dist(moved) < dist(home) * 0.95, `the wheel zooms in: ${dist(moved)} vs ${dist(home)}`);
  await page.click("#osplat-copy");
  const link = await page.inputValue("#osplat-link");
  const q = new URL(link).searchParams;
  for (const k of ["file", "eye", "target", "up", "fov", "color", "budget", "sse", "background"]) {
    assert.ok(q.get(k), `the link names ${k}: ${link}`);
  }
  assert.equal(q.get("background"), "20,30,40");
  assert.equal(q.get("sse"), "2");
  const before = await page.evaluate(async () =>
    Array.from(await window.osplatViewer.readPixels()),
  );
  const again = await open(`${link}&renderer=webgl2`);
  const view = await again.evaluate(() => window.osplatViewer.view());
  view.eye.forEach((x, a) =>
    assert.ok(Math.abs(x - moved.eye[a]) < 1e-6, `eye ${view.eye} vs ${moved.eye}`),
  );
  view.target.forEach((x, a) => assert.ok(Math.abs(x - moved.target[a]) < 1e-6));
  const after = await again.evaluate(async () =>
    Array.from(await window.osplatViewer.readPixels()),
  );
  let differ = 0;
  for (let i = 0; i < after.length; i++) if (Math.abs(after[i] - before[i]) > 2) differ++;
  assert.ok(differ < after.length * 0.001, `${differ} bytes differ between the view and its link`);
  await again.close();
  // Keys: C cycles the colour, T looks down the up axis, R returns to the default view.
  const state = () =>
    page.evaluate(() => ({
      color: window.osplatViewer.colorMode,
      view: window.osplatViewer.view(),
    }));
  const c0 = (await state()).color;
  await page.keyboard.press("c");
  const c1 = await state();
  assert.notEqual(c1.color, c0);
  assert.equal(
    await page.inputValue("#osplat-color"),
    c1.color,
    "the colour control follows the key",
  );
  await page.keyboard.press("t");
  const top = (await state()).view;
  const d = top.eye.map((e, a) => e - top.target[a]);
  const n = Math.hypot(...d);
  // Unknown up axis: +Y; the eye straight above the target.
  assert.ok(Math.abs(d[1] / n - 1) < 1e-4, `top view direction ${d}`);
  await page.keyboard.press("r");
  const reset = (await state()).view;
  const fresh = await open(`${server.url}/?file=/files/bunny.osplat&renderer=webgl2&budget=10000`);
  const def = await fresh.evaluate(() => window.osplatViewer.view());
  reset.eye.forEach((x, a) =>
    assert.ok(Math.abs(x - def.eye[a]) < 1e-6, `R: ${reset.eye} vs ${def.eye}`),
  );
  await fresh.close();
  await page.close();
});

test("LRU eviction keeps the resident nodes within the byte budget when the view moves", async () => {
  const vram = 700000;
  const page = await open(
    `${server.url}/?file=/files/bunny.osplat&renderer=webgl2&budget=10000&vram=${vram}`,
  );
  const first = await page.evaluate(() => ({ ...window.osplatViewer.stats }));
  assert.ok(first.residentBytes <= vram, JSON.stringify(first));
  // Look at the other side, close: other nodes are needed, the old ones must go.
  for (const [yaw, zoom] of [
    [Math.PI, 0.6],
    [Math.PI / 2, 0.8],
  ]) {
    const before = await page.evaluate(
      ([yaw, zoom]) => {
        const v = window.osplatViewer;
        const c = v.camera;
        const o = c.eye.map((e, a) => e - c.target[a]);
        const cs = Math.cos(yaw);
        const sn = Math.sin(yaw);
        const r = [o[0] * cs + o[2] * sn, o[1], -o[0] * sn + o[2] * cs].map((x) => x * zoom);
        c.eye = r.map((x, a) => Math.fround(x + c.target[a]));
        v.invalidate();
        return v.frameNo;
      },
      [yaw, zoom],
    );
    // A frame has selected for the new camera (on a loaded machine the next
    // animation frame can come later than any fixed wait) before "converged" counts.
    await page.waitForFunction(
      (n) => window.osplatViewer.frameNo > n && !window.osplatViewer.drawing,
      before,
      {
        timeout: 60000,
      },
    );
    await settled(page);
  }
  const last = await page.evaluate(() => ({ ...window.osplatViewer.stats }));
  figures.eviction = { vram, first, last };
  assert.ok(last.evictedNodes > 0, JSON.stringify(last));
  assert.ok(last.residentBytes <= vram, JSON.stringify(last));
  await page.close();
});

test("the ES module API and <osplat-viewer> play a file side by side, with progress events", async () => {
  const page = await browser.newPage({ viewport: { width: 600, height: 400 } });
  await page.goto(`${server.url}/embed.html?file=/files/bunny.osplat&budget=10000&renderer=webgl2`);
  await page.waitForFunction(
    () =>
      document.getElementById("el").dataset.state === "converged" &&
      window.apiViewer?.state === "converged",
    null,
    { timeout: 240000 },
  );
  const r = await page.evaluate(async () => {
    const count = async (v) => {
      const px = await v.readPixels();
      let fg = 0;
      for (let i = 0; i < px.length; i += 4) if (px[i] < 250) fg++;
      return fg / (px.length / 4);
    };
    return {
      events: [...new Set(window.events)],
      el: await count(document.getElementById("el").viewer),
      api: await count(window.apiViewer),
    };
  });
  assert.ok(
    r.events.includes("el:progress") && r.events.includes("api:progress"),
    JSON.stringify(r.events),
  );
  assert.ok(!r.events.some((e) => e.includes("error")), JSON.stringify(r.events));
  assert.ok(r.el > 0.05 && r.api > 0.05, JSON.stringify(r));
  // An element whose file is missing says so, on itself.
  await page.evaluate(() =>
    document.getElementById("el").setAttribute("src", "/files/missing.osplat"),
  );
  await page.waitForFunction(() => document.getElementById("el").dataset.state === "error", null, {
    timeout: 60000,
  });
  assert.ok(
    await page.evaluate(() =>
      window.events.some((e) => e.startsWith("el:error:") && e.includes("404")),
    ),
  );
  await page.close();
});
