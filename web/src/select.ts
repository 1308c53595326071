// The level-of-detail rule of the native player, ported from the pure
// selection function `player/src/select.rs` (`select_into`), in f32
// arithmetic (Math.fround at every step, in Rust's order) so that for the
// same node table, camera and budgets it picks the same nodes. Checked
// against `octaplay --dump-selection` by web/test/select.test.ts.

import type { NodeRecord } from "./format.js";

const f = Math.fround;

/** What the selection needs of one node (`SelectNode`). */
export interface SelectNode {
  level: number;
  bounds_min: [number, number, number];
  bounds_max: [number, number, number];
  geometric_error: number;
  splat_count: number;
  first_child: number;
  child_count: number;
  /** Bytes of the node's data on the GPU, without the node overhead. */
  bytes: number;
}

/** The view (`SelectCamera`): eye (local frame), column-major view-projection (depth 0..1). */
export interface SelectCamera {
  eye: [number, number, number];
  view_proj: number[];
  fov_y_deg: number;
  height_px: number;
}

/** Budgets (`Budgets`). */
export interface Budgets {
  splats: number;
  bytes: number;
  node_overhead: number;
  sse_px: number;
}

/** A node to load (`Wanted`); `sse_px` is Infinity when the eye is inside its box. */
export interface Wanted {
  node: number;
  sse_px: number;
  distance: number;
}

/** What `select` decided (`Selection`). */
export interface Selection {
  draw: number[];
  wanted: Wanted[];
  touched: number[];
  culled_nodes: number;
  drawn_splats: number;
  working_set_bytes: number;
}

type Plane = [number, number, number, number];

/** `render.rs` `frustum_planes`: rows of the column-major matrix combined (f32). */
export function frustumPlanes(m: ArrayLike<number>): Plane[] {
  const row = (r: number): Plane => [m[r]!, m[4 + r]!, m[8 + r]!, m[12 + r]!];
  const r0 = row(0);
  const r1 = row(1);
  const r2 = row(2);
  const r3 = row(3);
  const add = (a: Plane, b: Plane): Plane => [
    f(a[0] + b[0]),
    f(a[1] + b[1]),
    f(a[2] + b[2]),
    f(a[3] + b[3]),
  ];
  const sub = (a: Plane, b: Plane): Plane => [
    f(a[0] - b[0]),
    f(a[1] - b[1]),
    f(a[2] - b[2]),
    f(a[3] - b[3]),
  ];
  return [add(r3, r0), sub(r3, r0), add(r3, r1), sub(r3, r1), r2, sub(r3, r2)];
}

/** `render.rs` `aabb_in_frustum`: false only when the box is wholly outside one plane. */
export function aabbInFrustum(planes: Plane[], lo: number[], hi: number[]): boolean {
  for (const p of planes) {
    const cx = p[0] >= 0 ? hi[0]! : lo[0]!;
    const cy = p[1] >= 0 ? hi[1]! : lo[1]!;
    const cz = p[2] >= 0 ? hi[2]! : lo[2]!;
    const dot = f(f(f(p[0] * cx) + f(p[1] * cy)) + f(p[2] * cz));
    if (!(f(dot + p[3]) >= 0)) return false;
  }
  return true;
}

/** Distance from `p` to the box (0 inside), in f32. */
function boxDistance(p: number[], lo: number[], hi: number[]): number {
  let s = 0;
  for (let a = 0; a < 3; a++) {
    const d = Math.max(f(lo[a]! - p[a]!), f(p[a]! - hi[a]!), 0);
    s = a === 0 ? f(d * d) : f(s + f(d * d));
  }
  return f(Math.sqrt(s));
}

/** Rust's `f32::to_radians` (multiply by the f32 constant π/180). */
export function toRadians(deg: number): number {
  return f(deg * f(f(Math.PI) / 180));
}

/** Pixels per unit of geometric error at unit distance (`px_per_unit`). */
function pxPerUnit(c: SelectCamera): number {
  return f(f(c.height_px) / f(2 * f(Math.tan(f(toRadians(c.fov_y_deg) * 0.5)))));
}

/** A max-heap of (sse, node): higher sse first, then the lower node index. */
class Heap {
  private a: [number, number][] = [];
  private static less(x: [number, number], y: [number, number]): boolean {
    // x < y in the heap's order.
    return x[0] < y[0] || (x[0] === y[0] && x[1] > y[1]);
  }
  push(e: [number, number]): void {
    const a = this.a;
    a.push(e);
    let i = a.length - 1;
    while (i > 0) {
      const p = (i - 1) >> 1;
      if (!Heap.less(a[p]!, a[i]!)) break;
      [a[p], a[i]] = [a[i]!, a[p]!];
      i = p;
    }
  }
  pop(): [number, number] | undefined {
    const a = this.a;
    if (a.length === 0) return undefined;
    const top = a[0]!;
    const last = a.pop()!;
    if (a.length > 0) {
      a[0] = last;
      let i = 0;
      for (;;) {
        const l = 2 * i + 1;
        const r = l + 1;
        let m = i;
        if (l < a.length && Heap.less(a[m]!, a[l]!)) m = l;
        if (r < a.length && Heap.less(a[m]!, a[r]!)) m = r;
        if (m === i) break;
        [a[m], a[i]] = [a[i]!, a[m]!];
        i = m;
      }
    }
    return top;
  }
}

/**
 * Select the nodes to draw and to load (`select.rs` `select`): `resident[i]`
 * says node `i` is loaded, `damaged[i]` that it never can be.
 */
export function select(
  nodes: SelectNode[],
  camera: SelectCamera,
  budgets: Budgets,
  resident: ArrayLike<boolean>,
  damaged: ArrayLike<boolean>,
): Selection {
  const out: Selection = {
    draw: [],
    wanted: [],
    touched: [],
    culled_nodes: 0,
    drawn_splats: 0,
    working_set_bytes: 0,
  };
  if (nodes.length === 0) return out;
  const isResident = (i: number) => resident[i] === true;
  const isDamaged = (i: number) => damaged[i] === true;
  const bytes = (i: number) => nodes[i]!.bytes + budgets.node_overhead;
  const planes = frustumPlanes(camera.view_proj);
  const inFrustum = (i: number) =>
    aabbInFrustum(planes, nodes[i]!.bounds_min, nodes[i]!.bounds_max);
  const k = pxPerUnit(camera);
  const eye = camera.eye;
  const sseOf = (n: SelectNode): [number, number] => {
    const d = boxDistance(eye, n.bounds_min, n.bounds_max);
    const s = d <= 0 ? Infinity : f(f(n.geometric_error * k) / d);
    return [s, d];
  };
  const want = (i: number, sse: number, distance: number) => {
    if (!isDamaged(i)) out.wanted.push({ node: i, sse_px: sse, distance });
  };
  const root = nodes[0]!;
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
    const visible: number[] = [];
    for (let e = heap.pop(); e !== undefined; e = heap.pop()) {
      const [sse, i] = e;
      const n = nodes[i]!;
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
        kidSplats += nodes[c]!.splat_count;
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
          const [s, d] = sseOf(nodes[c]!);
          want(c, Math.max(s, sse), d);
        }
      }
      if (allResident) {
        for (const c of visible) {
          if (nodes[c]!.child_count > 0) heap.push([sseOf(nodes[c]!)[0], c]);
          else out.draw.push(c);
        }
      } else {
        out.draw.push(i);
      }
    }
    out.working_set_bytes = working;
  }
  out.drawn_splats = out.draw.reduce((a, i) => a + nodes[i]!.splat_count, 0);
  // Highest error first, then nearest; Array.prototype.sort is stable.
  out.wanted.sort((a, b) => b.sse_px - a.sse_px || a.distance - b.distance);
  return out;
}

/** `select_converged`: select until nothing is wanted, making the wanted nodes resident each round. */
export function selectConverged(
  nodes: SelectNode[],
  camera: SelectCamera,
  budgets: Budgets,
): { resident: boolean[]; selection: Selection; rounds: number; wantedPerRound: number[][] } {
  const resident = new Array<boolean>(nodes.length).fill(false);
  const wantedPerRound: number[][] = [];
  let sel = select(nodes, camera, budgets, resident, []);
  for (let round = 1; round <= nodes.length + 1; round++) {
    sel = select(nodes, camera, budgets, resident, []);
    if (sel.wanted.length === 0) return { resident, selection: sel, rounds: round, wantedPerRound };
    wantedPerRound.push(sel.wanted.map((w) => w.node));
    for (const w of sel.wanted) resident[w.node] = true;
  }
  return { resident, selection: sel, rounds: nodes.length + 1, wantedPerRound };
}

/** Bytes of a file's splat record on the GPU (`RECORD_BYTES`). */
const RECORD_BYTES = 56;

/**
 * The selection's node table of a file (`select.rs` `node_table`): records
 * of 56 bytes per splat plus, where `attrStride` is not null, the attribute
 * buffer rounded up to 4 bytes.
 */
export function nodeTable(
  nodes: Pick<
    NodeRecord,
    | "level"
    | "boundsMin"
    | "boundsMax"
    | "geometricError"
    | "splatCount"
    | "firstChild"
    | "childCount"
  >[],
  attrStride: number | null,
): SelectNode[] {
  return nodes.map((n) => ({
    level: n.level,
    bounds_min: n.boundsMin,
    bounds_max: n.boundsMax,
    geometric_error: n.geometricError,
    splat_count: n.splatCount,
    first_child: n.firstChild,
    child_count: n.childCount,
    bytes:
      n.splatCount * RECORD_BYTES +
      (attrStride === null ? 0 : Math.ceil((n.splatCount * attrStride) / 4) * 4),
  }));
}
