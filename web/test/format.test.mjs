// The web reader and xxh3 against the format's committed test vector and a
// baked file: every checksum the files store is recomputed here.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { REPO, bigTable, bunny } from "./env.mjs";
import {
  xxh3,
  parsePrefix,
  prefixNeeded,
  firstFrameNeeded,
  checkNode,
  FormatError,
} from "../.test-build/lib.mjs";

const vectorBytes = () =>
  new Uint8Array(readFileSync(join(REPO, "format/tests/data/vector.osplat")));
const vectorJson = () =>
  JSON.parse(readFileSync(join(REPO, "format/tests/data/vector.json"), "utf8"));

function blockOf(bytes, h, i) {
  const n = h.nodes[i];
  return bytes.subarray(n.dataOffset, n.dataOffset + n.blockBytes);
}

test("xxh3 of the empty input is XXH3's published value", () => {
  assert.equal(xxh3(new Uint8Array(0)), 0x2d06800538d394c2n);
});

test("the test vector parses, and its header, section and node checksums all match", () => {
  const bytes = vectorBytes();
  const want = vectorJson();
  const need = prefixNeeded(bytes);
  assert.ok(need !== null && need <= bytes.length);
  const h = parsePrefix(bytes.subarray(0, need));
  assert.equal(h.fileLength, want.file_length);
  assert.equal(h.nodes.length, want.nodes.length);
  assert.equal(h.attributeStride, want.attribute_stride);
  assert.equal(h.metadata, want.metadata);
  assert.deepEqual(h.boundsMin, want.bounds[0]);
  assert.deepEqual(h.boundsMax, want.bounds[1]);
  want.nodes.forEach((n, i) => {
    assert.equal(h.nodes[i].dataOffset, n.data_offset);
    assert.equal(h.nodes[i].level, n.level);
    assert.equal(checkNode(h, i, blockOf(bytes, h, i)), null, `node ${i}`);
  });
});

test("every single-byte change of the vector's tables is refused, of its node data caught by checkNode", () => {
  const bytes = vectorBytes();
  const h = parsePrefix(bytes);
  const tablesEnd = h.dataOffset;
  for (let i = 0; i < bytes.length; i++) {
    const b = bytes.slice();
    b[i] ^= 0x10;
    if (i < tablesEnd) {
      assert.throws(() => parsePrefix(b), FormatError, `byte ${i}`);
    } else {
      const hh = parsePrefix(b);
      const bad = hh.nodes.some((_, k) => checkNode(hh, k, blockOf(b, hh, k)) !== null);
      const inBlock = hh.nodes.some((n) => i >= n.dataOffset && i < n.dataOffset + n.blockBytes);
      assert.equal(bad, inBlock, `byte ${i}`);
    }
  }
});

test("a baked file's node checksums (long inputs: 1 kB blocks and more) all match", () => {
  const bytes = new Uint8Array(readFileSync(bunny()));
  const h = parsePrefix(bytes.subarray(0, prefixNeeded(bytes.subarray(0, 4096))));
  assert.ok(h.nodes.length >= 2);
  let hashed = 0;
  for (let i = 0; i < h.nodes.length; i++) {
    assert.equal(checkNode(h, i, blockOf(bytes, h, i)), null, `node ${i}`);
    hashed += h.nodes[i].blockBytes;
  }
  assert.ok(hashed > 1 << 20, `hashed ${hashed} bytes`);
  // And a flipped byte in the middle of the largest node is caught.
  const i = h.nodes.reduce((m, n, k) => (n.blockBytes > h.nodes[m].blockBytes ? k : m), 0);
  const block = blockOf(bytes, h, i).slice();
  block[block.length >> 1] ^= 1;
  assert.match(checkNode(h, i, block), /checksum mismatch/);
  assert.match(checkNode(h, i, block.subarray(0, block.length - 64)), /truncated/);
});

test("a v1 file and a foreign file are refused with clear messages", () => {
  const b = vectorBytes().slice();
  b[8] = 1;
  assert.throws(() => parsePrefix(b), /v1\.0 file.*Re-bake/);
  assert.throws(() => parsePrefix(new TextEncoder().encode("<html>not found</html>")), /bad magic/);
  assert.throws(() => parsePrefix(new Uint8Array(0)), /empty/);
});

test("firstFrameNeeded: the tables and the root, from the first 256 kB; a lying root entry adds nothing", () => {
  for (const [file, long] of [
    [bigTable(), true],
    [bunny(), false],
    [join(REPO, "format/tests/data/vector.osplat"), false],
  ]) {
    const bytes = new Uint8Array(readFileSync(file));
    const first = bytes.subarray(0, 262144);
    const h = parsePrefix(bytes);
    const root = h.nodes[0];
    const rootEnd = root.dataOffset + root.blockBytes;
    const tables = prefixNeeded(bytes);
    if (long) assert.ok(rootEnd > tables, `${file}: the root follows the tables`);
    assert.equal(firstFrameNeeded(first), Math.max(tables, rootEnd), file);
    assert.equal(tables > 262144, long, `${file}: tables end at ${tables}`);
    // A root entry that points far beyond the tables (or past the end) counts for nothing.
    const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    let entry = -1;
    for (let i = 0; i < v.getUint32(20, true); i++)
      if (v.getUint32(128 + 32 * i, true) === 1)
        entry = Number(v.getBigUint64(128 + 32 * i + 8, true));
    for (const lie of [BigInt(tables + 8192), BigInt(h.fileLength)]) {
      const b = bytes.slice(0, 262144);
      new DataView(b.buffer).setBigUint64(entry + 72, lie, true);
      assert.equal(firstFrameNeeded(b), tables, `${file}: root at ${lie}`);
    }
  }
  assert.equal(firstFrameNeeded(new Uint8Array(10)), null);
});
