// osplat-viewer.js: the web player of octasplat as an ES module.
//
//   import { Viewer } from "./osplat-viewer.js";
//   const v = new Viewer(canvas, "scan.osplat", { color: "elevation" });
//   v.addEventListener("progress", (e) => console.log(e.detail));
//   v.addEventListener("error", (e) => console.error(e.detail.message));
//
// or `<osplat-viewer src="scan.osplat"></osplat-viewer>` (defined on import).

import { defineElement } from "./element.js";

export { Viewer, COLOR_MODES, DEFAULT_BUDGET, DEFAULT_SSE } from "./viewer.js";
export type { ViewerOptions, ViewerStats, ViewerState, ColorMode } from "./viewer.js";
export { OsplatViewerElement, defineElement } from "./element.js";
export { runPage } from "./page.js";
export { attachControls } from "./controls.js";
export { parsePrefix, checkNode, FormatError } from "./format.js";
export { xxh3 } from "./xxh3.js";
export { select } from "./select.js";

defineElement();
