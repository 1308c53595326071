// XXH3-64 with seed 0 and the default secret (what `.osplat` calls "xxh3":
// `xxh3_64` of the Rust crate `xxhash-rust`), in TypeScript: BigInt for the
// 64-bit arithmetic, 32-bit lanes in the hot accumulate loop of long inputs
// (node blocks), so a 459 kB node hashes in milliseconds. Checked against the
// checksums stored in `format/tests/data/vector.osplat` and in a baked file
// (web/test/format.test.ts).

const M64 = (1n << 64n) - 1n;

const PRIME32_1 = 0x9e3779b1n;
const PRIME32_2 = 0x85ebca77n;
const PRIME32_3 = 0xc2b2ae3dn;
const PRIME64_1 = 0x9e3779b185ebca87n;
const PRIME64_2 = 0xc2b2ae3d27d4eb4fn;
const PRIME64_3 = 0x165667b19e3779f9n;
const PRIME64_4 = 0x85ebca77c2b2ae63n;
const PRIME64_5 = 0x27d4eb2f165667c5n;
const PRIME_MX1 = 0x165667919e3779f9n;
const PRIME_MX2 = 0x9fb21c651e98df25n;

/** The default 192-byte secret of XXH3. */
const SECRET = new Uint8Array([
  0xb8, 0xfe, 0x6c, 0x39, 0x23, 0xa4, 0x4b, 0xbe, 0x7c, 0x01, 0x81, 0x2c, 0xf7, 0x21, 0xad, 0x1c,
  0xde, 0xd4, 0x6d, 0xe9, 0x83, 0x90, 0x97, 0xdb, 0x72, 0x40, 0xa4, 0xa4, 0xb7, 0xb3, 0x67, 0x1f,
  0xcb, 0x79, 0xe6, 0x4e, 0xcc, 0xc0, 0xe5, 0x78, 0x82, 0x5a, 0xd0, 0x7d, 0xcc, 0xff, 0x72, 0x21,
  0xb8, 0x08, 0x46, 0x74, 0xf7, 0x43, 0x24, 0x8e, 0xe0, 0x35, 0x90, 0xe6, 0x81, 0x3a, 0x26, 0x4c,
  0x3c, 0x28, 0x52, 0xbb, 0x91, 0xc3, 0x00, 0xcb, 0x88, 0xd0, 0x65, 0x8b, 0x1b, 0x53, 0x2e, 0xa3,
  0x71, 0x64, 0x48, 0x97, 0xa2, 0x0d, 0xf9, 0x4e, 0x38, 0x19, 0xef, 0x46, 0xa9, 0xde, 0xac, 0xd8,
  0xa8, 0xfa, 0x76, 0x3f, 0xe3, 0x9c, 0x34, 0x3f, 0xf9, 0xdc, 0xbb, 0xc7, 0xc7, 0x0b, 0x4f, 0x1d,
  0x8a, 0x51, 0xe0, 0x4b, 0xcd, 0xb4, 0x59, 0x31, 0xc8, 0x9f, 0x7e, 0xc9, 0xd9, 0x78, 0x73, 0x64,
  0xea, 0xc5, 0xac, 0x83, 0x34, 0xd3, 0xeb, 0xc3, 0xc5, 0x81, 0xa0, 0xff, 0xfa, 0x13, 0x63, 0xeb,
  0x17, 0x0d, 0xdd, 0x51, 0xb7, 0xf0, 0xda, 0x49, 0xd3, 0x16, 0x55, 0x26, 0x29, 0xd4, 0x68, 0x9e,
  0x2b, 0x16, 0xbe, 0x58, 0x7d, 0x47, 0xa1, 0xfc, 0x8f, 0xf8, 0xb8, 0xd1, 0x7a, 0xd0, 0x31, 0xce,
  0x45, 0xcb, 0x3a, 0x8f, 0x95, 0x16, 0x04, 0x28, 0xaf, 0xd7, 0xfb, 0xca, 0xbb, 0x4b, 0x40, 0x7e,
]);
const SECRET_VIEW = new DataView(SECRET.buffer);
const SECRET32 = new Uint32Array(48);
for (let i = 0; i < 48; i++) SECRET32[i] = SECRET_VIEW.getUint32(4 * i, true);

const STRIPE = 64;
const STRIPES_PER_BLOCK = (SECRET.length - STRIPE) / 8; // 16
const BLOCK = STRIPE * STRIPES_PER_BLOCK; // 1024

function r64(v: DataView, o: number): bigint {
  return v.getBigUint64(o, true);
}
function r32(v: DataView, o: number): bigint {
  return BigInt(v.getUint32(o, true));
}
function s64(o: number): bigint {
  return SECRET_VIEW.getBigUint64(o, true);
}
function mul(a: bigint, b: bigint): bigint {
  return (a * b) & M64;
}
function mul128Fold64(a: bigint, b: bigint): bigint {
  const p = a * b;
  return (p & M64) ^ (p >> 64n);
}
function rotl64(x: bigint, r: bigint): bigint {
  return ((x << r) | (x >> (64n - r))) & M64;
}
function swap32(x: bigint): bigint {
  return (
    ((x & 0xffn) << 24n) | ((x & 0xff00n) << 8n) | ((x >> 8n) & 0xff00n) | ((x >> 24n) & 0xffn)
  );
}
function swap64(x: bigint): bigint {
  return (swap32(x & 0xffffffffn) << 32n) | swap32(x >> 32n);
}
function xxh64Avalanche(h: bigint): bigint {
  h ^= h >> 33n;
  h = mul(h, PRIME64_2);
  h ^= h >> 29n;
  h = mul(h, PRIME64_3);
  return h ^ (h >> 32n);
}
function avalanche(h: bigint): bigint {
  h ^= h >> 37n;
  h = mul(h, PRIME_MX1);
  return h ^ (h >> 32n);
}
function rrmxmx(h: bigint, len: number): bigint {
  h ^= rotl64(h, 49n) ^ rotl64(h, 24n);
  h = mul(h, PRIME_MX2);
  h ^= (h >> 35n) + BigInt(len);
  h = mul(h, PRIME_MX2);
  return h ^ (h >> 28n);
}
function mix16(v: DataView, o: number, s: number): bigint {
  return mul128Fold64(r64(v, o) ^ s64(s), r64(v, o + 8) ^ s64(s + 8));
}

/** Add a × b (u32 × u32, a 64-bit product) to the 64-bit lane (lo, hi) at `acc[2k]`. */
function addMul32(acc: Uint32Array, k: number, a: number, b: number): void {
  const al = a & 0xffff;
  const ah = a >>> 16;
  const bl = b & 0xffff;
  const bh = b >>> 16;
  const cross = ah * bl + al * bh; // < 2^33, exact
  let lo = al * bl + (cross % 65536) * 65536; // < 2^33
  let hi = ah * bh + Math.floor(cross / 65536) + Math.floor(lo / 4294967296);
  lo = lo >>> 0;
  const sum = acc[2 * k]! + lo;
  acc[2 * k] = sum >>> 0;
  acc[2 * k + 1] = (acc[2 * k + 1]! + hi + (sum > 0xffffffff ? 1 : 0)) >>> 0;
}

/** One 64-byte stripe at byte `o` of `v` with the secret at byte `s`. */
function accumulate512(acc: Uint32Array, v: DataView, o: number, s: number): void {
  for (let i = 0; i < 8; i++) {
    const dlo = v.getUint32(o + 8 * i, true);
    const dhi = v.getUint32(o + 8 * i + 4, true);
    let klo: number;
    let khi: number;
    if ((s & 3) === 0) {
      klo = (dlo ^ SECRET32[(s >> 2) + 2 * i]!) >>> 0;
      khi = (dhi ^ SECRET32[(s >> 2) + 2 * i + 1]!) >>> 0;
    } else {
      klo = (dlo ^ SECRET_VIEW.getUint32(s + 8 * i, true)) >>> 0;
      khi = (dhi ^ SECRET_VIEW.getUint32(s + 8 * i + 4, true)) >>> 0;
    }
    // acc[i ^ 1] += data
    const j = i ^ 1;
    const sum = acc[2 * j]! + dlo;
    acc[2 * j] = sum >>> 0;
    acc[2 * j + 1] = (acc[2 * j + 1]! + dhi + (sum > 0xffffffff ? 1 : 0)) >>> 0;
    // acc[i] += lo32(key) * hi32(key)
    addMul32(acc, i, klo, khi);
  }
}

function lane(acc: Uint32Array, i: number): bigint {
  return (BigInt(acc[2 * i + 1]!) << 32n) | BigInt(acc[2 * i]!);
}
function setLane(acc: Uint32Array, i: number, x: bigint): void {
  acc[2 * i] = Number(x & 0xffffffffn);
  acc[2 * i + 1] = Number(x >> 32n);
}

function scramble(acc: Uint32Array, s: number): void {
  for (let i = 0; i < 8; i++) {
    let a = lane(acc, i);
    a ^= a >> 47n;
    a ^= s64(s + 8 * i);
    setLane(acc, i, mul(a, PRIME32_1));
  }
}

function hashLong(v: DataView, len: number): bigint {
  const acc = new Uint32Array(16);
  const init = [
    PRIME32_3,
    PRIME64_1,
    PRIME64_2,
    PRIME64_3,
    PRIME64_4,
    PRIME32_2,
    PRIME64_5,
    PRIME32_1,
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
    result =
      (result + mul128Fold64(lane(acc, 2 * i) ^ s64(s), lane(acc, 2 * i + 1) ^ s64(s + 8))) & M64;
  }
  return avalanche(result);
}

/** XXH3-64 (seed 0) of `bytes`, as an unsigned 64-bit BigInt. */
export function xxh3(bytes: Uint8Array): bigint {
  const len = bytes.length;
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (len === 0) return xxh64Avalanche(s64(56) ^ s64(64));
  if (len <= 3) {
    const c1 = bytes[0]!;
    const c2 = bytes[len >> 1]!;
    const c3 = bytes[len - 1]!;
    const combined = BigInt(((c1 << 16) | (c2 << 24) | c3 | (len << 8)) >>> 0);
    const bitflip = (r32(SECRET_VIEW, 0) ^ r32(SECRET_VIEW, 4)) & M64;
    return xxh64Avalanche(combined ^ bitflip);
  }
  if (len <= 8) {
    const in1 = r32(v, 0);
    const in2 = r32(v, len - 4);
    const bitflip = s64(8) ^ s64(16);
    const in64 = (in2 + (in1 << 32n)) & M64;
    return rrmxmx(in64 ^ bitflip, len);
  }
  if (len <= 16) {
    const lo = r64(v, 0) ^ (s64(24) ^ s64(32));
    const hi = r64(v, len - 8) ^ (s64(40) ^ s64(48));
    const acc = (BigInt(len) + swap64(lo) + hi + mul128Fold64(lo, hi)) & M64;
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
