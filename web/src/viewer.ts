// `Viewer`: plays an .osplat file from a URL into a canvas. The first
// request reads a prefix (the header, the tables and, root first, the
// coarse nodes); then the nodes the view needs, in the order the selection
// wants them (parents before children: only children of resident nodes are
// ever wanted), a few requests in flight, adjacent nodes coalesced into one
// range, every node checked (xxh3, finite scales) before upload, least
// recently used nodes evicted beyond the byte budget. Only plain
// `Range: bytes=a-b` requests: CORS-safelisted, no preflight, no need to
// read `Content-Range`; a `200` answer means the server ignores Range and
// stops the viewer. No SharedArrayBuffer, no workers, no COOP/COEP.

import * as cam from "./camera.js";
import {
  checkNode,
  parsePrefix,
  firstFrameNeeded,
  upVector,
  type Attribute,
  type OsplatHeader,
} from "./format.js";
import {
  ATTR_STRIDE,
  type Globals,
  type GpuNode,
  type Renderer,
  type RendererInfo,
} from "./gpu.js";
import { nodeTable, select, type Budgets, type SelectNode, type Selection } from "./select.js";
import { WebGl2Renderer } from "./webgl2.js";
import { WebGpuRenderer } from "./webgpu.js";

/** Colour modes in the order the C key cycles (`ColorMode::ALL`), index = shader code. */
export const COLOR_MODES = [
  "rgb",
  "intensity",
  "classification",
  "elevation",
  "normal",
  "none",
] as const;
export type ColorMode = (typeof COLOR_MODES)[number];

/** Viewer options; camera positions are WORLD coordinates (the file's origin + local), as the native flags. */
export interface ViewerOptions {
  eye?: [number, number, number];
  target?: [number, number, number];
  up?: [number, number, number];
  fov?: number;
  /** The initial view from the file's scanner N (`view=scanner:N`, native `--view`); absent: the default view. */
  view?: number;
  color?: ColorMode;
  /** Most splats drawn (default 2 000 000). */
  budget?: number;
  /** Screen-space error threshold, pixels (default 1.5). */
  sse?: number;
  /** GPU memory for resident nodes, bytes (default: 3 × the budget's bytes, at least 64 MiB), as native `--vram`. */
  vram?: number;
  /** Background R, G, B 0..255 (default white). */
  background?: [number, number, number];
  /** "auto" (WebGPU, else WebGL2), "webgpu" or "webgl2". */
  renderer?: "auto" | "webgpu" | "webgl2";
  /** Requests in flight (default 5). */
  maxInFlight?: number;
  /** Bytes of the first request (default 262 144). */
  prefixBytes?: number;
  /** Most bytes of one coalesced request (default 4 MiB). */
  maxRequestBytes?: number;
  /** WebGPU: present to the canvas (default true); false draws offscreen and copies each frame in 2D (headless browsers). */
  present?: boolean;
}

/** Streaming figures, in the `progress` event and `viewer.stats`. */
export interface ViewerStats {
  requests: number;
  bytesFetched: number;
  nodes: number;
  residentNodes: number;
  residentBytes: number;
  damagedNodes: number;
  inFlight: number;
  wanted: number;
  drawnNodes: number;
  drawnSplats: number;
  evictedNodes: number;
  /** Milliseconds from the start to the first frame that drew something. */
  firstFrameMs: number | null;
  /** Bytes fetched when that frame was drawn. */
  firstFrameBytes: number | null;
  /** Responses that frame was made from (the prefix alone: 1). */
  firstFrameResponses: number | null;
  /** Responses received (bodies read). */
  responses: number;
}

export type ViewerState = "loading" | "converged" | "error";

/** Default splat budget: a browser cannot tell its GPU class. */
export const DEFAULT_BUDGET = 2_000_000;
/** Default screen-space error threshold (`DEFAULT_SSE_PX`). */
export const DEFAULT_SSE = 1.5;
/** Bytes charged per node beyond its data (`NODE_OVERHEAD_BYTES`). */
export const NODE_OVERHEAD_BYTES = 4096;

/** `default_vram`: 3 × the budget's bytes, at least 64 MiB, at most 8 × 256 MiB. */
export function defaultVram(budget: number, bytesPerSplat: number): number {
  return Math.min(Math.max(budget * bytesPerSplat * 3, 64 << 20), 8 * (256 << 20));
}

class RangeIgnored extends Error {}

interface AttrSource {
  mask: number;
  rgba: Attribute | undefined;
  intensity: Attribute | undefined;
  classification: Attribute | undefined;
}

export class Viewer extends EventTarget {
  readonly canvas: HTMLCanvasElement;
  readonly url: string;
  readonly options: ViewerOptions;
  state: ViewerState = "loading";
  /** What went wrong (state `error`) or what was skipped (bad nodes). */
  messages: string[] = [];
  header: OsplatHeader | null = null;
  renderer: Renderer | null = null;
  camera: cam.Camera | null = null;
  colorMode: ColorMode = "none";
  halfSplats = false;
  budget: number;
  sse: number;
  background: [number, number, number];
  selection: Selection | null = null;
  readonly stats: ViewerStats = {
    requests: 0,
    bytesFetched: 0,
    nodes: 0,
    residentNodes: 0,
    residentBytes: 0,
    damagedNodes: 0,
    inFlight: 0,
    wanted: 0,
    drawnNodes: 0,
    drawnSplats: 0,
    evictedNodes: 0,
    firstFrameMs: null,
    firstFrameBytes: null,
    firstFrameResponses: null,
    responses: 0,
  };

  private t0 = performance.now();
  private table: SelectNode[] = [];
  private gpu: (GpuNode | null)[] = [];
  private resident: boolean[] = [];
  private damaged: boolean[] = [];
  private loading: boolean[] = [];
  private lastUsed: number[] = [];
  private frameNo = 0;
  private attrs: AttrSource | null = null;
  private intensityMax = 65535;
  private abort = new AbortController();
  private dirty = true;
  private drawing = false;
  private rafPending = false;
  private destroyed = false;
  private stopped = false;
  private ready: Promise<void>;

  constructor(canvas: HTMLCanvasElement, url: string, options: ViewerOptions = {}) {
    super();
    this.canvas = canvas;
    this.url = url;
    this.options = options;
    this.budget = Math.max(1, Math.floor(options.budget ?? DEFAULT_BUDGET));
    this.sse = options.sse ?? DEFAULT_SSE;
    this.background = options.background ?? [255, 255, 255];
    this.ready = this.start().catch((e: unknown) => this.fail(e));
  }

  /** Resolves once the file's tables are read and the renderer is up (or failed). */
  whenReady(): Promise<void> {
    return this.ready;
  }

  /** Resolves when streaming has settled for the view (`converged`) or rejects on `error`. */
  whenSettled(): Promise<void> {
    return new Promise((resolve, reject) => {
      const check = () => {
        if (this.state === "converged") resolve();
        else if (this.state === "error") reject(new Error(this.messages.join("; ")));
        else return false;
        this.removeEventListener("statechange", check);
        return true;
      };
      if (!check()) this.addEventListener("statechange", check);
    });
  }

  /** The backend in use. */
  get rendererInfo(): RendererInfo | null {
    return this.renderer?.info ?? null;
  }

  private setState(s: ViewerState) {
    if (this.state === s) return;
    if (this.state === "error") return; // final
    this.state = s;
    this.dispatchEvent(new CustomEvent("statechange", { detail: { state: s } }));
    if (s === "converged") this.dispatchEvent(new CustomEvent("converged", { detail: this.stats }));
  }

  private fail(e: unknown) {
    if (this.destroyed) return;
    const message = e instanceof Error ? e.message : String(e);
    this.messages.push(message);
    this.abort.abort();
    if (this.state === "error") return;
    // Stopped: the canvas shows the background only.
    this.stopped = true;
    if (this.renderer && this.header && this.camera) {
      void this.drawFrame([], false).catch(() => undefined);
    }
    this.state = "loading";
    this.setState("error");
    this.dispatchEvent(new CustomEvent("error", { detail: { message } }));
  }

  private progress() {
    this.dispatchEvent(new CustomEvent("progress", { detail: { ...this.stats } }));
  }

  /** One Range request `[start, end)`; the body, which may be shorter at the end of the file. */
  private async fetchRange(start: number, end: number): Promise<Uint8Array> {
    this.stats.requests++;
    let res: Response;
    try {
      res = await fetch(this.url, {
        headers: { Range: `bytes=${start}-${end - 1}` },
        signal: this.abort.signal,
        cache: "no-store",
      });
    } catch (e) {
      throw new Error(`cannot fetch ${this.url}: ${e instanceof Error ? e.message : String(e)}`);
    }
    if (res.status === 200) {
      this.abort.abort();
      throw new RangeIgnored(
        `the server ignores Range requests (it answered 200 with the whole file to a request for bytes ${start}-${end - 1}): ` +
          `stopped instead of downloading ${this.url} whole. Serve it from a host that supports Range (HTTP 206), e.g. \`octaplay serve\`.`,
      );
    }
    if (res.status === 416) {
      await res.body?.cancel();
      return new Uint8Array(0); // beyond the end: the file is shorter than its header says
    }
    if (res.status !== 206) {
      await res.body?.cancel();
      throw new Error(`cannot fetch ${this.url}: HTTP ${res.status} ${res.statusText}`.trim());
    }
    let body: Uint8Array;
    try {
      body = new Uint8Array(await res.arrayBuffer());
    } catch (e) {
      throw new Error(
        `cannot read bytes ${start}-${end - 1} of ${this.url}: ${e instanceof Error ? e.message : String(e)}`,
      );
    }
    this.stats.bytesFetched += body.byteLength;
    this.stats.responses++;
    if (body.byteLength > end - start) {
      throw new Error(
        `${this.url}: the server sent ${body.byteLength} bytes for a ${end - start}-byte range`,
      );
    }
    return body;
  }

  private async start(): Promise<void> {
    const prefixBytes = this.options.prefixBytes ?? 262144;
    const rendererP = this.makeRenderer();
    let prefix = await this.fetchRange(0, prefixBytes);
    const need = firstFrameNeeded(prefix);
    if (need !== null && need > prefix.length && prefix.length === prefixBytes) {
      // The tables and the root are longer than the first request: read the
      // rest of both in one range (the header's own count, the root's entry).
      const rest = await this.fetchRange(prefix.length, need);
      const all = new Uint8Array(prefix.length + rest.length);
      all.set(prefix);
      all.set(rest, prefix.length);
      prefix = all;
    }
    let h: OsplatHeader;
    try {
      h = parsePrefix(prefix);
    } catch (e) {
      throw new Error(`${this.url}: ${e instanceof Error ? e.message : String(e)}`);
    }
    if (prefix.length < Math.min(prefixBytes, h.fileLength)) {
      throw new Error(
        `${this.url}: truncated: the header says ${h.fileLength} bytes, the server has ${prefix.length}`,
      );
    }
    this.header = h;
    const n = h.nodes.length;
    this.stats.nodes = n;
    this.attrs = attrSource(h);
    this.table = nodeTable(h.nodes, this.attrs ? ATTR_STRIDE : null);
    this.gpu = new Array<GpuNode | null>(n).fill(null);
    this.resident = new Array<boolean>(n).fill(false);
    this.damaged = new Array<boolean>(n).fill(false);
    this.loading = new Array<boolean>(n).fill(false);
    this.lastUsed = new Array<number>(n).fill(0);
    this.colorMode = this.options.color ?? defaultColorMode(h);
    const r = await rendererP;
    if (typeof r === "string") throw new Error(r);
    this.renderer = r;
    this.resize();
    this.camera = this.initialCamera();
    this.dispatchEvent(new CustomEvent("ready", { detail: { header: h, renderer: r.info } }));
    // Nodes that came whole with the prefix (the root at least, root first).
    for (let i = 0; i < n; i++) {
      const node = h.nodes[i]!;
      if (node.dataOffset + node.blockBytes > prefix.length) break;
      this.accept(i, prefix.subarray(node.dataOffset, node.dataOffset + node.blockBytes));
    }
    this.invalidate();
  }

  private async makeRenderer(): Promise<Renderer | string> {
    const want = this.options.renderer ?? "auto";
    let why = "";
    if (want !== "webgl2") {
      const g = await WebGpuRenderer.create(this.canvas, this.options.present ?? true).catch(
        (e: unknown) => String(e),
      );
      if (typeof g !== "string") return g;
      why = g;
      if (want === "webgpu") return `WebGPU is not available: ${g}`;
    }
    const gl = WebGl2Renderer.create(this.canvas);
    if (typeof gl === "string") return `no WebGPU (${why || "not tried"}) and no WebGL2 (${gl})`;
    return gl;
  }

  /** The camera from the options, over the web's default view (the projected box fills the frame). */
  private initialCamera(): cam.Camera {
    const h = this.header!;
    const o = this.options;
    if (o.view !== undefined) {
      const c = cam.scannerCamera(h, o.view, this.url, o.fov ?? cam.DEFAULT_FOV_Y_DEG);
      this.scannerView = o.view;
      return cam.resolveCamera({ up: o.up }, h.origin, c);
    }
    const base = cam.fitBox(
      h.boundsMin,
      h.boundsMax,
      this.aspect(),
      h.upAxis,
      o.fov ?? cam.DEFAULT_FOV_Y_DEG,
    );
    if (o.eye || o.target || o.up || o.fov !== undefined) {
      const c =
        o.eye || o.target ? cam.home(h.boundsMin, h.boundsMax, this.aspect(), h.upAxis) : base;
      return cam.resolveCamera({ eye: o.eye, target: o.target, up: o.up, fov: o.fov }, h.origin, c);
    }
    return base;
  }

  /** Back to the initial view, the options' or the default (the R key, as native's home). */
  resetView(): void {
    if (!this.header) return;
    this.camera = this.initialCamera();
    this.invalidate();
  }

  /** The scanner view shown last (-1: the default view), for the V key. */
  private scannerView = -1;

  /** The next scanner view the file records, then the default view again (the V key); false when it records none. */
  nextView(): boolean {
    if (!this.header) return false;
    const h = this.header;
    const n = cam.scannersOf(h.metadata).length;
    if (n === 0) return false;
    this.scannerView = this.scannerView + 1 < n ? this.scannerView + 1 : -1;
    this.camera =
      this.scannerView < 0
        ? cam.fitBox(h.boundsMin, h.boundsMax, this.aspect(), h.upAxis)
        : cam.scannerCamera(h, this.scannerView, this.url);
    this.invalidate();
    return true;
  }

  /** Looking down the up axis, the projected box filling the frame (the T key, `Camera::top`). */
  topView(): void {
    if (!this.header) return;
    const h = this.header;
    this.camera = cam.top(h.boundsMin, h.boundsMax, this.aspect(), h.upAxis);
    this.invalidate();
  }

  /** The next colour mode (the C key). */
  cycleColor(): void {
    const i = COLOR_MODES.indexOf(this.colorMode);
    this.colorMode = COLOR_MODES[(i + 1) % COLOR_MODES.length]!;
    this.invalidate();
  }

  setColor(m: ColorMode): void {
    this.colorMode = m;
    this.invalidate();
  }

  setBudget(splats: number): void {
    if (!(splats >= 1)) return;
    this.budget = Math.floor(splats);
    this.invalidate();
  }

  setSse(px: number): void {
    if (!(px > 0)) return;
    this.sse = px;
    this.invalidate();
  }

  /** The view in world coordinates, named as the native flags (for links). */
  view(): { eye: number[]; target: number[]; up: number[]; fov: number } | null {
    if (!this.header || !this.camera) return null;
    const o = this.header.origin;
    const c = this.camera;
    return {
      eye: c.eye.map((x, a) => x + o[a]!),
      target: c.target.map((x, a) => x + o[a]!),
      up: [...c.up],
      fov: c.fovYDeg,
    };
  }

  private aspect(): number {
    return Math.fround(Math.max(1, this.canvas.width) / Math.max(1, this.canvas.height));
  }

  /** Match the canvas to its displayed size (device pixels). */
  resize(): void {
    const dpr = globalThis.devicePixelRatio || 1;
    const w = Math.max(1, Math.round((this.canvas.clientWidth || this.canvas.width) * dpr));
    const h = Math.max(1, Math.round((this.canvas.clientHeight || this.canvas.height) * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this.invalidate();
  }

  /** Ask for a new frame (selection, requests, draw). */
  invalidate(): void {
    this.dirty = true;
    if (this.rafPending || this.destroyed) return;
    this.rafPending = true;
    const raf =
      typeof requestAnimationFrame === "function"
        ? requestAnimationFrame
        : (f: () => void) => setTimeout(f, 16);
    raf(() => {
      this.rafPending = false;
      void this.frame();
    });
  }

  private budgets(): Budgets {
    const bps = 56 + (this.attrs ? ATTR_STRIDE : 0);
    return {
      splats: this.budget,
      bytes: this.options.vram ?? defaultVram(this.budget, bps),
      node_overhead: NODE_OVERHEAD_BYTES,
      sse_px: Math.fround(this.sse),
    };
  }

  private lastViewProj: number[] = [];

  private selectNow(): Selection {
    const h = this.header!;
    const c = this.camera!;
    const aspect = this.aspect();
    this.lastViewProj = Array.from(cam.viewProj(c, aspect, h.boundsMin, h.boundsMax));
    const s = select(
      this.table,
      {
        eye: c.eye,
        view_proj: this.lastViewProj,
        fov_y_deg: c.fovYDeg,
        height_px: this.canvas.height,
      },
      this.budgets(),
      this.resident,
      this.damaged,
    );
    this.frameNo++;
    for (const i of s.touched) this.lastUsed[i] = this.frameNo;
    this.selection = s;
    return s;
  }

  private async frame(): Promise<void> {
    if (this.destroyed || !this.header || !this.renderer || !this.camera || this.state === "error")
      return;
    if (this.drawing) {
      this.dirty = true;
      return;
    }
    this.dirty = false;
    this.drawing = true;
    try {
      const s = this.selectNow();
      // What this frame is drawn from, before it asks for more.
      const from = { bytes: this.stats.bytesFetched, responses: this.stats.responses };
      this.pump(s);
      await this.drawFrame(
        s.draw.map((i) => this.gpu[i]!).filter((g) => g !== null),
        false,
      );
      this.stats.drawnNodes = s.draw.length;
      this.stats.drawnSplats = s.drawn_splats;
      this.stats.wanted = s.wanted.length;
      if (s.draw.length > 0 && this.stats.firstFrameMs === null) {
        this.stats.firstFrameMs = performance.now() - this.t0;
        this.stats.firstFrameBytes = from.bytes;
        this.stats.firstFrameResponses = from.responses;
      }
      this.dispatchEvent(
        new CustomEvent("frame", {
          detail: {
            draw: s.draw,
            viewProj: this.lastViewProj,
            bytesFetched: this.stats.bytesFetched,
          },
        }),
      );
      this.progress();
      if (s.wanted.length === 0 && this.stats.inFlight === 0) this.setState("converged");
      else this.setState("loading");
    } catch (e) {
      this.fail(e);
    } finally {
      this.drawing = false;
    }
    if (this.dirty) this.invalidate();
  }

  /** Draw the current view offscreen and return its RGBA pixels (top row first). */
  async readPixels(): Promise<Uint8Array> {
    if (!this.renderer || !this.camera || !this.header) throw new Error("nothing loaded");
    const s = this.selection ?? this.selectNow();
    const px = await this.drawFrame(
      this.stopped ? [] : s.draw.map((i) => this.gpu[i]!).filter((g) => g !== null),
      true,
    );
    return px!;
  }

  /** Draw `nodes` in the current view, over the background, at the canvas's size. */
  private drawFrame(nodes: GpuNode[], readback: boolean): Promise<Uint8Array | null> {
    return this.renderer!.draw({
      globals: this.globals(),
      background: this.background,
      nodes,
      withAttrs: this.attrs !== null,
      width: this.canvas.width,
      height: this.canvas.height,
      readback,
    });
  }

  private globals(): Globals {
    const h = this.header!;
    const c = this.camera!;
    const aspect = this.aspect();
    const upv = upVector(h.upAxis) ?? [0, 1, 0];
    const corners: number[] = [];
    for (let k = 0; k < 8; k++) {
      const p = [
        k & 1 ? h.boundsMax[0] : h.boundsMin[0],
        k & 2 ? h.boundsMax[1] : h.boundsMin[1],
        k & 4 ? h.boundsMax[2] : h.boundsMin[2],
      ];
      corners.push(Math.fround(p[0]! * upv[0] + p[1]! * upv[1] + p[2]! * upv[2]));
    }
    const lo = Math.min(...corners);
    const hi = Math.max(...corners);
    return {
      viewProj: cam.viewProj(c, aspect, h.boundsMin, h.boundsMax),
      view: cam.viewMatrix(c),
      eye: c.eye,
      mode: 0,
      halfSplats: this.halfSplats,
      colorMode: COLOR_MODES.indexOf(this.colorMode),
      attrMask: this.attrs?.mask ?? 0,
      up: upv,
      ramp: [lo, Math.max(hi, lo + 1e-6), 1 / Math.max(this.intensityMax, 1)],
    };
  }

  /** Start requests for the wanted nodes, highest priority first, coalescing neighbours. */
  private pump(s: Selection): void {
    const h = this.header!;
    const max = this.options.maxInFlight ?? 5;
    const maxBytes = this.options.maxRequestBytes ?? 4 << 20;
    const wanted = new Set<number>();
    for (const w of s.wanted)
      if (!this.loading[w.node] && !this.resident[w.node]) wanted.add(w.node);
    for (const w of s.wanted) {
      if (this.stats.inFlight >= max) break;
      const i = w.node;
      if (!wanted.has(i)) continue;
      let a = i;
      let b = i;
      let bytes = h.nodes[i]!.blockBytes;
      const fits = (k: number) => bytes + h.nodes[k]!.blockBytes <= maxBytes;
      while (b + 1 < h.nodes.length && wanted.has(b + 1) && fits(b + 1))
        bytes += h.nodes[++b]!.blockBytes;
      while (a - 1 >= 0 && wanted.has(a - 1) && fits(a - 1)) bytes += h.nodes[--a]!.blockBytes;
      for (let k = a; k <= b; k++) {
        wanted.delete(k);
        this.loading[k] = true;
      }
      void this.load(a, b);
    }
  }

  private async load(a: number, b: number, attempt = 0): Promise<void> {
    const h = this.header!;
    const start = h.nodes[a]!.dataOffset;
    const end = h.nodes[b]!.dataOffset + h.nodes[b]!.blockBytes;
    this.stats.inFlight++;
    let body: Uint8Array | null = null;
    let error: unknown = null;
    try {
      body = await this.fetchRange(start, end);
    } catch (e) {
      error = e;
    }
    this.stats.inFlight--;
    if (this.destroyed) return;
    if (error instanceof RangeIgnored || this.state === "error") {
      this.fail(error ?? new Error("stopped"));
      return;
    }
    if (error || !body) {
      if (attempt < 1) {
        void this.load(a, b, attempt + 1);
        return;
      }
      for (let k = a; k <= b; k++) {
        this.loading[k] = false;
        this.markDamaged(k, `node ${k}: ${error instanceof Error ? error.message : String(error)}`);
      }
      this.invalidate();
      return;
    }
    if (body.length < end - start) {
      // The file ends before its header says (the server has fewer bytes): refused, as the native reader does.
      this.fail(
        new Error(
          `${this.url}: truncated: the header says ${h.fileLength} bytes, but bytes ${start + body.length}-${end - 1} are not there`,
        ),
      );
      return;
    }
    for (let k = a; k <= b; k++) {
      this.loading[k] = false;
      const n = h.nodes[k]!;
      const o = n.dataOffset - start;
      this.accept(
        k,
        body.subarray(Math.min(o, body.length), Math.min(o + n.blockBytes, body.length)),
      );
    }
    this.evict();
    this.invalidate();
  }

  private markDamaged(i: number, message: string) {
    this.damaged[i] = true;
    this.stats.damagedNodes++;
    const m = `skipped ${message}`;
    this.messages.push(m);
    this.dispatchEvent(new CustomEvent("nodeerror", { detail: { node: i, message: m } }));
  }

  /** Check node `i`'s block and upload it, or mark it damaged (never drawn). */
  private accept(i: number, block: Uint8Array): void {
    const h = this.header!;
    const bad = checkNode(h, i, block);
    if (bad) {
      this.markDamaged(i, bad);
      return;
    }
    const n = h.nodes[i]!;
    const recBytes = n.splatCount * 56;
    const records = block.subarray(0, recBytes);
    let attrs: Uint8Array | null = null;
    if (this.attrs) {
      attrs = repack(block.subarray(recBytes), n.splatCount, h.attributeStride, this.attrs);
      if (i === 0 && this.attrs.intensity) this.intensityMax = intensityMax(attrs, n.splatCount);
    }
    this.gpu[i] = this.renderer!.upload({
      records,
      attrs,
      quantMin: n.quantMin,
      quantMax: n.quantMax,
      splatCount: n.splatCount,
    });
    this.resident[i] = true;
    this.stats.residentNodes++;
    this.stats.residentBytes += this.table[i]!.bytes + NODE_OVERHEAD_BYTES;
  }

  /** Evict least recently used nodes the current view does not use, beyond the byte budget. */
  private evict(): void {
    const limit = this.budgets().bytes;
    if (this.stats.residentBytes <= limit) return;
    // The view's nodes: drawn, their ancestors and siblings (touched) and the ones it asked for.
    const inUse = new Set(this.selection?.touched ?? []);
    for (const w of this.selection?.wanted ?? []) inUse.add(w.node);
    const candidates: number[] = [];
    for (let i = 1; i < this.resident.length; i++) {
      if (this.resident[i] && !inUse.has(i)) candidates.push(i);
    }
    candidates.sort((x, y) => this.lastUsed[x]! - this.lastUsed[y]!);
    for (const i of candidates) {
      if (this.stats.residentBytes <= limit) break;
      this.renderer!.release(this.gpu[i]!);
      this.gpu[i] = null;
      this.resident[i] = false;
      this.stats.residentNodes--;
      this.stats.residentBytes -= this.table[i]!.bytes + NODE_OVERHEAD_BYTES;
      this.stats.evictedNodes++;
    }
  }

  /** Stop streaming and free the GPU. */
  destroy(): void {
    this.destroyed = true;
    this.abort.abort();
    for (const g of this.gpu) if (g) this.renderer?.release(g);
    this.renderer?.destroy();
  }
}

function attrSource(h: OsplatHeader): AttrSource | null {
  const find = (name: string, type: number, count: number) =>
    h.attributes.find((a) => a.name === name && a.type === type && a.count === count);
  const rgba = find("rgba8", 1, 4);
  const intensity = find("intensity", 2, 1);
  const classification = find("classification", 1, 1);
  const mask = (rgba ? 1 : 0) | (intensity ? 2 : 0) | (classification ? 4 : 0);
  return mask ? { mask, rgba, intensity, classification } : null;
}

/** The file's attribute records as `AttrLayout::REPACKED` (8 bytes: rgba, u16 intensity, u8 class). */
function repack(src: Uint8Array, count: number, stride: number, a: AttrSource): Uint8Array {
  const out = new Uint8Array(count * ATTR_STRIDE);
  for (let j = 0; j < count; j++) {
    const s = j * stride;
    const d = j * ATTR_STRIDE;
    if (a.rgba) out.set(src.subarray(s + a.rgba.offset, s + a.rgba.offset + 4), d);
    if (a.intensity) {
      out[d + 4] = src[s + a.intensity.offset]!;
      out[d + 5] = src[s + a.intensity.offset + 1]!;
    }
    if (a.classification) out[d + 6] = src[s + a.classification.offset]!;
  }
  return out;
}

/** `intensity_max`: the 99th percentile of the root's intensities, at least 1. */
function intensityMax(repacked: Uint8Array, count: number): number {
  const v = new Uint16Array(count);
  for (let j = 0; j < count; j++) v[j] = repacked[j * 8 + 4]! | (repacked[j * 8 + 5]! << 8);
  v.sort();
  return Math.max(v[Math.floor(((count - 1) * 99) / 100)]!, 1);
}

/** `default_color_mode`: rgb with colours, elevation for georeferenced z-up lidar, else none. */
export function defaultColorMode(h: OsplatHeader): ColorMode {
  if (h.attributes.some((a) => a.name === "rgba8")) return "rgb";
  const o = h.origin;
  const far = Math.sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) > 1e4;
  const crs = h.metadata.includes('"crs"');
  return h.upAxis === 3 && (far || crs) ? "elevation" : "none";
}
