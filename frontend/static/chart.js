// A small canvas line chart: series with optional min/max bands, nice ticks, legend, hover readout.

export const PALETTE = ["#2563eb", "#dc2626", "#16a34a", "#9333ea", "#ea580c", "#0891b2", "#be185d", "#4d7c0f"];

/** Debiased EMA (TensorBoard / W&B style): weight in [0, 1), 0 = raw. */
export function smooth(values, weight) {
  if (!weight) return values.slice();
  const out = new Array(values.length);
  let last = 0, n = 0;
  for (let i = 0; i < values.length; i++) {
    last = last * weight + (1 - weight) * values[i];
    n++;
    out[i] = last / (1 - Math.pow(weight, n));
  }
  return out;
}

function niceTicks(lo, hi, count) {
  if (!isFinite(lo) || !isFinite(hi)) return [];
  if (lo === hi) { lo -= 1; hi += 1; }
  const raw = (hi - lo) / count, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= raw);
  const ticks = [];
  for (let t = Math.ceil(lo / step) * step; t <= hi + step * 1e-9; t += step) ticks.push(+t.toPrecision(12));
  return ticks;
}

export function fmt(v) {
  if (v === null || v === undefined || !isFinite(v)) return "–";
  const a = Math.abs(v);
  if (a >= 1e6) return (v / 1e6).toFixed(a >= 1e7 ? 0 : 1) + "M";
  if (a >= 1e4) return (v / 1e3).toFixed(a >= 1e5 ? 0 : 1) + "k";
  if (a >= 100 || Number.isInteger(v)) return v.toFixed(0);
  if (a >= 1) return v.toFixed(2);
  return a === 0 ? "0" : v.toPrecision(2);
}

/**
 * new LineChart(container, {title, xLabel}); chart.setSeries([{label, x, y, lo?, hi?, color?, width?, alpha?}])
 * `lo`/`hi` draw a translucent band (raw min/max envelope or a seed band).
 */
export class LineChart {
  constructor(container, { title = "", xLabel = "step", height = 220 } = {}) {
    this.el = document.createElement("div");
    this.el.className = "chart";
    this.el.innerHTML = `<div class="chart-title"></div><canvas></canvas><div class="chart-legend"></div>`;
    this.el.querySelector(".chart-title").textContent = title;
    container.appendChild(this.el);
    this.canvas = this.el.querySelector("canvas");
    this.canvas.style.height = height + "px";
    this.xLabel = xLabel;
    this.series = [];
    this.hoverX = null;
    this.canvas.addEventListener("mousemove", (e) => { this.hoverX = e.offsetX; this.draw(); });
    this.canvas.addEventListener("mouseleave", () => { this.hoverX = null; this.draw(); });
    new ResizeObserver(() => this.draw()).observe(this.canvas);
  }

  /** Draw a dashed vertical cursor at x (null hides it). */
  setCursor(x) { this.cursorX = x; this.draw(); }

  setSeries(series, xLabel) {
    this.series = series;
    if (xLabel) this.xLabel = xLabel;
    this.el.querySelector(".chart-legend").innerHTML = series.map((s, i) => (s.label
      ? `<span><i style="background:${s.color || PALETTE[i % PALETTE.length]}"></i>${escapeHtml(s.label)}</span>` : "")).join("");
    this.draw();
  }

  bounds() {
    let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
    for (const s of this.series) {
      for (let i = 0; i < s.x.length; i++) {
        x0 = Math.min(x0, s.x[i]); x1 = Math.max(x1, s.x[i]);
        y0 = Math.min(y0, s.lo ? s.lo[i] : s.y[i]); y1 = Math.max(y1, s.hi ? s.hi[i] : s.y[i]);
      }
    }
    const pad = (y1 - y0) * 0.05 || 1;
    return [x0, x1 === x0 ? x0 + 1 : x1, y0 - pad, y1 + pad];
  }

  draw() {
    const c = this.canvas, dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth, h = c.clientHeight;
    if (!w || !h) return;
    c.width = w * dpr; c.height = h * dpr;
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const m = { l: 52, r: 12, t: 8, b: 30 };
    const pw = w - m.l - m.r, ph = h - m.t - m.b;
    const has = this.series.some((s) => s.x.length);
    g.font = "11px system-ui, sans-serif";
    if (!has) { g.fillStyle = "#94a3b8"; g.fillText("no data yet", m.l + pw / 2 - 30, m.t + ph / 2); return; }
    const [x0, x1, y0, y1] = this.bounds();
    const X = (v) => m.l + ((v - x0) / (x1 - x0)) * pw, Y = (v) => m.t + ph - ((v - y0) / (y1 - y0)) * ph;
    g.strokeStyle = "#e2e8f0"; g.fillStyle = "#64748b"; g.lineWidth = 1;
    for (const t of niceTicks(y0, y1, 5)) {
      g.beginPath(); g.moveTo(m.l, Y(t)); g.lineTo(m.l + pw, Y(t)); g.stroke();
      g.fillText(fmt(t), 4, Y(t) + 4);
    }
    for (const t of niceTicks(x0, x1, Math.max(2, Math.floor(pw / 90)))) {
      const label = fmt(t);
      g.fillText(label, Math.min(X(t) - 10, w - m.r - g.measureText(label).width), h - 14);
    }
    g.fillText(this.xLabel, m.l + pw - g.measureText(this.xLabel).width, h - 2);
    g.save(); g.beginPath(); g.rect(m.l, m.t, pw, ph); g.clip();
    this.series.forEach((s, i) => {
      const color = s.color || PALETTE[i % PALETTE.length];
      if (s.lo && s.hi && s.x.length) {
        g.globalAlpha = s.bandAlpha ?? 0.15; g.fillStyle = color; g.beginPath();
        s.x.forEach((x, j) => (j ? g.lineTo(X(x), Y(s.hi[j])) : g.moveTo(X(x), Y(s.hi[j]))));
        for (let j = s.x.length - 1; j >= 0; j--) g.lineTo(X(s.x[j]), Y(s.lo[j]));
        g.closePath(); g.fill();
      }
      g.globalAlpha = s.alpha ?? 1; g.strokeStyle = color; g.lineWidth = s.width ?? 1.6; g.beginPath();
      s.x.forEach((x, j) => (j ? g.lineTo(X(x), Y(s.y[j])) : g.moveTo(X(x), Y(s.y[j]))));
      g.stroke();
    });
    g.restore(); g.globalAlpha = 1;
    if (this.cursorX !== undefined && this.cursorX !== null) {
      g.strokeStyle = "#0f172a"; g.setLineDash([4, 3]); g.beginPath();
      g.moveTo(X(this.cursorX), m.t); g.lineTo(X(this.cursorX), m.t + ph); g.stroke(); g.setLineDash([]);
    }
    if (this.hoverX !== null && this.hoverX > m.l) {
      const xv = x0 + ((this.hoverX - m.l) / pw) * (x1 - x0);
      g.strokeStyle = "#94a3b8"; g.beginPath(); g.moveTo(this.hoverX, m.t); g.lineTo(this.hoverX, m.t + ph); g.stroke();
      const lines = [`${this.xLabel} ${fmt(xv)}`];
      this.series.forEach((s) => { if (s.label && s.x.length) lines.push(`${s.label}: ${fmt(s.y[nearest(s.x, xv)])}`); });
      const bw = Math.max(...lines.map((l) => g.measureText(l).width)) + 10, bx = Math.min(this.hoverX + 8, w - bw - 2);
      g.fillStyle = "rgba(255,255,255,0.92)"; g.fillRect(bx, m.t, bw, lines.length * 14 + 6);
      g.fillStyle = "#0f172a"; lines.forEach((l, k) => g.fillText(l, bx + 5, m.t + 14 + k * 14));
    }
  }
}

function nearest(xs, v) {
  let lo = 0, hi = xs.length - 1;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (xs[mid] < v) lo = mid + 1; else hi = mid; }
  return lo > 0 && Math.abs(xs[lo - 1] - v) < Math.abs(xs[lo] - v) ? lo - 1 : lo;
}

export function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
}
