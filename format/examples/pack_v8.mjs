// Usage: npm install --prefix /tmp/m meshoptimizer@1.3.0 && NODE_PATH=/tmp/m/node_modules node format/examples/pack_v8.mjs FILE.osplat
// (run from a directory where `meshoptimizer` resolves, e.g. copy this file into /tmp/m).
// meshoptimizer's JS decoder (npm meshoptimizer 1.3.0, WebAssembly in V8) over the
// streams of a packed .osplat: MB/s of the 56-byte records those streams decode to.
import { MeshoptDecoder } from "meshoptimizer";
import { readFileSync } from "node:fs";
const b = readFileSync(process.argv[2]);
const dv = new DataView(b.buffer, b.byteOffset, b.byteLength);
const sections = dv.getUint32(20, true), nodes = dv.getUint32(40, true), stride = dv.getUint16(98, true);
let table = 0;
for (let i = 0; i < sections; i++) { const e = 128 + 32 * i; if (dv.getUint32(e, true) === 1) table = Number(dv.getBigUint64(e + 8, true)); }
const jobs = [];
for (let i = 0; i < nodes; i++) {
  const o = table + 96 * i; if (!(b[o + 45] & 2)) continue;
  const n = dv.getUint32(o + 28, true), at = Number(dv.getBigUint64(o + 72, true));
  const count = dv.getUint32(at + 16, true); let p = at + 20 + 4 * count;
  for (let k = 0; k < count; k++) { const len = dv.getUint32(at + 20 + 4 * k, true); jobs.push([n, k === 0 ? 84 : 4, b.subarray(p, p + len)]); p += len; }
  jobs.push([n, 0, null]);
}
await MeshoptDecoder.ready;
let splats = 0; const t = performance.now(); const reps = 10;
for (let r = 0; r < reps; r++) for (const [n, size, src] of jobs) { if (size === 0) { splats += n; continue; } const out = new Uint8Array(n * size); MeshoptDecoder.decodeVertexBuffer(out, n, size, src); }
const s = (performance.now() - t) / 1000;
console.log(`${process.argv[2]}: ${splats / reps} splats, ${(splats * 56 / s / 1e6).toFixed(0)} MB/s of 56-byte records (V8, one thread, meshopt streams only, ${reps} passes)`);
import { MeshoptEncoder } from "meshoptimizer";
await MeshoptEncoder.ready;
{
  const geo = jobs.filter(([n, size]) => size === 84).map(([n, size, src]) => { const out = new Uint8Array(n * 84); MeshoptDecoder.decodeVertexBuffer(out, n, 84, src); return [n, out]; });
  for (const version of [0, 1]) {
    const enc = geo.map(([n, raw]) => [n, MeshoptEncoder.encodeVertexBufferLevel ? MeshoptEncoder.encodeVertexBufferLevel(raw, n, 84, 2, version) : MeshoptEncoder.encodeVertexBuffer(raw, n, 84)]);
    const bytes = enc.reduce((a, [, e]) => a + e.length, 0);
    const outs = enc.map(([n]) => new Uint8Array(n * 84));
    let sp = 0; const t0 = performance.now();
    for (let r = 0; r < 10; r++) enc.forEach(([n, e], i) => { MeshoptDecoder.decodeVertexBuffer(outs[i], n, 84, e); sp += n; });
    const s = (performance.now() - t0) / 1000;
    console.log(`  geometry v${version}: ${(bytes / (sp / 10)).toFixed(2)} B/splat, ${(sp * 56 / s / 1e6).toFixed(0)} MB/s of records (${(sp * 84 / s / 1e6).toFixed(0)} MB/s of lanes), buffers reused`);
  }
}
