// The look-at camera of `player/src/camera.rs` in the file's local frame:
// view and projection as glam builds them (f32, right-handed, depth 0..1),
// the native home view, and the web's default view, which fits the
// projected bounding box (not the bounding sphere) seen from the file's up axis.

import type { UpAxis } from "./format.js";
import { toRadians } from "./select.js";

const f = Math.fround;
export type Vec3 = [number, number, number];

/** Default vertical field of view, degrees (`DEFAULT_FOV_Y_DEG`). */
export const DEFAULT_FOV_Y_DEG = 40;
/** Elevation of the home view above the horizon, degrees. */
export const HOME_ELEVATION_DEG = 30;
/** Azimuth of the home view from the side view, degrees. */
export const HOME_AZIMUTH_DEG = -35;

export const add = (a: Vec3, b: Vec3): Vec3 => [f(a[0] + b[0]), f(a[1] + b[1]), f(a[2] + b[2])];
export const sub = (a: Vec3, b: Vec3): Vec3 => [f(a[0] - b[0]), f(a[1] - b[1]), f(a[2] - b[2])];
export const scale = (a: Vec3, s: number): Vec3 => [f(a[0] * s), f(a[1] * s), f(a[2] * s)];
export const dot = (a: Vec3, b: Vec3): number =>
  f(f(f(a[0] * b[0]) + f(a[1] * b[1])) + f(a[2] * b[2]));
export const cross = (a: Vec3, b: Vec3): Vec3 => [
  f(f(a[1] * b[2]) - f(b[1] * a[2])),
  f(f(a[2] * b[0]) - f(b[2] * a[0])),
  f(f(a[0] * b[1]) - f(b[0] * a[1])),
];
export const length = (a: Vec3): number => f(Math.sqrt(dot(a, a)));
export const normalize = (a: Vec3): Vec3 => scale(a, f(1 / length(a)));

/** A right-handed look-at camera (local frame). */
export interface Camera {
  eye: Vec3;
  target: Vec3;
  up: Vec3;
  fovYDeg: number;
}

/** Column-major 4×4 product a · b, in f32 (glam's order). */
export function mul4(a: ArrayLike<number>, b: ArrayLike<number>): Float32Array {
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = f(a[r]! * b[4 * c]!);
      for (let k = 1; k < 4; k++) s = f(s + f(a[4 * k + r]! * b[4 * c + k]!));
      out[4 * c + r] = s;
    }
  }
  return out;
}

/** World-to-view matrix (glam `look_at_rh`), column-major. */
export function viewMatrix(c: Camera): Float32Array {
  const fw = normalize(sub(c.target, c.eye));
  const s = normalize(cross(fw, c.up));
  const u = cross(s, fw);
  return new Float32Array([
    s[0], u[0], -fw[0], 0,
    s[1], u[1], -fw[1], 0,
    s[2], u[2], -fw[2], 0,
    -dot(c.eye, s), -dot(c.eye, u), dot(c.eye, fw), 1,
  ]); // prettier-ignore
}

/** Near and far planes enclosing the sphere around the box (`clip_planes`). */
export function clipPlanes(c: Camera, lo: Vec3, hi: Vec3): [number, number] {
  const centre = scale(add(lo, hi), 0.5);
  const radius = Math.max(f(length(sub(hi, lo)) * 0.5), f(1e-6));
  const d = length(sub(centre, c.eye));
  const far = f(f(d + radius) * f(1.01));
  const near = f(Math.max(f(d - radius), f(far * f(1e-4))) * f(0.99));
  return [near, far];
}

/** Perspective projection, right-handed, depth 0..1 (glam `perspective_rh`). */
export function projMatrix(
  fovYDeg: number,
  aspect: number,
  near: number,
  far: number,
): Float32Array {
  const half = f(toRadians(fovYDeg) * 0.5);
  const h = f(f(Math.cos(half)) / f(Math.sin(half)));
  const w = f(h / aspect);
  const r = f(far / f(near - far));
  return new Float32Array([w, 0, 0, 0, 0, h, 0, 0, 0, 0, r, -1, 0, 0, f(r * near), 0]);
}

/** View-projection for a scene within the box (`Camera::view_proj`). */
export function viewProj(c: Camera, aspect: number, lo: Vec3, hi: Vec3): Float32Array {
  const [near, far] = clipPlanes(c, lo, hi);
  return mul4(projMatrix(c.fovYDeg, aspect, near, far), viewMatrix(c));
}

/** The side direction (eye side) and screen-up of the file's up axis (`side_and_up`). */
export function sideAndUp(up: UpAxis): [Vec3, Vec3] {
  switch (up) {
    case 5:
      return [
        [0, 0, -1],
        [0, -1, 0],
      ];
    case 3:
      return [
        [0, -1, 0],
        [0, 0, 1],
      ];
    case 6:
      return [
        [0, 1, 0],
        [0, 0, -1],
      ];
    case 1:
      return [
        [0, 0, -1],
        [1, 0, 0],
      ];
    case 4:
      return [
        [0, 0, 1],
        [-1, 0, 0],
      ];
    default:
      return [
        [0, 0, 1],
        [0, 1, 0],
      ];
  }
}

/** The direction of the home view (eye side): elevation and azimuth about the up axis. */
export function homeDirection(up: UpAxis, elevationDeg = HOME_ELEVATION_DEG): [Vec3, Vec3] {
  const [side, upv] = sideAndUp(up);
  const right = cross(upv, side);
  const el = toRadians(elevationDeg);
  const az = toRadians(HOME_AZIMUTH_DEG);
  const dir = add(
    scale(add(scale(side, f(Math.cos(az))), scale(right, f(Math.sin(az)))), f(Math.cos(el))),
    scale(upv, f(Math.sin(el))),
  );
  return [dir, upv];
}

/** `Camera::fit_from`: the bounding sphere fills the view, eye on the `dir` side. */
export function fitSphere(lo: Vec3, hi: Vec3, aspect: number, dir: Vec3, up: Vec3): Camera {
  const centre = scale(add(lo, hi), 0.5);
  const radius = Math.max(f(length(sub(hi, lo)) * 0.5), f(1e-6));
  const fovY = toRadians(DEFAULT_FOV_Y_DEG);
  const halfX = f(Math.atan(f(f(Math.tan(f(fovY * 0.5))) * Math.max(aspect, f(1e-3)))));
  const half = Math.min(f(fovY * 0.5), halfX);
  const dist = f(radius / f(Math.sin(half)));
  const d = length(dir) > 0 ? normalize(dir) : ([0, 0, 1] as Vec3);
  return { eye: add(centre, scale(d, dist)), target: centre, up, fovYDeg: DEFAULT_FOV_Y_DEG };
}

/** The native home view (`Camera::home`), which `--eye`/`--target` amend. */
export function home(lo: Vec3, hi: Vec3, aspect: number, up: UpAxis): Camera {
  const [dir, upv] = homeDirection(up);
  return fitSphere(lo, hi, aspect, dir, upv);
}

/**
 * The web's default view: from the home direction, the nearest eye at which
 * all 8 corners of the box project inside the frame (the projected box
 * fills it along its tighter axis), then shifted so the projected box is centred.
 */
export function fitBox(
  lo: Vec3,
  hi: Vec3,
  aspect: number,
  up: UpAxis,
  fovYDeg = DEFAULT_FOV_Y_DEG,
): Camera {
  const [dir, upv] = homeDirection(up);
  return fitBoxFrom(lo, hi, aspect, dir, upv, fovYDeg);
}

/**
 * Like `fitBox`, looking along `-dirRaw` (the eye on its side, `upv` up on
 * screen): `Camera::fit_box_from`.
 */
export function fitBoxFrom(
  lo: Vec3,
  hi: Vec3,
  aspect: number,
  dirRaw: Vec3,
  upv: Vec3,
  fovYDeg = DEFAULT_FOV_Y_DEG,
): Camera {
  const dir = normalize(dirRaw);
  const fw: Vec3 = [-dir[0], -dir[1], -dir[2]];
  const right = normalize(cross(fw, upv));
  const u = cross(right, fw);
  const ty = Math.tan((fovYDeg * Math.PI) / 360);
  const tx = ty * aspect;
  const centre: Vec3 = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  const corners: Vec3[] = [];
  for (let k = 0; k < 8; k++) {
    corners.push([k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]]);
  }
  const rel = corners.map((p) => {
    const d: Vec3 = [p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]];
    const dd = (a: Vec3) => d[0] * a[0] + d[1] * a[1] + d[2] * a[2];
    return [dd(right), dd(u), dd(dir)] as const;
  });
  // The eye on the home direction, shifted in the view plane by (sx, sy) and at
  // distance d from the box centre's plane: every corner within 98% of the
  // frame, the tighter axis touched, the projected box centred (a fixed point,
  // reached in a few rounds).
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
    sx += ((xmin + xmax) / 2) * dist;
    sy += ((ymin + ymax) / 2) * dist;
  }
  const target: Vec3 = [
    f(centre[0] + right[0] * sx + u[0] * sy),
    f(centre[1] + right[1] * sx + u[1] * sy),
    f(centre[2] + right[2] * sx + u[2] * sy),
  ];
  const eye: Vec3 = [
    f(target[0] + dir[0] * dist),
    f(target[1] + dir[1] * dist),
    f(target[2] + dir[2] * dist),
  ];
  return { eye, target, up: upv, fovYDeg };
}

/** Looking down the up axis, the projected box filling the frame (the T key, `Camera::top`). */
export function top(lo: Vec3, hi: Vec3, aspect: number, up: UpAxis): Camera {
  const [side, upv] = sideAndUp(up);
  return fitBoxFrom(lo, hi, aspect, upv, [-side[0], -side[1], -side[2]]);
}

/** Rotate `v` about the unit axis `a` by `angle` radians (Rodrigues). */
function rotate(v: Vec3, a: Vec3, angle: number): Vec3 {
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  const d = a[0] * v[0] + a[1] * v[1] + a[2] * v[2];
  const x: Vec3 = [a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2], a[0] * v[1] - a[1] * v[0]];
  return [
    v[0] * c + x[0] * s + a[0] * d * (1 - c),
    v[1] * c + x[1] * s + a[1] * d * (1 - c),
    v[2] * c + x[2] * s + a[2] * d * (1 - c),
  ];
}

/** `Camera::orbit`: yaw about up, pitch about the right axis (radians), short of the poles. */
export function orbit(c: Camera, yaw: number, pitch: number): void {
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
  c.eye = add(c.target, pitched.map(f) as Vec3);
}

/** `Camera::zoom`: move the eye towards the target by `factor` (< 1 zooms in). */
export function zoom(c: Camera, factor: number): void {
  c.eye = add(c.target, scale(sub(c.eye, c.target), factor));
}

/** `Camera::pan`: move eye and target in the view plane by fractions of the view height. */
export function pan(c: Camera, dx: number, dy: number): void {
  const forward = sub(c.target, c.eye);
  const dist = length(forward);
  const fw = scale(forward, 1 / dist);
  const right = normalize(cross(fw, c.up));
  const u = cross(right, fw);
  const s = 2 * dist * Math.tan((c.fovYDeg * Math.PI) / 360);
  const delta = add(scale(right, -dx * s), scale(u, dy * s));
  c.eye = add(c.eye, delta);
  c.target = add(c.target, delta);
}

/** A camera as the native flags give it: eye and target in WORLD coordinates. */
export interface CameraSpec {
  eye?: [number, number, number];
  target?: [number, number, number];
  up?: [number, number, number];
  fov?: number;
}

/**
 * `CameraSpec::resolve`: the camera in the local frame of a file (world
 * minus origin in f64, rounded once to f32); what is not given comes from
 * `base` (the native home view unless the caller gives another). Throws on
 * a degenerate view.
 */
export function resolveCamera(spec: CameraSpec, origin: Vec3, base: Camera): Camera {
  const c: Camera = { ...base };
  const local = (w: Vec3): Vec3 => [f(w[0] - origin[0]), f(w[1] - origin[1]), f(w[2] - origin[2])];
  if (spec.eye) c.eye = local(spec.eye);
  if (spec.target) c.target = local(spec.target);
  if (spec.up) c.up = spec.up.map(f) as Vec3;
  if (spec.fov !== undefined) {
    if (!(spec.fov > 0 && spec.fov < 180)) {
      throw new Error(`fov wants degrees strictly between 0 and 180, got ${spec.fov}`);
    }
    c.fovYDeg = f(spec.fov);
  }
  const dir = sub(c.target, c.eye);
  if (length(dir) < 1e-12 || length(cross(dir, c.up)) < 1e-12 * length(dir)) {
    throw new Error(
      "eye, target and up: the eye must differ from the target and up must not be parallel to the view direction",
    );
  }
  return c;
}

/** A scanner position a file records (its metadata's `scanners`), WORLD coordinates. */
export interface Scanner {
  source: string;
  position: [number, number, number];
  /** Unit quaternion [w, x, y, z], scanner axes to world. */
  rotation: [number, number, number, number];
}

/** `scanners_of`: the metadata's `scanners` (none without the list); throws on a damaged list. */
export function scannersOf(metadata: string): Scanner[] {
  let meta: unknown;
  try {
    meta = JSON.parse(metadata);
  } catch {
    return [];
  }
  const list = (meta as { scanners?: unknown } | null)?.scanners;
  if (list === undefined || list === null) return [];
  const nums = (v: unknown, n: number) =>
    Array.isArray(v) && v.length === n && v.every((x) => typeof x === "number" && isFinite(x));
  if (!Array.isArray(list)) throw new Error('the metadata\'s "scanners" is not a list of poses');
  return list.map((s: unknown, i) => {
    const r = s as Partial<Scanner> | null;
    const ok =
      r !== null &&
      typeof r === "object" &&
      typeof r.source === "string" &&
      nums(r.position, 3) &&
      nums(r.rotation, 4) &&
      Math.abs(Math.hypot(...r.rotation!) - 1) <= 1e-6;
    if (!ok) {
      throw new Error(
        `the metadata's scanner ${i} has a non-finite position or a rotation that is not a unit quaternion`,
      );
    }
    return { source: r.source!, position: r.position!, rotation: r.rotation! };
  });
}

/**
 * `Camera::scanner`: the eye at the scanner (`position`, local frame),
 * looking at the centre of the box, the file's up axis up (where unknown, the
 * sensor's −y turned by `rotation`: PCL's camera convention); where the eye
 * is at the centre or the centre lies along up, along the home direction.
 * In f64 from the f32 inputs, rounded once, as native.
 */
export function scannerView(
  lo: Vec3,
  hi: Vec3,
  up: UpAxis,
  position: Vec3,
  rotation: [number, number, number, number],
  fovYDeg = DEFAULT_FOV_Y_DEG,
): Camera {
  const centre: Vec3 = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  const len = (a: Vec3) => Math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  const radius = Math.max(len([hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]) / 2, 1e-6);
  const [w, x, y, z] = rotation;
  const upv: Vec3 =
    up === 0
      ? [-2 * (x * y - w * z), -(1 - 2 * (x * x + z * z)), -2 * (y * z + w * x)]
      : sideAndUp(up)[1];
  const d: Vec3 = [centre[0] - position[0], centre[1] - position[1], centre[2] - position[2]];
  const dist = len(d);
  const side = len([
    d[1] * upv[2] - upv[1] * d[2],
    d[2] * upv[0] - upv[2] * d[0],
    d[0] * upv[1] - upv[0] * d[1],
  ]);
  let target = centre;
  if (dist < 2e-3 * radius || side < 1e-6 * dist) {
    const dir = homeDirection(up)[0];
    const l = len(dir);
    target = [0, 1, 2].map((k) => position[k]! - (dir[k]! / l) * radius) as Vec3;
  }
  return {
    eye: position,
    target: target.map(f) as Vec3,
    up: upv.map(f) as Vec3,
    fovYDeg: f(fovYDeg),
  };
}

/**
 * The view from scanner `n` of a file (`--view scanner:N`): its world
 * position made local (minus `origin` in f64, rounded once); throws, naming
 * `file`, when the file records no such scanner.
 */
export function scannerCamera(
  h: { boundsMin: Vec3; boundsMax: Vec3; upAxis: UpAxis; origin: Vec3; metadata: string },
  n: number,
  file: string,
  fovYDeg = DEFAULT_FOV_Y_DEG,
): Camera {
  let list: Scanner[];
  try {
    list = scannersOf(h.metadata);
  } catch (e) {
    throw new Error(`view=scanner: ${file}: ${e instanceof Error ? e.message : String(e)}`);
  }
  const s = list[n];
  if (!s) {
    throw new Error(
      `view=scanner: ${file}: ` +
        (list.length === 0
          ? "it records no scanner position (E57 pose or PCD VIEWPOINT)"
          : list.length === 1
            ? "it records 1 scanner position (scanner:0)"
            : `it records ${list.length} scanner positions (scanner:0 .. scanner:${list.length - 1})`),
    );
  }
  const o = h.origin;
  const local: Vec3 = [f(s.position[0] - o[0]), f(s.position[1] - o[1]), f(s.position[2] - o[2])];
  return scannerView(h.boundsMin, h.boundsMax, h.upAxis, local, s.rotation, fovYDeg);
}
