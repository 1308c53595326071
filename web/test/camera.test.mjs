// The web's default view fits the projected bounding box: on a flat lidar-like
// tile (z up) the box's projected corners span the frame along the tighter
// axis, where the native sphere fit spans about half of it; so does the T
// key's top view (player/tests/camera.rs keeps both equal to native).
import { test } from "node:test";
import assert from "node:assert/strict";
import { fitBox, home, top, viewProj } from "../.test-build/lib.mjs";

/** The extent of the box's 8 projected corners in NDC (−1..1): [width, height] / 2. */
function projectedSpan(c, lo, hi, aspect) {
  const m = viewProj(c, aspect, lo, hi);
  let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
  for (let k = 0; k < 8; k++) {
    const p = [k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]];
    const v = [0, 1, 3].map((r) => m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
    const [x, y] = [v[0] / v[2], v[1] / v[2]];
    x0 = Math.min(x0, x);
    x1 = Math.max(x1, x);
    y0 = Math.min(y0, y);
    y1 = Math.max(y1, y);
  }
  return { w: (x1 - x0) / 2, h: (y1 - y0) / 2, cx: (x0 + x1) / 2, cy: (y0 + y1) / 2 };
}

for (const [name, lo, hi, up, aspect] of [
  ["a flat lidar tile, z up, 4:3", [0, 0, 0], [500, 500, 30], 3, 4 / 3],
  ["a tall tower, y up, 16:9", [-5, 0, -5], [5, 80, 5], 2, 16 / 9],
  ["a near-cube, unknown up, square", [-1, -1, -1], [1, 1.2, 0.9], 0, 1],
]) {
  test(`the default view of ${name} fills the frame with the projected box`, () => {
    const c = fitBox(lo, hi, aspect, up);
    const s = projectedSpan(c, lo, hi, aspect);
    const fill = Math.max(s.w, s.h);
    assert.ok(fill >= 0.97 && fill <= 1.0, `fills ${JSON.stringify(s)}`);
    assert.ok(s.w <= 1 && s.h <= 1, `inside the frame: ${JSON.stringify(s)}`);
    assert.ok(Math.abs(s.cx) < 0.02 && Math.abs(s.cy) < 0.02, `centred: ${JSON.stringify(s)}`);
    const sphere = projectedSpan(home(lo, hi, aspect, up), lo, hi, aspect);
    assert.ok(
      fill >= Math.max(sphere.w, sphere.h) - 1e-6,
      `at least the sphere fit's ${JSON.stringify(sphere)}`,
    );
    // The T key's top view fills the frame the same way, looking down the up axis.
    const t = top(lo, hi, aspect, up);
    const st = projectedSpan(t, lo, hi, aspect);
    assert.ok(Math.max(st.w, st.h) >= 0.97 && st.w <= 1 && st.h <= 1, `top ${JSON.stringify(st)}`);
    assert.ok(
      Math.abs(st.cx) < 0.02 && Math.abs(st.cy) < 0.02,
      `top centred ${JSON.stringify(st)}`,
    );
    if (name.includes("lidar")) {
      assert.ok(
        Math.max(sphere.w, sphere.h) < 0.8,
        `the sphere fit leaves the tile small: ${JSON.stringify(sphere)}`,
      );
    }
  });
}
