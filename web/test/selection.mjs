// The web's selection against the native one, for any baked file: the
// cameras (world coordinates, from the file's up axis: orbits at several
// distances, close-ups that cull, budgets that bind) and the comparison with
// `octaplay --dump-selection` (the same nodes drawn and touched, the same
// resident set in the same number of rounds, from the same node table; the
// web's camera builds the same view-projection and the same selection).
// Used by select.test.mjs (the baked bunny) and shared/select.test.mjs (the
// scans of ../shared/data).
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { mkdirSync, readFileSync } from "node:fs";
import { join } from "node:path";
import { octaplay } from "./env.mjs";
import {
  parsePrefix,
  prefixNeeded,
  nodeTable,
  selectConverged,
  resolveCamera,
  home,
  viewProj,
  sideAndUp,
} from "../.test-build/lib.mjs";

const f = Math.fround;
const v3 = (a) => a.map(f);

/** The header of a whole file's bytes. */
export function headerOf(bytes) {
  return parsePrefix(bytes.subarray(0, prefixNeeded(bytes.subarray(0, 65536))));
}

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

/**
 * 24 cameras for header `h` in world coordinates, built in the frame of the
 * file's up axis: 12 orbits at three distances and elevations, 6 close-ups
 * at a region of the box (the frustum culls part of the tree), 6 views with
 * binding splat or memory budgets (fractions of the file's splats) and other
 * thresholds.
 */
export function cameras(h) {
  const lo = h.boundsMin;
  const hi = h.boundsMax;
  const c = [0, 1, 2].map((a) => (lo[a] + hi[a]) / 2);
  const r = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) / 2;
  const [side, up] = sideAndUp(h.upAxis);
  const right = [
    up[1] * side[2] - up[2] * side[1],
    up[2] * side[0] - up[0] * side[2],
    up[0] * side[1] - up[1] * side[0],
  ];
  /** c + x·right + y·up + z·side */
  const at = (x, y, z) => [0, 1, 2].map((a) => c[a] + x * right[a] + y * up[a] + z * side[a]);
  const ext = (v) => [0, 1, 2].reduce((s, a) => s + Math.abs(v[a]) * (hi[a] - lo[a]), 0);
  const [ex, ey] = [ext(right), ext(up)];
  const world = (p) => p.map((x, a) => x + h.origin[a]);
  const upw = up.map((x) => x);
  const total = h.splatCount;
  const out = [];
  for (let k = 0; k < 12; k++) {
    const az = (k * 2 * Math.PI) / 12;
    const el = ((k % 3) - 1) * 0.5;
    const d = r * [2.8, 1.6, 4.5][k % 3];
    const eye = at(
      d * Math.cos(el) * Math.sin(az),
      d * Math.sin(el),
      d * Math.cos(el) * Math.cos(az),
    );
    out.push({ eye: world(eye), target: world(c), up: upw, fov: 40, size: "512x512", sse: 1.5 });
  }
  for (let k = 0; k < 6; k++) {
    const x = ex * (-0.3 + 0.12 * k);
    const y = ey * 0.1;
    const t = at(x, y, 0);
    const eye = at(x + r * 0.3, y + r * 0.1, r * (0.5 + 0.1 * k));
    out.push({
      eye: world(eye),
      target: world(t),
      up: upw,
      fov: 30 + 5 * k,
      size: "640x480",
      sse: 1.5,
    });
  }
  for (let k = 0; k < 6; k++) {
    const eye = at(r * 1.2, r * 0.4, r * 1.5);
    const budget = [undefined, 0.5, undefined, 0.25, 0.8, 0.4][k];
    out.push({
      eye: world(eye),
      target: world(c),
      up: upw,
      fov: 40,
      size: "800x600",
      sse: [0.5, 1, 3, 1.5, 1.5, 0.75][k],
      budget: budget && Math.max(1, Math.round(budget * total)),
      vram: [undefined, undefined, "4M", undefined, "2M", undefined][k],
    });
  }
  return out;
}

/**
 * For each of `cams`, `octaplay FILE --dump-selection` (into `dir`) against
 * the web's selection; asserts equality and returns how many views refine
 * (draw more than one node), cull, and have a budget or a memory limit.
 */
export function checkSelection(file, cams, dir) {
  const bytes = new Uint8Array(readFileSync(file));
  const h = headerOf(bytes);
  mkdirSync(dir, { recursive: true });
  const counts = { views: 0, refined: 0, culled: 0, budgeted: 0, bound: 0 };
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
    const what = `${file} camera ${k} (${JSON.stringify(cam)})`;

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

    counts.views++;
    if (sel.draw.length > 1) counts.refined++;
    if (sel.culled_nodes > 0) counts.culled++;
    if (cam.budget || cam.vram) {
      counts.budgeted++;
      // A budget binds where the unbudgeted selection of the same camera would draw more.
      const free = selectConverged(d.nodes, d.camera.select, {
        ...d.budgets,
        splats: Number.MAX_SAFE_INTEGER,
        bytes: Number.MAX_SAFE_INTEGER,
      });
      if (free.selection.drawn_splats > sel.drawn_splats) counts.bound++;
    }
  });
  return counts;
}
