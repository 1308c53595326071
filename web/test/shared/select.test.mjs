// The shared-data suite (`cargo test --release -p octasplat-player --test web
// --features shared-data`): the web's selection equals `octaplay
// --dump-selection` on the scans of ../shared/data, baked by the Rust driver
// (OSPLAT_SHARED_FILES: the .osplat paths, one per line), at 24 cameras each
// in world coordinates (selection.mjs: orbits at three distances, close-ups
// that cull, budgets that bind).
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { basename, join } from "node:path";
import { OUTPUT } from "../env.mjs";
import { sharedFiles } from "./env.mjs";
import { cameras, checkSelection, headerOf } from "../selection.mjs";

const files = sharedFiles();

test("the shared scans are all here, each with several levels", () => {
  assert.ok(files.length >= 6, `${files.length} files: ${files}`);
  for (const file of files) {
    const h = headerOf(new Uint8Array(readFileSync(file)));
    assert.ok(h.levelCount >= 3, `${file}: ${h.levelCount} levels`);
  }
});

for (const file of files) {
  test(`${basename(file)}: the web's selection equals octaplay --dump-selection at 24 cameras`, () => {
    const h = headerOf(new Uint8Array(readFileSync(file)));
    const cams = cameras(h);
    assert.ok(cams.length >= 20);
    const n = checkSelection(file, cams, join(OUTPUT, "shared-select", basename(file)));
    console.log(
      `${basename(file)}: ${h.splatCount} splats, ${h.nodes.length} nodes, ${h.levelCount} levels; ${JSON.stringify(n)}`,
    );
    assert.equal(n.views, cams.length);
    assert.ok(n.refined >= 10, `${n.refined} views refine`);
    assert.ok(n.culled >= 3, `${n.culled} views cull`);
    assert.ok(n.bound >= 2, `${n.bound} of ${n.budgeted} budgets bind`);
  });
}
