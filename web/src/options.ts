// Viewer options from a query string or element attributes, named as the
// native flags: file, eye, target, up, fov, view, color, budget, sse, background
// (world coordinates), plus renderer (auto, webgpu, webgl2).

import { COLOR_MODES, type ColorMode, type ViewerOptions } from "./viewer.js";

function vec3(s: string, name: string): [number, number, number] {
  const p = s.split(",").map((x) => Number(x.trim()));
  if (p.length !== 3 || !p.every(Number.isFinite)) {
    throw new Error(`${name} wants 3 comma-separated numbers, got "${s}"`);
  }
  return [p[0]!, p[1]!, p[2]!];
}

/** Options from named string values (`get(name)` is null when absent); throws on bad values. */
export function parseOptions(get: (name: string) => string | null): ViewerOptions {
  const o: ViewerOptions = {};
  const eye = get("eye");
  if (eye) o.eye = vec3(eye, "eye");
  const target = get("target");
  if (target) o.target = vec3(target, "target");
  const up = get("up");
  if (up) o.up = vec3(up, "up");
  const fov = get("fov");
  if (fov) {
    const f = Number(fov);
    if (!(f > 0 && f < 180))
      throw new Error(`fov wants degrees strictly between 0 and 180, got "${fov}"`);
    o.fov = f;
  }
  const view = get("view");
  if (view && view !== "default") {
    const m = /^scanner(?::(\d+))?$/.exec(view);
    if (!m) throw new Error(`view wants default, scanner or scanner:N, got "${view}"`);
    if (o.eye || o.target)
      throw new Error("view=scanner sets the eye and target: give one or the other");
    o.view = Number(m[1] ?? 0);
  }
  const color = get("color");
  if (color) {
    if (!(COLOR_MODES as readonly string[]).includes(color)) {
      throw new Error(`color wants ${COLOR_MODES.join(", ")}, got "${color}"`);
    }
    o.color = color as ColorMode;
  }
  const budget = get("budget");
  if (budget) {
    const b = Number(budget);
    if (!(Number.isInteger(b) && b >= 1))
      throw new Error(`budget wants a positive integer, got "${budget}"`);
    o.budget = b;
  }
  const sse = get("sse");
  if (sse) {
    const s = Number(sse);
    if (!(s > 0 && Number.isFinite(s)))
      throw new Error(`sse wants a positive number, got "${sse}"`);
    o.sse = s;
  }
  const bg = get("background");
  if (bg) {
    const p = bg.split(",").map((x) => Number(x.trim()));
    if (p.length !== 3 || !p.every((x) => Number.isInteger(x) && x >= 0 && x <= 255)) {
      throw new Error(`background wants R,G,B with integers 0-255, got "${bg}"`);
    }
    o.background = [p[0]!, p[1]!, p[2]!];
  }
  const renderer = get("renderer");
  if (renderer) {
    if (!["auto", "webgpu", "webgl2"].includes(renderer)) {
      throw new Error(`renderer wants auto, webgpu or webgl2, got "${renderer}"`);
    }
    o.renderer = renderer as ViewerOptions["renderer"];
  }
  const vram = get("vram");
  if (vram) {
    const m = /^(\d+(?:\.\d+)?)([kKmMgG]?)$/.exec(vram.trim());
    const units: Record<string, number> = { "": 1, k: 1 << 10, m: 1 << 20, g: 1 << 30 };
    const unit = units[(m?.[2] ?? "").toLowerCase()];
    if (!m || unit === undefined)
      throw new Error(`vram wants bytes, e.g. 512M or 2G, got "${vram}"`);
    o.vram = Math.floor(Number(m[1]) * unit);
  }
  const present = get("present");
  if (present) o.present = present !== "0" && present !== "false";
  return o;
}

/** The query string that reopens `file` at this view (world coordinates, as the native flags). */
export function viewQuery(
  file: string,
  view: { eye: number[]; target: number[]; up: number[]; fov: number },
  o: { color: string; budget: number; sse: number; background: number[] },
): string {
  const q = new URLSearchParams();
  const v = (a: number[]) => a.map((x) => String(Number(x.toPrecision(9)))).join(",");
  q.set("file", file);
  q.set("eye", v(view.eye));
  q.set("target", v(view.target));
  q.set("up", v(view.up));
  q.set("fov", String(Number(view.fov.toPrecision(6))));
  q.set("color", o.color);
  q.set("budget", String(o.budget));
  q.set("sse", String(o.sse));
  q.set("background", o.background.join(","));
  return q.toString().replace(/%2C/g, ",");
}
