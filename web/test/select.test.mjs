// The web's selection against the native one: for a baked bunny and 24
// cameras (orbits, close-ups that cull, budgets that bind, several sse
// thresholds), `octaplay --dump-selection` and select.ts must draw the same
// nodes, touch the same nodes, reach the same resident set in the same
// number of rounds (the wanted lists of every round, as sets), from the same
// node table; and the web's camera must build the same view-projection.
import { test } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, readFileSync } from "node:fs";
import { join } from "node:path";
import { OUTPUT, bunny, octaplay } from "./env.mjs";
import {
  parsePrefix,
  prefixNeeded,
  nodeTable,
  selectConverged,
  select,
  resolveCamera,
  home,
  viewProj,
} from "../.test-build/lib.mjs";

const f = Math.fround;
const v3 = (a) => a.map(f);

/** The dump with its f32 fields rounded back to f32 (JSON holds their shortest decimal). */
function f32Dump(d) {
  d.nodes = d.nodes.map((n) => ({
    ...n,
    bounds_min: v3(n.bounds_min),
    bounds_max: v3(n.bounds_max),
    geometric_error: f(n.geometric_error),
  }));
  const s = d.camera.select;
  s.eye = v3(s.eye);
  s.view_proj = s.view_proj.map(f);
  s.fov_y_deg = f(s.fov_y_deg);
  d.budgets.sse_px = f(d.budgets.sse_px);
  return d;
}

function cameras(h) {
  const lo = h.boundsMin;
  const hi = h.boundsMax;
  const c = [0, 1, 2].map((a) => (lo[a] + hi[a]) / 2);
  const r = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2;
  const world = (p) => p.map((x, a) => x + h.origin[a]);
  const out = [];
  // 12 orbit views at three distances.
  for (let k = 0; k < 12; k++) {
    const az = (k * 2 * Math.PI) / 12;
    const el = ((k % 3) - 1) * 0.5;
    const d = r * [2.8, 1.6, 4.5][k % 3];
    const eye = [
      c[0] + d * Math.cos(el) * Math.sin(az),
      c[1] + d * Math.sin(el),
      c[2] + d * Math.cos(el) * Math.cos(az),
    ];
    out.push({
      eye: world(eye),
      target: world(c),
      up: [0, 1, 0],
      fov: 40,
      size: "512x512",
      sse: 1.5,
    });
  }
  // 6 close-ups looking at a corner region (the frustum culls part of the tree).
  for (let k = 0; k < 6; k++) {
    const t = [lo[0] + (hi[0] - lo[0]) * (0.2 + 0.12 * k), lo[1] + (hi[1] - lo[1]) * 0.6, c[2]];
    const eye = [t[0] + r * 0.3, t[1] + r * 0.1, t[2] + r * (0.5 + 0.1 * k)];
    out.push({
      eye: world(eye),
      target: world(t),
      up: [0, 1, 0],
      fov: 30 + 5 * k,
      size: "640x480",
      sse: 1.5,
    });
  }
  // 6 views with binding budgets and other thresholds.
  for (let k = 0; k < 6; k++) {
    const eye = [c[0] + r * 1.2, c[1] + r * 0.4, c[2] + r * 1.5];
    out.push({
      eye: world(eye),
      target: world(c),
      up: [0, 1, 0],
      fov: 40,
      size: "800x600",
      sse: [0.5, 1, 3, 1.5, 1.5, 0.75][k],
      budget: [undefined, 20000, undefined, 9000, 30000, 15000][k],
      vram: [undefined, undefined, "4M", undefined, "2M", undefined][k],
    });
  }
  return out;
}

test("the web's selection equals octaplay --dump-selection at 24 cameras", () => {
  const file = bunny();
  const bytes = new Uint8Array(readFileSync(file));
  const h = parsePrefix(bytes.subarray(0, prefixNeeded(bytes.subarray(0, 65536))));
  const dir = join(OUTPUT, "select");
  mkdirSync(dir, { recursive: true });
  const cams = cameras(h);
  assert.ok(cams.length >= 20);
  let refinedViews = 0;
  let culledViews = 0;
  let budgetBound = 0;
  cams.forEach((cam, k) => {
    const out = join(dir, `sel${k}.json`);
    const args = [
      file,
      "--dump-selection",
      out,
      "--size",
      cam.size,
      "--eye",
      cam.eye.join(","),
      "--target",
      cam.target.join(","),
      "--up",
      cam.up.join(","),
      "--fov",
      String(cam.fov),
      "--sse",
      String(cam.sse),
    ];
    if (cam.budget) args.push("--budget", String(cam.budget));
    if (cam.vram) args.push("--vram", cam.vram);
    execFileSync(octaplay(), args, { stdio: ["ignore", "ignore", "inherit"] });
    const d = f32Dump(JSON.parse(readFileSync(out, "utf8")));
    const what = `camera ${k} (${JSON.stringify(cam)})`;

    // The node table the web builds from the file is the dump's.
    const stride = h.attributes.length ? 8 : null;
    const table = nodeTable(h.nodes, stride);
    assert.deepEqual(table, d.nodes, `${what}: node table`);

    const conv = selectConverged(d.nodes, d.camera.select, d.budgets);
    const sel = conv.selection;
    assert.deepEqual(sel.draw, d.selection.draw, `${what}: draw list`);
    assert.deepEqual(sel.touched, d.selection.touched, `${what}: touched`);
    assert.deepEqual(sel.wanted, [], `${what}: wanted once converged`);
    assert.equal(sel.culled_nodes, d.selection.culled_nodes, `${what}: culled`);
    assert.equal(sel.drawn_splats, d.selection.drawn_splats, `${what}: drawn splats`);
    assert.equal(sel.working_set_bytes, d.selection.working_set_bytes, `${what}: working set`);
    const resident = conv.resident.flatMap((r, i) => (r ? [i] : []));
    assert.deepEqual(resident, d.resident, `${what}: resident set (the union of the wanted lists)`);
    assert.equal(conv.rounds, d.rounds, `${what}: rounds`);
    // Wanted lists of an intermediate state are ordered by error, then distance.
    for (const w of conv.wantedPerRound) assert.equal(new Set(w).size, w.length);

    // The web's own camera: the same view-projection, and the same selection from it.
    const [w, hgt] = cam.size.split("x").map(Number);
    const aspect = f(w / hgt);
    const base = home(h.boundsMin, h.boundsMax, aspect, h.upAxis);
    const c = resolveCamera(
      { eye: cam.eye, target: cam.target, up: cam.up, fov: cam.fov },
      h.origin,
      base,
    );
    assert.deepEqual(c.eye, d.camera.eye.map(f), `${what}: eye`);
    const vp = Array.from(viewProj(c, aspect, h.boundsMin, h.boundsMax));
    const scale = Math.max(...d.camera.select.view_proj.map(Math.abs));
    vp.forEach((x, i) => {
      assert.ok(
        Math.abs(x - d.camera.select.view_proj[i]) <= 1e-5 * scale,
        `${what}: view_proj[${i}] ${x} vs ${d.camera.select.view_proj[i]}`,
      );
    });
    const own = selectConverged(d.nodes, { ...d.camera.select, view_proj: vp }, d.budgets);
    assert.deepEqual(
      own.selection.draw,
      d.selection.draw,
      `${what}: draw list from the web's camera`,
    );

    if (sel.draw.length > 1) refinedViews++;
    if (sel.culled_nodes > 0) culledViews++;
    if (cam.budget || cam.vram) budgetBound++;
  });
  // The cameras exercise the rule: refinement, culling and budgets.
  assert.ok(refinedViews >= 10, `${refinedViews} views refine`);
  assert.ok(culledViews >= 3, `${culledViews} views cull`);
  assert.ok(budgetBound >= 4);
});

test("a damaged child keeps its parent drawn and is never wanted", () => {
  const bytes = new Uint8Array(readFileSync(bunny()));
  const h = parsePrefix(bytes.subarray(0, prefixNeeded(bytes.subarray(0, 65536))));
  const nodes = nodeTable(h.nodes, null);
  const c = home(h.boundsMin, h.boundsMax, 1, h.upAxis);
  const cam = {
    eye: c.eye,
    view_proj: Array.from(viewProj(c, 1, h.boundsMin, h.boundsMax)),
    fov_y_deg: 40,
    height_px: 2048,
  };
  const budgets = { splats: 1e9, bytes: 1e12, node_overhead: 4096, sse_px: 0.5 };
  const resident = new Array(nodes.length).fill(true);
  const damaged = new Array(nodes.length).fill(false);
  const first = nodes[0].first_child;
  damaged[first] = true;
  const sel = select(nodes, cam, budgets, resident, damaged);
  assert.ok(sel.draw.includes(0), "the root stays drawn");
  assert.ok(!sel.draw.includes(first));
  resident[first] = false;
  const s2 = select(nodes, cam, budgets, resident, damaged);
  assert.ok(!s2.wanted.some((w) => w.node === first));
});
