// What the shared-data suite needs beyond ../env.mjs: the scans of
// ../shared/data baked by the Rust driver (player/tests/web.rs, behind
// `--features shared-data`), which fail loudly when missing.
import { existsSync } from "node:fs";

/** The baked shared scans: OSPLAT_SHARED_FILES, one .osplat path per line; each must exist. */
export function sharedFiles() {
  const v = process.env.OSPLAT_SHARED_FILES;
  if (!v) {
    throw new Error(
      "OSPLAT_SHARED_FILES must list the baked scans of ../shared/data: run this suite through " +
        "`cargo test --release -p octasplat-player --test web --features shared-data`",
    );
  }
  const files = v.split("\n").filter((l) => l.length > 0);
  for (const f of files)
    if (!existsSync(f)) throw new Error(`OSPLAT_SHARED_FILES names ${f}, which is missing`);
  return files;
}
