// Orbit / pan / zoom with mouse, wheel and touch (pointer events), and the
// native window's keys: R reset, T top view, V scanner views, C cycle colour,
// H half splats.
// Left-drag orbits, right- or shift-drag pans, the wheel zooms (0.9 per
// notch, as native); one finger orbits, two fingers pinch-zoom and pan.

import * as cam from "./camera.js";
import type { Viewer } from "./viewer.js";

/** Attach the controls of `viewer` to its canvas (and `keyTarget` for keys); returns a detach function. */
export function attachControls(viewer: Viewer, keyTarget: EventTarget = viewer.canvas): () => void {
  const canvas = viewer.canvas;
  canvas.style.touchAction = "none";
  if (canvas.tabIndex < 0) canvas.tabIndex = 0;
  const pointers = new Map<number, { x: number; y: number }>();
  let mode: "orbit" | "pan" = "orbit";
  let pinch: { d: number; mx: number; my: number } | null = null;
  const two = () => {
    const [a, b] = [...pointers.values()];
    return {
      d: Math.hypot(a!.x - b!.x, a!.y - b!.y),
      mx: (a!.x + b!.x) / 2,
      my: (a!.y + b!.y) / 2,
    };
  };
  const down = (e: PointerEvent) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    mode = e.button === 2 || e.shiftKey ? "pan" : "orbit";
    pinch = pointers.size === 2 ? two() : null;
    canvas.focus();
  };
  const move = (e: PointerEvent) => {
    const p = pointers.get(e.pointerId);
    const c = viewer.camera;
    if (!p || !c) return;
    const dx = e.clientX - p.x;
    const dy = e.clientY - p.y;
    p.x = e.clientX;
    p.y = e.clientY;
    const h = Math.max(1, canvas.clientHeight);
    if (pointers.size >= 2 && pinch) {
      const now = two();
      if (now.d > 0 && pinch.d > 0) cam.zoom(c, pinch.d / now.d);
      cam.pan(c, (now.mx - pinch.mx) / h, (now.my - pinch.my) / h);
      pinch = now;
    } else if (mode === "pan") {
      cam.pan(c, dx / h, dy / h);
    } else {
      cam.orbit(c, dx * 0.01, dy * 0.01);
    }
    viewer.invalidate();
  };
  const up = (e: PointerEvent) => {
    pointers.delete(e.pointerId);
    pinch = pointers.size === 2 ? two() : null;
  };
  const wheel = (e: WheelEvent) => {
    const c = viewer.camera;
    if (!c) return;
    e.preventDefault();
    const lines = e.deltaMode === 1 ? e.deltaY : e.deltaY / 100;
    cam.zoom(c, Math.pow(0.9, -lines));
    viewer.invalidate();
  };
  const key = (ev: Event) => {
    const e = ev as KeyboardEvent;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    const t = e.target as HTMLElement | null;
    if (t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA")) return;
    switch (e.key.toLowerCase()) {
      case "r":
        viewer.resetView();
        break;
      case "t":
        viewer.topView();
        break;
      case "v":
        viewer.nextView();
        break;
      case "c":
        viewer.cycleColor();
        break;
      case "h":
        viewer.halfSplats = !viewer.halfSplats;
        viewer.invalidate();
        break;
      default:
        return;
    }
    viewer.dispatchEvent(new CustomEvent("viewchange"));
  };
  const menu = (e: Event) => e.preventDefault();
  const resize = () => viewer.resize();
  canvas.addEventListener("pointerdown", down);
  canvas.addEventListener("pointermove", move);
  canvas.addEventListener("pointerup", up);
  canvas.addEventListener("pointercancel", up);
  canvas.addEventListener("wheel", wheel, { passive: false });
  canvas.addEventListener("contextmenu", menu);
  keyTarget.addEventListener("keydown", key);
  const ro = typeof ResizeObserver === "function" ? new ResizeObserver(resize) : null;
  ro?.observe(canvas);
  return () => {
    canvas.removeEventListener("pointerdown", down);
    canvas.removeEventListener("pointermove", move);
    canvas.removeEventListener("pointerup", up);
    canvas.removeEventListener("pointercancel", up);
    canvas.removeEventListener("wheel", wheel);
    canvas.removeEventListener("contextmenu", menu);
    keyTarget.removeEventListener("keydown", key);
    ro?.disconnect();
  };
}
