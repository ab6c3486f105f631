// A small msgpack codec for the teleop protocol (no dependencies, no network).
// Encoding: integers -> msgpack ints, other numbers -> float64, BigInt -> int64/uint64 (nanosecond times),
// Float64Array -> an array of float64 (poses: stays a float even when a value is integral), asFloat(x) -> float64.
// Decoding: maps -> plain objects, 64-bit ints beyond 2^53 -> BigInt, bin -> Uint8Array.

export class Float { constructor(value) { this.value = value; } }
/** Mark a scalar as a msgpack float64 even when it is integral (e.g. a joint radius of 0). */
export const asFloat = (value) => new Float(value);

const utf8 = new TextEncoder();
const utf8d = new TextDecoder();

class Writer {
  constructor() { this.buf = new Uint8Array(4096); this.view = new DataView(this.buf.buffer); this.n = 0; }
  room(k) {
    if (this.n + k <= this.buf.length) return;
    const bigger = new Uint8Array(Math.max(this.buf.length * 2, this.n + k));
    bigger.set(this.buf);
    this.buf = bigger; this.view = new DataView(bigger.buffer);
  }
  u8(v) { this.room(1); this.buf[this.n++] = v; }
  u16(v) { this.room(2); this.view.setUint16(this.n, v); this.n += 2; }
  u32(v) { this.room(4); this.view.setUint32(this.n, v); this.n += 4; }
  f64(v) { this.room(9); this.buf[this.n] = 0xcb; this.view.setFloat64(this.n + 1, v); this.n += 9; }
  bytes(b) { this.room(b.length); this.buf.set(b, this.n); this.n += b.length; }
}

function writeInt(w, v) {
  if (v >= 0) {
    if (v < 0x80) w.u8(v);
    else if (v < 0x100) { w.u8(0xcc); w.u8(v); }
    else if (v < 0x10000) { w.u8(0xcd); w.u16(v); }
    else if (v < 0x100000000) { w.u8(0xce); w.u32(v); }
    else writeBig(w, BigInt(v));
  } else if (v >= -32) w.u8(v & 0xff);
  else if (v >= -0x80) { w.u8(0xd0); w.u8(v & 0xff); }
  else if (v >= -0x8000) { w.u8(0xd1); w.u16(v & 0xffff); }
  else if (v >= -0x80000000) { w.u8(0xd2); w.u32(v >>> 0); }
  else writeBig(w, BigInt(v));
}

function writeBig(w, v) {
  w.room(9);
  w.buf[w.n] = v >= 0n ? 0xcf : 0xd3;
  if (v >= 0n) w.view.setBigUint64(w.n + 1, v); else w.view.setBigInt64(w.n + 1, v);
  w.n += 9;
}

function writeLength(w, n, fix, fixMax, c16, c32) {
  if (n <= fixMax) w.u8(fix | n);
  else if (n < 0x10000) { w.u8(c16); w.u16(n); }
  else { w.u8(c32); w.u32(n); }
}

function write(w, v) {
  if (v === null || v === undefined) w.u8(0xc0);
  else if (v === false) w.u8(0xc2);
  else if (v === true) w.u8(0xc3);
  else if (typeof v === "number") {
    if (Number.isSafeInteger(v) && !Object.is(v, -0)) writeInt(w, v); else w.f64(v);
  } else if (typeof v === "bigint") writeBig(w, v);
  else if (typeof v === "string") {
    const b = utf8.encode(v);
    if (b.length < 32) w.u8(0xa0 | b.length);
    else if (b.length < 0x100) { w.u8(0xd9); w.u8(b.length); }
    else if (b.length < 0x10000) { w.u8(0xda); w.u16(b.length); }
    else { w.u8(0xdb); w.u32(b.length); }
    w.bytes(b);
  } else if (v instanceof Float) w.f64(v.value);
  else if (v instanceof Float64Array || v instanceof Float32Array) {
    writeLength(w, v.length, 0x90, 15, 0xdc, 0xdd);
    for (const x of v) w.f64(x);
  } else if (v instanceof Uint8Array) {
    if (v.length < 0x100) { w.u8(0xc4); w.u8(v.length); } else { w.u8(0xc6); w.u32(v.length); }
    w.bytes(v);
  } else if (Array.isArray(v)) {
    writeLength(w, v.length, 0x90, 15, 0xdc, 0xdd);
    for (const x of v) write(w, x);
  } else if (typeof v === "object") {
    const keys = Object.keys(v).filter((k) => v[k] !== undefined);
    writeLength(w, keys.length, 0x80, 15, 0xde, 0xdf);
    for (const k of keys) { write(w, k); write(w, v[k]); }
  } else throw new TypeError(`msgpack: cannot encode ${typeof v}`);
}

/** Encode one message to a Uint8Array. */
export function encode(value) {
  const w = new Writer();
  write(w, value);
  return w.buf.slice(0, w.n);
}

/** Decode one msgpack value from an ArrayBuffer or Uint8Array. */
export function decode(data) {
  const buf = data instanceof Uint8Array ? data : new Uint8Array(data);
  const view = new DataView(buf.buffer, buf.byteOffset, buf.byteLength);
  let i = 0;
  const big = (v) => (v <= BigInt(Number.MAX_SAFE_INTEGER) && v >= BigInt(Number.MIN_SAFE_INTEGER) ? Number(v) : v);
  const str = (n) => { const s = utf8d.decode(buf.subarray(i, i + n)); i += n; return s; };
  const arr = (n) => { const out = new Array(n); for (let k = 0; k < n; k++) out[k] = read(); return out; };
  const map = (n) => { const out = {}; for (let k = 0; k < n; k++) { const key = read(); out[key] = read(); } return out; };
  const bin = (n) => { const b = buf.slice(i, i + n); i += n; return b; };
  function read() {
    const c = buf[i++];
    if (c === undefined) throw new RangeError("msgpack: truncated");
    if (c < 0x80) return c;
    if (c < 0x90) return map(c & 0x0f);
    if (c < 0xa0) return arr(c & 0x0f);
    if (c < 0xc0) return str(c & 0x1f);
    if (c >= 0xe0) return c - 0x100;
    let v;
    switch (c) {
      case 0xc0: return null;
      case 0xc2: return false;
      case 0xc3: return true;
      case 0xc4: v = buf[i]; i += 1; return bin(v);
      case 0xc5: v = view.getUint16(i); i += 2; return bin(v);
      case 0xc6: v = view.getUint32(i); i += 4; return bin(v);
      case 0xca: v = view.getFloat32(i); i += 4; return v;
      case 0xcb: v = view.getFloat64(i); i += 8; return v;
      case 0xcc: return buf[i++];
      case 0xcd: v = view.getUint16(i); i += 2; return v;
      case 0xce: v = view.getUint32(i); i += 4; return v;
      case 0xcf: v = view.getBigUint64(i); i += 8; return big(v);
      case 0xd0: v = view.getInt8(i); i += 1; return v;
      case 0xd1: v = view.getInt16(i); i += 2; return v;
      case 0xd2: v = view.getInt32(i); i += 4; return v;
      case 0xd3: v = view.getBigInt64(i); i += 8; return big(v);
      case 0xd9: v = buf[i]; i += 1; return str(v);
      case 0xda: v = view.getUint16(i); i += 2; return str(v);
      case 0xdb: v = view.getUint32(i); i += 4; return str(v);
      case 0xdc: v = view.getUint16(i); i += 2; return arr(v);
      case 0xdd: v = view.getUint32(i); i += 4; return arr(v);
      case 0xde: v = view.getUint16(i); i += 2; return map(v);
      case 0xdf: v = view.getUint32(i); i += 4; return map(v);
      default: throw new RangeError(`msgpack: unsupported type 0x${c.toString(16)}`);
    }
  }
  const value = read();
  if (i !== buf.length) throw new RangeError("msgpack: trailing bytes");
  return value;
}
