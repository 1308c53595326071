// Debian's headless Chromium for the browser tests (playwright-core): the
// flags of each backend (WebGPU and WebGL2 run in separate launches, both on
// SwiftShader), and a page opened until its root's data-state settles.
import { existsSync } from "node:fs";
import { chromium } from "playwright-core";

/** Chromium's flags per backend: the WebGPU presentation flags would break WebGL2. */
export const FLAGS = {
  webgpu: ["--enable-unsafe-webgpu"],
  webgl2: ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"],
};

/** The Chromium binary ($CHROMIUM or Debian's); throws when there is none. */
export function chromiumPath() {
  const candidates = [
    process.env.CHROMIUM,
    "/usr/lib/chromium/chromium",
    "/usr/bin/chromium",
  ].filter(Boolean);
  const found = candidates.find((p) => existsSync(p));
  if (!found) {
    throw new Error(
      "no Chromium: install Debian's (apt-get install -y chromium) or set CHROMIUM to its binary",
    );
  }
  return found;
}

/** A headless Chromium for `kind` ("webgpu" or "webgl2"). */
export async function launch(kind) {
  return chromium.launch({ executablePath: chromiumPath(), headless: true, args: FLAGS[kind] });
}

/** Open `url` in a `size`² page and wait until it is `converged` or `error`: { page, state, logs }. */
export async function open(browser, url, size) {
  const page = await browser.newPage({
    viewport: { width: size, height: size },
    deviceScaleFactor: 1,
  });
  const logs = [];
  page.on("console", (m) => logs.push(m.text()));
  page.on("pageerror", (e) => logs.push(`pageerror: ${e.message}`));
  await page.goto(url);
  await page.waitForFunction(
    () => ["converged", "error"].includes(document.documentElement.dataset.state),
    null,
    {
      timeout: 240000,
    },
  );
  const state = await page.evaluate(() => document.documentElement.dataset.state);
  return { page, state, logs };
}

/**
 * The fixed cameras (world coordinates) of the "same picture as native"
 * tests for a bunny with header `h`: from the front (+z) and from above
 * right, around the box centre.
 */
export function bunnyCameras(h) {
  const lo = h.boundsMin;
  const hi = h.boundsMax;
  const c = [0, 1, 2].map((a) => (lo[a] + hi[a]) / 2);
  const r = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2;
  const world = (p) => p.map((x, a) => x + h.origin[a]);
  return [
    { eye: world([c[0], c[1], c[2] + 2.9 * r]), target: world(c), up: [0, 1, 0], fov: 40 },
    {
      eye: world([c[0] + 1.9 * r, c[1] + 1.2 * r, c[2] + 1.6 * r]),
      target: world(c),
      up: [0, 1, 0],
      fov: 40,
    },
  ];
}

/** `octaplay`'s camera flags for `cam` at `size`² and splat budget `budget`. */
export function cameraFlags(cam, size, budget) {
  const csv = (v) => v.map((x) => String(x)).join(",");
  return [
    "--size",
    `${size}x${size}`,
    "--eye",
    csv(cam.eye),
    "--target",
    csv(cam.target),
    "--up",
    csv(cam.up),
    "--fov",
    String(cam.fov),
    "--budget",
    String(budget),
  ];
}
