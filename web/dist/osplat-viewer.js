// src/select.ts
var f = Math.fround;
function frustumPlanes(m) {
  const row = (r) => [m[r], m[4 + r], m[8 + r], m[12 + r]];
  const r0 = row(0);
  const r1 = row(1);
  const r2 = row(2);
  const r3 = row(3);
  const add2 = (a, b) => [
    f(a[0] + b[0]),
    f(a[1] + b[1]),
    f(a[2] + b[2]),
    f(a[3] + b[3])
  ];
  const sub2 = (a, b) => [
    f(a[0] - b[0]),
    f(a[1] - b[1]),
    f(a[2] - b[2]),
    f(a[3] - b[3])
  ];
  return [add2(r3, r0), sub2(r3, r0), add2(r3, r1), sub2(r3, r1), r2, sub2(r3, r2)];
}
function aabbInFrustum(planes, lo, hi) {
  for (const p of planes) {
    const cx = p[0] >= 0 ? hi[0] : lo[0];
    const cy = p[1] >= 0 ? hi[1] : lo[1];
    const cz = p[2] >= 0 ? hi[2] : lo[2];
    const dot2 = f(f(f(p[0] * cx) + f(p[1] * cy)) + f(p[2] * cz));
    if (!(f(dot2 + p[3]) >= 0)) return false;
  }
  return true;
}
function boxDistance(p, lo, hi) {
  let s = 0;
  for (let a = 0; a < 3; a++) {
    const d = Math.max(f(lo[a] - p[a]), f(p[a] - hi[a]), 0);
    s = a === 0 ? f(d * d) : f(s + f(d * d));
  }
  return f(Math.sqrt(s));
}
function toRadians(deg) {
  return f(deg * f(f(Math.PI) / 180));
}
function pxPerUnit(c) {
  return f(f(c.height_px) / f(2 * f(Math.tan(f(toRadians(c.fov_y_deg) * 0.5)))));
}
var Heap = class _Heap {
  a = [];
  static less(x, y) {
    return x[0] < y[0] || x[0] === y[0] && x[1] > y[1];
  }
  push(e) {
    const a = this.a;
    a.push(e);
    let i = a.length - 1;
    while (i > 0) {
      const p = i - 1 >> 1;
      if (!_Heap.less(a[p], a[i])) break;
      [a[p], a[i]] = [a[i], a[p]];
      i = p;
    }
  }
  pop() {
    const a = this.a;
    if (a.length === 0) return void 0;
    const top2 = a[0];
    const last = a.pop();
    if (a.length > 0) {
      a[0] = last;
      let i = 0;
      for (; ; ) {
        const l = 2 * i + 1;
        const r = l + 1;
        let m = i;
        if (l < a.length && _Heap.less(a[m], a[l])) m = l;
        if (r < a.length && _Heap.less(a[m], a[r])) m = r;
        if (m === i) break;
        [a[m], a[i]] = [a[i], a[m]];
        i = m;
      }
    }
    return top2;
  }
};
function select(nodes, camera, budgets, resident, damaged) {
  const out = {
    draw: [],
    wanted: [],
    touched: [],
    culled_nodes: 0,
    drawn_splats: 0,
    working_set_bytes: 0
  };
  if (nodes.length === 0) return out;
  const isResident = (i) => resident[i] === true;
  const isDamaged = (i) => damaged[i] === true;
  const bytes = (i) => nodes[i].bytes + budgets.node_overhead;
  const planes = frustumPlanes(camera.view_proj);
  const inFrustum = (i) => aabbInFrustum(planes, nodes[i].bounds_min, nodes[i].bounds_max);
  const k = pxPerUnit(camera);
  const eye = camera.eye;
  const sseOf = (n) => {
    const d = boxDistance(eye, n.bounds_min, n.bounds_max);
    const s = d <= 0 ? Infinity : f(f(n.geometric_error * k) / d);
    return [s, d];
  };
  const want = (i, sse, distance) => {
    if (!isDamaged(i)) out.wanted.push({ node: i, sse_px: sse, distance });
  };
  const root = nodes[0];
  const rootDist = sseOf(root);
  if (!inFrustum(0)) {
    out.culled_nodes = 1;
  } else if (!isResident(0)) {
    want(0, rootDist[0], rootDist[1]);
  } else {
    out.touched.push(0);
    let splats = root.splat_count;
    let working = bytes(0);
    const heap = new Heap();
    if (root.child_count > 0) heap.push([rootDist[0], 0]);
    else out.draw.push(0);
    const visible = [];
    for (let e = heap.pop(); e !== void 0; e = heap.pop()) {
      const [sse, i] = e;
      const n = nodes[i];
      if (sse <= budgets.sse_px) {
        out.draw.push(i);
        continue;
      }
      visible.length = 0;
      for (let c = n.first_child; c < n.first_child + n.child_count && c < nodes.length; c++) {
        if (inFrustum(c)) visible.push(c);
      }
      let kidSplats = 0;
      let kidBytes = 0;
      for (const c of visible) {
        kidSplats += nodes[c].splat_count;
        kidBytes += bytes(c);
      }
      if (visible.some(isDamaged)) {
        out.draw.push(i);
        continue;
      }
      const own = n.splat_count;
      const allResident = visible.every(isResident);
      const cost = allResident ? kidSplats : Math.max(kidSplats, own);
      if (splats - own + cost > budgets.splats || working + kidBytes > budgets.bytes) {
        out.draw.push(i);
        continue;
      }
      splats = splats - own + cost;
      working += kidBytes;
      out.culled_nodes += n.child_count - visible.length;
      for (const c of visible) {
        if (isResident(c)) {
          out.touched.push(c);
        } else {
          const [s, d] = sseOf(nodes[c]);
          want(c, Math.max(s, sse), d);
        }
      }
      if (allResident) {
        for (const c of visible) {
          if (nodes[c].child_count > 0) heap.push([sseOf(nodes[c])[0], c]);
          else out.draw.push(c);
        }
      } else {
        out.draw.push(i);
      }
    }
    out.working_set_bytes = working;
  }
  out.drawn_splats = out.draw.reduce((a, i) => a + nodes[i].splat_count, 0);
  out.wanted.sort((a, b) => b.sse_px - a.sse_px || a.distance - b.distance);
  return out;
}
var RECORD_BYTES = 56;
function nodeTable(nodes, attrStride) {
  return nodes.map((n) => ({
    level: n.level,
    bounds_min: n.boundsMin,
    bounds_max: n.boundsMax,
    geometric_error: n.geometricError,
    splat_count: n.splatCount,
    first_child: n.firstChild,
    child_count: n.childCount,
    bytes: n.splatCount * RECORD_BYTES + (attrStride === null ? 0 : Math.ceil(n.splatCount * attrStride / 4) * 4)
  }));
}

// src/camera.ts
var f2 = Math.fround;
var DEFAULT_FOV_Y_DEG = 40;
var HOME_ELEVATION_DEG = 30;
var HOME_AZIMUTH_DEG = -35;
var add = (a, b) => [f2(a[0] + b[0]), f2(a[1] + b[1]), f2(a[2] + b[2])];
var sub = (a, b) => [f2(a[0] - b[0]), f2(a[1] - b[1]), f2(a[2] - b[2])];
var scale = (a, s) => [f2(a[0] * s), f2(a[1] * s), f2(a[2] * s)];
var dot = (a, b) => f2(f2(f2(a[0] * b[0]) + f2(a[1] * b[1])) + f2(a[2] * b[2]));
var cross = (a, b) => [
  f2(f2(a[1] * b[2]) - f2(b[1] * a[2])),
  f2(f2(a[2] * b[0]) - f2(b[2] * a[0])),
  f2(f2(a[0] * b[1]) - f2(b[0] * a[1]))
];
var length = (a) => f2(Math.sqrt(dot(a, a)));
var normalize = (a) => scale(a, f2(1 / length(a)));
function mul4(a, b) {
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = f2(a[r] * b[4 * c]);
      for (let k = 1; k < 4; k++) s = f2(s + f2(a[4 * k + r] * b[4 * c + k]));
      out[4 * c + r] = s;
    }
  }
  return out;
}
function viewMatrix(c) {
  const fw = normalize(sub(c.target, c.eye));
  const s = normalize(cross(fw, c.up));
  const u = cross(s, fw);
  return new Float32Array([
    s[0],
    u[0],
    -fw[0],
    0,
    s[1],
    u[1],
    -fw[1],
    0,
    s[2],
    u[2],
    -fw[2],
    0,
    -dot(c.eye, s),
    -dot(c.eye, u),
    dot(c.eye, fw),
    1
  ]);
}
function clipPlanes(c, lo, hi) {
  const centre = scale(add(lo, hi), 0.5);
  const radius = Math.max(f2(length(sub(hi, lo)) * 0.5), f2(1e-6));
  const d = length(sub(centre, c.eye));
  const far = f2(f2(d + radius) * f2(1.01));
  const near = f2(Math.max(f2(d - radius), f2(far * f2(1e-4))) * f2(0.99));
  return [near, far];
}
function projMatrix(fovYDeg, aspect, near, far) {
  const half = f2(toRadians(fovYDeg) * 0.5);
  const h = f2(f2(Math.cos(half)) / f2(Math.sin(half)));
  const w = f2(h / aspect);
  const r = f2(far / f2(near - far));
  return new Float32Array([w, 0, 0, 0, 0, h, 0, 0, 0, 0, r, -1, 0, 0, f2(r * near), 0]);
}
function viewProj(c, aspect, lo, hi) {
  const [near, far] = clipPlanes(c, lo, hi);
  return mul4(projMatrix(c.fovYDeg, aspect, near, far), viewMatrix(c));
}
function sideAndUp(up) {
  switch (up) {
    case 5:
      return [
        [0, 0, -1],
        [0, -1, 0]
      ];
    case 3:
      return [
        [0, -1, 0],
        [0, 0, 1]
      ];
    case 6:
      return [
        [0, 1, 0],
        [0, 0, -1]
      ];
    case 1:
      return [
        [0, 0, -1],
        [1, 0, 0]
      ];
    case 4:
      return [
        [0, 0, 1],
        [-1, 0, 0]
      ];
    default:
      return [
        [0, 0, 1],
        [0, 1, 0]
      ];
  }
}
function homeDirection(up, elevationDeg = HOME_ELEVATION_DEG) {
  const [side, upv] = sideAndUp(up);
  const right = cross(upv, side);
  const el2 = toRadians(elevationDeg);
  const az = toRadians(HOME_AZIMUTH_DEG);
  const dir = add(
    scale(add(scale(side, f2(Math.cos(az))), scale(right, f2(Math.sin(az)))), f2(Math.cos(el2))),
    scale(upv, f2(Math.sin(el2)))
  );
  return [dir, upv];
}
function fitSphere(lo, hi, aspect, dir, up) {
  const centre = scale(add(lo, hi), 0.5);
  const radius = Math.max(f2(length(sub(hi, lo)) * 0.5), f2(1e-6));
  const fovY = toRadians(DEFAULT_FOV_Y_DEG);
  const halfX = f2(Math.atan(f2(f2(Math.tan(f2(fovY * 0.5))) * Math.max(aspect, f2(1e-3)))));
  const half = Math.min(f2(fovY * 0.5), halfX);
  const dist = f2(radius / f2(Math.sin(half)));
  const d = length(dir) > 0 ? normalize(dir) : [0, 0, 1];
  return { eye: add(centre, scale(d, dist)), target: centre, up, fovYDeg: DEFAULT_FOV_Y_DEG };
}
function home(lo, hi, aspect, up) {
  const [dir, upv] = homeDirection(up);
  return fitSphere(lo, hi, aspect, dir, upv);
}
function fitBox(lo, hi, aspect, up, fovYDeg = DEFAULT_FOV_Y_DEG) {
  const [dirRaw, upv] = homeDirection(up);
  const dir = normalize(dirRaw);
  const fw = [-dir[0], -dir[1], -dir[2]];
  const right = normalize(cross(fw, upv));
  const u = cross(right, fw);
  const ty = Math.tan(fovYDeg * Math.PI / 360);
  const tx = ty * aspect;
  const centre = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  const corners = [];
  for (let k = 0; k < 8; k++) {
    corners.push([k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]]);
  }
  const rel = corners.map((p) => {
    const d = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
    const dd = (a) => d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    return [dd(right), dd(u), dd(dir)];
  });
  const m = 0.98;
  let sx = 0;
  let sy = 0;
  let dist = 1e-6;
  for (let round = 0; round < 32; round++) {
    dist = 1e-6;
    for (const [x, y, z] of rel) {
      dist = Math.max(dist, z + Math.abs(x - sx) / (tx * m), z + Math.abs(y - sy) / (ty * m));
    }
    let xmin = Infinity;
    let xmax = -Infinity;
    let ymin = Infinity;
    let ymax = -Infinity;
    for (const [x, y, z] of rel) {
      const depth = dist - z;
      xmin = Math.min(xmin, (x - sx) / depth);
      xmax = Math.max(xmax, (x - sx) / depth);
      ymin = Math.min(ymin, (y - sy) / depth);
      ymax = Math.max(ymax, (y - sy) / depth);
    }
    sx += (xmin + xmax) / 2 * dist;
    sy += (ymin + ymax) / 2 * dist;
  }
  const target = [
    f2(centre[0] + right[0] * sx + u[0] * sy),
    f2(centre[1] + right[1] * sx + u[1] * sy),
    f2(centre[2] + right[2] * sx + u[2] * sy)
  ];
  const eye = [
    f2(target[0] + dir[0] * dist),
    f2(target[1] + dir[1] * dist),
    f2(target[2] + dir[2] * dist)
  ];
  return { eye, target, up: upv, fovYDeg };
}
function top(lo, hi, aspect, up) {
  const [side, upv] = sideAndUp(up);
  return fitSphere(lo, hi, aspect, upv, [-side[0], -side[1], -side[2]]);
}
function rotate(v, a, angle) {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  const d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
  const x = [a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2], a[0] * v[1] - a[1] * v[0]];
  return [
    v[0] * c + x[0] * s + a[0] * d * (1 - c),
    v[1] * c + x[1] * s + a[1] * d * (1 - c),
    v[2] * c + x[2] * s + a[2] * d * (1 - c)
  ];
}
function orbit(c, yaw, pitch) {
  const up = normalize(c.up);
  const offset = sub(c.eye, c.target);
  const yawed = rotate(offset, up, -yaw);
  let right = cross(yawed, up);
  right = length(right) > 0 ? normalize(right) : [1, 0, 0];
  const ny = normalize(yawed);
  const current = Math.acos(Math.min(1, Math.max(-1, dot(ny, up))));
  const limit = 0.01;
  const next = Math.min(Math.PI - limit, Math.max(limit, current - pitch));
  const pitched = rotate(yawed, right, current - next);
  c.eye = add(c.target, pitched.map(f2));
}
function zoom(c, factor) {
  c.eye = add(c.target, scale(sub(c.eye, c.target), factor));
}
function pan(c, dx, dy) {
  const forward = sub(c.target, c.eye);
  const dist = length(forward);
  const fw = scale(forward, 1 / dist);
  const right = normalize(cross(fw, c.up));
  const u = cross(right, fw);
  const s = 2 * dist * Math.tan(c.fovYDeg * Math.PI / 360);
  const delta = add(scale(right, -dx * s), scale(u, dy * s));
  c.eye = add(c.eye, delta);
  c.target = add(c.target, delta);
}
function resolveCamera(spec, origin, base) {
  const c = { ...base };
  const local = (w) => [f2(w[0] - origin[0]), f2(w[1] - origin[1]), f2(w[2] - origin[2])];
  if (spec.eye) c.eye = local(spec.eye);
  if (spec.target) c.target = local(spec.target);
  if (spec.up) c.up = spec.up.map(f2);
  if (spec.fov !== void 0) {
    if (!(spec.fov > 0 && spec.fov < 180)) {
      throw new Error(`fov wants degrees strictly between 0 and 180, got ${spec.fov}`);
    }
    c.fovYDeg = f2(spec.fov);
  }
  const dir = sub(c.target, c.eye);
  if (length(dir) < 1e-12 || length(cross(dir, c.up)) < 1e-12 * length(dir)) {
    throw new Error(
      "eye, target and up: the eye must differ from the target and up must not be parallel to the view direction"
    );
  }
  return c;
}

// src/controls.ts
function attachControls(viewer, keyTarget = viewer.canvas) {
  const canvas = viewer.canvas;
  canvas.style.touchAction = "none";
  if (canvas.tabIndex < 0) canvas.tabIndex = 0;
  const pointers = /* @__PURE__ */ new Map();
  let mode = "orbit";
  let pinch = null;
  const two = () => {
    const [a, b] = [...pointers.values()];
    return {
      d: Math.hypot(a.x - b.x, a.y - b.y),
      mx: (a.x + b.x) / 2,
      my: (a.y + b.y) / 2
    };
  };
  const down = (e) => {
    canvas.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    mode = e.button === 2 || e.shiftKey ? "pan" : "orbit";
    pinch = pointers.size === 2 ? two() : null;
    canvas.focus();
  };
  const move = (e) => {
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
      if (now.d > 0 && pinch.d > 0) zoom(c, pinch.d / now.d);
      pan(c, (now.mx - pinch.mx) / h, (now.my - pinch.my) / h);
      pinch = now;
    } else if (mode === "pan") {
      pan(c, dx / h, dy / h);
    } else {
      orbit(c, dx * 0.01, dy * 0.01);
    }
    viewer.invalidate();
  };
  const up = (e) => {
    pointers.delete(e.pointerId);
    pinch = pointers.size === 2 ? two() : null;
  };
  const wheel = (e) => {
    const c = viewer.camera;
    if (!c) return;
    e.preventDefault();
    const lines = e.deltaMode === 1 ? e.deltaY : e.deltaY / 100;
    zoom(c, Math.pow(0.9, -lines));
    viewer.invalidate();
  };
  const key = (ev) => {
    const e = ev;
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    const t = e.target;
    if (t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA")) return;
    switch (e.key.toLowerCase()) {
      case "r":
        viewer.resetView();
        break;
      case "t":
        viewer.topView();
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
  const menu = (e) => e.preventDefault();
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

// src/xxh3.ts
var M64 = (1n << 64n) - 1n;
var PRIME32_1 = 0x9e3779b1n;
var PRIME32_2 = 0x85ebca77n;
var PRIME32_3 = 0xc2b2ae3dn;
var PRIME64_1 = 0x9e3779b185ebca87n;
var PRIME64_2 = 0xc2b2ae3d27d4eb4fn;
var PRIME64_3 = 0x165667b19e3779f9n;
var PRIME64_4 = 0x85ebca77c2b2ae63n;
var PRIME64_5 = 0x27d4eb2f165667c5n;
var PRIME_MX1 = 0x165667919e3779f9n;
var PRIME_MX2 = 0x9fb21c651e98df25n;
var SECRET = new Uint8Array([
  184,
  254,
  108,
  57,
  35,
  164,
  75,
  190,
  124,
  1,
  129,
  44,
  247,
  33,
  173,
  28,
  222,
  212,
  109,
  233,
  131,
  144,
  151,
  219,
  114,
  64,
  164,
  164,
  183,
  179,
  103,
  31,
  203,
  121,
  230,
  78,
  204,
  192,
  229,
  120,
  130,
  90,
  208,
  125,
  204,
  255,
  114,
  33,
  184,
  8,
  70,
  116,
  247,
  67,
  36,
  142,
  224,
  53,
  144,
  230,
  129,
  58,
  38,
  76,
  60,
  40,
  82,
  187,
  145,
  195,
  0,
  203,
  136,
  208,
  101,
  139,
  27,
  83,
  46,
  163,
  113,
  100,
  72,
  151,
  162,
  13,
  249,
  78,
  56,
  25,
  239,
  70,
  169,
  222,
  172,
  216,
  168,
  250,
  118,
  63,
  227,
  156,
  52,
  63,
  249,
  220,
  187,
  199,
  199,
  11,
  79,
  29,
  138,
  81,
  224,
  75,
  205,
  180,
  89,
  49,
  200,
  159,
  126,
  201,
  217,
  120,
  115,
  100,
  234,
  197,
  172,
  131,
  52,
  211,
  235,
  195,
  197,
  129,
  160,
  255,
  250,
  19,
  99,
  235,
  23,
  13,
  221,
  81,
  183,
  240,
  218,
  73,
  211,
  22,
  85,
  38,
  41,
  212,
  104,
  158,
  43,
  22,
  190,
  88,
  125,
  71,
  161,
  252,
  143,
  248,
  184,
  209,
  122,
  208,
  49,
  206,
  69,
  203,
  58,
  143,
  149,
  22,
  4,
  40,
  175,
  215,
  251,
  202,
  187,
  75,
  64,
  126
]);
var SECRET_VIEW = new DataView(SECRET.buffer);
var SECRET32 = new Uint32Array(48);
for (let i = 0; i < 48; i++) SECRET32[i] = SECRET_VIEW.getUint32(4 * i, true);
var STRIPE = 64;
var STRIPES_PER_BLOCK = (SECRET.length - STRIPE) / 8;
var BLOCK = STRIPE * STRIPES_PER_BLOCK;
function r64(v, o) {
  return v.getBigUint64(o, true);
}
function r32(v, o) {
  return BigInt(v.getUint32(o, true));
}
function s64(o) {
  return SECRET_VIEW.getBigUint64(o, true);
}
function mul(a, b) {
  return a * b & M64;
}
function mul128Fold64(a, b) {
  const p = a * b;
  return p & M64 ^ p >> 64n;
}
function rotl64(x, r) {
  return (x << r | x >> 64n - r) & M64;
}
function swap32(x) {
  return (x & 0xffn) << 24n | (x & 0xff00n) << 8n | x >> 8n & 0xff00n | x >> 24n & 0xffn;
}
function swap64(x) {
  return swap32(x & 0xffffffffn) << 32n | swap32(x >> 32n);
}
function xxh64Avalanche(h) {
  h ^= h >> 33n;
  h = mul(h, PRIME64_2);
  h ^= h >> 29n;
  h = mul(h, PRIME64_3);
  return h ^ h >> 32n;
}
function avalanche(h) {
  h ^= h >> 37n;
  h = mul(h, PRIME_MX1);
  return h ^ h >> 32n;
}
function rrmxmx(h, len) {
  h ^= rotl64(h, 49n) ^ rotl64(h, 24n);
  h = mul(h, PRIME_MX2);
  h ^= (h >> 35n) + BigInt(len);
  h = mul(h, PRIME_MX2);
  return h ^ h >> 28n;
}
function mix16(v, o, s) {
  return mul128Fold64(r64(v, o) ^ s64(s), r64(v, o + 8) ^ s64(s + 8));
}
function addMul32(acc, k, a, b) {
  const al = a & 65535;
  const ah = a >>> 16;
  const bl = b & 65535;
  const bh = b >>> 16;
  const cross2 = ah * bl + al * bh;
  let lo = al * bl + cross2 % 65536 * 65536;
  let hi = ah * bh + Math.floor(cross2 / 65536) + Math.floor(lo / 4294967296);
  lo = lo >>> 0;
  const sum = acc[2 * k] + lo;
  acc[2 * k] = sum >>> 0;
  acc[2 * k + 1] = acc[2 * k + 1] + hi + (sum > 4294967295 ? 1 : 0) >>> 0;
}
function accumulate512(acc, v, o, s) {
  for (let i = 0; i < 8; i++) {
    const dlo = v.getUint32(o + 8 * i, true);
    const dhi = v.getUint32(o + 8 * i + 4, true);
    let klo;
    let khi;
    if ((s & 3) === 0) {
      klo = (dlo ^ SECRET32[(s >> 2) + 2 * i]) >>> 0;
      khi = (dhi ^ SECRET32[(s >> 2) + 2 * i + 1]) >>> 0;
    } else {
      klo = (dlo ^ SECRET_VIEW.getUint32(s + 8 * i, true)) >>> 0;
      khi = (dhi ^ SECRET_VIEW.getUint32(s + 8 * i + 4, true)) >>> 0;
    }
    const j = i ^ 1;
    const sum = acc[2 * j] + dlo;
    acc[2 * j] = sum >>> 0;
    acc[2 * j + 1] = acc[2 * j + 1] + dhi + (sum > 4294967295 ? 1 : 0) >>> 0;
    addMul32(acc, i, klo, khi);
  }
}
function lane(acc, i) {
  return BigInt(acc[2 * i + 1]) << 32n | BigInt(acc[2 * i]);
}
function setLane(acc, i, x) {
  acc[2 * i] = Number(x & 0xffffffffn);
  acc[2 * i + 1] = Number(x >> 32n);
}
function scramble(acc, s) {
  for (let i = 0; i < 8; i++) {
    let a = lane(acc, i);
    a ^= a >> 47n;
    a ^= s64(s + 8 * i);
    setLane(acc, i, mul(a, PRIME32_1));
  }
}
function hashLong(v, len) {
  const acc = new Uint32Array(16);
  const init = [
    PRIME32_3,
    PRIME64_1,
    PRIME64_2,
    PRIME64_3,
    PRIME64_4,
    PRIME32_2,
    PRIME64_5,
    PRIME32_1
  ];
  init.forEach((x, i) => setLane(acc, i, x));
  const blocks = Math.floor((len - 1) / BLOCK);
  for (let n = 0; n < blocks; n++) {
    for (let s = 0; s < STRIPES_PER_BLOCK; s++) {
      accumulate512(acc, v, n * BLOCK + s * STRIPE, s * 8);
    }
    scramble(acc, SECRET.length - STRIPE);
  }
  const stripes = Math.floor((len - 1 - BLOCK * blocks) / STRIPE);
  for (let s = 0; s < stripes; s++) {
    accumulate512(acc, v, blocks * BLOCK + s * STRIPE, s * 8);
  }
  accumulate512(acc, v, len - STRIPE, SECRET.length - STRIPE - 7);
  let result = mul(BigInt(len), PRIME64_1);
  for (let i = 0; i < 4; i++) {
    const s = 11 + 16 * i;
    result = result + mul128Fold64(lane(acc, 2 * i) ^ s64(s), lane(acc, 2 * i + 1) ^ s64(s + 8)) & M64;
  }
  return avalanche(result);
}
function xxh3(bytes) {
  const len = bytes.length;
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (len === 0) return xxh64Avalanche(s64(56) ^ s64(64));
  if (len <= 3) {
    const c1 = bytes[0];
    const c2 = bytes[len >> 1];
    const c3 = bytes[len - 1];
    const combined = BigInt((c1 << 16 | c2 << 24 | c3 | len << 8) >>> 0);
    const bitflip = (r32(SECRET_VIEW, 0) ^ r32(SECRET_VIEW, 4)) & M64;
    return xxh64Avalanche(combined ^ bitflip);
  }
  if (len <= 8) {
    const in1 = r32(v, 0);
    const in2 = r32(v, len - 4);
    const bitflip = s64(8) ^ s64(16);
    const in64 = in2 + (in1 << 32n) & M64;
    return rrmxmx(in64 ^ bitflip, len);
  }
  if (len <= 16) {
    const lo = r64(v, 0) ^ (s64(24) ^ s64(32));
    const hi = r64(v, len - 8) ^ (s64(40) ^ s64(48));
    const acc = BigInt(len) + swap64(lo) + hi + mul128Fold64(lo, hi) & M64;
    return avalanche(acc);
  }
  if (len <= 128) {
    let acc = mul(BigInt(len), PRIME64_1);
    if (len > 32) {
      if (len > 64) {
        if (len > 96) {
          acc += mix16(v, 48, 96);
          acc += mix16(v, len - 64, 112);
        }
        acc += mix16(v, 32, 64);
        acc += mix16(v, len - 48, 80);
      }
      acc += mix16(v, 16, 32);
      acc += mix16(v, len - 32, 48);
    }
    acc += mix16(v, 0, 0);
    acc += mix16(v, len - 16, 16);
    return avalanche(acc & M64);
  }
  if (len <= 240) {
    let acc = mul(BigInt(len), PRIME64_1);
    const rounds = Math.floor(len / 16);
    for (let i = 0; i < 8; i++) acc += mix16(v, 16 * i, 16 * i);
    acc = avalanche(acc & M64);
    for (let i = 8; i < rounds; i++) acc += mix16(v, 16 * i, 16 * (i - 8) + 3);
    acc += mix16(v, len - 16, 136 - 17);
    return avalanche(acc & M64);
  }
  return hashLong(v, len);
}

// src/format.ts
var MAGIC = [137, 79, 83, 80, 76, 65, 84, 10];
var VERSION_MAJOR = 2;
var VERSION_MINOR = 0;
var HEADER_BYTES = 128;
var SECTION_ENTRY_BYTES = 32;
var MAX_SECTIONS = 256;
var NODE_BYTES = 96;
var ATTRIBUTE_BYTES = 32;
var RECORD_BYTES2 = 56;
var MAX_ATTRIBUTE_STRIDE = 252;
var MAX_ATTRIBUTES = 12;
var MAX_LEVELS = 64;
var MAX_NODE_SPLATS = 1 << 20;
var SECTION_ALIGN = 64;
var SECTION_NODE_TABLE = 1;
var SECTION_NODE_DATA = 2;
var SECTION_ATTRIBUTES = 3;
var SECTION_METADATA = 4;
var FormatError = class extends Error {
  constructor(message) {
    super(message);
    this.name = "FormatError";
  }
};
function upVector(up) {
  switch (up) {
    case 1:
      return [1, 0, 0];
    case 2:
      return [0, 1, 0];
    case 3:
      return [0, 0, 1];
    case 4:
      return [-1, 0, 0];
    case 5:
      return [0, -1, 0];
    case 6:
      return [0, 0, -1];
    default:
      return null;
  }
}
var ATTR_TYPE_SIZE = { 1: 1, 2: 2, 3: 4, 4: 1, 5: 2, 6: 4, 7: 4 };
function align64(n) {
  return Math.ceil(n / SECTION_ALIGN) * SECTION_ALIGN;
}
function prefixNeeded(bytes) {
  if (bytes.length < HEADER_BYTES) return null;
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const headerBytes = v.getUint32(12, true);
  const count = Math.min(v.getUint32(20, true), MAX_SECTIONS);
  const tableEnd = headerBytes + SECTION_ENTRY_BYTES * count;
  if (bytes.length < tableEnd) return tableEnd;
  let end = tableEnd;
  for (let i = 0; i < count; i++) {
    const o = headerBytes + SECTION_ENTRY_BYTES * i;
    const kind = v.getUint32(o, true);
    if (kind === SECTION_NODE_DATA) continue;
    const e = Number(v.getBigUint64(o + 8, true) + v.getBigUint64(o + 16, true));
    end = Math.max(end, e);
  }
  return end;
}
function f32(v, o) {
  return v.getFloat32(o, true);
}
function vec3(v, o) {
  return [f32(v, o), f32(v, o + 4), f32(v, o + 8)];
}
function u64(v, o, what) {
  const x = v.getBigUint64(o, true);
  if (x > BigInt(Number.MAX_SAFE_INTEGER)) {
    throw new FormatError(`${what} ${x} (byte ${o}) is beyond 2^53`);
  }
  return Number(x);
}
function checkZero(b, start, end, what) {
  for (let i = start; i < end; i++) {
    if (b[i] !== 0) throw new FormatError(`${what} is not zero (byte ${i})`);
  }
}
function boundsValid(min, max, what) {
  for (let a = 0; a < 3; a++) {
    const lo = min[a];
    const hi = max[a];
    if (!Number.isFinite(lo) || !Number.isFinite(hi)) {
      throw new FormatError(`${what} ${min}..${max} are not finite`);
    }
    if (lo > hi) throw new FormatError(`${what} min ${min} exceed max ${max} on axis ${a}`);
    if (!Number.isFinite(Math.fround(hi - lo))) {
      throw new FormatError(`${what} ${min}..${max} have an extent overflowing f32`);
    }
  }
}
function hex(x) {
  return "0x" + x.toString(16).padStart(16, "0");
}
function parsePrefix(bytes) {
  const fail = (m2) => {
    throw new FormatError(m2);
  };
  if (bytes.length === 0) fail("the file is empty");
  const m = Math.min(bytes.length, MAGIC.length);
  for (let i = 0; i < m; i++) {
    if (bytes[i] !== MAGIC[i]) fail("not an .osplat file (bad magic)");
  }
  if (bytes.length < HEADER_BYTES) fail(`truncated: ${bytes.length} bytes, the header needs 128`);
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const major = v.getUint16(8, true);
  const minor = v.getUint16(10, true);
  if (major === 1) {
    fail(
      `this is an .osplat v${major}.${minor} file; this player reads v2 files only. Re-bake it from its source scan: \`octabake bake SCAN -o OUT.osplat\``
    );
  }
  if (major !== VERSION_MAJOR) {
    fail(`unsupported version ${major}.${minor} (this player reads v${VERSION_MAJOR})`);
  }
  const strict = minor <= VERSION_MINOR;
  const headerBytes = v.getUint32(12, true);
  if (strict ? headerBytes !== HEADER_BYTES : headerBytes < HEADER_BYTES || headerBytes % 8 !== 0) {
    fail(`header_bytes ${headerBytes} (expected ${HEADER_BYTES} for v${major}.${minor})`);
  }
  const sectionCount = v.getUint32(20, true);
  if (sectionCount > MAX_SECTIONS) fail(`section_count ${sectionCount} exceeds ${MAX_SECTIONS}`);
  const tableEnd = headerBytes + SECTION_ENTRY_BYTES * sectionCount;
  if (bytes.length < tableEnd) fail(`truncated: the section table ends at ${tableEnd}`);
  const head = bytes.slice(0, tableEnd);
  head.fill(0, 120, 128);
  const storedHead = v.getBigUint64(120, true);
  const computedHead = xxh3(head);
  if (storedHead !== computedHead) {
    fail(`header checksum mismatch: stored ${hex(storedHead)}, computed ${hex(computedHead)}`);
  }
  const fileLength = u64(v, 24, "file_length");
  const flags = v.getUint32(16, true);
  if (strict && flags !== 0) fail(`header flags ${flags} are undefined in v2.0 (byte 16)`);
  const splatCount = u64(v, 32, "splat_count");
  const nodeCount = v.getUint32(40, true);
  const maxNodeSplats = v.getUint32(44, true);
  if (nodeCount === 0) fail("node_count must be at least 1");
  if (maxNodeSplats === 0 || maxNodeSplats > MAX_NODE_SPLATS) {
    fail(`max_node_splats ${maxNodeSplats}, expected 1..=${MAX_NODE_SPLATS}`);
  }
  const origin = [
    v.getFloat64(48, true),
    v.getFloat64(56, true),
    v.getFloat64(64, true)
  ];
  if (!origin.every(Number.isFinite)) fail(`origin ${origin} is not finite`);
  const boundsMin = vec3(v, 72);
  const boundsMax = vec3(v, 84);
  boundsValid(boundsMin, boundsMax, "header bounds");
  const recordBytes = v.getUint16(96, true);
  if (recordBytes !== RECORD_BYTES2) fail(`record_bytes ${recordBytes}, expected ${RECORD_BYTES2}`);
  const stride = v.getUint16(98, true);
  if (stride > MAX_ATTRIBUTE_STRIDE) {
    fail(`attribute_stride ${stride} bytes, at most ${MAX_ATTRIBUTE_STRIDE}`);
  }
  const levelCount = bytes[100];
  if (levelCount === 0 || levelCount > MAX_LEVELS) {
    fail(`level_count ${levelCount}, expected 1..=${MAX_LEVELS}`);
  }
  let upAxis = bytes[101];
  if (upAxis > 6) {
    if (strict) fail(`up_axis ${upAxis}, expected 0..=6`);
    upAxis = 0;
  }
  const attributeCount = v.getUint32(104, true);
  if (attributeCount > MAX_ATTRIBUTES) {
    fail(`attribute_count ${attributeCount}, at most ${MAX_ATTRIBUTES}`);
  }
  if (strict) {
    checkZero(bytes, 102, 104, "header reserved field");
    checkZero(bytes, 108, 120, "header reserved field");
  }
  const sections = [];
  let prevEnd = tableEnd;
  for (let index = 0; index < sectionCount; index++) {
    const o = headerBytes + index * SECTION_ENTRY_BYTES;
    const s = {
      kind: v.getUint32(o, true),
      offset: u64(v, o + 8, `section ${index} offset`),
      length: u64(v, o + 16, `section ${index} length`),
      checksum: v.getBigUint64(o + 24, true)
    };
    if (strict) checkZero(bytes, o + 4, o + 8, `section ${index} reserved field`);
    if (s.offset % SECTION_ALIGN !== 0) {
      fail(`section ${index} (kind ${s.kind}) offset ${s.offset} is not a multiple of 64`);
    }
    const end = s.offset + s.length;
    if (end > fileLength) {
      fail(
        `section ${index} (kind ${s.kind}) ends at ${end}, beyond the file's ${fileLength} bytes`
      );
    }
    if (s.offset < prevEnd) fail(`section ${index} (kind ${s.kind}) overlaps what precedes it`);
    if (s.offset > align64(prevEnd)) fail(`a hole before section ${index} (kind ${s.kind})`);
    if (s.offset <= bytes.length) {
      checkZero(bytes, prevEnd, s.offset, `padding before section ${index}`);
    }
    if (s.kind === SECTION_NODE_DATA && s.checksum !== 0n) {
      fail(`section ${index} (node data) checksum field must be 0`);
    }
    if (s.length === 0) fail(`section ${index} (kind ${s.kind}) has length 0`);
    if (sections.some((p) => p.kind === s.kind)) {
      fail(`section ${index}: kind ${s.kind} appears twice`);
    }
    if (strict && (s.kind < 1 || s.kind > 4)) {
      fail(`section ${index}: unknown kind ${s.kind} in a v${major}.${minor} file`);
    }
    prevEnd = end;
    sections.push(s);
  }
  if (prevEnd !== fileLength) fail(`a hole at the end of the file: ${prevEnd}..${fileLength}`);
  const find = (kind) => sections.find((s) => s.kind === kind);
  const required = (kind, name) => find(kind) ?? fail(`the ${name} section is missing`);
  const table = required(SECTION_NODE_TABLE, "node table");
  const data = required(SECTION_NODE_DATA, "node data");
  const meta = required(SECTION_METADATA, "metadata");
  const attrSection = find(SECTION_ATTRIBUTES);
  if (table.length !== nodeCount * NODE_BYTES) {
    fail(`node table length ${table.length}, expected ${nodeCount * NODE_BYTES}`);
  }
  const own = (s, name) => {
    if (s.offset + s.length > bytes.length) {
      fail(
        `truncated: the ${name} ends at ${s.offset + s.length}, only ${bytes.length} bytes read`
      );
    }
    const b = bytes.subarray(s.offset, s.offset + s.length);
    const c = xxh3(b);
    if (c !== s.checksum) {
      fail(`${name} checksum mismatch: stored ${hex(s.checksum)}, computed ${hex(c)}`);
    }
    return b;
  };
  const attributes = [];
  if (!attrSection) {
    if (attributeCount !== 0) fail(`${attributeCount} attributes but no attribute table`);
  } else {
    if (attrSection.length !== attributeCount * ATTRIBUTE_BYTES) {
      fail(
        `attribute table length ${attrSection.length}, expected ${attributeCount * ATTRIBUTE_BYTES}`
      );
    }
    const t = own(attrSection, "attribute table");
    let end = 0;
    for (let index = 0; index < attributeCount; index++) {
      const r = t.subarray(index * ATTRIBUTE_BYTES, (index + 1) * ATTRIBUTE_BYTES);
      const nul = r.subarray(0, 16).indexOf(0);
      const len = nul < 0 ? 16 : nul;
      const nameBytes = r.subarray(0, len);
      const okName = len >= 1 && len <= 15 && r.subarray(len, 16).every((b) => b === 0) && nameBytes.every((b) => b >= 97 && b <= 122 || b >= 48 && b <= 57 || b === 95);
      if (!okName) fail(`attribute ${index}: a bad name (expected 1-15 characters of [a-z0-9_])`);
      const name = String.fromCharCode(...nameBytes);
      if (attributes.some((a) => a.name === name))
        fail(`attribute ${index}: ${name} declared twice`);
      const type = r[16];
      const size = ATTR_TYPE_SIZE[type] ?? fail(`attribute ${index}: type code ${type}, expected 1..=7`);
      const count = r[17];
      if (count < 1 || count > 64) fail(`attribute ${index}: count ${count}, expected 1..=64`);
      const offset = r[18] | r[19] << 8;
      if (strict) checkZero(r, 20, 32, `attribute ${index} reserved field`);
      const expected = Math.ceil(end / size) * size;
      if (offset !== expected) {
        fail(`attribute ${index}: offset ${offset}, expected ${expected}`);
      }
      end = offset + size * count;
      attributes.push({ name, type, count, offset });
    }
    if (stride !== Math.ceil(end / 4) * 4) {
      fail(`attribute_stride ${stride}, but the attributes end at byte ${end}`);
    }
  }
  if (attributes.length === 0 && stride !== 0)
    fail(`attribute_stride ${stride} without attributes`);
  const nt = own(table, "node table");
  const nv = new DataView(nt.buffer, nt.byteOffset, nt.byteLength);
  const blockPerSplat = RECORD_BYTES2 + stride;
  const nodes = [];
  const parentLevel = new Int32Array(nodeCount).fill(-1);
  let nextChild = 1;
  let nextSplat = 0;
  let dataEnd = data.offset;
  let most = 0;
  const uMin = [Infinity, Infinity, Infinity];
  const uMax = [-Infinity, -Infinity, -Infinity];
  const dataSectionEnd = data.offset + data.length;
  for (let i = 0; i < nodeCount; i++) {
    const o = i * NODE_BYTES;
    const bad = (r) => fail(`node ${i}: ${r}`);
    const n = {
      boundsMin: vec3(nv, o),
      geometricError: f32(nv, o + 12),
      boundsMax: vec3(nv, o + 16),
      splatCount: nv.getUint32(o + 28, true),
      quantMin: vec3(nv, o + 32),
      level: nt[o + 44],
      childCount: nv.getUint16(o + 46, true),
      quantMax: vec3(nv, o + 48),
      firstChild: nv.getUint32(o + 60, true),
      firstSplat: u64(nv, o + 64, `node ${i} first_splat`),
      dataOffset: u64(nv, o + 72, `node ${i} data_offset`),
      checksum: nv.getBigUint64(o + 80, true),
      blockBytes: 0
    };
    n.blockBytes = n.splatCount * blockPerSplat;
    if (strict && (nt[o + 45] !== 0 || nv.getBigUint64(o + 88, true) !== 0n)) {
      bad("flags or reserved field not zero");
    }
    if (n.splatCount === 0 || n.splatCount > maxNodeSplats) {
      bad(`splat count ${n.splatCount} outside 1..=${maxNodeSplats}`);
    }
    most = Math.max(most, n.splatCount);
    if (n.level >= levelCount) bad(`level ${n.level} but the file has ${levelCount} levels`);
    if (i === 0 && n.level + 1 !== levelCount) {
      bad(`the root has level ${n.level} but the file has ${levelCount} levels`);
    }
    if (i > 0 && n.level >= parentLevel[i]) {
      bad(`level ${n.level} is not below its parent's level ${parentLevel[i]}`);
    }
    if (!(Number.isFinite(n.geometricError) && n.geometricError > 0)) {
      bad(`geometric error ${n.geometricError} is not finite and positive`);
    }
    boundsValid(n.boundsMin, n.boundsMax, `node ${i} bounds`);
    boundsValid(n.quantMin, n.quantMax, `node ${i} quantization box`);
    if (n.childCount === 0) {
      if (n.firstChild !== 0) bad(`first child ${n.firstChild} but no children`);
    } else {
      if (n.firstChild !== nextChild || n.firstChild <= i) {
        bad(`first child ${n.firstChild}, expected ${nextChild}`);
      }
      const end2 = nextChild + n.childCount;
      if (end2 > nodeCount) bad(`children ${n.firstChild}..${end2} exceed the ${nodeCount} nodes`);
      for (let c = nextChild; c < end2; c++) parentLevel[c] = n.level;
      nextChild = end2;
    }
    if (n.firstSplat !== nextSplat) {
      bad(`first splat ${n.firstSplat}, but the previous nodes end at ${nextSplat}`);
    }
    nextSplat += n.splatCount;
    if (nextSplat > splatCount) bad(`splats exceed the file's ${splatCount}`);
    const expected = align64(dataEnd);
    if (n.dataOffset !== expected) bad(`data offset ${n.dataOffset}, expected ${expected}`);
    const end = n.dataOffset + n.blockBytes;
    if (end > dataSectionEnd)
      bad(`data run past the node data section (ends at ${dataSectionEnd})`);
    dataEnd = end;
    for (let a = 0; a < 3; a++) {
      uMin[a] = Math.min(uMin[a], n.boundsMin[a]);
      uMax[a] = Math.max(uMax[a], n.boundsMax[a]);
    }
    nodes.push(n);
  }
  if (nextChild !== nodeCount) fail(`the tree reaches ${nextChild} of ${nodeCount} nodes`);
  if (nextSplat !== splatCount) fail(`splat_count ${splatCount}, but the nodes hold ${nextSplat}`);
  if (most !== maxNodeSplats) {
    fail(`max_node_splats ${maxNodeSplats}, but the largest node holds ${most}`);
  }
  if (dataEnd !== dataSectionEnd)
    fail(`node data length ${data.length}, the nodes end at ${dataEnd}`);
  for (let a = 0; a < 3; a++) {
    if (uMin[a] !== boundsMin[a] || uMax[a] !== boundsMax[a]) {
      fail(`header bounds ${boundsMin}..${boundsMax} are not the union of the node bounds`);
    }
  }
  const mb2 = own(meta, "metadata");
  let metadata;
  try {
    metadata = new TextDecoder("utf-8", { fatal: true }).decode(mb2);
  } catch {
    return fail("metadata is not UTF-8");
  }
  let parsed;
  try {
    parsed = JSON.parse(metadata);
  } catch (e) {
    return fail(`metadata is not JSON: ${String(e)}`);
  }
  if (parsed === null || typeof parsed !== "object" || Array.isArray(parsed)) {
    fail("metadata is not a JSON object");
  }
  return {
    version: [major, minor],
    fileLength,
    splatCount,
    maxNodeSplats,
    levelCount,
    upAxis,
    origin,
    boundsMin,
    boundsMax,
    attributeStride: stride,
    sections,
    attributes,
    metadata,
    nodes,
    dataOffset: data.offset
  };
}
function checkNode(h, i, block) {
  const n = h.nodes[i];
  if (block.length !== n.blockBytes) {
    return `node ${i}: ${block.length} bytes read, its block has ${n.blockBytes} (the file is truncated)`;
  }
  const c = xxh3(block);
  if (c !== n.checksum) {
    return `node ${i} (level ${n.level}, splats ${n.firstSplat}..${n.firstSplat + n.splatCount}): checksum mismatch, stored ${hex(n.checksum)}, computed ${hex(c)}`;
  }
  const v = new DataView(block.buffer, block.byteOffset, block.byteLength);
  for (let j = 0; j < n.splatCount; j++) {
    const w3 = v.getUint32(j * RECORD_BYTES2 + 12, true);
    const scale2 = w3 >>> 18 & 4095;
    if (scale2 >>> 4 === 255) {
      return `node ${i} (level ${n.level}): splat ${n.firstSplat + j} has a non-finite scale`;
    }
  }
  return null;
}

// src/gpu.ts
var SPLAT_INDICES = new Uint16Array([
  0,
  1,
  2,
  0,
  2,
  3,
  0,
  3,
  4,
  0,
  4,
  5,
  0,
  5,
  6,
  0,
  6,
  7,
  0,
  7,
  8,
  0,
  8,
  1
]);
var GLOBALS_BYTES = 208;
var NODE_UNIFORM_BYTES = 32;
var ATTR_STRIDE = 8;
var SAMPLES = 4;
var NEUTRAL_MATERIAL = [0.62, 0.6, 0.56];
function packGlobals(g, viewProj2 = g.viewProj) {
  const buf = new ArrayBuffer(GLOBALS_BYTES);
  const fl = new Float32Array(buf);
  const u = new Uint32Array(buf);
  fl.set(viewProj2, 0);
  fl.set(g.view, 16);
  fl.set([g.eye[0], g.eye[1], g.eye[2], 1], 32);
  fl.set([NEUTRAL_MATERIAL[0], NEUTRAL_MATERIAL[1], NEUTRAL_MATERIAL[2], 1], 36);
  u[40] = g.mode;
  u[41] = g.halfSplats ? 1 : 0;
  u[42] = g.colorMode;
  u[43] = g.attrMask;
  fl.set([g.up[0], g.up[1], g.up[2], 0], 44);
  fl.set([g.ramp[0], g.ramp[1], g.ramp[2], 0], 48);
  return buf;
}
function packNodeUniforms(n) {
  const [a, b] = [n.quantMin, n.quantMax];
  return new Float32Array([a[0], a[1], a[2], 0, b[0], b[1], b[2], 0]);
}
function uploadBytes(n) {
  return n.records.byteLength + (n.attrs?.byteLength ?? 0);
}

// src/generated/vs_splat.vert.glsl
var vs_splat_vert_default = "#version 300 es\n\nprecision highp float;\nprecision highp int;\n\nstruct Globals {\n    mat4x4 view_proj;\n    mat4x4 view;\n    vec4 eye;\n    vec4 base_color;\n    uint mode;\n    uint half_splats;\n    uint color_mode;\n    uint attr_mask;\n    vec4 up;\n    vec4 ramp;\n};\nstruct Node {\n    vec4 quant_min;\n    vec4 quant_max;\n};\nstruct SplatRecord {\n    uvec4 w0_;\n    uvec4 w1_;\n    uvec4 w2_;\n    uvec2 w3_;\n};\nstruct VertexOutput {\n    vec4 clip;\n    vec3 world_pos;\n    vec3 normal;\n    vec3 centre_normal;\n    float centre_weight;\n    vec4 color;\n};\nstruct Decoded {\n    vec3 position;\n    vec3 normal;\n    vec3 centre_normal;\n};\nconst uint SHADING_LIT = 0u;\nconst uint SHADING_WORLD_NORMALS = 1u;\nconst uint SHADING_VIEW_NORMALS = 2u;\nconst uint COLOR_MODE_RGB = 0u;\nconst uint COLOR_MODE_INTENSITY = 1u;\nconst uint COLOR_MODE_CLASSIFICATION = 2u;\nconst uint COLOR_MODE_ELEVATION = 3u;\nconst uint COLOR_MODE_NORMAL = 4u;\nconst uint COLOR_MODE_NONE = 5u;\nconst uint ATTR_RGBA = 1u;\nconst uint ATTR_INTENSITY = 2u;\nconst uint ATTR_CLASSIFICATION = 4u;\nconst uint RECORD_WORDS = 14u;\nconst uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);\nconst uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);\nconst vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);\nconst uint BIT_QUAT_IDX = 64u;\nconst uint QUAT_IDX_BITS = 2u;\nconst uint BIT_QUAT = 66u;\nconst uint QUAT_BITS = 16u;\nconst float QUAT_MAX = 32767.0;\nconst float QUAT_SCALE = 0.70710677;\nconst uint BIT_SCALE = 114u;\nconst uint SCALE_BITS = 12u;\nconst uint SCALE_SHIFT = 19u;\nconst uint BIT_OMEGA = 126u;\nconst uint OMEGA_BITS = 13u;\nconst float OMEGA_MAX = 8191.0;\nconst uint BIT_LIFT_RANGE = 178u;\nconst uint LIFT_RANGE_BITS = 4u;\nconst uint BIT_LIFT = 182u;\nconst uint LIFT_BITS = 13u;\nconst float LIFT_MAX = 4095.0;\nconst uint BIT_NORMAL = 286u;\nconst uint NORMAL_BITS = 9u;\nconst float NORMAL_MAX = 255.0;\nconst float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);\nconst float S = 0.41421357;\n\nlayout(std140) uniform Globals_block_0Vertex { Globals _group_0_binding_0_vs; };\n\nlayout(std140) uniform Node_block_1Vertex { Node _group_1_binding_0_vs; };\n\nlayout(location = 0) in uvec4 _p2vs_location0;\nlayout(location = 1) in uvec4 _p2vs_location1;\nlayout(location = 2) in uvec4 _p2vs_location2;\nlayout(location = 3) in uvec2 _p2vs_location3;\nsmooth out vec3 _vs2fs_location0;\nsmooth out vec3 _vs2fs_location1;\nflat out vec3 _vs2fs_location2;\nsmooth out float _vs2fs_location3;\nsmooth out vec4 _vs2fs_location4;\n\nuint get_bits(inout uint w[14], uint bit, uint width) {\n    uint v = 0u;\n    bool local = false;\n    uint i = (bit >> 5u);\n    uint s = (bit & 31u);\n    uint _e8 = w[i];\n    v = (_e8 >> s);\n    if ((s != 0u)) {\n        local = ((s + width) > 32u);\n    } else {\n        local = false;\n    }\n    bool _e19 = local;\n    if (_e19) {\n        uint _e20 = v;\n        uint _e24 = w[(i + 1u)];\n        v = (_e20 | (_e24 << (32u - s)));\n    }\n    if ((width == 32u)) {\n        uint _e31 = v;\n        return _e31;\n    }\n    uint _e32 = v;\n    return (_e32 & ((1u << width) - 1u));\n}\n\nint get_signed(inout uint w_1[14], uint bit_1, uint width_1) {\n    uint _e3 = get_bits(w_1, bit_1, width_1);\n    return (int((_e3 << (32u - width_1))) >> (32u - width_1));\n}\n\nmat3x3 decode_frame(inout uint w_2[14]) {\n    vec4 q = vec4(0.0);\n    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);\n    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);\n    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    int _e16 = get_signed(w_2, 82u, QUAT_BITS);\n    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    int _e26 = get_signed(w_2, 98u, QUAT_BITS);\n    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));\n    if ((_e3 == 0u)) {\n        q = vec4(big, a, b, c_3);\n    } else {\n        if ((_e3 == 1u)) {\n            q = vec4(a, big, b, c_3);\n        } else {\n            if ((_e3 == 2u)) {\n                q = vec4(a, b, big, c_3);\n            } else {\n                q = vec4(a, b, c_3, big);\n            }\n        }\n    }\n    vec4 _e55 = q;\n    float _e57 = q.x;\n    float _e59 = q.x;\n    float _e62 = q.y;\n    float _e64 = q.y;\n    float _e68 = q.z;\n    float _e70 = q.z;\n    float _e74 = q.w;\n    float _e76 = q.w;\n    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));\n    float x = q.x;\n    float y = q.y;\n    float z = q.z;\n    float qw = q.w;\n    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));\n}\n\nvec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {\n    uint bit_2 = (BIT_NORMAL + (18u * j));\n    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);\n    float u = max((float(_e8) / NORMAL_MAX), -1.0);\n    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);\n    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);\n    float px = (0.5 * (u + v_1));\n    float py = (0.5 * (u - v_1));\n    float pz = ((1.0 - abs(px)) - abs(py));\n    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));\n    vec3 local_4 = vec3((px / l), (py / l), (pz / l));\n    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));\n}\n\nDecoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {\n    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));\n    vec2 xy = vec2(0.0);\n    float ranges[16] = LIFT_RANGE;\n    uint _e6 = get_bits(w_4, 0u, 21u);\n    uint _e10 = get_bits(w_4, 21u, 21u);\n    uint _e14 = get_bits(w_4, 42u, 22u);\n    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));\n    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));\n    mat3x3 _e22 = decode_frame(w_4);\n    vec3 _e26 = decode_normal(w_4, _e22, 0u);\n    out_1.centre_normal = _e26;\n    vec3 _e28 = decode_normal(w_4, _e22, vi_2);\n    out_1.normal = _e28;\n    out_1.position = centre;\n    if ((vi_2 == 0u)) {\n        Decoded _e32 = out_1;\n        return _e32;\n    }\n    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);\n    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));\n    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);\n    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);\n    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);\n    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);\n    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);\n    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);\n    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);\n    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);\n    switch(vi_2) {\n        case 1u: {\n            xy = vec2(w1_, (-0.41421357 * w4_));\n            break;\n        }\n        case 2u: {\n            xy = vec2(w1_, (S * w2_));\n            break;\n        }\n        case 3u: {\n            xy = vec2((S * w1_), w2_);\n            break;\n        }\n        case 4u: {\n            xy = vec2((-0.41421357 * w3_), w2_);\n            break;\n        }\n        case 5u: {\n            xy = vec2(-(w3_), (S * w2_));\n            break;\n        }\n        case 6u: {\n            xy = vec2(-(w3_), (-0.41421357 * w4_));\n            break;\n        }\n        case 7u: {\n            xy = vec2((-0.41421357 * w3_), -(w4_));\n            break;\n        }\n        default: {\n            xy = vec2((S * w1_), -(w4_));\n            break;\n        }\n    }\n    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);\n    float _e102 = ranges[_e100];\n    float range = (_e102 * scale);\n    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);\n    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);\n    float _e120 = xy.x;\n    float _e125 = xy.y;\n    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));\n    Decoded _e132 = out_1;\n    return _e132;\n}\n\nuint[14] record_words(SplatRecord r_2) {\n    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);\n}\n\nvec3 srgb_to_linear(vec3 c) {\n    vec3 lo = (c / vec3(12.92));\n    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));\n    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));\n}\n\nvec3 linear_to_srgb(vec3 c_1) {\n    vec3 lo_1 = (c_1 * 12.92);\n    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));\n    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));\n}\n\nvec3 viridis(float t_in) {\n    float t = clamp(t_in, 0.0, 1.0);\n    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);\n    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);\n    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);\n    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);\n    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);\n    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);\n    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);\n    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));\n    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));\n    return _e49;\n}\n\nvec3 class_color(uint c_2) {\n    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));\n    if ((c_2 < 19u)) {\n        vec3 _e82 = lut[c_2];\n        vec3 _e83 = srgb_to_linear(_e82);\n        return _e83;\n    }\n    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));\n    return _e88;\n}\n\nvec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {\n    bool local_1 = false;\n    bool local_2 = false;\n    bool local_3 = false;\n    uint m = _group_0_binding_0_vs.color_mode;\n    if ((m == COLOR_MODE_RGB)) {\n        uint _e14 = _group_0_binding_0_vs.attr_mask;\n        local_1 = ((_e14 & ATTR_RGBA) != 0u);\n    } else {\n        local_1 = false;\n    }\n    bool _e20 = local_1;\n    if (_e20) {\n        return rgba_1;\n    }\n    if ((m == COLOR_MODE_INTENSITY)) {\n        uint _e27 = _group_0_binding_0_vs.attr_mask;\n        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);\n    } else {\n        local_2 = false;\n    }\n    bool _e33 = local_2;\n    if (_e33) {\n        float _e38 = _group_0_binding_0_vs.ramp.z;\n        vec3 _e40 = viridis((float(intensity_1) * _e38));\n        return vec4(_e40, 1.0);\n    }\n    if ((m == COLOR_MODE_CLASSIFICATION)) {\n        uint _e49 = _group_0_binding_0_vs.attr_mask;\n        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);\n    } else {\n        local_3 = false;\n    }\n    bool _e55 = local_3;\n    if (_e55) {\n        vec3 _e56 = class_color(classification_1);\n        return vec4(_e56, 1.0);\n    }\n    if ((m == COLOR_MODE_ELEVATION)) {\n        vec4 _e63 = _group_0_binding_0_vs.up;\n        float e = dot(pos, _e63.xyz);\n        float _e69 = _group_0_binding_0_vs.ramp.x;\n        float _e74 = _group_0_binding_0_vs.ramp.y;\n        float _e78 = _group_0_binding_0_vs.ramp.x;\n        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));\n        return vec4(_e81, 1.0);\n    }\n    if ((m == COLOR_MODE_NORMAL)) {\n        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));\n        return vec4(_e91, 1.0);\n    }\n    vec4 _e96 = _group_0_binding_0_vs.base_color;\n    return _e96;\n}\n\nVertexOutput splat_common(SplatRecord r_3, uint vi_3, vec4 color, uint intensity_2, uint classification_2) {\n    uint w_5[14] = uint[14](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);\n    VertexOutput out_2 = VertexOutput(vec4(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, vec4(0.0));\n    uint _e5[14] = record_words(r_3);\n    w_5 = _e5;\n    vec4 _e9 = _group_1_binding_0_vs.quant_min;\n    vec4 _e13 = _group_1_binding_0_vs.quant_max;\n    Decoded _e15 = decode_vertex(w_5, _e9.xyz, _e13.xyz, vi_3);\n    mat4x4 _e20 = _group_0_binding_0_vs.view_proj;\n    out_2.clip = (_e20 * vec4(_e15.position, 1.0));\n    out_2.world_pos = _e15.position;\n    out_2.normal = _e15.normal;\n    out_2.centre_normal = _e15.centre_normal;\n    out_2.centre_weight = ((vi_3 == 0u) ? 1.0 : 0.0);\n    vec4 _e40 = splat_color(_e15.position, _e15.normal, color, intensity_2, classification_2);\n    out_2.color = _e40;\n    VertexOutput _e41 = out_2;\n    return _e41;\n}\n\nvoid main() {\n    SplatRecord r = SplatRecord(_p2vs_location0, _p2vs_location1, _p2vs_location2, _p2vs_location3);\n    uint vi = uint(gl_VertexID);\n    vec4 _e4 = _group_0_binding_0_vs.base_color;\n    VertexOutput _e7 = splat_common(r, vi, _e4, 0u, 0u);\n    gl_Position = _e7.clip;\n    _vs2fs_location0 = _e7.world_pos;\n    _vs2fs_location1 = _e7.normal;\n    _vs2fs_location2 = _e7.centre_normal;\n    _vs2fs_location3 = _e7.centre_weight;\n    _vs2fs_location4 = _e7.color;\n    return;\n}\n\n";

// src/generated/vs_splat_attrs.vert.glsl
var vs_splat_attrs_vert_default = "#version 300 es\n\nprecision highp float;\nprecision highp int;\n\nstruct Globals {\n    mat4x4 view_proj;\n    mat4x4 view;\n    vec4 eye;\n    vec4 base_color;\n    uint mode;\n    uint half_splats;\n    uint color_mode;\n    uint attr_mask;\n    vec4 up;\n    vec4 ramp;\n};\nstruct Node {\n    vec4 quant_min;\n    vec4 quant_max;\n};\nstruct SplatRecord {\n    uvec4 w0_;\n    uvec4 w1_;\n    uvec4 w2_;\n    uvec2 w3_;\n};\nstruct VertexOutput {\n    vec4 clip;\n    vec3 world_pos;\n    vec3 normal;\n    vec3 centre_normal;\n    float centre_weight;\n    vec4 color;\n};\nstruct Decoded {\n    vec3 position;\n    vec3 normal;\n    vec3 centre_normal;\n};\nconst uint SHADING_LIT = 0u;\nconst uint SHADING_WORLD_NORMALS = 1u;\nconst uint SHADING_VIEW_NORMALS = 2u;\nconst uint COLOR_MODE_RGB = 0u;\nconst uint COLOR_MODE_INTENSITY = 1u;\nconst uint COLOR_MODE_CLASSIFICATION = 2u;\nconst uint COLOR_MODE_ELEVATION = 3u;\nconst uint COLOR_MODE_NORMAL = 4u;\nconst uint COLOR_MODE_NONE = 5u;\nconst uint ATTR_RGBA = 1u;\nconst uint ATTR_INTENSITY = 2u;\nconst uint ATTR_CLASSIFICATION = 4u;\nconst uint RECORD_WORDS = 14u;\nconst uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);\nconst uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);\nconst vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);\nconst uint BIT_QUAT_IDX = 64u;\nconst uint QUAT_IDX_BITS = 2u;\nconst uint BIT_QUAT = 66u;\nconst uint QUAT_BITS = 16u;\nconst float QUAT_MAX = 32767.0;\nconst float QUAT_SCALE = 0.70710677;\nconst uint BIT_SCALE = 114u;\nconst uint SCALE_BITS = 12u;\nconst uint SCALE_SHIFT = 19u;\nconst uint BIT_OMEGA = 126u;\nconst uint OMEGA_BITS = 13u;\nconst float OMEGA_MAX = 8191.0;\nconst uint BIT_LIFT_RANGE = 178u;\nconst uint LIFT_RANGE_BITS = 4u;\nconst uint BIT_LIFT = 182u;\nconst uint LIFT_BITS = 13u;\nconst float LIFT_MAX = 4095.0;\nconst uint BIT_NORMAL = 286u;\nconst uint NORMAL_BITS = 9u;\nconst float NORMAL_MAX = 255.0;\nconst float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);\nconst float S = 0.41421357;\n\nlayout(std140) uniform Globals_block_0Vertex { Globals _group_0_binding_0_vs; };\n\nlayout(std140) uniform Node_block_1Vertex { Node _group_1_binding_0_vs; };\n\nlayout(location = 0) in uvec4 _p2vs_location0;\nlayout(location = 1) in uvec4 _p2vs_location1;\nlayout(location = 2) in uvec4 _p2vs_location2;\nlayout(location = 3) in uvec2 _p2vs_location3;\nlayout(location = 4) in vec4 _p2vs_location4;\nlayout(location = 5) in uint _p2vs_location5;\nlayout(location = 6) in uint _p2vs_location6;\nsmooth out vec3 _vs2fs_location0;\nsmooth out vec3 _vs2fs_location1;\nflat out vec3 _vs2fs_location2;\nsmooth out float _vs2fs_location3;\nsmooth out vec4 _vs2fs_location4;\n\nuint get_bits(inout uint w[14], uint bit, uint width) {\n    uint v = 0u;\n    bool local = false;\n    uint i = (bit >> 5u);\n    uint s = (bit & 31u);\n    uint _e8 = w[i];\n    v = (_e8 >> s);\n    if ((s != 0u)) {\n        local = ((s + width) > 32u);\n    } else {\n        local = false;\n    }\n    bool _e19 = local;\n    if (_e19) {\n        uint _e20 = v;\n        uint _e24 = w[(i + 1u)];\n        v = (_e20 | (_e24 << (32u - s)));\n    }\n    if ((width == 32u)) {\n        uint _e31 = v;\n        return _e31;\n    }\n    uint _e32 = v;\n    return (_e32 & ((1u << width) - 1u));\n}\n\nint get_signed(inout uint w_1[14], uint bit_1, uint width_1) {\n    uint _e3 = get_bits(w_1, bit_1, width_1);\n    return (int((_e3 << (32u - width_1))) >> (32u - width_1));\n}\n\nmat3x3 decode_frame(inout uint w_2[14]) {\n    vec4 q = vec4(0.0);\n    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);\n    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);\n    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    int _e16 = get_signed(w_2, 82u, QUAT_BITS);\n    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    int _e26 = get_signed(w_2, 98u, QUAT_BITS);\n    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));\n    if ((_e3 == 0u)) {\n        q = vec4(big, a, b, c_3);\n    } else {\n        if ((_e3 == 1u)) {\n            q = vec4(a, big, b, c_3);\n        } else {\n            if ((_e3 == 2u)) {\n                q = vec4(a, b, big, c_3);\n            } else {\n                q = vec4(a, b, c_3, big);\n            }\n        }\n    }\n    vec4 _e55 = q;\n    float _e57 = q.x;\n    float _e59 = q.x;\n    float _e62 = q.y;\n    float _e64 = q.y;\n    float _e68 = q.z;\n    float _e70 = q.z;\n    float _e74 = q.w;\n    float _e76 = q.w;\n    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));\n    float x = q.x;\n    float y = q.y;\n    float z = q.z;\n    float qw = q.w;\n    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));\n}\n\nvec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {\n    uint bit_2 = (BIT_NORMAL + (18u * j));\n    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);\n    float u = max((float(_e8) / NORMAL_MAX), -1.0);\n    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);\n    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);\n    float px = (0.5 * (u + v_1));\n    float py = (0.5 * (u - v_1));\n    float pz = ((1.0 - abs(px)) - abs(py));\n    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));\n    vec3 local_4 = vec3((px / l), (py / l), (pz / l));\n    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));\n}\n\nDecoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {\n    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));\n    vec2 xy = vec2(0.0);\n    float ranges[16] = LIFT_RANGE;\n    uint _e6 = get_bits(w_4, 0u, 21u);\n    uint _e10 = get_bits(w_4, 21u, 21u);\n    uint _e14 = get_bits(w_4, 42u, 22u);\n    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));\n    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));\n    mat3x3 _e22 = decode_frame(w_4);\n    vec3 _e26 = decode_normal(w_4, _e22, 0u);\n    out_1.centre_normal = _e26;\n    vec3 _e28 = decode_normal(w_4, _e22, vi_2);\n    out_1.normal = _e28;\n    out_1.position = centre;\n    if ((vi_2 == 0u)) {\n        Decoded _e32 = out_1;\n        return _e32;\n    }\n    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);\n    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));\n    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);\n    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);\n    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);\n    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);\n    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);\n    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);\n    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);\n    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);\n    switch(vi_2) {\n        case 1u: {\n            xy = vec2(w1_, (-0.41421357 * w4_));\n            break;\n        }\n        case 2u: {\n            xy = vec2(w1_, (S * w2_));\n            break;\n        }\n        case 3u: {\n            xy = vec2((S * w1_), w2_);\n            break;\n        }\n        case 4u: {\n            xy = vec2((-0.41421357 * w3_), w2_);\n            break;\n        }\n        case 5u: {\n            xy = vec2(-(w3_), (S * w2_));\n            break;\n        }\n        case 6u: {\n            xy = vec2(-(w3_), (-0.41421357 * w4_));\n            break;\n        }\n        case 7u: {\n            xy = vec2((-0.41421357 * w3_), -(w4_));\n            break;\n        }\n        default: {\n            xy = vec2((S * w1_), -(w4_));\n            break;\n        }\n    }\n    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);\n    float _e102 = ranges[_e100];\n    float range = (_e102 * scale);\n    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);\n    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);\n    float _e120 = xy.x;\n    float _e125 = xy.y;\n    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));\n    Decoded _e132 = out_1;\n    return _e132;\n}\n\nuint[14] record_words(SplatRecord r_2) {\n    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);\n}\n\nvec3 srgb_to_linear(vec3 c) {\n    vec3 lo = (c / vec3(12.92));\n    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));\n    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));\n}\n\nvec3 linear_to_srgb(vec3 c_1) {\n    vec3 lo_1 = (c_1 * 12.92);\n    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));\n    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));\n}\n\nvec3 viridis(float t_in) {\n    float t = clamp(t_in, 0.0, 1.0);\n    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);\n    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);\n    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);\n    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);\n    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);\n    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);\n    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);\n    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));\n    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));\n    return _e49;\n}\n\nvec3 class_color(uint c_2) {\n    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));\n    if ((c_2 < 19u)) {\n        vec3 _e82 = lut[c_2];\n        vec3 _e83 = srgb_to_linear(_e82);\n        return _e83;\n    }\n    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));\n    return _e88;\n}\n\nvec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {\n    bool local_1 = false;\n    bool local_2 = false;\n    bool local_3 = false;\n    uint m = _group_0_binding_0_vs.color_mode;\n    if ((m == COLOR_MODE_RGB)) {\n        uint _e14 = _group_0_binding_0_vs.attr_mask;\n        local_1 = ((_e14 & ATTR_RGBA) != 0u);\n    } else {\n        local_1 = false;\n    }\n    bool _e20 = local_1;\n    if (_e20) {\n        return rgba_1;\n    }\n    if ((m == COLOR_MODE_INTENSITY)) {\n        uint _e27 = _group_0_binding_0_vs.attr_mask;\n        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);\n    } else {\n        local_2 = false;\n    }\n    bool _e33 = local_2;\n    if (_e33) {\n        float _e38 = _group_0_binding_0_vs.ramp.z;\n        vec3 _e40 = viridis((float(intensity_1) * _e38));\n        return vec4(_e40, 1.0);\n    }\n    if ((m == COLOR_MODE_CLASSIFICATION)) {\n        uint _e49 = _group_0_binding_0_vs.attr_mask;\n        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);\n    } else {\n        local_3 = false;\n    }\n    bool _e55 = local_3;\n    if (_e55) {\n        vec3 _e56 = class_color(classification_1);\n        return vec4(_e56, 1.0);\n    }\n    if ((m == COLOR_MODE_ELEVATION)) {\n        vec4 _e63 = _group_0_binding_0_vs.up;\n        float e = dot(pos, _e63.xyz);\n        float _e69 = _group_0_binding_0_vs.ramp.x;\n        float _e74 = _group_0_binding_0_vs.ramp.y;\n        float _e78 = _group_0_binding_0_vs.ramp.x;\n        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));\n        return vec4(_e81, 1.0);\n    }\n    if ((m == COLOR_MODE_NORMAL)) {\n        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));\n        return vec4(_e91, 1.0);\n    }\n    vec4 _e96 = _group_0_binding_0_vs.base_color;\n    return _e96;\n}\n\nVertexOutput splat_common(SplatRecord r_3, uint vi_3, vec4 color, uint intensity_2, uint classification_2) {\n    uint w_5[14] = uint[14](0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u, 0u);\n    VertexOutput out_2 = VertexOutput(vec4(0.0), vec3(0.0), vec3(0.0), vec3(0.0), 0.0, vec4(0.0));\n    uint _e5[14] = record_words(r_3);\n    w_5 = _e5;\n    vec4 _e9 = _group_1_binding_0_vs.quant_min;\n    vec4 _e13 = _group_1_binding_0_vs.quant_max;\n    Decoded _e15 = decode_vertex(w_5, _e9.xyz, _e13.xyz, vi_3);\n    mat4x4 _e20 = _group_0_binding_0_vs.view_proj;\n    out_2.clip = (_e20 * vec4(_e15.position, 1.0));\n    out_2.world_pos = _e15.position;\n    out_2.normal = _e15.normal;\n    out_2.centre_normal = _e15.centre_normal;\n    out_2.centre_weight = ((vi_3 == 0u) ? 1.0 : 0.0);\n    vec4 _e40 = splat_color(_e15.position, _e15.normal, color, intensity_2, classification_2);\n    out_2.color = _e40;\n    VertexOutput _e41 = out_2;\n    return _e41;\n}\n\nvoid main() {\n    SplatRecord r_1 = SplatRecord(_p2vs_location0, _p2vs_location1, _p2vs_location2, _p2vs_location3);\n    vec4 rgba = _p2vs_location4;\n    uint intensity = _p2vs_location5;\n    uint classification = _p2vs_location6;\n    uint vi_1 = uint(gl_VertexID);\n    vec3 _e6 = srgb_to_linear(rgba.xyz);\n    VertexOutput _e9 = splat_common(r_1, vi_1, vec4(_e6, rgba.w), intensity, classification);\n    gl_Position = _e9.clip;\n    _vs2fs_location0 = _e9.world_pos;\n    _vs2fs_location1 = _e9.normal;\n    _vs2fs_location2 = _e9.centre_normal;\n    _vs2fs_location3 = _e9.centre_weight;\n    _vs2fs_location4 = _e9.color;\n    return;\n}\n\n";

// src/generated/fs_main.frag.glsl
var fs_main_frag_default = "#version 300 es\n\nprecision highp float;\nprecision highp int;\n\nstruct Globals {\n    mat4x4 view_proj;\n    mat4x4 view;\n    vec4 eye;\n    vec4 base_color;\n    uint mode;\n    uint half_splats;\n    uint color_mode;\n    uint attr_mask;\n    vec4 up;\n    vec4 ramp;\n};\nstruct Node {\n    vec4 quant_min;\n    vec4 quant_max;\n};\nstruct SplatRecord {\n    uvec4 w0_;\n    uvec4 w1_;\n    uvec4 w2_;\n    uvec2 w3_;\n};\nstruct VertexOutput {\n    vec4 clip;\n    vec3 world_pos;\n    vec3 normal;\n    vec3 centre_normal;\n    float centre_weight;\n    vec4 color;\n};\nstruct Decoded {\n    vec3 position;\n    vec3 normal;\n    vec3 centre_normal;\n};\nconst uint SHADING_LIT = 0u;\nconst uint SHADING_WORLD_NORMALS = 1u;\nconst uint SHADING_VIEW_NORMALS = 2u;\nconst uint COLOR_MODE_RGB = 0u;\nconst uint COLOR_MODE_INTENSITY = 1u;\nconst uint COLOR_MODE_CLASSIFICATION = 2u;\nconst uint COLOR_MODE_ELEVATION = 3u;\nconst uint COLOR_MODE_NORMAL = 4u;\nconst uint COLOR_MODE_NONE = 5u;\nconst uint ATTR_RGBA = 1u;\nconst uint ATTR_INTENSITY = 2u;\nconst uint ATTR_CLASSIFICATION = 4u;\nconst uint RECORD_WORDS = 14u;\nconst uint BIT_POSITION[3] = uint[3](0u, 21u, 42u);\nconst uint POSITION_BITS[3] = uint[3](21u, 21u, 22u);\nconst vec3 POSITION_MAX = vec3(2097151.0, 2097151.0, 4194303.0);\nconst uint BIT_QUAT_IDX = 64u;\nconst uint QUAT_IDX_BITS = 2u;\nconst uint BIT_QUAT = 66u;\nconst uint QUAT_BITS = 16u;\nconst float QUAT_MAX = 32767.0;\nconst float QUAT_SCALE = 0.70710677;\nconst uint BIT_SCALE = 114u;\nconst uint SCALE_BITS = 12u;\nconst uint SCALE_SHIFT = 19u;\nconst uint BIT_OMEGA = 126u;\nconst uint OMEGA_BITS = 13u;\nconst float OMEGA_MAX = 8191.0;\nconst uint BIT_LIFT_RANGE = 178u;\nconst uint LIFT_RANGE_BITS = 4u;\nconst uint BIT_LIFT = 182u;\nconst uint LIFT_BITS = 13u;\nconst float LIFT_MAX = 4095.0;\nconst uint BIT_NORMAL = 286u;\nconst uint NORMAL_BITS = 9u;\nconst float NORMAL_MAX = 255.0;\nconst float LIFT_RANGE[16] = float[16](2.0, 1.5874012, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026, 0.31498027, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625);\nconst float S = 0.41421357;\n\nlayout(std140) uniform Globals_block_0Fragment { Globals _group_0_binding_0_fs; };\n\nsmooth in vec3 _vs2fs_location0;\nsmooth in vec3 _vs2fs_location1;\nflat in vec3 _vs2fs_location2;\nsmooth in float _vs2fs_location3;\nsmooth in vec4 _vs2fs_location4;\nlayout(location = 0) out vec4 _fs2p_location0;\n\nuint get_bits(inout uint w[14], uint bit, uint width) {\n    uint v = 0u;\n    bool local = false;\n    uint i = (bit >> 5u);\n    uint s = (bit & 31u);\n    uint _e8 = w[i];\n    v = (_e8 >> s);\n    if ((s != 0u)) {\n        local = ((s + width) > 32u);\n    } else {\n        local = false;\n    }\n    bool _e19 = local;\n    if (_e19) {\n        uint _e20 = v;\n        uint _e24 = w[(i + 1u)];\n        v = (_e20 | (_e24 << (32u - s)));\n    }\n    if ((width == 32u)) {\n        uint _e31 = v;\n        return _e31;\n    }\n    uint _e32 = v;\n    return (_e32 & ((1u << width) - 1u));\n}\n\nint get_signed(inout uint w_1[14], uint bit_1, uint width_1) {\n    uint _e3 = get_bits(w_1, bit_1, width_1);\n    return (int((_e3 << (32u - width_1))) >> (32u - width_1));\n}\n\nmat3x3 decode_frame(inout uint w_2[14]) {\n    vec4 q = vec4(0.0);\n    uint _e3 = get_bits(w_2, BIT_QUAT_IDX, QUAT_IDX_BITS);\n    int _e6 = get_signed(w_2, BIT_QUAT, QUAT_BITS);\n    float a = (max((float(_e6) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    int _e16 = get_signed(w_2, 82u, QUAT_BITS);\n    float b = (max((float(_e16) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    int _e26 = get_signed(w_2, 98u, QUAT_BITS);\n    float c_3 = (max((float(_e26) / QUAT_MAX), -1.0) * QUAT_SCALE);\n    float big = sqrt(max((((1.0 - (a * a)) - (b * b)) - (c_3 * c_3)), 0.0));\n    if ((_e3 == 0u)) {\n        q = vec4(big, a, b, c_3);\n    } else {\n        if ((_e3 == 1u)) {\n            q = vec4(a, big, b, c_3);\n        } else {\n            if ((_e3 == 2u)) {\n                q = vec4(a, b, big, c_3);\n            } else {\n                q = vec4(a, b, c_3, big);\n            }\n        }\n    }\n    vec4 _e55 = q;\n    float _e57 = q.x;\n    float _e59 = q.x;\n    float _e62 = q.y;\n    float _e64 = q.y;\n    float _e68 = q.z;\n    float _e70 = q.z;\n    float _e74 = q.w;\n    float _e76 = q.w;\n    q = (_e55 / vec4(sqrt(((((_e57 * _e59) + (_e62 * _e64)) + (_e68 * _e70)) + (_e74 * _e76)))));\n    float x = q.x;\n    float y = q.y;\n    float z = q.z;\n    float qw = q.w;\n    return mat3x3(vec3((1.0 - (2.0 * ((y * y) + (z * z)))), (2.0 * ((x * y) + (qw * z))), (2.0 * ((x * z) - (qw * y)))), vec3((2.0 * ((x * y) - (qw * z))), (1.0 - (2.0 * ((x * x) + (z * z)))), (2.0 * ((y * z) + (qw * x)))), vec3((2.0 * ((x * z) + (qw * y))), (2.0 * ((y * z) - (qw * x))), (1.0 - (2.0 * ((x * x) + (y * y))))));\n}\n\nvec3 decode_normal(inout uint w_3[14], mat3x3 frame, uint j) {\n    uint bit_2 = (BIT_NORMAL + (18u * j));\n    int _e8 = get_signed(w_3, bit_2, NORMAL_BITS);\n    float u = max((float(_e8) / NORMAL_MAX), -1.0);\n    int _e17 = get_signed(w_3, (bit_2 + NORMAL_BITS), NORMAL_BITS);\n    float v_1 = max((float(_e17) / NORMAL_MAX), -1.0);\n    float px = (0.5 * (u + v_1));\n    float py = (0.5 * (u - v_1));\n    float pz = ((1.0 - abs(px)) - abs(py));\n    float l = sqrt((((px * px) + (py * py)) + (pz * pz)));\n    vec3 local_4 = vec3((px / l), (py / l), (pz / l));\n    return (((frame[0] * local_4.x) + (frame[1] * local_4.y)) + (frame[2] * local_4.z));\n}\n\nDecoded decode_vertex(inout uint w_4[14], vec3 qmin, vec3 qmax, uint vi_2) {\n    Decoded out_1 = Decoded(vec3(0.0), vec3(0.0), vec3(0.0));\n    vec2 xy = vec2(0.0);\n    float ranges[16] = LIFT_RANGE;\n    uint _e6 = get_bits(w_4, 0u, 21u);\n    uint _e10 = get_bits(w_4, 21u, 21u);\n    uint _e14 = get_bits(w_4, 42u, 22u);\n    vec3 q_1 = vec3(float(_e6), float(_e10), float(_e14));\n    vec3 centre = (qmin + ((q_1 * (qmax - qmin)) / POSITION_MAX));\n    mat3x3 _e22 = decode_frame(w_4);\n    vec3 _e26 = decode_normal(w_4, _e22, 0u);\n    out_1.centre_normal = _e26;\n    vec3 _e28 = decode_normal(w_4, _e22, vi_2);\n    out_1.normal = _e28;\n    out_1.position = centre;\n    if ((vi_2 == 0u)) {\n        Decoded _e32 = out_1;\n        return _e32;\n    }\n    uint _e35 = get_bits(w_4, BIT_SCALE, SCALE_BITS);\n    float scale = uintBitsToFloat((_e35 << SCALE_SHIFT));\n    uint _e41 = get_bits(w_4, BIT_OMEGA, OMEGA_BITS);\n    float w1_ = ((float(_e41) / OMEGA_MAX) * scale);\n    uint _e48 = get_bits(w_4, 139u, OMEGA_BITS);\n    float w2_ = ((float(_e48) / OMEGA_MAX) * scale);\n    uint _e55 = get_bits(w_4, 152u, OMEGA_BITS);\n    float w3_ = ((float(_e55) / OMEGA_MAX) * scale);\n    uint _e62 = get_bits(w_4, 165u, OMEGA_BITS);\n    float w4_ = ((float(_e62) / OMEGA_MAX) * scale);\n    switch(vi_2) {\n        case 1u: {\n            xy = vec2(w1_, (-0.41421357 * w4_));\n            break;\n        }\n        case 2u: {\n            xy = vec2(w1_, (S * w2_));\n            break;\n        }\n        case 3u: {\n            xy = vec2((S * w1_), w2_);\n            break;\n        }\n        case 4u: {\n            xy = vec2((-0.41421357 * w3_), w2_);\n            break;\n        }\n        case 5u: {\n            xy = vec2(-(w3_), (S * w2_));\n            break;\n        }\n        case 6u: {\n            xy = vec2(-(w3_), (-0.41421357 * w4_));\n            break;\n        }\n        case 7u: {\n            xy = vec2((-0.41421357 * w3_), -(w4_));\n            break;\n        }\n        default: {\n            xy = vec2((S * w1_), -(w4_));\n            break;\n        }\n    }\n    uint _e100 = get_bits(w_4, BIT_LIFT_RANGE, LIFT_RANGE_BITS);\n    float _e102 = ranges[_e100];\n    float range = (_e102 * scale);\n    int _e111 = get_signed(w_4, (BIT_LIFT + (LIFT_BITS * (vi_2 - 1u))), LIFT_BITS);\n    float lift = (max((float(_e111) / LIFT_MAX), -1.0) * range);\n    float _e120 = xy.x;\n    float _e125 = xy.y;\n    out_1.position = (((centre + (_e120 * _e22[0])) + (_e125 * _e22[1])) + (lift * _e22[2]));\n    Decoded _e132 = out_1;\n    return _e132;\n}\n\nuint[14] record_words(SplatRecord r_2) {\n    return uint[14](r_2.w0_.x, r_2.w0_.y, r_2.w0_.z, r_2.w0_.w, r_2.w1_.x, r_2.w1_.y, r_2.w1_.z, r_2.w1_.w, r_2.w2_.x, r_2.w2_.y, r_2.w2_.z, r_2.w2_.w, r_2.w3_.x, r_2.w3_.y);\n}\n\nvec3 srgb_to_linear(vec3 c) {\n    vec3 lo = (c / vec3(12.92));\n    vec3 hi = pow(((c + vec3(0.055)) / vec3(1.055)), vec3(2.4));\n    return mix(hi, lo, lessThanEqual(c, vec3(0.04045)));\n}\n\nvec3 linear_to_srgb(vec3 c_1) {\n    vec3 lo_1 = (c_1 * 12.92);\n    vec3 hi_1 = ((1.055 * pow(c_1, vec3(0.41666666))) - vec3(0.055));\n    return mix(hi_1, lo_1, lessThanEqual(c_1, vec3(0.0031308)));\n}\n\nvec3 viridis(float t_in) {\n    float t = clamp(t_in, 0.0, 1.0);\n    vec3 c0_ = vec3(0.27772734, 0.0054073445, 0.3340998);\n    vec3 c1_ = vec3(0.10509304, 1.4046135, 1.3845901);\n    vec3 c2_ = vec3(-0.33086184, 0.21484756, 0.095095165);\n    vec3 c3_ = vec3(-4.6342306, -5.799101, -19.332441);\n    vec3 c4_ = vec3(6.22827, 14.179934, 56.69055);\n    vec3 c5_ = vec3(4.776385, -13.745146, -65.353035);\n    vec3 c6_ = vec3(-5.435456, 4.6458526, 26.312435);\n    vec3 srgb = (c0_ + (t * (c1_ + (t * (c2_ + (t * (c3_ + (t * (c4_ + (t * (c5_ + (t * c6_))))))))))));\n    vec3 _e49 = srgb_to_linear(clamp(srgb, vec3(0.0), vec3(1.0)));\n    return _e49;\n}\n\nvec3 class_color(uint c_2) {\n    vec3 lut[19] = vec3[19](vec3(0.75, 0.75, 0.75), vec3(0.6, 0.6, 0.6), vec3(0.63, 0.42, 0.22), vec3(0.55, 0.85, 0.35), vec3(0.2, 0.7, 0.2), vec3(0.05, 0.45, 0.1), vec3(0.9, 0.3, 0.2), vec3(1.0, 0.0, 1.0), vec3(1.0, 0.0, 0.0), vec3(0.15, 0.4, 0.95), vec3(0.45, 0.3, 0.45), vec3(0.3, 0.3, 0.3), vec3(1.0, 1.0, 0.0), vec3(0.95, 0.8, 0.4), vec3(1.0, 0.6, 0.0), vec3(0.8, 0.6, 0.9), vec3(0.95, 0.9, 0.6), vec3(0.5, 0.35, 0.25), vec3(0.85, 0.1, 0.55));\n    if ((c_2 < 19u)) {\n        vec3 _e82 = lut[c_2];\n        vec3 _e83 = srgb_to_linear(_e82);\n        return _e83;\n    }\n    vec3 _e88 = srgb_to_linear(vec3(0.3, 0.6, 0.6));\n    return _e88;\n}\n\nvec4 splat_color(vec3 pos, vec3 normal, vec4 rgba_1, uint intensity_1, uint classification_1) {\n    bool local_1 = false;\n    bool local_2 = false;\n    bool local_3 = false;\n    uint m = _group_0_binding_0_fs.color_mode;\n    if ((m == COLOR_MODE_RGB)) {\n        uint _e14 = _group_0_binding_0_fs.attr_mask;\n        local_1 = ((_e14 & ATTR_RGBA) != 0u);\n    } else {\n        local_1 = false;\n    }\n    bool _e20 = local_1;\n    if (_e20) {\n        return rgba_1;\n    }\n    if ((m == COLOR_MODE_INTENSITY)) {\n        uint _e27 = _group_0_binding_0_fs.attr_mask;\n        local_2 = ((_e27 & ATTR_INTENSITY) != 0u);\n    } else {\n        local_2 = false;\n    }\n    bool _e33 = local_2;\n    if (_e33) {\n        float _e38 = _group_0_binding_0_fs.ramp.z;\n        vec3 _e40 = viridis((float(intensity_1) * _e38));\n        return vec4(_e40, 1.0);\n    }\n    if ((m == COLOR_MODE_CLASSIFICATION)) {\n        uint _e49 = _group_0_binding_0_fs.attr_mask;\n        local_3 = ((_e49 & ATTR_CLASSIFICATION) != 0u);\n    } else {\n        local_3 = false;\n    }\n    bool _e55 = local_3;\n    if (_e55) {\n        vec3 _e56 = class_color(classification_1);\n        return vec4(_e56, 1.0);\n    }\n    if ((m == COLOR_MODE_ELEVATION)) {\n        vec4 _e63 = _group_0_binding_0_fs.up;\n        float e = dot(pos, _e63.xyz);\n        float _e69 = _group_0_binding_0_fs.ramp.x;\n        float _e74 = _group_0_binding_0_fs.ramp.y;\n        float _e78 = _group_0_binding_0_fs.ramp.x;\n        vec3 _e81 = viridis(((e - _e69) / (_e74 - _e78)));\n        return vec4(_e81, 1.0);\n    }\n    if ((m == COLOR_MODE_NORMAL)) {\n        vec3 _e91 = srgb_to_linear(((normal * 0.5) + vec3(0.5)));\n        return vec4(_e91, 1.0);\n    }\n    vec4 _e96 = _group_0_binding_0_fs.base_color;\n    return _e96;\n}\n\nvoid main() {\n    VertexOutput in_ = VertexOutput(gl_FragCoord, _vs2fs_location0, _vs2fs_location1, _vs2fs_location2, _vs2fs_location3, _vs2fs_location4);\n    vec3 n_raw = vec3(0.0);\n    vec3 n_1 = vec3(0.0);\n    n_raw = in_.normal;\n    uint _e5 = _group_0_binding_0_fs.half_splats;\n    if ((_e5 != 0u)) {\n        if ((in_.centre_weight < 0.5)) {\n            discard;\n        }\n        n_raw = ((2.0 * in_.normal) - in_.centre_normal);\n    }\n    vec3 _e16 = n_raw;\n    n_1 = normalize(_e16);\n    vec4 _e21 = _group_0_binding_0_fs.eye;\n    vec3 v_2 = normalize((_e21.xyz - in_.world_pos));\n    vec3 _e26 = n_1;\n    if ((dot(_e26, v_2) < 0.0)) {\n        vec3 _e30 = n_1;\n        n_1 = -(_e30);\n    }\n    uint _e34 = _group_0_binding_0_fs.mode;\n    if ((_e34 == SHADING_WORLD_NORMALS)) {\n        vec3 _e37 = n_1;\n        _fs2p_location0 = vec4(((_e37 * 0.5) + vec3(0.5)), 1.0);\n        return;\n    }\n    uint _e47 = _group_0_binding_0_fs.mode;\n    if ((_e47 == SHADING_VIEW_NORMALS)) {\n        mat4x4 _e52 = _group_0_binding_0_fs.view;\n        vec3 _e53 = n_1;\n        vec3 nv = normalize((_e52 * vec4(_e53, 0.0)).xyz);\n        _fs2p_location0 = vec4(((nv * 0.5) + vec3(0.5)), 1.0);\n        return;\n    }\n    vec3 _e66 = n_1;\n    float ndv = max(dot(_e66, v_2), 0.0);\n    float diffuse = (0.15 + (0.85 * ndv));\n    float specular = (0.25 * pow(ndv, 40.0));\n    vec3 lit = ((in_.color.xyz * diffuse) + vec3(specular));\n    vec3 _e88 = linear_to_srgb(clamp(lit, vec3(0.0), vec3(1.0)));\n    _fs2p_location0 = vec4(_e88, 1.0);\n    return;\n}\n\n";

// src/webgl2.ts
function glDepth(m) {
  const o = new Float32Array(m);
  for (let c = 0; c < 4; c++) o[4 * c + 2] = 2 * m[4 * c + 2] - m[4 * c + 3];
  return o;
}
var WebGl2Renderer = class _WebGl2Renderer {
  info;
  gl;
  programs;
  globals;
  indices;
  fbo = null;
  samples;
  constructor(gl, info) {
    this.gl = gl;
    this.info = info;
    this.samples = Math.min(SAMPLES, gl.getParameter(gl.MAX_SAMPLES));
    this.programs = [this.program(vs_splat_vert_default), this.program(vs_splat_attrs_vert_default)];
    this.globals = gl.createBuffer();
    gl.bindBuffer(gl.UNIFORM_BUFFER, this.globals);
    gl.bufferData(gl.UNIFORM_BUFFER, GLOBALS_BYTES, gl.DYNAMIC_DRAW);
    this.indices = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, this.indices);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, SPLAT_INDICES, gl.STATIC_DRAW);
  }
  /** A WebGL2 renderer on `canvas`, or the reason there is none. */
  static create(canvas) {
    const gl = canvas.getContext("webgl2", {
      antialias: false,
      depth: false,
      alpha: false,
      preserveDrawingBuffer: true
    });
    if (!gl) return "this browser has no WebGL2";
    const dbg = gl.getExtension("WEBGL_debug_renderer_info");
    const renderer = String(gl.getParameter(dbg ? dbg.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
    const vendor = String(gl.getParameter(dbg ? dbg.UNMASKED_VENDOR_WEBGL : gl.VENDOR));
    const info = {
      kind: "webgl2",
      vendor,
      architecture: "",
      description: renderer,
      isFallbackAdapter: /swiftshader|llvmpipe|software/i.test(renderer)
    };
    try {
      return new _WebGl2Renderer(gl, info);
    } catch (e) {
      return String(e instanceof Error ? e.message : e);
    }
  }
  program(vs) {
    const gl = this.gl;
    const shader = (type, src) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, src);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
        throw new Error(`GLSL compile failed: ${gl.getShaderInfoLog(s)}`);
      }
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fs_main_frag_default));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) {
      throw new Error(`GLSL link failed: ${gl.getProgramInfoLog(p)}`);
    }
    const bind = (name, point) => {
      const i = gl.getUniformBlockIndex(p, name);
      if (i !== gl.INVALID_INDEX) gl.uniformBlockBinding(p, i, point);
    };
    bind("Globals_block_0Vertex", 0);
    bind("Globals_block_0Fragment", 0);
    bind("Node_block_1Vertex", 1);
    return p;
  }
  upload(n) {
    const { records, attrs } = n;
    const gl = this.gl;
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const rec = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, rec);
    gl.bufferData(gl.ARRAY_BUFFER, records, gl.STATIC_DRAW);
    const words = [4, 4, 4, 2];
    words.forEach((n2, loc) => {
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribIPointer(loc, n2, gl.UNSIGNED_INT, 56, 16 * loc);
      gl.vertexAttribDivisor(loc, 1);
    });
    let att = null;
    if (attrs) {
      att = gl.createBuffer();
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
    const uniforms = gl.createBuffer();
    gl.bindBuffer(gl.UNIFORM_BUFFER, uniforms);
    gl.bufferData(gl.UNIFORM_BUFFER, packNodeUniforms(n), gl.STATIC_DRAW);
    const node = {
      splatCount: n.splatCount,
      bytes: uploadBytes(n),
      vao,
      records: rec,
      attrs: att,
      uniforms
    };
    return node;
  }
  release(node) {
    const gl = this.gl;
    const n = node;
    gl.deleteVertexArray(n.vao);
    gl.deleteBuffer(n.records);
    if (n.attrs) gl.deleteBuffer(n.attrs);
    gl.deleteBuffer(n.uniforms);
  }
  ensureFbo(w, h) {
    const gl = this.gl;
    if (this.fbo && this.fbo.w === w && this.fbo.h === h) return this.fbo;
    if (this.fbo) {
      gl.deleteFramebuffer(this.fbo.ms);
      gl.deleteFramebuffer(this.fbo.resolve);
      this.fbo.rbs.forEach((r) => gl.deleteRenderbuffer(r));
    }
    const ms = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, ms);
    const color = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, color);
    gl.renderbufferStorageMultisample(gl.RENDERBUFFER, this.samples, gl.RGBA8, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, color);
    const depth = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
    gl.renderbufferStorageMultisample(gl.RENDERBUFFER, this.samples, gl.DEPTH_COMPONENT32F, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
    const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
    if (status !== gl.FRAMEBUFFER_COMPLETE)
      throw new Error(`WebGL2 framebuffer incomplete (${status})`);
    const resolve = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, resolve);
    const single = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, single);
    gl.renderbufferStorage(gl.RENDERBUFFER, gl.RGBA8, w, h);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.RENDERBUFFER, single);
    this.fbo = { w, h, ms, resolve, rbs: [color, depth, single] };
    return this.fbo;
  }
  async draw(req) {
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
      new Uint8Array(packGlobals(globals, glDepth(globals.viewProj)))
    );
    gl.bindBufferBase(gl.UNIFORM_BUFFER, 0, this.globals);
    gl.useProgram(this.programs[withAttrs ? 1 : 0]);
    for (const node of nodes) {
      const n = node;
      gl.bindBufferBase(gl.UNIFORM_BUFFER, 1, n.uniforms);
      gl.bindVertexArray(n.vao);
      gl.drawElementsInstanced(gl.TRIANGLES, 24, gl.UNSIGNED_SHORT, 0, n.splatCount);
    }
    gl.bindVertexArray(null);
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
        y * width * 4
      );
    }
    return pixels;
  }
  destroy() {
    this.gl.getExtension("WEBGL_lose_context")?.loseContext();
  }
};

// ../shaders/render.wgsl
var render_default = "// octaplay's one shader module: the splat vertex stages (which decode the\n// file's 56-byte v2 splat records), a plain triangle-mesh vertex stage and\n// one shared fragment stage (headlight Blinn-Phong, two-sided, or a normal\n// pass). Tests append `shaders/decode_test.wgsl`, a compute entry point over\n// the decode functions below, to check the GPU decode against the CPU's\n// `octasplat_format::SplatRecord::decode`.\n//\n// The splat path is WebGL2-compatible: the records arrive as a per-instance\n// vertex buffer (no storage buffers), one instance per splat, and the shared\n// 24-entry index buffer draws vertex ids 0..8 of each splat's octagon fan.\n//\n// The GPU contract: every module-scope `const` below has a Rust constant of\n// the same name (the record's bit layout in `format/src/codec.rs`, colour and\n// shading codes in `player/src/render.rs`, attribute bits in\n// `player/src/layout.rs`), and the uniform structs and the instance struct\n// mirror `player/src/render.rs` `Globals` / `NodeUniforms` and\n// `player/src/layout.rs` `SPLAT_LAYOUT`. `player/tests/gpu_contract.rs`\n// compares them all on the CPU (naga); a constant only the shader needs goes\n// on that test's allow-list.\n\n// Shading (`Globals.mode`, player/src/render.rs `Shading`).\nconst SHADING_LIT: u32 = 0u;\nconst SHADING_WORLD_NORMALS: u32 = 1u;\nconst SHADING_VIEW_NORMALS: u32 = 2u;\n// Colour modes (`Globals.color_mode`, player/src/render.rs `ColorMode::code`).\nconst COLOR_MODE_RGB: u32 = 0u;\nconst COLOR_MODE_INTENSITY: u32 = 1u;\nconst COLOR_MODE_CLASSIFICATION: u32 = 2u;\nconst COLOR_MODE_ELEVATION: u32 = 3u;\nconst COLOR_MODE_NORMAL: u32 = 4u;\nconst COLOR_MODE_NONE: u32 = 5u;\n// Bits of `Globals.attr_mask` (player/src/layout.rs): attributes in slot 1.\nconst ATTR_RGBA: u32 = 1u;\nconst ATTR_INTENSITY: u32 = 2u;\nconst ATTR_CLASSIFICATION: u32 = 4u;\n\nstruct Globals {\n    view_proj: mat4x4<f32>,\n    view: mat4x4<f32>,\n    // xyz: the eye in the file's local frame.\n    eye: vec4<f32>,\n    // Linear RGB of the neutral material (files without colour, meshes).\n    base_color: vec4<f32>,\n    // SHADING_*: lit, world-space normals as RGB, view-space normals as RGB.\n    mode: u32,\n    // 1: draw every splat halved about its centre.\n    half_splats: u32,\n    // Colour, COLOR_MODE_*: rgb, intensity, classification, elevation,\n    // normal, none (neutral material).\n    color_mode: u32,\n    // Attributes present in slot 1: ATTR_* bits.\n    attr_mask: u32,\n    // xyz: unit up axis of the elevation ramp.\n    up: vec4<f32>,\n    // x, y: elevation range along `up`; z: intensity scale (1 / 65535).\n    ramp: vec4<f32>,\n};\n\n// Per-node uniforms (one 256-byte slot per node, bound with a dynamic offset):\n// player/src/render.rs `NodeUniforms`.\nstruct Node {\n    // xyz: minimum corner of the node's centre quantization box.\n    quant_min: vec4<f32>,\n    // xyz: maximum corner.\n    quant_max: vec4<f32>,\n};\n\n@group(0) @binding(0) var<uniform> globals: Globals;\n@group(1) @binding(0) var<uniform> node: Node;\n\n// One 56-byte splat record (octasplat_format::SplatRecord), per instance, as\n// 14 little-endian u32 words.\nstruct SplatRecord {\n    @location(0) w0: vec4<u32>,\n    @location(1) w1: vec4<u32>,\n    @location(2) w2: vec4<u32>,\n    @location(3) w3: vec2<u32>,\n};\n\nstruct VertexOutput {\n    @builtin(position) clip: vec4<f32>,\n    @location(0) world_pos: vec3<f32>,\n    @location(1) normal: vec3<f32>,\n    // The provoking (first) vertex of every splat triangle is the centre, so\n    // this is the centre's normal across the whole triangle.\n    @location(2) @interpolate(flat) centre_normal: vec3<f32>,\n    // 1 at the splat centre, 0 on the octagon ring (barycentric weight of the centre).\n    @location(3) centre_weight: f32,\n    @location(4) color: vec4<f32>,\n};\n\n// ---- Record decode: exactly `SplatRecord::decode` (format/src/codec.rs), in f32.\n\n// 32-bit words of one record (codec.rs RECORD_WORDS).\nconst RECORD_WORDS: u32 = 14u;\n// First bit and width of each field (codec.rs BIT_*, *_BITS, FIELDS), and\n// the divisors of the quantized fields (codec.rs *_MAX).\nconst BIT_POSITION = array<u32, 3>(0u, 21u, 42u);\nconst POSITION_BITS = array<u32, 3>(21u, 21u, 22u);\nconst POSITION_MAX = vec3<f32>(2097151.0, 2097151.0, 4194303.0);\nconst BIT_QUAT_IDX: u32 = 64u;\nconst QUAT_IDX_BITS: u32 = 2u;\nconst BIT_QUAT: u32 = 66u;\nconst QUAT_BITS: u32 = 16u;\nconst QUAT_MAX: f32 = 32767.0;\n// 1/√2, a stored component at QUAT_MAX (codec.rs QUAT_SCALE).\nconst QUAT_SCALE: f32 = 0.7071067811865476;\nconst BIT_SCALE: u32 = 114u;\nconst SCALE_BITS: u32 = 12u;\nconst SCALE_SHIFT: u32 = 19u;\nconst BIT_OMEGA: u32 = 126u;\nconst OMEGA_BITS: u32 = 13u;\nconst OMEGA_MAX: f32 = 8191.0;\nconst BIT_LIFT_RANGE: u32 = 178u;\nconst LIFT_RANGE_BITS: u32 = 4u;\nconst BIT_LIFT: u32 = 182u;\nconst LIFT_BITS: u32 = 13u;\nconst LIFT_MAX: f32 = 4095.0;\nconst BIT_NORMAL: u32 = 286u;\nconst NORMAL_BITS: u32 = 9u;\nconst NORMAL_MAX: f32 = 255.0;\n// Lift range per code, a multiple of the scale: 2 · 2^(−m/3) (codec.rs LIFT_RANGE).\nconst LIFT_RANGE = array<f32, 16>(\n    2.0, 1.5874011, 1.259921, 1.0, 0.7937005, 0.6299605, 0.5, 0.39685026,\n    0.31498026, 0.25, 0.19842513, 0.15749013, 0.125, 0.099212565, 0.07874506, 0.0625,\n);\n// tan 22.5° = √2 − 1, correctly rounded: one f32 ulp above codec.rs S\n// (f32 √2 − 1), a difference gpu_contract.rs pins (changing either side\n// changes rendered pixels or encoded bytes).\nconst S: f32 = 0.41421356237309515;\n\n// `width` (1..=32) bits starting at bit `bit` of the 448-bit record; a field\n// may straddle two words.\nfn get_bits(w: ptr<function, array<u32, RECORD_WORDS>>, bit: u32, width: u32) -> u32 {\n    let i = bit >> 5u;\n    let s = bit & 31u;\n    var v = (*w)[i] >> s;\n    if (s != 0u && s + width > 32u) {\n        v = v | ((*w)[i + 1u] << (32u - s));\n    }\n    if (width == 32u) {\n        return v;\n    }\n    return v & ((1u << width) - 1u);\n}\n\n// A two's complement field, sign-extended.\nfn get_signed(w: ptr<function, array<u32, RECORD_WORDS>>, bit: u32, width: u32) -> i32 {\n    let v = get_bits(w, bit, width);\n    return bitcast<i32>(v << (32u - width)) >> (32u - width);\n}\n\n// The splat's tangent frame [κ1, κ2, n] from its smallest-three quaternion.\nfn decode_frame(w: ptr<function, array<u32, RECORD_WORDS>>) -> mat3x3<f32> {\n    let idx = get_bits(w, BIT_QUAT_IDX, QUAT_IDX_BITS);\n    let a = max(f32(get_signed(w, BIT_QUAT, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;\n    let b = max(f32(get_signed(w, BIT_QUAT + QUAT_BITS, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;\n    let c = max(f32(get_signed(w, BIT_QUAT + 2u * QUAT_BITS, QUAT_BITS)) / QUAT_MAX, -1.0) * QUAT_SCALE;\n    let big = sqrt(max(1.0 - a * a - b * b - c * c, 0.0));\n    var q: vec4<f32>;\n    if (idx == 0u) {\n        q = vec4<f32>(big, a, b, c);\n    } else if (idx == 1u) {\n        q = vec4<f32>(a, big, b, c);\n    } else if (idx == 2u) {\n        q = vec4<f32>(a, b, big, c);\n    } else {\n        q = vec4<f32>(a, b, c, big);\n    }\n    q = q / sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w);\n    let x = q.x;\n    let y = q.y;\n    let z = q.z;\n    let qw = q.w;\n    return mat3x3<f32>(\n        vec3<f32>(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + qw * z), 2.0 * (x * z - qw * y)),\n        vec3<f32>(2.0 * (x * y - qw * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + qw * x)),\n        vec3<f32>(2.0 * (x * z + qw * y), 2.0 * (y * z - qw * x), 1.0 - 2.0 * (x * x + y * y)),\n    );\n}\n\n// Vertex normal j (0 = centre, 1..8 = ring), hemi-octahedral in the frame.\nfn decode_normal(w: ptr<function, array<u32, RECORD_WORDS>>, frame: mat3x3<f32>, j: u32) -> vec3<f32> {\n    let bit = BIT_NORMAL + 2u * NORMAL_BITS * j;\n    let u = max(f32(get_signed(w, bit, NORMAL_BITS)) / NORMAL_MAX, -1.0);\n    let v = max(f32(get_signed(w, bit + NORMAL_BITS, NORMAL_BITS)) / NORMAL_MAX, -1.0);\n    let px = 0.5 * (u + v);\n    let py = 0.5 * (u - v);\n    let pz = 1.0 - abs(px) - abs(py);\n    let l = sqrt(px * px + py * py + pz * pz);\n    let local = vec3<f32>(px / l, py / l, pz / l);\n    return frame[0] * local.x + frame[1] * local.y + frame[2] * local.z;\n}\n\nstruct Decoded {\n    position: vec3<f32>,\n    normal: vec3<f32>,\n    centre_normal: vec3<f32>,\n};\n\n// Vertex `vi` (0 = centre, 1..8 = ring, `ring(ω)` order) of the splat whose\n// record is `w`, in a node with centre quantization box [qmin, qmax].\nfn decode_vertex(w: ptr<function, array<u32, RECORD_WORDS>>, qmin: vec3<f32>, qmax: vec3<f32>, vi: u32) -> Decoded {\n    let q = vec3<f32>(\n        f32(get_bits(w, BIT_POSITION[0], POSITION_BITS[0])),\n        f32(get_bits(w, BIT_POSITION[1], POSITION_BITS[1])),\n        f32(get_bits(w, BIT_POSITION[2], POSITION_BITS[2])),\n    );\n    let centre = qmin + q * (qmax - qmin) / POSITION_MAX;\n    let frame = decode_frame(w);\n    var out: Decoded;\n    out.centre_normal = decode_normal(w, frame, 0u);\n    out.normal = decode_normal(w, frame, vi);\n    out.position = centre;\n    if (vi == 0u) {\n        return out;\n    }\n    let scale = bitcast<f32>(get_bits(w, BIT_SCALE, SCALE_BITS) << SCALE_SHIFT);\n    let w1 = f32(get_bits(w, BIT_OMEGA, OMEGA_BITS)) / OMEGA_MAX * scale;\n    let w2 = f32(get_bits(w, BIT_OMEGA + OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;\n    let w3 = f32(get_bits(w, BIT_OMEGA + 2u * OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;\n    let w4 = f32(get_bits(w, BIT_OMEGA + 3u * OMEGA_BITS, OMEGA_BITS)) / OMEGA_MAX * scale;\n    // ring(ω), codec.rs.\n    var xy: vec2<f32>;\n    switch (vi) {\n        case 1u: { xy = vec2<f32>(w1, -S * w4); }\n        case 2u: { xy = vec2<f32>(w1, S * w2); }\n        case 3u: { xy = vec2<f32>(S * w1, w2); }\n        case 4u: { xy = vec2<f32>(-S * w3, w2); }\n        case 5u: { xy = vec2<f32>(-w3, S * w2); }\n        case 6u: { xy = vec2<f32>(-w3, -S * w4); }\n        case 7u: { xy = vec2<f32>(-S * w3, -w4); }\n        default: { xy = vec2<f32>(S * w1, -w4); }\n    }\n    var ranges = LIFT_RANGE;\n    let range = ranges[get_bits(w, BIT_LIFT_RANGE, LIFT_RANGE_BITS)] * scale;\n    let lift = max(f32(get_signed(w, BIT_LIFT + LIFT_BITS * (vi - 1u), LIFT_BITS)) / LIFT_MAX, -1.0) * range;\n    out.position = centre + xy.x * frame[0] + xy.y * frame[1] + lift * frame[2];\n    return out;\n}\n\nfn record_words(r: SplatRecord) -> array<u32, RECORD_WORDS> {\n    return array<u32, RECORD_WORDS>(\n        r.w0.x, r.w0.y, r.w0.z, r.w0.w,\n        r.w1.x, r.w1.y, r.w1.z, r.w1.w,\n        r.w2.x, r.w2.y, r.w2.z, r.w2.w,\n        r.w3.x, r.w3.y,\n    );\n}\n\nfn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {\n    let lo = c / 12.92;\n    let hi = pow((c + 0.055) / 1.055, vec3<f32>(2.4));\n    return select(hi, lo, c <= vec3<f32>(0.04045));\n}\n\nfn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {\n    let lo = c * 12.92;\n    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;\n    return select(hi, lo, c <= vec3<f32>(0.0031308));\n}\n\n// Viridis, a perceptual ramp (polynomial fit of matplotlib's table), sRGB\n// in, linear out; t in 0..1.\nfn viridis(t_in: f32) -> vec3<f32> {\n    let t = clamp(t_in, 0.0, 1.0);\n    let c0 = vec3<f32>(0.2777273272234177, 0.005407344544966578, 0.3340998053353061);\n    let c1 = vec3<f32>(0.1050930431085774, 1.404613529898575, 1.384590162594685);\n    let c2 = vec3<f32>(-0.3308618287255563, 0.214847559468213, 0.09509516302823659);\n    let c3 = vec3<f32>(-4.634230498983486, -5.799100973351585, -19.33244095627987);\n    let c4 = vec3<f32>(6.228269936347081, 14.17993336680509, 56.69055260068105);\n    let c5 = vec3<f32>(4.776384997670288, -13.74514537774601, -65.35303263337234);\n    let c6 = vec3<f32>(-5.435455855934631, 4.645852612178535, 26.3124352495832);\n    let srgb = c0 + t * (c1 + t * (c2 + t * (c3 + t * (c4 + t * (c5 + t * c6)))));\n    return srgb_to_linear(clamp(srgb, vec3<f32>(0.0), vec3<f32>(1.0)));\n}\n\n// ASPRS LAS 1.4 standard classes 0..18 (sRGB), the usual viewer palette;\n// other classes: teal.\nfn class_color(c: u32) -> vec3<f32> {\n    var lut = array<vec3<f32>, 19>(\n        vec3<f32>(0.75, 0.75, 0.75), // 0 created, never classified\n        vec3<f32>(0.60, 0.60, 0.60), // 1 unclassified\n        vec3<f32>(0.63, 0.42, 0.22), // 2 ground\n        vec3<f32>(0.55, 0.85, 0.35), // 3 low vegetation\n        vec3<f32>(0.20, 0.70, 0.20), // 4 medium vegetation\n        vec3<f32>(0.05, 0.45, 0.10), // 5 high vegetation\n        vec3<f32>(0.90, 0.30, 0.20), // 6 building\n        vec3<f32>(1.00, 0.00, 1.00), // 7 low point (noise)\n        vec3<f32>(1.00, 0.00, 0.00), // 8 reserved (model key point)\n        vec3<f32>(0.15, 0.40, 0.95), // 9 water\n        vec3<f32>(0.45, 0.30, 0.45), // 10 rail\n        vec3<f32>(0.30, 0.30, 0.30), // 11 road surface\n        vec3<f32>(1.00, 1.00, 0.00), // 12 reserved (overlap)\n        vec3<f32>(0.95, 0.80, 0.40), // 13 wire guard (shield)\n        vec3<f32>(1.00, 0.60, 0.00), // 14 wire conductor (phase)\n        vec3<f32>(0.80, 0.60, 0.90), // 15 transmission tower\n        vec3<f32>(0.95, 0.90, 0.60), // 16 wire-structure connector\n        vec3<f32>(0.50, 0.35, 0.25), // 17 bridge deck\n        vec3<f32>(0.85, 0.10, 0.55), // 18 high noise\n    );\n    if (c < 19u) {\n        return srgb_to_linear(lut[c]);\n    }\n    return srgb_to_linear(vec3<f32>(0.30, 0.60, 0.60));\n}\n\n// The linear colour of a splat vertex at `pos` with `normal` for the\n// current colour mode; `rgba` (linear), `intensity` and `class` are valid\n// where `globals.attr_mask` says so.\nfn splat_color(pos: vec3<f32>, normal: vec3<f32>, rgba: vec4<f32>, intensity: u32, classification: u32) -> vec4<f32> {\n    let m = globals.color_mode;\n    if (m == COLOR_MODE_RGB && (globals.attr_mask & ATTR_RGBA) != 0u) {\n        return rgba;\n    }\n    if (m == COLOR_MODE_INTENSITY && (globals.attr_mask & ATTR_INTENSITY) != 0u) {\n        return vec4<f32>(viridis(f32(intensity) * globals.ramp.z), 1.0);\n    }\n    if (m == COLOR_MODE_CLASSIFICATION && (globals.attr_mask & ATTR_CLASSIFICATION) != 0u) {\n        return vec4<f32>(class_color(classification), 1.0);\n    }\n    if (m == COLOR_MODE_ELEVATION) {\n        let e = dot(pos, globals.up.xyz);\n        return vec4<f32>(viridis((e - globals.ramp.x) / (globals.ramp.y - globals.ramp.x)), 1.0);\n    }\n    if (m == COLOR_MODE_NORMAL) {\n        return vec4<f32>(srgb_to_linear(normal * 0.5 + 0.5), 1.0);\n    }\n    // COLOR_MODE_NONE, or the mode's attribute is absent.\n    return globals.base_color;\n}\n\n// `color` is linear RGBA; `intensity` and `class` as in `splat_color`.\nfn splat_common(r: SplatRecord, vi: u32, color: vec4<f32>, intensity: u32, classification: u32) -> VertexOutput {\n    var w = record_words(r);\n    let d = decode_vertex(&w, node.quant_min.xyz, node.quant_max.xyz, vi);\n    var out: VertexOutput;\n    out.clip = globals.view_proj * vec4<f32>(d.position, 1.0);\n    out.world_pos = d.position;\n    out.normal = d.normal;\n    out.centre_normal = d.centre_normal;\n    out.centre_weight = select(0.0, 1.0, vi == 0u);\n    out.color = splat_color(d.position, d.normal, color, intensity, classification);\n    return out;\n}\n\n// Files without colour: the neutral material (or elevation, normal colour).\n@vertex\nfn vs_splat(r: SplatRecord, @builtin(vertex_index) vi: u32) -> VertexOutput {\n    return splat_common(r, vi, globals.base_color, 0u, 0u);\n}\n\n// Files with any of `rgba8` (sRGB, straight alpha), `intensity`,\n// `classification` (player/src/layout.rs AttrLayout): per instance.\n@vertex\nfn vs_splat_attrs(\n    r: SplatRecord,\n    @location(4) rgba: vec4<f32>,\n    @location(5) intensity: u32,\n    @location(6) classification: u32,\n    @builtin(vertex_index) vi: u32,\n) -> VertexOutput {\n    return splat_common(r, vi, vec4<f32>(srgb_to_linear(rgba.rgb), rgba.a), intensity, classification);\n}\n\n@vertex\nfn vs_mesh(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> VertexOutput {\n    var out: VertexOutput;\n    out.clip = globals.view_proj * vec4<f32>(p, 1.0);\n    out.world_pos = p;\n    out.normal = n;\n    out.centre_normal = n;\n    out.centre_weight = 1.0;\n    out.color = globals.base_color;\n    return out;\n}\n\n// The one fragment stage of splats and meshes.\n@fragment\nfn fs_main(in: VertexOutput) -> @location(0) vec4<f32> {\n    var n_raw = in.normal;\n    if (globals.half_splats != 0u) {\n        // The splat halved about its centre c is the part of each fan triangle\n        // where the centre's barycentric weight is at least 1/2; there the\n        // halved splat's interpolated normal is 2 * N(x) - n_c.\n        if (in.centre_weight < 0.5) {\n            discard;\n        }\n        n_raw = 2.0 * in.normal - in.centre_normal;\n    }\n    var n = normalize(n_raw);\n    let v = normalize(globals.eye.xyz - in.world_pos);\n    // Two-sided: a normal facing away from the eye is flipped.\n    if (dot(n, v) < 0.0) {\n        n = -n;\n    }\n    if (globals.mode == SHADING_WORLD_NORMALS) {\n        return vec4<f32>(n * 0.5 + 0.5, 1.0);\n    }\n    if (globals.mode == SHADING_VIEW_NORMALS) {\n        let nv = normalize((globals.view * vec4<f32>(n, 0.0)).xyz);\n        return vec4<f32>(nv * 0.5 + 0.5, 1.0);\n    }\n    // SHADING_LIT, headlight Blinn-Phong: the light sits at the eye, so the half vector is v.\n    let ndv = max(dot(n, v), 0.0);\n    let diffuse = 0.15 + 0.85 * ndv;\n    let specular = 0.25 * pow(ndv, 40.0);\n    let lit = in.color.rgb * diffuse + vec3<f32>(specular);\n    return vec4<f32>(linear_to_srgb(clamp(lit, vec3<f32>(0.0), vec3<f32>(1.0))), 1.0);\n}\n";

// src/webgpu.ts
var SPLAT_LAYOUT = {
  arrayStride: 56,
  stepMode: "instance",
  attributes: [
    { format: "uint32x4", offset: 0, shaderLocation: 0 },
    { format: "uint32x4", offset: 16, shaderLocation: 1 },
    { format: "uint32x4", offset: 32, shaderLocation: 2 },
    { format: "uint32x2", offset: 48, shaderLocation: 3 }
  ]
};
var ATTR_LAYOUT = {
  arrayStride: ATTR_STRIDE,
  stepMode: "instance",
  attributes: [
    { format: "unorm8x4", offset: 0, shaderLocation: 4 },
    { format: "uint16x2", offset: 4, shaderLocation: 5 },
    { format: "uint8x2", offset: 6, shaderLocation: 6 }
  ]
};
var WebGpuRenderer = class _WebGpuRenderer {
  info;
  device;
  context;
  canvasFormat;
  module;
  layout;
  nodeLayout;
  globalsBuffer;
  globalsGroup;
  indices;
  pipelines = /* @__PURE__ */ new Map();
  targets = null;
  lost = null;
  /** Without presentation: frames are drawn offscreen, read back and put on the canvas in 2D. */
  canvas2d = null;
  constructor(device, adapterInfo, canvas, present) {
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
        this.context = null;
      }
    }
    this.module = device.createShaderModule({ label: "render.wgsl", code: render_default });
    const entry = () => ({
      binding: 0,
      visibility: GPUShaderStage.VERTEX | GPUShaderStage.FRAGMENT,
      buffer: { type: "uniform" }
    });
    const globalsLayout = device.createBindGroupLayout({ entries: [entry()] });
    this.nodeLayout = device.createBindGroupLayout({ entries: [entry()] });
    this.layout = device.createPipelineLayout({
      bindGroupLayouts: [globalsLayout, this.nodeLayout]
    });
    this.globalsBuffer = device.createBuffer({
      size: GLOBALS_BYTES,
      usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST
    });
    this.globalsGroup = device.createBindGroup({
      layout: globalsLayout,
      entries: [{ binding: 0, resource: { buffer: this.globalsBuffer } }]
    });
    this.indices = device.createBuffer({
      size: SPLAT_INDICES.byteLength,
      usage: GPUBufferUsage.INDEX | GPUBufferUsage.COPY_DST
    });
    device.queue.writeBuffer(this.indices, 0, SPLAT_INDICES);
  }
  /** A WebGPU renderer, or `null` with the reason when the browser has no usable adapter. */
  static async create(canvas, present = true) {
    if (!("gpu" in navigator) || !navigator.gpu) return "this browser has no WebGPU";
    const adapter = await navigator.gpu.requestAdapter();
    if (!adapter) return "WebGPU has no adapter";
    const device = await adapter.requestDevice();
    const ai = adapter.info;
    const fallback = ai.isFallbackAdapter ?? adapter.isFallbackAdapter ?? false;
    const info = {
      kind: "webgpu",
      vendor: ai.vendor,
      architecture: ai.architecture,
      description: ai.description || ai.device,
      isFallbackAdapter: fallback
    };
    const r = new _WebGpuRenderer(device, info, canvas, present);
    const errors = [];
    device.pushErrorScope("validation");
    r.pipeline(false, "rgba8unorm");
    r.pipeline(true, "rgba8unorm");
    const e = await device.popErrorScope();
    if (e) errors.push(e.message);
    if (errors.length) return `WebGPU pipeline creation failed: ${errors.join("; ")}`;
    return r;
  }
  pipeline(withAttrs, format) {
    const key = `${withAttrs}:${format}`;
    let p = this.pipelines.get(key);
    if (!p) {
      p = this.device.createRenderPipeline({
        label: withAttrs ? "vs_splat_attrs" : "vs_splat",
        layout: this.layout,
        vertex: {
          module: this.module,
          entryPoint: withAttrs ? "vs_splat_attrs" : "vs_splat",
          buffers: withAttrs ? [SPLAT_LAYOUT, ATTR_LAYOUT] : [SPLAT_LAYOUT]
        },
        primitive: { topology: "triangle-list", cullMode: "none" },
        depthStencil: { format: "depth32float", depthWriteEnabled: true, depthCompare: "less" },
        multisample: { count: SAMPLES },
        fragment: { module: this.module, entryPoint: "fs_main", targets: [{ format }] }
      });
      this.pipelines.set(key, p);
    }
    return p;
  }
  upload(n) {
    const { records, attrs } = n;
    const d = this.device;
    const mk = (data, usage) => {
      const b = d.createBuffer({
        size: Math.ceil(data.byteLength / 4) * 4,
        usage: usage | GPUBufferUsage.COPY_DST
      });
      if (data.byteLength % 4 === 0) d.queue.writeBuffer(b, 0, data);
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
      usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST
    });
    d.queue.writeBuffer(uniforms, 0, packNodeUniforms(n));
    const bindGroup = d.createBindGroup({
      layout: this.nodeLayout,
      entries: [{ binding: 0, resource: { buffer: uniforms } }]
    });
    const node = {
      splatCount: n.splatCount,
      bytes: uploadBytes(n),
      records: rec,
      attrs: att,
      uniforms,
      bindGroup
    };
    return node;
  }
  release(node) {
    const n = node;
    n.records.destroy();
    n.attrs?.destroy();
    n.uniforms.destroy();
  }
  ensureTargets(w, h, format) {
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
        usage: GPUTextureUsage.RENDER_ATTACHMENT
      }),
      depth: this.device.createTexture({
        size,
        format: "depth32float",
        sampleCount: SAMPLES,
        usage: GPUTextureUsage.RENDER_ATTACHMENT
      })
    };
    return this.targets;
  }
  async draw(req) {
    const { globals, background, nodes, withAttrs, width, height, readback } = req;
    if (this.lost) throw new Error(this.lost);
    const d = this.device;
    const toCanvas = !readback && this.context !== null;
    if (!readback && !toCanvas) {
      if (!this.canvas2d) return null;
      const px = await this.draw({ ...req, readback: true });
      this.canvas2d.putImageData(
        new ImageData(new Uint8ClampedArray(px.buffer), width, height),
        0,
        0
      );
      return null;
    }
    const format = toCanvas ? this.canvasFormat : "rgba8unorm";
    const targets = this.ensureTargets(width, height, format);
    let resolve;
    let tmp = null;
    if (toCanvas) {
      resolve = this.context.getCurrentTexture();
    } else {
      tmp = d.createTexture({
        size: { width, height },
        format: "rgba8unorm",
        usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC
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
            a: 1
          },
          loadOp: "clear",
          storeOp: "discard"
        }
      ],
      depthStencilAttachment: {
        view: targets.depth.createView(),
        depthClearValue: 1,
        depthLoadOp: "clear",
        depthStoreOp: "discard"
      }
    });
    pass.setPipeline(this.pipeline(withAttrs, format));
    pass.setBindGroup(0, this.globalsGroup);
    pass.setIndexBuffer(this.indices, "uint16");
    for (const node of nodes) {
      const n = node;
      pass.setBindGroup(1, n.bindGroup);
      pass.setVertexBuffer(0, n.records);
      if (withAttrs && n.attrs) pass.setVertexBuffer(1, n.attrs);
      pass.drawIndexed(24, n.splatCount);
    }
    pass.end();
    let out = null;
    const bytesPerRow = Math.ceil(width * 4 / 256) * 256;
    if (tmp) {
      out = d.createBuffer({
        size: bytesPerRow * height,
        usage: GPUBufferUsage.COPY_DST | GPUBufferUsage.MAP_READ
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
  destroy() {
    this.device.destroy();
  }
};

// src/viewer.ts
var COLOR_MODES = [
  "rgb",
  "intensity",
  "classification",
  "elevation",
  "normal",
  "none"
];
var DEFAULT_BUDGET = 2e6;
var DEFAULT_SSE = 1.5;
var NODE_OVERHEAD_BYTES = 4096;
function defaultVram(budget, bytesPerSplat) {
  return Math.min(Math.max(budget * bytesPerSplat * 3, 64 << 20), 8 * (256 << 20));
}
var RangeIgnored = class extends Error {
};
var Viewer = class extends EventTarget {
  canvas;
  url;
  options;
  state = "loading";
  /** What went wrong (state `error`) or what was skipped (bad nodes). */
  messages = [];
  header = null;
  renderer = null;
  camera = null;
  colorMode = "none";
  halfSplats = false;
  budget;
  sse;
  background;
  selection = null;
  stats = {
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
    responses: 0
  };
  t0 = performance.now();
  table = [];
  gpu = [];
  resident = [];
  damaged = [];
  loading = [];
  lastUsed = [];
  frameNo = 0;
  attrs = null;
  intensityMax = 65535;
  abort = new AbortController();
  dirty = true;
  drawing = false;
  rafPending = false;
  destroyed = false;
  stopped = false;
  ready;
  constructor(canvas, url, options = {}) {
    super();
    this.canvas = canvas;
    this.url = url;
    this.options = options;
    this.budget = Math.max(1, Math.floor(options.budget ?? DEFAULT_BUDGET));
    this.sse = options.sse ?? DEFAULT_SSE;
    this.background = options.background ?? [255, 255, 255];
    this.ready = this.start().catch((e) => this.fail(e));
  }
  /** Resolves once the file's tables are read and the renderer is up (or failed). */
  whenReady() {
    return this.ready;
  }
  /** Resolves when streaming has settled for the view (`converged`) or rejects on `error`. */
  whenSettled() {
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
  get rendererInfo() {
    return this.renderer?.info ?? null;
  }
  setState(s) {
    if (this.state === s) return;
    if (this.state === "error") return;
    this.state = s;
    this.dispatchEvent(new CustomEvent("statechange", { detail: { state: s } }));
    if (s === "converged") this.dispatchEvent(new CustomEvent("converged", { detail: this.stats }));
  }
  fail(e) {
    if (this.destroyed) return;
    const message = e instanceof Error ? e.message : String(e);
    this.messages.push(message);
    this.abort.abort();
    if (this.state === "error") return;
    this.stopped = true;
    if (this.renderer && this.header && this.camera) {
      void this.drawFrame([], false).catch(() => void 0);
    }
    this.state = "loading";
    this.setState("error");
    this.dispatchEvent(new CustomEvent("error", { detail: { message } }));
  }
  progress() {
    this.dispatchEvent(new CustomEvent("progress", { detail: { ...this.stats } }));
  }
  /** One Range request `[start, end)`; the body, which may be shorter at the end of the file. */
  async fetchRange(start, end) {
    this.stats.requests++;
    let res;
    try {
      res = await fetch(this.url, {
        headers: { Range: `bytes=${start}-${end - 1}` },
        signal: this.abort.signal,
        cache: "no-store"
      });
    } catch (e) {
      throw new Error(`cannot fetch ${this.url}: ${e instanceof Error ? e.message : String(e)}`);
    }
    if (res.status === 200) {
      this.abort.abort();
      throw new RangeIgnored(
        `the server ignores Range requests (it answered 200 with the whole file to a request for bytes ${start}-${end - 1}): stopped instead of downloading ${this.url} whole. Serve it from a host that supports Range (HTTP 206), e.g. \`octaplay serve\`.`
      );
    }
    if (res.status === 416) {
      await res.body?.cancel();
      return new Uint8Array(0);
    }
    if (res.status !== 206) {
      await res.body?.cancel();
      throw new Error(`cannot fetch ${this.url}: HTTP ${res.status} ${res.statusText}`.trim());
    }
    let body;
    try {
      body = new Uint8Array(await res.arrayBuffer());
    } catch (e) {
      throw new Error(
        `cannot read bytes ${start}-${end - 1} of ${this.url}: ${e instanceof Error ? e.message : String(e)}`
      );
    }
    this.stats.bytesFetched += body.byteLength;
    this.stats.responses++;
    if (body.byteLength > end - start) {
      throw new Error(
        `${this.url}: the server sent ${body.byteLength} bytes for a ${end - start}-byte range`
      );
    }
    return body;
  }
  async start() {
    const prefixBytes = this.options.prefixBytes ?? 262144;
    const rendererP = this.makeRenderer();
    let prefix = await this.fetchRange(0, prefixBytes);
    let need = prefixNeeded(prefix);
    if (need !== null && need > prefix.length && prefix.length === prefixBytes) {
      const rest = await this.fetchRange(prefix.length, need);
      const all = new Uint8Array(prefix.length + rest.length);
      all.set(prefix);
      all.set(rest, prefix.length);
      prefix = all;
    }
    let h;
    try {
      h = parsePrefix(prefix);
    } catch (e) {
      throw new Error(`${this.url}: ${e instanceof Error ? e.message : String(e)}`);
    }
    if (prefix.length < Math.min(prefixBytes, h.fileLength)) {
      throw new Error(
        `${this.url}: truncated: the header says ${h.fileLength} bytes, the server has ${prefix.length}`
      );
    }
    this.header = h;
    const n = h.nodes.length;
    this.stats.nodes = n;
    this.attrs = attrSource(h);
    this.table = nodeTable(h.nodes, this.attrs ? ATTR_STRIDE : null);
    this.gpu = new Array(n).fill(null);
    this.resident = new Array(n).fill(false);
    this.damaged = new Array(n).fill(false);
    this.loading = new Array(n).fill(false);
    this.lastUsed = new Array(n).fill(0);
    this.colorMode = this.options.color ?? defaultColorMode(h);
    const r = await rendererP;
    if (typeof r === "string") throw new Error(r);
    this.renderer = r;
    this.resize();
    this.camera = this.initialCamera();
    this.dispatchEvent(new CustomEvent("ready", { detail: { header: h, renderer: r.info } }));
    for (let i = 0; i < n; i++) {
      const node = h.nodes[i];
      if (node.dataOffset + node.blockBytes > prefix.length) break;
      this.accept(i, prefix.subarray(node.dataOffset, node.dataOffset + node.blockBytes));
    }
    this.invalidate();
  }
  async makeRenderer() {
    const want = this.options.renderer ?? "auto";
    let why = "";
    if (want !== "webgl2") {
      const g = await WebGpuRenderer.create(this.canvas, this.options.present ?? true).catch(
        (e) => String(e)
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
  initialCamera() {
    const h = this.header;
    const o = this.options;
    const base = fitBox(
      h.boundsMin,
      h.boundsMax,
      this.aspect(),
      h.upAxis,
      o.fov ?? DEFAULT_FOV_Y_DEG
    );
    if (o.eye || o.target || o.up || o.fov !== void 0) {
      const c = o.eye || o.target ? home(h.boundsMin, h.boundsMax, this.aspect(), h.upAxis) : base;
      return resolveCamera({ eye: o.eye, target: o.target, up: o.up, fov: o.fov }, h.origin, c);
    }
    return base;
  }
  /** Back to the default view (the R key). */
  resetView() {
    if (!this.header) return;
    const h = this.header;
    this.camera = fitBox(h.boundsMin, h.boundsMax, this.aspect(), h.upAxis);
    this.invalidate();
  }
  /** Looking down the up axis (the T key). */
  topView() {
    if (!this.header) return;
    const h = this.header;
    this.camera = top(h.boundsMin, h.boundsMax, this.aspect(), h.upAxis);
    this.invalidate();
  }
  /** The next colour mode (the C key). */
  cycleColor() {
    const i = COLOR_MODES.indexOf(this.colorMode);
    this.colorMode = COLOR_MODES[(i + 1) % COLOR_MODES.length];
    this.invalidate();
  }
  setColor(m) {
    this.colorMode = m;
    this.invalidate();
  }
  setBudget(splats) {
    if (!(splats >= 1)) return;
    this.budget = Math.floor(splats);
    this.invalidate();
  }
  setSse(px) {
    if (!(px > 0)) return;
    this.sse = px;
    this.invalidate();
  }
  /** The view in world coordinates, named as the native flags (for links). */
  view() {
    if (!this.header || !this.camera) return null;
    const o = this.header.origin;
    const c = this.camera;
    return {
      eye: c.eye.map((x, a) => x + o[a]),
      target: c.target.map((x, a) => x + o[a]),
      up: [...c.up],
      fov: c.fovYDeg
    };
  }
  aspect() {
    return Math.fround(Math.max(1, this.canvas.width) / Math.max(1, this.canvas.height));
  }
  /** Match the canvas to its displayed size (device pixels). */
  resize() {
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
  invalidate() {
    this.dirty = true;
    if (this.rafPending || this.destroyed) return;
    this.rafPending = true;
    const raf = typeof requestAnimationFrame === "function" ? requestAnimationFrame : (f3) => setTimeout(f3, 16);
    raf(() => {
      this.rafPending = false;
      void this.frame();
    });
  }
  budgets() {
    const bps = 56 + (this.attrs ? ATTR_STRIDE : 0);
    return {
      splats: this.budget,
      bytes: this.options.vram ?? defaultVram(this.budget, bps),
      node_overhead: NODE_OVERHEAD_BYTES,
      sse_px: Math.fround(this.sse)
    };
  }
  lastViewProj = [];
  selectNow() {
    const h = this.header;
    const c = this.camera;
    const aspect = this.aspect();
    this.lastViewProj = Array.from(viewProj(c, aspect, h.boundsMin, h.boundsMax));
    const s = select(
      this.table,
      {
        eye: c.eye,
        view_proj: this.lastViewProj,
        fov_y_deg: c.fovYDeg,
        height_px: this.canvas.height
      },
      this.budgets(),
      this.resident,
      this.damaged
    );
    this.frameNo++;
    for (const i of s.touched) this.lastUsed[i] = this.frameNo;
    this.selection = s;
    return s;
  }
  async frame() {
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
      const from = { bytes: this.stats.bytesFetched, responses: this.stats.responses };
      this.pump(s);
      await this.drawFrame(
        s.draw.map((i) => this.gpu[i]).filter((g) => g !== null),
        false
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
            bytesFetched: this.stats.bytesFetched
          }
        })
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
  async readPixels() {
    if (!this.renderer || !this.camera || !this.header) throw new Error("nothing loaded");
    const s = this.selection ?? this.selectNow();
    const px = await this.drawFrame(
      this.stopped ? [] : s.draw.map((i) => this.gpu[i]).filter((g) => g !== null),
      true
    );
    return px;
  }
  /** Draw `nodes` in the current view, over the background, at the canvas's size. */
  drawFrame(nodes, readback) {
    return this.renderer.draw({
      globals: this.globals(),
      background: this.background,
      nodes,
      withAttrs: this.attrs !== null,
      width: this.canvas.width,
      height: this.canvas.height,
      readback
    });
  }
  globals() {
    const h = this.header;
    const c = this.camera;
    const aspect = this.aspect();
    const upv = upVector(h.upAxis) ?? [0, 1, 0];
    const corners = [];
    for (let k = 0; k < 8; k++) {
      const p = [
        k & 1 ? h.boundsMax[0] : h.boundsMin[0],
        k & 2 ? h.boundsMax[1] : h.boundsMin[1],
        k & 4 ? h.boundsMax[2] : h.boundsMin[2]
      ];
      corners.push(Math.fround(p[0] * upv[0] + p[1] * upv[1] + p[2] * upv[2]));
    }
    const lo = Math.min(...corners);
    const hi = Math.max(...corners);
    return {
      viewProj: viewProj(c, aspect, h.boundsMin, h.boundsMax),
      view: viewMatrix(c),
      eye: c.eye,
      mode: 0,
      halfSplats: this.halfSplats,
      colorMode: COLOR_MODES.indexOf(this.colorMode),
      attrMask: this.attrs?.mask ?? 0,
      up: upv,
      ramp: [lo, Math.max(hi, lo + 1e-6), 1 / Math.max(this.intensityMax, 1)]
    };
  }
  /** Start requests for the wanted nodes, highest priority first, coalescing neighbours. */
  pump(s) {
    const h = this.header;
    const max = this.options.maxInFlight ?? 5;
    const maxBytes = this.options.maxRequestBytes ?? 4 << 20;
    const wanted = /* @__PURE__ */ new Set();
    for (const w of s.wanted)
      if (!this.loading[w.node] && !this.resident[w.node]) wanted.add(w.node);
    for (const w of s.wanted) {
      if (this.stats.inFlight >= max) break;
      const i = w.node;
      if (!wanted.has(i)) continue;
      let a = i;
      let b = i;
      let bytes = h.nodes[i].blockBytes;
      const fits = (k) => bytes + h.nodes[k].blockBytes <= maxBytes;
      while (b + 1 < h.nodes.length && wanted.has(b + 1) && fits(b + 1))
        bytes += h.nodes[++b].blockBytes;
      while (a - 1 >= 0 && wanted.has(a - 1) && fits(a - 1)) bytes += h.nodes[--a].blockBytes;
      for (let k = a; k <= b; k++) {
        wanted.delete(k);
        this.loading[k] = true;
      }
      void this.load(a, b);
    }
  }
  async load(a, b, attempt = 0) {
    const h = this.header;
    const start = h.nodes[a].dataOffset;
    const end = h.nodes[b].dataOffset + h.nodes[b].blockBytes;
    this.stats.inFlight++;
    let body = null;
    let error = null;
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
      this.fail(
        new Error(
          `${this.url}: truncated: the header says ${h.fileLength} bytes, but bytes ${start + body.length}-${end - 1} are not there`
        )
      );
      return;
    }
    for (let k = a; k <= b; k++) {
      this.loading[k] = false;
      const n = h.nodes[k];
      const o = n.dataOffset - start;
      this.accept(
        k,
        body.subarray(Math.min(o, body.length), Math.min(o + n.blockBytes, body.length))
      );
    }
    this.evict();
    this.invalidate();
  }
  markDamaged(i, message) {
    this.damaged[i] = true;
    this.stats.damagedNodes++;
    const m = `skipped ${message}`;
    this.messages.push(m);
    this.dispatchEvent(new CustomEvent("nodeerror", { detail: { node: i, message: m } }));
  }
  /** Check node `i`'s block and upload it, or mark it damaged (never drawn). */
  accept(i, block) {
    const h = this.header;
    const bad = checkNode(h, i, block);
    if (bad) {
      this.markDamaged(i, bad);
      return;
    }
    const n = h.nodes[i];
    const recBytes = n.splatCount * 56;
    const records = block.subarray(0, recBytes);
    let attrs = null;
    if (this.attrs) {
      attrs = repack(block.subarray(recBytes), n.splatCount, h.attributeStride, this.attrs);
      if (i === 0 && this.attrs.intensity) this.intensityMax = intensityMax(attrs, n.splatCount);
    }
    this.gpu[i] = this.renderer.upload({
      records,
      attrs,
      quantMin: n.quantMin,
      quantMax: n.quantMax,
      splatCount: n.splatCount
    });
    this.resident[i] = true;
    this.stats.residentNodes++;
    this.stats.residentBytes += this.table[i].bytes + NODE_OVERHEAD_BYTES;
  }
  /** Evict least recently used nodes the current view does not use, beyond the byte budget. */
  evict() {
    const limit = this.budgets().bytes;
    if (this.stats.residentBytes <= limit) return;
    const inUse = new Set(this.selection?.touched ?? []);
    for (const w of this.selection?.wanted ?? []) inUse.add(w.node);
    const candidates = [];
    for (let i = 1; i < this.resident.length; i++) {
      if (this.resident[i] && !inUse.has(i)) candidates.push(i);
    }
    candidates.sort((x, y) => this.lastUsed[x] - this.lastUsed[y]);
    for (const i of candidates) {
      if (this.stats.residentBytes <= limit) break;
      this.renderer.release(this.gpu[i]);
      this.gpu[i] = null;
      this.resident[i] = false;
      this.stats.residentNodes--;
      this.stats.residentBytes -= this.table[i].bytes + NODE_OVERHEAD_BYTES;
      this.stats.evictedNodes++;
    }
  }
  /** Stop streaming and free the GPU. */
  destroy() {
    this.destroyed = true;
    this.abort.abort();
    for (const g of this.gpu) if (g) this.renderer?.release(g);
    this.renderer?.destroy();
  }
};
function attrSource(h) {
  const find = (name, type, count) => h.attributes.find((a) => a.name === name && a.type === type && a.count === count);
  const rgba = find("rgba8", 1, 4);
  const intensity = find("intensity", 2, 1);
  const classification = find("classification", 1, 1);
  const mask = (rgba ? 1 : 0) | (intensity ? 2 : 0) | (classification ? 4 : 0);
  return mask ? { mask, rgba, intensity, classification } : null;
}
function repack(src, count, stride, a) {
  const out = new Uint8Array(count * ATTR_STRIDE);
  for (let j = 0; j < count; j++) {
    const s = j * stride;
    const d = j * ATTR_STRIDE;
    if (a.rgba) out.set(src.subarray(s + a.rgba.offset, s + a.rgba.offset + 4), d);
    if (a.intensity) {
      out[d + 4] = src[s + a.intensity.offset];
      out[d + 5] = src[s + a.intensity.offset + 1];
    }
    if (a.classification) out[d + 6] = src[s + a.classification.offset];
  }
  return out;
}
function intensityMax(repacked, count) {
  const v = new Uint16Array(count);
  for (let j = 0; j < count; j++) v[j] = repacked[j * 8 + 4] | repacked[j * 8 + 5] << 8;
  v.sort();
  return Math.max(v[Math.floor((count - 1) * 99 / 100)], 1);
}
function defaultColorMode(h) {
  if (h.attributes.some((a) => a.name === "rgba8")) return "rgb";
  const o = h.origin;
  const far = Math.sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]) > 1e4;
  const crs = h.metadata.includes('"crs"');
  return h.upAxis === 3 && (far || crs) ? "elevation" : "none";
}

// src/options.ts
function vec32(s, name) {
  const p = s.split(",").map((x) => Number(x.trim()));
  if (p.length !== 3 || !p.every(Number.isFinite)) {
    throw new Error(`${name} wants 3 comma-separated numbers, got "${s}"`);
  }
  return [p[0], p[1], p[2]];
}
function parseOptions(get) {
  const o = {};
  const eye = get("eye");
  if (eye) o.eye = vec32(eye, "eye");
  const target = get("target");
  if (target) o.target = vec32(target, "target");
  const up = get("up");
  if (up) o.up = vec32(up, "up");
  const fov = get("fov");
  if (fov) {
    const f3 = Number(fov);
    if (!(f3 > 0 && f3 < 180))
      throw new Error(`fov wants degrees strictly between 0 and 180, got "${fov}"`);
    o.fov = f3;
  }
  const color = get("color");
  if (color) {
    if (!COLOR_MODES.includes(color)) {
      throw new Error(`color wants ${COLOR_MODES.join(", ")}, got "${color}"`);
    }
    o.color = color;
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
    o.background = [p[0], p[1], p[2]];
  }
  const renderer = get("renderer");
  if (renderer) {
    if (!["auto", "webgpu", "webgl2"].includes(renderer)) {
      throw new Error(`renderer wants auto, webgpu or webgl2, got "${renderer}"`);
    }
    o.renderer = renderer;
  }
  const vram = get("vram");
  if (vram) {
    const m = /^(\d+(?:\.\d+)?)([kKmMgG]?)$/.exec(vram.trim());
    const units = { "": 1, k: 1 << 10, m: 1 << 20, g: 1 << 30 };
    const unit = units[(m?.[2] ?? "").toLowerCase()];
    if (!m || unit === void 0)
      throw new Error(`vram wants bytes, e.g. 512M or 2G, got "${vram}"`);
    o.vram = Math.floor(Number(m[1]) * unit);
  }
  const present = get("present");
  if (present) o.present = present !== "0" && present !== "false";
  return o;
}
function viewQuery(file, view, o) {
  const q = new URLSearchParams();
  const v = (a) => a.map((x) => String(Number(x.toPrecision(9)))).join(",");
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

// src/element.ts
var OsplatViewerElement = class extends HTMLElement {
  static observedAttributes = ["src"];
  viewer = null;
  detach = null;
  canvas;
  message;
  constructor() {
    super();
    const shadow = this.attachShadow({ mode: "open" });
    const style = document.createElement("style");
    style.textContent = ":host{display:block;position:relative;width:100%;height:400px}canvas{width:100%;height:100%;display:block;outline:none}div{position:absolute;left:8px;bottom:8px;font:13px sans-serif;color:#b00;background:#fffd;padding:2px 6px}";
    this.canvas = document.createElement("canvas");
    this.message = document.createElement("div");
    this.message.hidden = true;
    shadow.append(style, this.canvas, this.message);
  }
  connectedCallback() {
    this.start();
  }
  disconnectedCallback() {
    this.stop();
  }
  attributeChangedCallback() {
    if (this.isConnected) this.start();
  }
  stop() {
    this.detach?.();
    this.viewer?.destroy();
    this.viewer = null;
  }
  start() {
    this.stop();
    const src = this.getAttribute("src");
    this.dataset.state = "loading";
    if (!src) {
      this.dataset.state = "error";
      return;
    }
    const show = (m) => {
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
    v.addEventListener("statechange", () => this.dataset.state = v.state);
    for (const name of ["progress", "error", "nodeerror", "converged"]) {
      v.addEventListener(name, (e) => {
        const d = e.detail;
        if (name === "error" || name === "nodeerror") show(d.message);
        this.dispatchEvent(new CustomEvent(name, { detail: d }));
      });
    }
  }
};
function defineElement(name = "osplat-viewer") {
  if (typeof customElements !== "undefined" && !customElements.get(name)) {
    customElements.define(name, OsplatViewerElement);
  }
}

// src/page.ts
function el(tag, attrs = {}, text = "") {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text) e.textContent = text;
  return e;
}
function mb(n) {
  return n < 1 << 20 ? `${(n / 1024).toFixed(0)} kB` : `${(n / (1 << 20)).toFixed(1)} MB`;
}
function runPage() {
  const root = document.documentElement;
  root.dataset.state = "loading";
  const params = new URLSearchParams(location.search);
  const canvas = document.getElementById("osplat-canvas");
  const status = document.getElementById("osplat-status");
  const errors = document.getElementById("osplat-errors");
  const showError = (m) => {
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
  const color = document.getElementById("osplat-color");
  for (const m of COLOR_MODES) color.append(el("option", { value: m }, m));
  color.addEventListener("change", () => viewer.setColor(color.value));
  const budget = document.getElementById("osplat-budget");
  budget.value = String(viewer.budget);
  budget.addEventListener("change", () => viewer.setBudget(Number(budget.value)));
  const copy = document.getElementById("osplat-copy");
  const link = document.getElementById("osplat-link");
  copy.addEventListener("click", () => {
    const v = viewer.view();
    if (!v) return;
    const q = viewQuery(file, v, {
      color: viewer.colorMode,
      budget: viewer.budget,
      sse: viewer.sse,
      background: viewer.background
    });
    const url = `${location.origin}${location.pathname}?${q}`;
    link.value = url;
    link.hidden = false;
    history.replaceState(null, "", `?${q}`);
    navigator.clipboard?.writeText(url).catch(() => void 0);
  });
  const update = () => {
    const s = viewer.stats;
    const state = viewer.state;
    color.value = viewer.colorMode;
    const what = state === "error" ? "error" : state === "converged" ? "done" : `loading (${s.inFlight} requests in flight)`;
    status.textContent = `${what} · ${s.residentNodes}/${s.nodes} nodes · ${s.drawnSplats.toLocaleString("en")} splats drawn · ${mb(s.bytesFetched)} in ${s.requests} requests` + (viewer.rendererInfo ? ` · ${viewer.rendererInfo.kind}` : "");
    const bar = document.getElementById("osplat-progress");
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
    showError(e.detail.message);
    update();
  });
  viewer.addEventListener(
    "nodeerror",
    (e) => showError(e.detail.message)
  );
  return viewer;
}

// src/index.ts
defineElement();
export {
  COLOR_MODES,
  DEFAULT_BUDGET,
  DEFAULT_SSE,
  FormatError,
  OsplatViewerElement,
  Viewer,
  attachControls,
  checkNode,
  defineElement,
  parsePrefix,
  runPage,
  select,
  xxh3
};
