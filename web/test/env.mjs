// What the web tests need from the rest of the repository, given by the Rust
// harness (player/tests/web.rs) in the environment; missing ones fail loudly.
import { existsSync } from "node:fs";
import { dirname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

export const WEB = resolve(dirname(fileURLToPath(import.meta.url)), "..");
export const REPO = resolve(WEB, "..");

/** The path in environment variable `name`, which must exist. */
export function need(name, what) {
  const v = process.env[name];
  if (!v || !existsSync(v)) {
    throw new Error(
      `${name} must name ${what} (got ${v === undefined ? "nothing" : JSON.stringify(v)}). ` +
        "Run the web suite through `cargo test --release -p octasplat-player --test web`, " +
        "which builds octaplay, bakes the bunny and sets it.",
    );
  }
  return v;
}

/** octaplay (OSPLAT_OCTAPLAY). */
export const octaplay = () => need("OSPLAT_OCTAPLAY", "the octaplay binary");
/** The baked bunny (OSPLAT_BUNNY). */
export const bunny = () => need("OSPLAT_BUNNY", "a baked assets/bunny.ply (.osplat)");
/** A file whose node table is longer than the web's 256 kB first request (OSPLAT_BIG_TABLE). */
export const bigTable = () =>
  need("OSPLAT_BIG_TABLE", "an .osplat whose node table is longer than 256 kB");
/** Where tests write what they leave behind (screenshots, dumps). */
export const OUTPUT = process.env.OSPLAT_WEB_OUTPUT || join(WEB, ".test-output");
