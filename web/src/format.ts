// The `.osplat` v2 reader of the web player (format/SPEC.md): the header,
// section table, attribute table, metadata and node table parsed from a
// PREFIX of the file (the node data follows the tables), with the checks of
// `format/src/reader.rs` `SplatFile::parse` that a prefix allows, and the
// per-node check of `SplatFile::check_node` (checksum, finite scales) for
// each node block as it arrives. The file's real length is checked as the
// node blocks arrive (a short body is a truncated file).

import { xxh3 } from "./xxh3.js";

/** `\x89OSPLAT\n`. */
export const MAGIC = [0x89, 0x4f, 0x53, 0x50, 0x4c, 0x41, 0x54, 0x0a];
export const VERSION_MAJOR = 2;
export const VERSION_MINOR = 0;
export const HEADER_BYTES = 128;
export const SECTION_ENTRY_BYTES = 32;
export const MAX_SECTIONS = 256;
export const NODE_BYTES = 96;
export const ATTRIBUTE_BYTES = 32;
export const RECORD_BYTES = 56;
export const MAX_ATTRIBUTE_STRIDE = 252;
export const MAX_ATTRIBUTES = 12;
export const MAX_LEVELS = 64;
export const MAX_NODE_SPLATS = 1 << 20;
export const SECTION_ALIGN = 64;
export const SECTION_NODE_TABLE = 1;
export const SECTION_NODE_DATA = 2;
export const SECTION_ATTRIBUTES = 3;
export const SECTION_METADATA = 4;

/** A file the reader refuses: `message` says what and where. */
export class FormatError extends Error {
  constructor(message: string) {
    super(message);
    this.name = "FormatError";
  }
}

/** Up axis codes (header byte 101): 0 unknown, 1 +x, 2 +y, 3 +z, 4 −x, 5 −y, 6 −z. */
export type UpAxis = 0 | 1 | 2 | 3 | 4 | 5 | 6;

/** The unit vector of an up axis code (`null` when unknown). */
export function upVector(up: UpAxis): [number, number, number] | null {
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

/** Attribute component types (SPEC.md, *Attribute table*): code → bytes. */
const ATTR_TYPE_SIZE: Record<number, number> = { 1: 1, 2: 2, 3: 4, 4: 1, 5: 2, 6: 4, 7: 4 };

export interface Section {
  kind: number;
  offset: number;
  length: number;
  checksum: bigint;
}

export interface Attribute {
  name: string;
  /** Type code 1 u8, 2 u16, 3 u32, 4 i8, 5 i16, 6 i32, 7 f32. */
  type: number;
  count: number;
  offset: number;
}

/** One node of the node table (SPEC.md, *Node record*). */
export interface NodeRecord {
  boundsMin: [number, number, number];
  geometricError: number;
  boundsMax: [number, number, number];
  splatCount: number;
  quantMin: [number, number, number];
  level: number;
  childCount: number;
  quantMax: [number, number, number];
  firstChild: number;
  firstSplat: number;
  dataOffset: number;
  checksum: bigint;
  /** Bytes of the node's block: records then attribute records. */
  blockBytes: number;
}

/** A parsed file: everything but the node data. */
export interface OsplatHeader {
  version: [number, number];
  fileLength: number;
  splatCount: number;
  maxNodeSplats: number;
  levelCount: number;
  upAxis: UpAxis;
  origin: [number, number, number];
  boundsMin: [number, number, number];
  boundsMax: [number, number, number];
  attributeStride: number;
  sections: Section[];
  attributes: Attribute[];
  metadata: string;
  nodes: NodeRecord[];
  /** Offset of the node data section (= node 0's block). */
  dataOffset: number;
}

function align64(n: number): number {
  return Math.ceil(n / SECTION_ALIGN) * SECTION_ALIGN;
}

/**
 * Bytes of the prefix `parsePrefix` needs, from the first 128 + 32 ×
 * section_count bytes (`null` while those are not all there): the end of
 * the last section that precedes the node data.
 */
export function prefixNeeded(bytes: Uint8Array): number | null {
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

/**
 * What the first frame needs from the file's start: `prefixNeeded(bytes)`
 * and, when the node table's first entry is within `bytes`, the root's block
 * too (stored root first, just after the tables), so one range reads the
 * rest of both. The root counts only where its block starts within 4 KiB of
 * the tables' end (alignment) and ends within the file: a table that lies
 * cannot make this one range read the file. `null` as `prefixNeeded`.
 */
export function firstFrameNeeded(bytes: Uint8Array): number | null {
  const tables = prefixNeeded(bytes);
  if (tables === null || bytes.length < HEADER_BYTES) return tables;
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const headerBytes = v.getUint32(12, true);
  const count = Math.min(v.getUint32(20, true), MAX_SECTIONS);
  if (bytes.length < headerBytes + SECTION_ENTRY_BYTES * count) return tables;
  const fileLength = Number(v.getBigUint64(24, true));
  const stride = v.getUint16(98, true);
  for (let i = 0; i < count; i++) {
    const o = headerBytes + SECTION_ENTRY_BYTES * i;
    if (v.getUint32(o, true) !== SECTION_NODE_TABLE) continue;
    const root = Number(v.getBigUint64(o + 8, true));
    if (root + NODE_BYTES > bytes.length) return tables;
    const start = Number(v.getBigUint64(root + 72, true));
    const end = start + v.getUint32(root + 28, true) * (RECORD_BYTES + stride);
    if (start > tables + 4096 || end > fileLength) return tables;
    return Math.max(tables, end);
  }
  return tables;
}

function f32(v: DataView, o: number): number {
  return v.getFloat32(o, true);
}
function vec3(v: DataView, o: number): [number, number, number] {
  return [f32(v, o), f32(v, o + 4), f32(v, o + 8)];
}
/** A u64 field as a number; refused beyond 2^53 (no file is that large). */
function u64(v: DataView, o: number, what: string): number {
  const x = v.getBigUint64(o, true);
  if (x > BigInt(Number.MAX_SAFE_INTEGER)) {
    throw new FormatError(`${what} ${x} (byte ${o}) is beyond 2^53`);
  }
  return Number(x);
}

function checkZero(b: Uint8Array, start: number, end: number, what: string): void {
  for (let i = start; i < end; i++) {
    if (b[i] !== 0) throw new FormatError(`${what} is not zero (byte ${i})`);
  }
}

function boundsValid(min: number[], max: number[], what: string): void {
  for (let a = 0; a < 3; a++) {
    const lo = min[a]!;
    const hi = max[a]!;
    if (!Number.isFinite(lo) || !Number.isFinite(hi)) {
      throw new FormatError(`${what} ${min}..${max} are not finite`);
    }
    if (lo > hi) throw new FormatError(`${what} min ${min} exceed max ${max} on axis ${a}`);
    if (!Number.isFinite(Math.fround(hi - lo))) {
      throw new FormatError(`${what} ${min}..${max} have an extent overflowing f32`);
    }
  }
}

function hex(x: bigint): string {
  return "0x" + x.toString(16).padStart(16, "0");
}

/**
 * Parse and validate the tables of a file from its first bytes (at least
 * `prefixNeeded(bytes)` of them; more is fine). Throws `FormatError`.
 */
export function parsePrefix(bytes: Uint8Array): OsplatHeader {
  const fail = (m: string): never => {
    throw new FormatError(m);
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
      `this is an .osplat v${major}.${minor} file; this player reads v2 files only. ` +
        "Re-bake it from its source scan: `octabake bake SCAN -o OUT.osplat`",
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
  // Header checksum over [0, tableEnd) with bytes 120..128 as zero.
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
  const origin: [number, number, number] = [
    v.getFloat64(48, true),
    v.getFloat64(56, true),
    v.getFloat64(64, true),
  ];
  if (!origin.every(Number.isFinite)) fail(`origin ${origin} is not finite`);
  const boundsMin = vec3(v, 72);
  const boundsMax = vec3(v, 84);
  boundsValid(boundsMin, boundsMax, "header bounds");
  const recordBytes = v.getUint16(96, true);
  if (recordBytes !== RECORD_BYTES) fail(`record_bytes ${recordBytes}, expected ${RECORD_BYTES}`);
  const stride = v.getUint16(98, true);
  if (stride > MAX_ATTRIBUTE_STRIDE) {
    fail(`attribute_stride ${stride} bytes, at most ${MAX_ATTRIBUTE_STRIDE}`);
  }
  const levelCount = bytes[100]!;
  if (levelCount === 0 || levelCount > MAX_LEVELS) {
    fail(`level_count ${levelCount}, expected 1..=${MAX_LEVELS}`);
  }
  let upAxis = bytes[101]! as UpAxis;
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

  // Section table: placement.
  const sections: Section[] = [];
  let prevEnd = tableEnd;
  for (let index = 0; index < sectionCount; index++) {
    const o = headerBytes + index * SECTION_ENTRY_BYTES;
    const s: Section = {
      kind: v.getUint32(o, true),
      offset: u64(v, o + 8, `section ${index} offset`),
      length: u64(v, o + 16, `section ${index} length`),
      checksum: v.getBigUint64(o + 24, true),
    };
    if (strict) checkZero(bytes, o + 4, o + 8, `section ${index} reserved field`);
    if (s.offset % SECTION_ALIGN !== 0) {
      fail(`section ${index} (kind ${s.kind}) offset ${s.offset} is not a multiple of 64`);
    }
    const end = s.offset + s.length;
    if (end > fileLength) {
      fail(
        `section ${index} (kind ${s.kind}) ends at ${end}, beyond the file's ${fileLength} bytes`,
      );
    }
    if (s.offset < prevEnd) fail(`section ${index} (kind ${s.kind}) overlaps what precedes it`);
    if (s.offset > align64(prevEnd)) fail(`a hole before section ${index} (kind ${s.kind})`);
    // Padding in the prefix is checked (the node data's may lie beyond it).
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
  const find = (kind: number) => sections.find((s) => s.kind === kind);
  const required = (kind: number, name: string): Section =>
    find(kind) ?? fail(`the ${name} section is missing`);
  const table = required(SECTION_NODE_TABLE, "node table");
  const data = required(SECTION_NODE_DATA, "node data");
  const meta = required(SECTION_METADATA, "metadata");
  const attrSection = find(SECTION_ATTRIBUTES);
  if (table.length !== nodeCount * NODE_BYTES) {
    fail(`node table length ${table.length}, expected ${nodeCount * NODE_BYTES}`);
  }
  const own = (s: Section, name: string): Uint8Array => {
    if (s.offset + s.length > bytes.length) {
      fail(
        `truncated: the ${name} ends at ${s.offset + s.length}, only ${bytes.length} bytes read`,
      );
    }
    const b = bytes.subarray(s.offset, s.offset + s.length);
    const c = xxh3(b);
    if (c !== s.checksum) {
      fail(`${name} checksum mismatch: stored ${hex(s.checksum)}, computed ${hex(c)}`);
    }
    return b;
  };

  // Attribute table.
  const attributes: Attribute[] = [];
  if (!attrSection) {
    if (attributeCount !== 0) fail(`${attributeCount} attributes but no attribute table`);
  } else {
    if (attrSection.length !== attributeCount * ATTRIBUTE_BYTES) {
      fail(
        `attribute table length ${attrSection.length}, expected ${attributeCount * ATTRIBUTE_BYTES}`,
      );
    }
    const t = own(attrSection, "attribute table");
    let end = 0;
    for (let index = 0; index < attributeCount; index++) {
      const r = t.subarray(index * ATTRIBUTE_BYTES, (index + 1) * ATTRIBUTE_BYTES);
      const nul = r.subarray(0, 16).indexOf(0);
      const len = nul < 0 ? 16 : nul;
      const nameBytes = r.subarray(0, len);
      const okName =
        len >= 1 &&
        len <= 15 &&
        r.subarray(len, 16).every((b) => b === 0) &&
        nameBytes.every((b) => (b >= 0x61 && b <= 0x7a) || (b >= 0x30 && b <= 0x39) || b === 0x5f);
      if (!okName) fail(`attribute ${index}: a bad name (expected 1-15 characters of [a-z0-9_])`);
      const name = String.fromCharCode(...nameBytes);
      if (attributes.some((a) => a.name === name))
        fail(`attribute ${index}: ${name} declared twice`);
      const type = r[16]!;
      const size =
        ATTR_TYPE_SIZE[type] ?? fail(`attribute ${index}: type code ${type}, expected 1..=7`);
      const count = r[17]!;
      if (count < 1 || count > 64) fail(`attribute ${index}: count ${count}, expected 1..=64`);
      const offset = r[18]! | (r[19]! << 8);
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

  // Node table.
  const nt = own(table, "node table");
  const nv = new DataView(nt.buffer, nt.byteOffset, nt.byteLength);
  const blockPerSplat = RECORD_BYTES + stride;
  const nodes: NodeRecord[] = [];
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
    const bad = (r: string): never => fail(`node ${i}: ${r}`);
    const n: NodeRecord = {
      boundsMin: vec3(nv, o),
      geometricError: f32(nv, o + 12),
      boundsMax: vec3(nv, o + 16),
      splatCount: nv.getUint32(o + 28, true),
      quantMin: vec3(nv, o + 32),
      level: nt[o + 44]!,
      childCount: nv.getUint16(o + 46, true),
      quantMax: vec3(nv, o + 48),
      firstChild: nv.getUint32(o + 60, true),
      firstSplat: u64(nv, o + 64, `node ${i} first_splat`),
      dataOffset: u64(nv, o + 72, `node ${i} data_offset`),
      checksum: nv.getBigUint64(o + 80, true),
      blockBytes: 0,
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
    if (i > 0 && n.level >= parentLevel[i]!) {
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
      const end = nextChild + n.childCount;
      if (end > nodeCount) bad(`children ${n.firstChild}..${end} exceed the ${nodeCount} nodes`);
      for (let c = nextChild; c < end; c++) parentLevel[c] = n.level;
      nextChild = end;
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
      uMin[a] = Math.min(uMin[a]!, n.boundsMin[a]!);
      uMax[a] = Math.max(uMax[a]!, n.boundsMax[a]!);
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

  // Metadata: UTF-8, its checksum, a JSON object (what `verify_sections` checks).
  const mb = own(meta, "metadata");
  let metadata: string;
  try {
    metadata = new TextDecoder("utf-8", { fatal: true }).decode(mb);
  } catch {
    return fail("metadata is not UTF-8");
  }
  let parsed: unknown;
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
    dataOffset: data.offset,
  };
}

/**
 * `SplatFile::check_node` over a node's block: its checksum, and that no
 * splat's scale is NaN or infinite (every other field decodes finite from a
 * finite scale). Returns `null` when good, else what is wrong.
 */
export function checkNode(h: OsplatHeader, i: number, block: Uint8Array): string | null {
  const n = h.nodes[i]!;
  if (block.length !== n.blockBytes) {
    return `node ${i}: ${block.length} bytes read, its block has ${n.blockBytes} (the file is truncated)`;
  }
  const c = xxh3(block);
  if (c !== n.checksum) {
    return `node ${i} (level ${n.level}, splats ${n.firstSplat}..${n.firstSplat + n.splatCount}): checksum mismatch, stored ${hex(n.checksum)}, computed ${hex(c)}`;
  }
  const v = new DataView(block.buffer, block.byteOffset, block.byteLength);
  for (let j = 0; j < n.splatCount; j++) {
    // The scale: 12 bits at bit 114 (word 3, bits 18..30); its top 8 bits are
    // the f32 exponent: all ones is infinite or NaN.
    const w3 = v.getUint32(j * RECORD_BYTES + 12, true);
    const scale = (w3 >>> 18) & 0xfff;
    if (scale >>> 4 === 0xff) {
      return `node ${i} (level ${n.level}): splat ${n.firstSplat + j} has a non-finite scale`;
    }
  }
  return null;
}
