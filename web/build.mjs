// Build the web player: web/src → web/dist (an ES module and the page),
// deterministically (no timestamps, no source maps, fixed input order), so
// that `web/dist` can be compared with a fresh build (player/tests/web.rs).
// `--tests` also builds the pure modules for the node tests into .test-build/
// (`--tests-only`: only those; `npm test` tests the committed dist/),
// `--out DIR` writes the page to DIR instead of dist/ (the freshness check).
import * as esbuild from "esbuild";
import { mkdirSync, copyFileSync, rmSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const outIdx = args.indexOf("--out");
const out = outIdx >= 0 ? args[outIdx + 1] : join(here, "dist");
if (!out) throw new Error("--out wants a directory");

const common = {
  bundle: true,
  format: "esm",
  target: "es2022",
  charset: "utf8",
  legalComments: "none",
  logLevel: "warning",
  // The shaders come from the repository itself: `shaders/render.wgsl` and
  // the GLSL that naga generates from it (web/src/generated, kept equal to
  // naga's output by player/tests/web_glsl.rs).
  loader: { ".wgsl": "text", ".glsl": "text" },
};

const testsOnly = args.includes("--tests-only");
if (!testsOnly) {
  rmSync(out, { recursive: true, force: true });
  mkdirSync(out, { recursive: true });
  await esbuild.build({
    ...common,
    entryPoints: [join(here, "src/index.ts")],
    outfile: join(out, "osplat-viewer.js"),
    platform: "browser",
  });
  copyFileSync(join(here, "src/index.html"), join(out, "index.html"));
}

if (testsOnly || args.includes("--tests")) {
  const tb = join(here, ".test-build");
  rmSync(tb, { recursive: true, force: true });
  await esbuild.build({
    ...common,
    entryPoints: [join(here, "src/lib.ts")],
    outfile: join(tb, "lib.mjs"),
    platform: "node",
  });
}
