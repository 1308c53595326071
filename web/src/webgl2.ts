// The WebGL2 fallback: the same shaders/render.wgsl, as the GLSL ES 3.00
// that naga generates from it (web/src/generated, kept equal to naga's
// output by player/tests/web_glsl.rs), the same pipeline state, 4× MSAA into
// a renderbuffer blitted to the canvas. naga writes no coordinate-space
// adjustment, so the view-projection uploaded here maps WebGPU's depth 0..1
// to GL's −1..1 (z' = 2z − w); x, y and the image orientation are unchanged.

import vsSplat from "./generated/vs_splat.vert.glsl";
import vsSplatAttrs from "./generated/vs_splat_attrs.vert.glsl";
import fsMain from "./generated/fs_main.frag.glsl";
import {
  ATTR_STRIDE,
  GLOBALS_BYTES,
  SAMPLES,
  SPLAT_INDICES,
  packGlobals,
  packNodeUniforms,
  uploadBytes,
} from "./gpu.js";
import type { DrawRequest, GpuNode, NodeUpload, Renderer, RendererInfo } from "./gpu.js";

interface GlNode extends GpuNode {
  vao: WebGLVertexArrayObject;
  records: WebGLBuffer;
  attrs: WebGLBuffer | null;
  uniforms: WebGLBuffer;
}

/** Column-major view-projection with depth remapped from 0..1 to −1..1. */
export function glDepth(m: Float32Array): Float32Array {
  const o = new Float32Array(m);
  for (let c = 0; c < 4; c++) o[4 * c + 2] = 2 * m[4 * c + 2]! - m[4 * c + 3]!;
  return o;
}

export class WebGl2Renderer implements Renderer {
  readonly info: RendererInfo;
  private gl: WebGL2RenderingContext;
  private programs: [WebGLProgram, WebGLProgram];
  private globals: WebGLBuffer;
  private indices: WebGLBuffer;
  private fbo: {
    w: number;
    h: number;
    ms: WebGLFramebuffer;
    resolve: WebGLFramebuffer;
    rbs: WebGLRenderbuffer[];
  } | null = null;
  private samples: number;

  private constructor(gl: WebGL2RenderingContext, info: RendererInfo) {
    this.gl = gl;
    this.info = info;
    this.samples = Math.min(SAMPLES, gl.getParameter(gl.MAX_SAMPLES) as number);
    this.programs = [this.program(vsSplat), this.program(vsSplatAttrs)];
    this.globals = gl.createBuffer()!;
    gl.bindBuffer(gl.UNIFORM_BUFFER, this.globals);
    gl.bufferData(gl.UNIFORM_BUFFER, GLOBALS_BYTES, gl.DYNAMIC_DRAW);
    this.indices = gl.createBuffer()!;
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.indices);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, SPLAT_INDICES, gl.STATIC_DRAW);
  }

  /** A WebGL2 renderer on `canvas`, or the reason there is none. */
  static create(canvas: HTMLCanvasElement): WebGl2Renderer | string {
    const gl = canvas.getContext("webgl2", {
      antialias: false,
      depth: false,
      alpha: false,
      preserveDrawingBuffer: true,
    });
    if (!gl) return "this browser has no WebGL2";
    const dbg = gl.getExtension("WEBGL_debug_renderer_info");
    const renderer = String(gl.getParameter(dbg ? dbg.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    const vendor = String(gl.getParameter(dbg ? dbg.UNMASKED_VENDOR_WEBGL : gl.VENDOR));
    const info: RendererInfo = {
      kind: "webgl2",
      vendor,
      architecture: "",
      description: renderer,
      isFallbackAdapter: /swiftshader|llvmpipe|software/i.test(renderer),
    };
    try {
      return new WebGl2Renderer(gl, info);
    } catch (e) {
      return String(e instanceof Error ? e.message : e);
    }
  }

  private program(vs: string): WebGLProgram {
    const gl = this.gl;
    const shader = (type: number, src: string) => {
      const s = gl.createShader(type)!;
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
        throw new Error(`GLSL compile failed: ${gl.getShaderInfoLog(s)}`);
      }
      return s;
    };
    const p = gl.createProgram()!;
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fsMain));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) {
      throw new Error(`GLSL link failed: ${gl.getProgramInfoLog(p)}`);
    }
    // naga names a uniform block per stage: bind both stages' Globals to 0, Node to 1.
    const bind = (name: string, point: number) => {
      const i = gl.getUniformBlockIndex(p, name);
      if (i !== gl.INVALID_INDEX) gl.uniformBlockBinding(p, i, point);
    };
    bind("Globals_block_0Vertex", 0);
    bind("Globals_block_0Fragment", 0);
    bind("Node_block_1Vertex", 1);
    return p;
  }

  upload(n: NodeUpload): GpuNode {
    const { records, attrs } = n;
    const gl = this.gl;
    const vao = gl.createVertexArray()!;
    gl.bindVertexArray(vao);
    const rec = gl.createBuffer()!;
    gl.bindBuffer(gl.ARRAY_BUFFER, rec);
    gl.bufferData(gl.ARRAY_BUFFER, records, gl.STATIC_DRAW);
    const words = [4, 4, 4, 2];
    words.forEach((n, loc) => {
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribIPointer(loc, n, gl.UNSIGNED_INT, 56, 16 * loc);
      gl.vertexAttribDivisor(loc, 1);
    });
    let att: WebGLBuffer | null = null;
    if (attrs) {
      att = gl.createBuffer()!;
      gl.bindBuffer(gl.ARRAY_BUFFER, att);
      gl.bufferData(gl.ARRAY_BUFFER, attrs, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(4);
      gl.vertexAttribPointer(4, 4, gl.UNSIGNED_BYTE, true, ATTR_STRIDE, 0);
      gl.vertexAttribDivisor(4, 1);
      gl.enableVertexAttribArray(5);
      gl.vertexAttribIPointer(5, 1, gl.UNSIGNED_SHORT, ATTR_STRIDE, 4);
      gl.vertexAttribDivisor(5, 1);
      gl.enableVertexAttribArray(6);
      gl.vertexAttribIPointer(6, 1, gl.UNSIGNED_BYTE, ATTR_STRIDE, 6);
      gl.vertexAttribDivisor(6, 1);
    }
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.indices);
    gl.bindVertexArray(null);
    const uniforms = gl.createBuffer()!;
    gl.bindBuffer(gl.UNIFORM_BUFFER, uniforms);
    gl.bufferData(gl.UNIFORM_BUFFER, packNodeUniforms(n), gl.STATIC_DRAW);
    const node: GlNode = {
      splatCount: n.splatCount,
      bytes: uploadBytes(n),
      vao,
      records: rec,
      attrs: att,
      uniforms,
    };
    return node;
  }

  release(node: GpuNode): void {
    const gl = this.gl;
    const n = node as GlNode;
    gl.deleteVertexArray(n.vao);
    gl.deleteBuffer(n.records);
    if (n.attrs) gl.deleteBuffer(n.attrs);
    gl.deleteBuffer(n.uniforms);
  }

  private ensureFbo(w: number, h: number) {
    const gl = this.gl;
    if (this.fbo && this.fbo.w === w && this.fbo.h === h) return this.fbo;
    if (this.fbo) {
      gl.deleteFramebuffer(this.fbo.ms);
      gl.deleteFramebuffer(this.fbo.resolve);
      this.fbo.rbs.forEach((r) => gl.deleteRenderbuffer(r));
    }
    const ms = gl.createFramebuffer()!;
    gl.bindFramebuffer(gl.FRAMEBUFFER, ms);
    const color = gl.createRenderbuffer()!;
    gl.bindRenderbuffer(gl.RENDERBUFFER, color);
    gl.renderbufferStorageMultisample(gl.RENDERBUFFER, this.samples, gl.RGBA8, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, color);
    const depth = gl.createRenderbuffer()!;
    gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
    gl.renderbufferStorageMultisample(gl.RENDERBUFFER, this.samples, gl.DEPTH_COMPONENT32F, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
    const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
    if (status !== gl.FRAMEBUFFER_COMPLETE)
      throw new Error(`WebGL2 framebuffer incomplete (${status})`);
    // The single-sample RGBA8 target the samples resolve into (same format), read back and blitted to the canvas.
    const resolve = gl.createFramebuffer()!;
    gl.bindFramebuffer(gl.FRAMEBUFFER, resolve);
    const single = gl.createRenderbuffer()!;
    gl.bindRenderbuffer(gl.RENDERBUFFER, single);
    gl.renderbufferStorage(gl.RENDERBUFFER, gl.RGBA8, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, single);
    this.fbo = { w, h, ms, resolve, rbs: [color, depth, single] };
    return this.fbo;
  }

  async draw(req: DrawRequest): Promise<Uint8Array | null> {
    const { globals, background, nodes, withAttrs, width, height, readback } = req;
    const gl = this.gl;
    if (gl.isContextLost()) throw new Error("the WebGL2 context was lost");
    const fbo = this.ensureFbo(width, height);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo.ms);
    gl.viewport(0, 0, width, height);
    gl.disable(gl.CULL_FACE);
    gl.disable(gl.BLEND);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LESS);
    gl.depthMask(true);
    gl.clearColor(background[0] / 255, background[1] / 255, background[2] / 255, 1);
    gl.clearDepth(1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.bindBuffer(gl.UNIFORM_BUFFER, this.globals);
    gl.bufferSubData(
      gl.UNIFORM_BUFFER,
      0,
      new Uint8Array(packGlobals(globals, glDepth(globals.viewProj))),
    );
    gl.bindBufferBase(gl.UNIFORM_BUFFER, 0, this.globals);
    gl.useProgram(this.programs[withAttrs ? 1 : 0]);
    for (const node of nodes) {
      const n = node as GlNode;
      gl.bindBufferBase(gl.UNIFORM_BUFFER, 1, n.uniforms);
      gl.bindVertexArray(n.vao);
      gl.drawElementsInstanced(gl.TRIANGLES, 24, gl.UNSIGNED_SHORT, 0, n.splatCount);
    }
    gl.bindVertexArray(null);
    // Resolve the samples, then copy to the canvas.
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fbo.ms);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, fbo.resolve);
    gl.blitFramebuffer(0, 0, width, height, 0, 0, width, height, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fbo.resolve);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, null);
    gl.blitFramebuffer(0, 0, width, height, 0, 0, width, height, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    if (!readback) {
      gl.bindFramebuffer(gl.FRAMEBUFFER, null);
      return null;
    }
    const raw = new Uint8Array(width * height * 4);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fbo.resolve);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, raw);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    const pixels = new Uint8Array(width * height * 4);
    for (let y = 0; y < height; y++) {
      pixels.set(
        raw.subarray((height - 1 - y) * width * 4, (height - y) * width * 4),
        y * width * 4,
      );
    }
    return pixels;
  }

  destroy(): void {
    this.gl.getExtension("WEBGL_lose_context")?.loseContext();
  }
}
