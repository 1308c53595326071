// The shared-data suite's "same picture as native" frames for the hole
// counts against the mesh: the bunny baked from ../shared/data's 34,834
// points (OSPLAT_SHARED_BUNNY), at the fixed world cameras of the browser
// test, drawn by `octaplay --png` and by the page in WebGPU and in WebGL2
// (separate launches, SwiftShader), each web frame read back exactly
// (`readPixels`, RGBA) into OSPLAT_WEB_OUTPUT/shared-picture/. The Rust
// driver (player/tests/web.rs) then counts each picture's holes against
// bun_zipper.ply rendered from the same camera with the quality harness's
// rule (src/quality/metrics.rs) and asserts them equal, and the PSNR >= 35 dB.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { OUTPUT, need, octaplay } from "../env.mjs";
import { startServer } from "../harness.mjs";
import { bunnyCameras, cameraFlags, launch, open } from "../browser.mjs";
import { headerOf } from "../selection.mjs";

const SIZE = 512;
const BUDGET = 10000;
const out = join(OUTPUT, "shared-picture");
const file = need("OSPLAT_SHARED_BUNNY", "the bunny baked from ../shared/data (.osplat)");
let server;
let cams;
const manifest = [];

before(async () => {
  mkdirSync(out, { recursive: true });
  const h = headerOf(new Uint8Array(readFileSync(file)));
  cams = bunnyCameras(h);
  cams.forEach((cam, k) => {
    const png = join(out, `native${k}.png`);
    execFileSync(octaplay(), [file, "--png", png, ...cameraFlags(cam, SIZE, BUDGET)], {
      stdio: ["ignore", "ignore", "inherit"],
    });
    manifest.push({ ...cam, size: SIZE, budget: BUDGET, native: png });
  });
  const name = file.split("/").pop();
  server = await startServer({ files: { [name]: file }, octaplay: octaplay() });
  server.name = name;
});

after(async () => {
  await server?.close();
});

const csv = (v) => v.join(",");

for (const kind of ["webgpu", "webgl2"]) {
  test(`${kind}: the shared bunny's frames at the fixed cameras, read back for the hole counts`, async () => {
    const browser = await launch(kind);
    try {
      for (const [k, cam] of cams.entries()) {
        const q =
          `file=/files/${server.name}&renderer=${kind}&budget=${BUDGET}` +
          (kind === "webgpu" ? "&present=0" : "") +
          `&eye=${csv(cam.eye)}&target=${csv(cam.target)}&up=${csv(cam.up)}&fov=${cam.fov}`;
        const { page, state, logs } = await open(browser, `${server.url}/?${q}`, SIZE);
        assert.equal(state, "converged", `camera ${k}: ${logs.join("\n")}`);
        const info = await page.evaluate(() => window.osplatViewer.rendererInfo);
        assert.equal(info.kind, kind, JSON.stringify(info));
        assert.ok(info.vendor.length > 0, JSON.stringify(info));
        const px = await page.evaluate(async () => {
          const p = await window.osplatViewer.readPixels();
          let s = "";
          for (let i = 0; i < p.length; i += 8192)
            s += String.fromCharCode(...p.subarray(i, i + 8192));
          return {
            b64: btoa(s),
            w: window.osplatViewer.canvas.width,
            h: window.osplatViewer.canvas.height,
          };
        });
        assert.deepEqual([px.w, px.h], [SIZE, SIZE]);
        const raw = Buffer.from(px.b64, "base64");
        assert.equal(raw.length, SIZE * SIZE * 4);
        const path = join(out, `${kind}${k}.rgba`);
        writeFileSync(path, raw);
        manifest[k][kind] = path;
        await page.close();
      }
    } finally {
      await browser.close();
      writeFileSync(join(out, "manifest.json"), JSON.stringify(manifest, null, 2));
    }
  });
}
