// The web's selection against the native one: for a baked bunny and 24
// cameras (orbits, close-ups that cull, budgets that bind, several sse
// thresholds), `octaplay --dump-selection` and select.ts must draw the same
// nodes, touch the same nodes, reach the same resident set in the same
// number of rounds (the wanted lists of every round, as sets), from the same
// node table; and the web's camera must build the same view-projection.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { OUTPUT, bunny } from "./env.mjs";
import { cameras, checkSelection, headerOf } from "./selection.mjs";
import { nodeTable, select, home, viewProj } from "../.test-build/lib.mjs";

test("the web's selection equals octaplay --dump-selection at 24 cameras", () => {
  const file = bunny();
  const cams = cameras(headerOf(new Uint8Array(readFileSync(file))));
  assert.ok(cams.length >= 20);
  const n = checkSelection(file, cams, join(OUTPUT, "select"));
  // The cameras exercise the rule: refinement, culling and budgets.
  assert.ok(n.refined >= 10, `${n.refined} views refine`);
  assert.ok(n.culled >= 3, `${n.culled} views cull`);
  assert.ok(n.bound >= 3, `${n.bound} of ${n.budgeted} budgets bind`);
});

test("a damaged child keeps its parent drawn and is never wanted", () => {
  const h = headerOf(new Uint8Array(readFileSync(bunny())));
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
