// What the viewer needs of a GPU backend (WebGPU in webgpu.ts, WebGL2 in
// webgl2.ts): nodes uploaded as per-instance vertex buffers, a frame drawn
// from the `Globals` uniform block of shaders/render.wgsl, and a readback.

/** The 24 indices of a splat's 8 triangles over vertex ids 0..8 (`SPLAT_INDICES`). */
export const SPLAT_INDICES = new Uint16Array([
  0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 5, 0, 5, 6, 0, 6, 7, 0, 7, 8, 0, 8, 1,
]);

/** Bytes of `struct Globals` (player/src/render.rs `Globals`). */
export const GLOBALS_BYTES = 208;
/** Bytes of `struct Node` (`NodeUniforms`). */
export const NODE_UNIFORM_BYTES = 32;
/** Stride of the repacked attribute buffer: rgba8 at 0, intensity u16 at 4, class u8 at 6 (`AttrLayout::REPACKED`). */
export const ATTR_STRIDE = 8;
/** MSAA samples, as the native player (4×). */
export const SAMPLES = 4;

/** Linear RGB of the neutral material (`NEUTRAL_MATERIAL`). */
export const NEUTRAL_MATERIAL = [0.62, 0.6, 0.56];

/** The uniforms of one frame, laid out as WGSL `Globals`. */
export interface Globals {
  viewProj: Float32Array;
  view: Float32Array;
  eye: [number, number, number];
  mode: number;
  halfSplats: boolean;
  colorMode: number;
  attrMask: number;
  up: [number, number, number];
  ramp: [number, number, number];
}

/** `Globals` as the 208 bytes of the uniform block. */
export function packGlobals(g: Globals, viewProj: Float32Array = g.viewProj): ArrayBuffer {
  const buf = new ArrayBuffer(GLOBALS_BYTES);
  const fl = new Float32Array(buf);
  const u = new Uint32Array(buf);
  fl.set(viewProj, 0);
  fl.set(g.view, 16);
  fl.set([g.eye[0], g.eye[1], g.eye[2], 1], 32);
  fl.set([NEUTRAL_MATERIAL[0]!, NEUTRAL_MATERIAL[1]!, NEUTRAL_MATERIAL[2]!, 1], 36);
  u[40] = g.mode;
  u[41] = g.halfSplats ? 1 : 0;
  u[42] = g.colorMode;
  u[43] = g.attrMask;
  fl.set([g.up[0], g.up[1], g.up[2], 0], 44);
  fl.set([g.ramp[0], g.ramp[1], g.ramp[2], 0], 48);
  return buf;
}

/** A node on the GPU (backend-specific handles inside). */
export interface GpuNode {
  splatCount: number;
  bytes: number;
}

/** What a backend says about itself (the tests assert a real adapter). */
export interface RendererInfo {
  kind: "webgpu" | "webgl2";
  /** WebGPU: adapter info; WebGL2: the (unmasked) renderer and vendor. */
  vendor: string;
  architecture: string;
  description: string;
  /** WebGPU: `GPUAdapterInfo.isFallbackAdapter` (or the adapter's); WebGL2: whether it is a software rasterizer. */
  isFallbackAdapter: boolean;
}

/** A node's data as a backend uploads it. */
export interface NodeUpload {
  /** The node records, 56 bytes per splat. */
  records: Uint8Array;
  /** The repacked attributes, 8 bytes per splat, or none. */
  attrs: Uint8Array | null;
  /** The corners of the node's quantization box. */
  quantMin: number[];
  quantMax: number[];
  splatCount: number;
}

/** The per-node uniform block (WGSL `Node`): the quantization box as two `vec4`s. */
export function packNodeUniforms(n: NodeUpload): Float32Array<ArrayBuffer> {
  const [a, b] = [n.quantMin, n.quantMax];
  return new Float32Array([a[0]!, a[1]!, a[2]!, 0, b[0]!, b[1]!, b[2]!, 0]);
}

/** The bytes of a node's buffers (`GpuNode.bytes`): records and attributes. */
export function uploadBytes(n: NodeUpload): number {
  return n.records.byteLength + (n.attrs?.byteLength ?? 0);
}

/** One frame to draw. */
export interface DrawRequest {
  globals: Globals;
  /** The background, 0..255. */
  background: [number, number, number];
  nodes: GpuNode[];
  withAttrs: boolean;
  width: number;
  height: number;
  /** Return the RGBA pixels, top row first (else draw to the canvas and return null). */
  readback: boolean;
}

/** A drawing backend. */
export interface Renderer {
  readonly info: RendererInfo;
  /** Upload a node's records and attributes. */
  upload(node: NodeUpload): GpuNode;
  release(node: GpuNode): void;
  /** Draw a frame to the canvas, or read it back (`DrawRequest.readback`). */
  draw(req: DrawRequest): Promise<Uint8Array | null>;
  destroy(): void;
}
