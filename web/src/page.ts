// The page (dist/index.html): plays `?file=URL` with the view in the query
// string; the root element's `data-state` is `loading`, `converged` or
// `error` so scripts and tests can wait for it. `window.osplatViewer` is the
// Viewer (for tests and the console).

import { attachControls } from "./controls.js";
import { parseOptions, viewQuery } from "./options.js";
import { COLOR_MODES, Viewer, type ColorMode } from "./viewer.js";

declare global {
  interface Window {
    osplatViewer?: Viewer;
  }
}

function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Record<string, string> = {},
  text = "",
): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}

function mb(n: number): string {
  return n < 1 << 20 ? `${(n / 1024).toFixed(0)} kB` : `${(n / (1 << 20)).toFixed(1)} MB`;
}

/** Run the page in `document` (the element with id `osplat` holds the canvas). */
export function runPage(): Viewer | null {
  const root = document.documentElement;
  root.dataset.state = "loading";
  const params = new URLSearchParams(location.search);
  const canvas = document.getElementById("osplat-canvas") as HTMLCanvasElement;
  const status = document.getElementById("osplat-status")!;
  const errors = document.getElementById("osplat-errors")!;
  const showError = (m: string) => {
    const p = el("p", { class: "error" }, m);
    errors.append(p);
    errors.hidden = false;
  };
  const file = params.get("file");
  if (!file) {
    root.dataset.state = "error";
    showError("No file: open this page as index.html?file=URL-of-a-file.osplat");
    return null;
  }
  let options;
  try {
    options = parseOptions((n) => params.get(n));
  } catch (e) {
    root.dataset.state = "error";
    showError(e instanceof Error ? e.message : String(e));
    return null;
  }
  const viewer = new Viewer(canvas, new URL(file, location.href).href, options);
  window.osplatViewer = viewer;
  attachControls(viewer, window);

  // Controls: colour, budget, copy view.
  const color = document.getElementById("osplat-color") as HTMLSelectElement;
  for (const m of COLOR_MODES) color.append(el("option", { value: m }, m));
  color.addEventListener("change", () => viewer.setColor(color.value as ColorMode));
  const budget = document.getElementById("osplat-budget") as HTMLInputElement;
  budget.value = String(viewer.budget);
  budget.addEventListener("change", () => viewer.setBudget(Number(budget.value)));
  const copy = document.getElementById("osplat-copy") as HTMLButtonElement;
  const link = document.getElementById("osplat-link") as HTMLInputElement;
  copy.addEventListener("click", () => {
    const v = viewer.view();
    if (!v) return;
    const q = viewQuery(file, v, {
      color: viewer.colorMode,
      budget: viewer.budget,
      sse: viewer.sse,
      background: viewer.background,
    });
    const url = `${location.origin}${location.pathname}?${q}`;
    link.value = url;
    link.hidden = false;
    history.replaceState(null, "", `?${q}`);
    navigator.clipboard?.writeText(url).catch(() => undefined);
  });

  const update = () => {
    const s = viewer.stats;
    const state = viewer.state;
    color.value = viewer.colorMode;
    const what =
      state === "error"
        ? "error"
        : state === "converged"
          ? "done"
          : `loading (${s.inFlight} requests in flight)`;
    status.textContent =
      `${what} · ${s.residentNodes}/${s.nodes} nodes · ${s.drawnSplats.toLocaleString("en")} splats drawn · ` +
      `${mb(s.bytesFetched)} in ${s.requests} requests` +
      (viewer.rendererInfo ? ` · ${viewer.rendererInfo.kind}` : "");
    const bar = document.getElementById("osplat-progress") as HTMLProgressElement;
    const total = s.residentNodes + s.wanted + s.inFlight;
    bar.max = Math.max(1, total);
    bar.value = state === "converged" ? bar.max : s.residentNodes;
  };
  viewer.addEventListener("progress", update);
  viewer.addEventListener("viewchange", update);
  viewer.addEventListener("statechange", () => {
    root.dataset.state = viewer.state;
    update();
  });
  viewer.addEventListener("error", (e) => {
    showError((e as CustomEvent<{ message: string }>).detail.message);
    update();
  });
  viewer.addEventListener("nodeerror", (e) =>
    showError((e as CustomEvent<{ message: string }>).detail.message),
  );
  return viewer;
}
