// Compare: overlay runs on one metric, or group by algorithm with the mean and a band over seeds;
// and the task x algorithm success-rate table (the paper's Table IV).
import { api } from "../api.js";
import { LineChart, PALETTE, smooth } from "../chart.js";
import { escapeHtml, h, hashParams, pct } from "./util.js";

function interp(xs, ys, x) {
  if (x <= xs[0]) return ys[0];
  if (x >= xs[xs.length - 1]) return ys[ys.length - 1];
  let lo = 0, hi = xs.length - 1;
  while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (xs[mid] <= x) lo = mid; else hi = mid; }
  const t = (x - xs[lo]) / (xs[hi] - xs[lo] || 1);
  return ys[lo] + t * (ys[hi] - ys[lo]);
}

/** Mean and mean +- std of several (x, y) curves on a shared grid over their common x range. */
export function aggregate(curves, points = 200) {
  const x0 = Math.max(...curves.map((c) => c.x[0])), x1 = Math.min(...curves.map((c) => c.x[c.x.length - 1]));
  if (!(x1 > x0)) return null;
  const x = Array.from({ length: points }, (_, i) => x0 + ((x1 - x0) * i) / (points - 1));
  const mean = [], lo = [], hi = [];
  for (const xv of x) {
    const ys = curves.map((c) => interp(c.x, c.y, xv));
    const m = ys.reduce((a, b) => a + b, 0) / ys.length;
    const sd = Math.sqrt(ys.reduce((a, b) => a + (b - m) ** 2, 0) / ys.length);
    mean.push(m); lo.push(m - sd); hi.push(m + sd);
  }
  return { x, y: mean, lo, hi };
}

export function comparePage() {
  return async (view) => {
    const ids = (hashParams().get("ids") || "").split(",").filter(Boolean).map(Number);
    const recent = (await api("/runs", { query: { limit: 100, sort: "-id" } })).data;
    const root = h(`<div>
      <h1>Compare runs</h1>
      <div class="card"><div class="toolbar">
        <label>Metric <select id="key"></select></label>
        <label><input type="checkbox" id="group"> group by algorithm (mean ± std over seeds)</label>
        <label>Smoothing <input type="range" id="smooth" min="0" max="0.99" step="0.01" value="0.6"></label>
      </div>
      <div id="chart"></div>
      <details ${ids.length ? "" : "open"}><summary>Runs (${ids.length} selected)</summary>
        <div id="picker" style="columns: 3; margin-top: 8px">${recent.map((r) => `<label style="display:block"><input type="checkbox" value="${r.id}" ${ids.includes(r.id) ? "checked" : ""}>
          #${r.id} ${escapeHtml(r.name)} <span class="muted">${escapeHtml(r.algorithm)}/${escapeHtml(r.task)} s${r.seed}</span></label>`).join("")}</div>
      </details></div>
      <h2>Success rate by task and algorithm</h2>
      <div class="card" id="table"></div>
    </div>`);
    view.appendChild(root);
    root.querySelector("#picker").addEventListener("change", () => {
      const chosen = [...root.querySelectorAll("#picker input:checked")].map((i) => i.value);
      location.hash = `#/compare?ids=${chosen.join(",")}`;
    });
    const chart = new LineChart(root.querySelector("#chart"), { title: "", height: 320 });
    const runs = await Promise.all(ids.map((id) => api(`/runs/${id}`)));
    const series = await Promise.all(ids.map((id) => api(`/runs/${id}/metrics`, { query: { max_points: 500 } })));
    const keys = [...new Set(series.flatMap((s) => s.data.map((d) => d.key)))].sort();
    const keySelect = root.querySelector("#key");
    keySelect.innerHTML = keys.map((k) => `<option ${k === "charts/episodic_return" ? "selected" : ""}>${escapeHtml(k)}</option>`).join("");

    function draw() {
      const key = keySelect.value, w = +root.querySelector("#smooth").value;
      chart.el.querySelector(".chart-title").textContent = key || "no metrics in the selected runs";
      const curves = runs.map((run, i) => {
        const s = series[i].data.find((d) => d.key === key);
        return s && s.step.length ? { run, x: s.step, y: smooth(s.value, w) } : null;
      }).filter(Boolean);
      if (!root.querySelector("#group").checked) {
        chart.setSeries(curves.map((c, i) => ({ x: c.x, y: c.y, label: `#${c.run.id} ${c.run.algorithm} s${c.run.seed}`, color: PALETTE[i % PALETTE.length] })));
        return;
      }
      const groups = new Map();
      curves.forEach((c) => groups.set(c.run.algorithm, [...(groups.get(c.run.algorithm) || []), c]));
      chart.setSeries([...groups].map(([algo, cs], i) => {
        const agg = aggregate(cs) || { x: cs[0].x, y: cs[0].y };
        return { ...agg, label: `${algo} (n=${cs.length})`, color: PALETTE[i % PALETTE.length], bandAlpha: 0.18 };
      }));
    }
    [keySelect, root.querySelector("#group"), root.querySelector("#smooth")].forEach((el) => el.addEventListener("input", draw));
    draw();

    const table = (await api("/evaluations/table", { query: { limit: 500 } })).data;
    const tasks = [...new Set(table.map((c) => c.task))], algos = [...new Set(table.map((c) => c.algorithm))];
    const cell = (t, a) => table.find((c) => c.task === t && c.algorithm === a);
    const shade = (m) => (m >= 0.7 ? "cell-good" : m >= 0.3 ? "cell-mid" : "cell-bad");
    root.querySelector("#table").innerHTML = table.length ? `<table><tr><th>task</th>${algos.map((a) => `<th>${escapeHtml(a)}</th>`).join("")}</tr>
      ${tasks.map((t) => `<tr><td><b>${escapeHtml(t)}</b></td>${algos.map((a) => { const c = cell(t, a);
        return c ? `<td class="${shade(c.mean)}">${pct(c.mean)} ± ${pct(c.std)} <span class="muted">(${c.runs} seeds)</span></td>` : "<td>–</td>"; }).join("")}</tr>`).join("")}
      </table>` : `<span class="muted">No evaluated runs yet.</span>`;
  };
}
