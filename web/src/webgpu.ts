// The WebGPU backend: shaders/render.wgsl itself (bundled as text by esbuild),
// the native pipeline state (triangle list, no culling, depth32float less,
// 4× MSAA, no blending), one vertex buffer of records per node and one of
// repacked attributes, a 32-byte `Node` uniform per node.

import wgsl from "../../shaders/render.wgsl";
import {
  ATTR_STRIDE,
  GLOBALS_BYTES,
  NODE_UNIFORM_BYTES,
  SAMPLES,
  SPLAT_INDICES,
  packGlobals,
  packNodeUniforms,
  uploadBytes,
} from "./gpu.js";
import type { DrawRequest, GpuNode, NodeUpload, Renderer, RendererInfo } from "./gpu.js";

interface WebGpuNode extends GpuNode {
  records: GPUBuffer;
  attrs: GPUBuffer | null;
  uniforms: GPUBuffer;
  bindGroup: GPUBindGroup;
}

const SPLAT_LAYOUT: GPUVertexBufferLayout = {
  arrayStride: 56,
  stepMode: "instance",
  attributes: [
    { format: "uint32x4", offset: 0, shaderLocation: 0 },
    { format: "uint32x4", offset: 16, shaderLocation: 1 },
    { format: "uint32x4", offset: 32, shaderLocation: 2 },
    { format: "uint32x2", offset: 48, shaderLocation: 3 },
  ],
};
// The repacked attributes; the shader reads the first component of the
// two-component formats (intensity at 4, classification at 6).
const ATTR_LAYOUT: GPUVertexBufferLayout = {
  arrayStride: ATTR_STRIDE,
  stepMode: "instance",
  attributes: [
    { format: "unorm8x4", offset: 0, shaderLocation: 4 },
    { format: "uint16x2", offset: 4, shaderLocation: 5 },
    { format: "uint8x2", offset: 6, shaderLocation: 6 },
  ],
};

export class WebGpuRenderer implements Renderer {
  readonly info: RendererInfo;
  private device: GPUDevice;
  private context: GPUCanvasContext | null;
  private canvasFormat: GPUTextureFormat;
  private module: GPUShaderModule;
  private layout: GPUPipelineLayout;
  private nodeLayout: GPUBindGroupLayout;
  private globalsBuffer: GPUBuffer;
  private globalsGroup: GPUBindGroup;
  private indices: GPUBuffer;
  private pipelines = new Map<string, GPURenderPipeline>();
  private targets: {
    w: number;
    h: number;
    format: string;
    msaa: GPUTexture;
    depth: GPUTexture;
  } | null = null;
  private lost: string | null = null;

  /** Without presentation: frames are drawn offscreen, read back and put on the canvas in 2D. */
  private canvas2d: CanvasRenderingContext2D | null = null;

  private constructor(
    device: GPUDevice,
    adapterInfo: RendererInfo,
    canvas: HTMLCanvasElement | null,
    present: boolean,
  ) {
    this.device = device;
    this.info = adapterInfo;
    device.lost.then((l) => {
      this.lost = `the WebGPU device was lost: ${l.message}`;
    });
    this.canvasFormat = navigator.gpu.getPreferredCanvasFormat();
    this.context = null;
    if (canvas && !present) this.canvas2d = canvas.getContext("2d");
    if (canvas && present) {
      try {
        const ctx = canvas.getContext("webgpu");
        if (ctx) {
          ctx.configure({ device, format: this.canvasFormat, alphaMode: "opaque" });
          this.context = ctx;
        }
      } catch {
        this.context = null; // headless browsers may not present: readback still works
      }
    }
    this.module = device.createShaderModule({ label: "render.wgsl", code: wgsl });
    const entry = (): GPUBindGroupLayoutEntry => ({
      binding: 0,
      visibility: GPUShaderStage.VERTEX | GPUShaderStage.FRAGMENT,
      buffer: { type: "uniform" },
    });
    const globalsLayout = device.createBindGroupLayout({ entries: [entry()] });
    this.nodeLayout = device.createBindGroupLayout({ entries: [entry()] });
    this.layout = device.createPipelineLayout({
      bindGroupLayouts: [globalsLayout, this.nodeLayout],
    });
    this.globalsBuffer = device.createBuffer({
      size: GLOBALS_BYTES,
      usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
    });
    this.globalsGroup = device.createBindGroup({
      layout: globalsLayout,
      entries: [{ binding: 0, resource: { buffer: this.globalsBuffer } }],
    });
    this.indices = device.createBuffer({
      size: SPLAT_INDICES.byteLength,
      usage: GPUBufferUsage.INDEX | GPUBufferUsage.COPY_DST,
    });
    device.queue.writeBuffer(this.indices, 0, SPLAT_INDICES);
  }

  /** A WebGPU renderer, or `null` with the reason when the browser has no usable adapter. */
  static async create(
    canvas: HTMLCanvasElement | null,
    present = true,
  ): Promise<WebGpuRenderer | string> {
    if (!("gpu" in navigator) || !navigator.gpu) return "this browser has no WebGPU";
    const adapter = await navigator.gpu.requestAdapter();
    if (!adapter) return "WebGPU has no adapter";
    const device = await adapter.requestDevice();
    const ai = adapter.info;
    const fallback =
      (ai as GPUAdapterInfo & { isFallbackAdapter?: boolean }).isFallbackAdapter ??
      (adapter as GPUAdapter & { isFallbackAdapter?: boolean }).isFallbackAdapter ??
      false;
    const info: RendererInfo = {
      kind: "webgpu",
      vendor: ai.vendor,
      architecture: ai.architecture,
      description: ai.description || ai.device,
      isFallbackAdapter: fallback,
    };
    const r = new WebGpuRenderer(device, info, canvas, present);
    const errors: string[] = [];
    device.pushErrorScope("validation");
    r.pipeline(false, "rgba8unorm");
    r.pipeline(true, "rgba8unorm");
    const e = await device.popErrorScope();
    if (e) errors.push(e.message);
    if (errors.length) return `WebGPU pipeline creation failed: ${errors.join("; ")}`;
    return r;
  }

  private pipeline(withAttrs: boolean, format: GPUTextureFormat): GPURenderPipeline {
    const key = `${withAttrs}:${format}`;
    let p = this.pipelines.get(key);
    if (!p) {
      p = this.device.createRenderPipeline({
        label: withAttrs ? "vs_splat_attrs" : "vs_splat",
        layout: this.layout,
        vertex: {
          module: this.module,
          entryPoint: withAttrs ? "vs_splat_attrs" : "vs_splat",
          buffers: withAttrs ? [SPLAT_LAYOUT, ATTR_LAYOUT] : [SPLAT_LAYOUT],
        },
        primitive: { topology: "triangle-list", cullMode: "none" },
        depthStencil: { format: "depth32float", depthWriteEnabled: true, depthCompare: "less" },
        multisample: { count: SAMPLES },
        fragment: { module: this.module, entryPoint: "fs_main", targets: [{ format }] },
      });
      this.pipelines.set(key, p);
    }
    return p;
  }

  upload(n: NodeUpload): GpuNode {
    const { records, attrs } = n;
    const d = this.device;
    const mk = (data: Uint8Array, usage: number) => {
      const b = d.createBuffer({
        size: Math.ceil(data.byteLength / 4) * 4,
        usage: usage | GPUBufferUsage.COPY_DST,
      });
      if (data.byteLength % 4 === 0) d.queue.writeBuffer(b, 0, data as Uint8Array<ArrayBuffer>);
      else {
        const padded = new Uint8Array(Math.ceil(data.byteLength / 4) * 4);
        padded.set(data);
        d.queue.writeBuffer(b, 0, padded);
      }
      return b;
    };
    const rec = mk(records, GPUBufferUsage.VERTEX);
    const att = attrs ? mk(attrs, GPUBufferUsage.VERTEX) : null;
    const uniforms = d.createBuffer({
      size: NODE_UNIFORM_BYTES,
      usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
    });
    d.queue.writeBuffer(uniforms, 0, packNodeUniforms(n));
    const bindGroup = d.createBindGroup({
      layout: this.nodeLayout,
      entries: [{ binding: 0, resource: { buffer: uniforms } }],
    });
    const node: WebGpuNode = {
      splatCount: n.splatCount,
      bytes: uploadBytes(n),
      records: rec,
      attrs: att,
      uniforms,
      bindGroup,
    };
    return node;
  }

  release(node: GpuNode): void {
    const n = node as WebGpuNode;
    n.records.destroy();
    n.attrs?.destroy();
    n.uniforms.destroy();
  }

  private ensureTargets(w: number, h: number, format: GPUTextureFormat) {
    const t = this.targets;
    if (t && t.w === w && t.h === h && t.format === format) return t;
    t?.msaa.destroy();
    t?.depth.destroy();
    const size = { width: w, height: h };
    this.targets = {
      w,
      h,
      format,
      msaa: this.device.createTexture({
        size,
        format,
        sampleCount: SAMPLES,
        usage: GPUTextureUsage.RENDER_ATTACHMENT,
      }),
      depth: this.device.createTexture({
        size,
        format: "depth32float",
        sampleCount: SAMPLES,
        usage: GPUTextureUsage.RENDER_ATTACHMENT,
      }),
    };
    return this.targets;
  }

  async draw(req: DrawRequest): Promise<Uint8Array | null> {
    const { globals, background, nodes, withAttrs, width, height, readback } = req;
    if (this.lost) throw new Error(this.lost);
    const d = this.device;
    const toCanvas = !readback && this.context !== null;
    if (!readback && !toCanvas) {
      // No presentation (headless browsers): offscreen, then onto the canvas in 2D.
      if (!this.canvas2d) return null;
      const px = await this.draw({ ...req, readback: true });
      this.canvas2d.putImageData(
        new ImageData(new Uint8ClampedArray(px!.buffer as ArrayBuffer), width, height),
        0,
        0,
      );
      return null;
    }
    const format: GPUTextureFormat = toCanvas ? this.canvasFormat : "rgba8unorm";
    const targets = this.ensureTargets(width, height, format);
    let resolve: GPUTexture;
    let tmp: GPUTexture | null = null;
    if (toCanvas) {
      resolve = this.context!.getCurrentTexture();
    } else {
      tmp = d.createTexture({
        size: { width, height },
        format: "rgba8unorm",
        usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC,
      });
      resolve = tmp;
    }
    d.queue.writeBuffer(this.globalsBuffer, 0, packGlobals(globals));
    const enc = d.createCommandEncoder();
    const pass = enc.beginRenderPass({
      colorAttachments: [
        {
          view: targets.msaa.createView(),
          resolveTarget: resolve.createView(),
          clearValue: {
            r: background[0] / 255,
            g: background[1] / 255,
            b: background[2] / 255,
            a: 1,
          },
          loadOp: "clear",
          storeOp: "discard",
        },
      ],
      depthStencilAttachment: {
        view: targets.depth.createView(),
        depthClearValue: 1,
        depthLoadOp: "clear",
        depthStoreOp: "discard",
      },
    });
    pass.setPipeline(this.pipeline(withAttrs, format));
    pass.setBindGroup(0, this.globalsGroup);
    pass.setIndexBuffer(this.indices, "uint16");
    for (const node of nodes) {
      const n = node as WebGpuNode;
      pass.setBindGroup(1, n.bindGroup);
      pass.setVertexBuffer(0, n.records);
      if (withAttrs && n.attrs) pass.setVertexBuffer(1, n.attrs);
      pass.drawIndexed(24, n.splatCount);
    }
    pass.end();
    let out: GPUBuffer | null = null;
    const bytesPerRow = Math.ceil((width * 4) / 256) * 256;
    if (tmp) {
      out = d.createBuffer({
        size: bytesPerRow * height,
        usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ,
      });
      enc.copyTextureToBuffer({ texture: tmp }, { buffer: out, bytesPerRow }, { width, height });
    }
    d.queue.submit([enc.finish()]);
    if (!out) {
      await d.queue.onSubmittedWorkDone();
      return null;
    }
    await out.mapAsync(GPUMapMode.READ);
    const mapped = new Uint8Array(out.getMappedRange());
    const pixels = new Uint8Array(width * height * 4);
    for (let y = 0; y < height; y++) {
      pixels.set(mapped.subarray(y * bytesPerRow, y * bytesPerRow + width * 4), y * width * 4);
    }
    out.unmap();
    out.destroy();
    tmp?.destroy();
    return pixels;
  }

  destroy(): void {
    this.device.destroy();
  }
}
