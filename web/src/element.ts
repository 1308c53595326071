// `<osplat-viewer src="scan.osplat" color=... budget=... eye=...>`: the
// viewer as a custom element (a canvas in its shadow root, the page's
// controls, `data-state` on the element, `progress`/`error` events re-sent).

import { attachControls } from "./controls.js";
import { parseOptions } from "./options.js";
import { Viewer } from "./viewer.js";

export class OsplatViewerElement extends HTMLElement {
  static observedAttributes = ["src"];
  viewer: Viewer | null = null;
  private detach: (() => void) | null = null;
  private canvas: HTMLCanvasElement;
  private message: HTMLDivElement;

  constructor() {
    super();
    const shadow = this.attachShadow({ mode: "open" });
    const style = document.createElement("style");
    style.textContent =
      ":host{display:block;position:relative;width:100%;height:400px}" +
      "canvas{width:100%;height:100%;display:block;outline:none}" +
      "div{position:absolute;left:8px;bottom:8px;font:13px sans-serif;color:#b00;background:#fffd;padding:2px 6px}";
    this.canvas = document.createElement("canvas");
    this.message = document.createElement("div");
    this.message.hidden = true;
    shadow.append(style, this.canvas, this.message);
  }

  connectedCallback(): void {
    this.start();
  }

  disconnectedCallback(): void {
    this.stop();
  }

  attributeChangedCallback(): void {
    if (this.isConnected) this.start();
  }

  private stop() {
    this.detach?.();
    this.viewer?.destroy();
    this.viewer = null;
  }

  private start() {
    this.stop();
    const src = this.getAttribute("src");
    this.dataset.state = "loading";
    if (!src) {
      this.dataset.state = "error";
      return;
    }
    const show = (m: string) => {
      this.message.textContent = m;
      this.message.hidden = false;
    };
    let options;
    try {
      options = parseOptions((n) => this.getAttribute(n));
    } catch (e) {
      this.dataset.state = "error";
      show(e instanceof Error ? e.message : String(e));
      return;
    }
    const v = new Viewer(this.canvas, new URL(src, document.baseURI).href, options);
    this.viewer = v;
    this.detach = attachControls(v);
    v.addEventListener("statechange", () => (this.dataset.state = v.state));
    for (const name of ["progress", "error", "nodeerror", "converged"]) {
      v.addEventListener(name, (e) => {
        const d = (e as CustomEvent).detail;
        if (name === "error" || name === "nodeerror") show((d as { message: string }).message);
        this.dispatchEvent(new CustomEvent(name, { detail: d }));
      });
    }
  }
}

/** Define `<osplat-viewer>` (once). */
export function defineElement(name = "osplat-viewer"): void {
  if (typeof customElements !== "undefined" && !customElements.get(name)) {
    customElements.define(name, OsplatViewerElement);
  }
}
