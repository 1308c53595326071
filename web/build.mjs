// Build the web player: web/src → web/dist (an ES module and the page),
// deterministically (no timestamps, no source maps, fixed input order), so
// that `web/dist` can be compared with a fresh build (player/tests/web.rs).
// The page's files are minified: the module by esbuild (the shader texts it
// bundles without their comments and line breaks), the page's style sheet by
// esbuild and the page onto one line. No source map: it would be larger than
// the module itself, and the readable sources are web/src.
// `--tests` also builds the pure modules for the node tests into .test-build/
// (`--tests-only`: only those; `npm test` tests the committed dist/),
// `--out DIR` writes the page to DIR instead of dist/ (the freshness check).
import * as esbuild from "esbuild";
import { mkdirSync, readFileSync, rmSync, writeFileSync } from "node:fs";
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
  plugins: [
    {
      name: "shader-text",
      setup(build) {
        build.onLoad({ filter: /\.(wgsl|glsl)$/ }, ({ path }) => ({
          contents: minifyShader(readFileSync(path, "utf8")),
          loader: "text",
        }));
      },
    },
  ],
};

/** WGSL or GLSL without its `//` comments (neither language has string literals)
 * and its line breaks, but for those that end a GLSL preprocessor line
 * (`#version` must stand alone on the first line). */
function minifyShader(src) {
  if (src.includes("/*"))
    throw new Error("a shader with a block comment: minifyShader keeps only // comments out");
  let out = "";
  for (const raw of src.split("\n")) {
    const line = raw.replace(/\/\/.*$/, "").trim();
    if (line === "") continue;
    const directive = line.startsWith("#");
    if (out !== "" && !out.endsWith("\n")) out += directive ? "\n" : " ";
    out += directive ? `${line}\n` : line;
  }
  return `${out}\n`;
}

const testsOnly = args.includes("--tests-only");
if (!testsOnly) {
  rmSync(out, { recursive: true, force: true });
  mkdirSync(out, { recursive: true });
  await esbuild.build({
    ...common,
    entryPoints: [join(here, "src/index.ts")],
    outfile: join(out, "osplat-viewer.js"),
    platform: "browser",
    minify: true,
  });
  writeFileSync(join(out, "index.html"), await minifyPage(join(here, "src/index.html")));
}

/** The page at `path` with its `<style>` minified and its lines joined by single
 * spaces (white space between tags stays white space, so the page renders the same;
 * its inline script ends every statement with a semicolon). */
async function minifyPage(path) {
  const html = readFileSync(path, "utf8");
  const style = html.match(/<style>([^<]*)<\/style>/);
  if (!style) throw new Error(`${path}: no <style> element to minify`);
  const css = (await esbuild.transform(style[1], { loader: "css", minify: true })).code;
  return (
    html
      .replace(style[0], `<style>${css.trim()}</style>`)
      .split("\n")
      .map((line) => line.trim())
      .filter((line) => line !== "")
      .join(" ") + "\n"
  );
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
