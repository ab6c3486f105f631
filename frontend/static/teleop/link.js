// The gateway connection: hello, msgpack frames, ping/latency, and reconnect after a drop.
import { decode, encode } from "./msgpack.js";

export const PROTOCOL = "1.0";
const PING_EVERY_MS = 1000;
const MAX_BUFFERED = 256 * 1024; // hand frames are skipped (never queued) while the socket is this far behind
const BACKOFF_MS = [250, 500, 1000, 2000, 4000];

/** Client clock in integer nanoseconds (BigInt), the `t_client_ns` of frames and pings. */
export const nowNs = (ms = performance.now()) => BigInt(Math.round((performance.timeOrigin + ms) * 1e6));

/**
 * One teleop connection that survives network drops. `hello` holds the hello fields (device, joint_set,
 * frame, rate_hz, token); `on(type, fn)` receives server messages, `on("state", fn)` the link state:
 * connecting | open | reconnecting | refused | closed.
 */
export class GatewayLink {
  constructor(url, hello) {
    this.url = url;
    this.hello = hello;
    this.handlers = new Map();
    this.state = "closed";
    this.ws = null;
    this.rttMs = null;
    this.attempt = 0;
    this.stopped = false;
    this.sessions = 0;
    this.skipped = 0; // hand frames not sent because the socket was backed up
  }

  on(type, fn) { (this.handlers.get(type) || this.handlers.set(type, []).get(type)).push(fn); return this; }
  emit(type, payload) { (this.handlers.get(type) || []).forEach((fn) => fn(payload)); }
  setState(state, detail = "") { this.state = state; this.emit("state", { state, detail, attempt: this.attempt }); }

  open() { this.stopped = false; this.connect(); }

  connect() {
    this.setState(this.attempt ? "reconnecting" : "connecting");
    const ws = new WebSocket(this.url);
    ws.binaryType = "arraybuffer";
    this.ws = ws;
    let welcomed = false, refusal = "";
    ws.onopen = () => ws.send(encode({ type: "hello", protocol: PROTOCOL, ...this.hello }));
    ws.onmessage = (event) => {
      let msg;
      try { msg = typeof event.data === "string" ? JSON.parse(event.data) : decode(event.data); }
      catch (err) { console.warn("undecodable server message", err); return; }
      if (msg.type === "welcome") {
        welcomed = true;
        this.attempt = 0;
        this.sessions++;
        this.setState("open");
        this.pinger = setInterval(() => this.send({ type: "ping", t_client_ns: nowNs() }), PING_EVERY_MS);
      } else if (msg.type === "pong" && typeof msg.t_client_ns !== "object") {
        const rtt = Number(nowNs() - BigInt(msg.t_client_ns)) / 1e6;
        this.rttMs = this.rttMs === null ? rtt : 0.8 * this.rttMs + 0.2 * rtt;
      } else if (msg.type === "error" && ["unauthorized", "unsupported_version", "hello_required"].includes(msg.code)) {
        refusal = `${msg.code}: ${msg.message}`;
      }
      this.emit(msg.type, msg);
    };
    ws.onclose = (event) => {
      clearInterval(this.pinger);
      if (this.ws !== ws) return;
      this.ws = null;
      if (this.stopped) { this.setState("closed"); return; }
      if (refusal || (!welcomed && event.code === 1008)) {
        this.setState("refused", refusal || event.reason || "the gateway refused the connection");
        return;
      }
      this.emit("dropped", { code: event.code, wasOpen: welcomed });
      const delay = BACKOFF_MS[Math.min(this.attempt, BACKOFF_MS.length - 1)];
      this.attempt++;
      this.setState("reconnecting", `connection lost (${event.code}); retrying in ${delay} ms`);
      this.retry = setTimeout(() => this.connect(), delay);
    };
  }

  /** Send one message when connected and welcomed; returns false when it could not go out. */
  send(msg) {
    const ws = this.ws;
    if (!ws || ws.readyState !== WebSocket.OPEN || this.state !== "open") return false;
    if (msg.type === "hand_frame" && ws.bufferedAmount > MAX_BUFFERED) { this.skipped++; return false; }
    ws.send(encode(msg));
    return true;
  }

  close() {
    this.stopped = true;
    clearTimeout(this.retry);
    if (this.ws) this.ws.close(1000, "operator left");
    else this.setState("closed");
  }
}
