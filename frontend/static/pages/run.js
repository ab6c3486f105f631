// Run page: header, live learning curves (SSE-triggered refetch of the downsampled series), evaluations.
import { api, streamUrl } from "../api.js";
import { LineChart, smooth } from "../chart.js";
import { badge, escapeHtml, fmt, h, pct, progress, when } from "./util.js";

const GROUPS = ["charts/", "eval/", "losses/", "reward/"];
const order = (k) => { const i = GROUPS.findIndex((g) => k.startsWith(g)); return (i < 0 ? GROUPS.length : i) + k; };

/** Chart series of one metric: min/max envelope and raw line as a faint shadow, smoothed line on top. */
export function metricSeries(series, { weight, xAxis, color = "#2563eb", label }) {
  const x = xAxis === "wall_time" ? series.wall_time.map((t) => t - series.wall_time[0]) : series.step;
  return [
    { x, y: series.value, lo: series.min, hi: series.max, color, alpha: 0.22, width: 1, bandAlpha: 0.12 },
    { x, y: smooth(series.value, weight), color, label },
  ];
}

export function runPage(runId) {
  return async (view) => {
    const root = h(`<div>
      <div class="toolbar"><h1 style="margin:0" id="title"></h1><span id="status"></span>
        <button id="cancel" class="danger">Cancel</button><button id="retry">Retry</button>
        <a id="csv" class="muted" href="#">CSV</a></div>
      <div class="card stats" id="stats"></div>
      <div class="toolbar">
        <label>Smoothing <input type="range" id="smooth" min="0" max="0.99" step="0.01" value="0.6"></label>
        <span id="smooth-value" class="muted">0.60</span>
        <label>x-axis <select id="xaxis"><option value="step">step</option><option value="wall_time">wall time (s)</option></select></label>
        <span class="muted" id="points"></span>
      </div>
      <div class="grid" id="charts"></div>
      <h2>Evaluations</h2><div class="card" id="evals"></div>
      <h2>Config</h2><details class="card"><summary>resolved config</summary><pre id="config"></pre></details>
    </div>`);
    view.appendChild(root);
    const charts = new Map();
    let data = [], evals = [], lastPoints = -1, timer = null;
    const weight = () => +root.querySelector("#smooth").value;
    const xAxis = () => root.querySelector("#xaxis").value;

    function drawCharts() {
      const box = root.querySelector("#charts");
      const all = [...data].sort((a, b) => order(a.key).localeCompare(order(b.key)));
      for (const s of all) {
        if (!charts.has(s.key)) charts.set(s.key, new LineChart(box, { title: s.key }));
        charts.get(s.key).setSeries(metricSeries(s, { weight: weight(), xAxis: xAxis() }), xAxis() === "step" ? "step" : "seconds");
      }
      if (evals.length) {
        if (!charts.has("eval")) charts.set("eval", new LineChart(box, { title: "evaluation success rate (Wilson 95%)" }));
        charts.get("eval").setSeries([{ x: evals.map((e) => e.step), y: evals.map((e) => e.success_rate),
          lo: evals.map((e) => e.success_ci_low), hi: evals.map((e) => e.success_ci_high), label: "success", color: "#16a34a" }]);
      }
      if (!all.length && !evals.length) box.innerHTML = `<p class="muted">No metrics yet.</p>`;
      else box.querySelector("p.muted")?.remove();
    }

    async function loadMetrics() {
      const t0 = performance.now();
      const res = await api(`/runs/${runId}/metrics`, { query: { max_points: 1000 } });
      data = res.data;
      const total = data.reduce((n, s) => n + s.total, 0);
      root.querySelector("#points").textContent = `${fmt(total)} points, ${data.length} series, fetched in ${(performance.now() - t0).toFixed(0)} ms`;
      root.dataset.points = total;
      drawCharts();
    }

    async function loadEvals() {
      evals = (await api(`/runs/${runId}/evaluations`, { query: { limit: 500 } })).data;
      root.querySelector("#evals").innerHTML = evals.length ? `<table><tr><th>step</th><th>kind</th><th>n</th><th>success</th><th>95% CI</th><th>mean reward</th><th>converged</th></tr>
        ${evals.map((e) => `<tr><td>${e.step}</td><td>${e.kind}</td><td>${e.n_episodes}</td><td>${pct(e.success_rate)}</td>
        <td>${pct(e.success_ci_low)}–${pct(e.success_ci_high)}</td><td>${fmt(e.mean_reward)}</td><td>${e.converged ? `at ${fmt(e.convergence_step)}` : "no"}</td></tr>`).join("")}</table>`
        : `<span class="muted">No evaluation yet.</span>`;
    }

    function showRun(run) {
      root.querySelector("#title").textContent = `#${run.id} ${run.name}`;
      root.querySelector("#status").innerHTML = badge(run.status);
      const finished = ["succeeded", "failed", "cancelled"].includes(run.status);
      root.querySelector("#cancel").disabled = finished;
      root.querySelector("#retry").disabled = !["failed", "cancelled"].includes(run.status);
      const items = [["Progress", progress(run.progress)], ["Step", `${fmt(run.current_step)} / ${fmt(run.total_steps)}`],
        ["Algorithm", escapeHtml(run.algorithm)], ["Task", escapeHtml(run.task)], ["Seed", run.seed], ["Preset", escapeHtml(run.preset)],
        ["Best success", pct(run.best_success)], ["Worker", escapeHtml(run.worker || "–")], ["Started", when(run.started_at)],
        ["Message", escapeHtml(run.error ? run.error.split("\n")[0] : run.progress_message)]];
      root.querySelector("#stats").innerHTML = items.map(([k, v]) => `<div class="stat"><span>${k}</span><b>${v}</b></div>`).join("");
    }

    const run = await api(`/runs/${runId}`);
    showRun(run);
    root.querySelector("#config").textContent = JSON.stringify(run.config, null, 2);
    root.querySelector("#csv").href = `/api/v1/runs/${runId}/metrics.csv?token=${encodeURIComponent(localStorage.getItem("dexlab.token") || "")}`;
    await Promise.all([loadMetrics(), loadEvals()]);
    root.querySelector("#smooth").addEventListener("input", (e) => {
      root.querySelector("#smooth-value").textContent = (+e.target.value).toFixed(2);
      drawCharts();
    });
    root.querySelector("#xaxis").addEventListener("change", drawCharts);
    root.querySelector("#cancel").addEventListener("click", async () => showRun(await api(`/runs/${runId}/cancel`, { method: "POST" })));
    root.querySelector("#retry").addEventListener("click", async () => {
      const next = await api(`/runs/${runId}/retry`, { method: "POST" });
      location.hash = `#/runs/${next.id}`;
    });

    const source = new EventSource(streamUrl(`/runs/${runId}/stream`));
    source.addEventListener("run", async (e) => {
      const snap = JSON.parse(e.data);
      showRun({ ...run, ...snap, best_success: run.best_success });
      if (snap.points !== lastPoints && !timer) {
        lastPoints = snap.points;
        timer = setTimeout(async () => { timer = null; await loadMetrics(); await loadEvals(); }, 300);
      }
    });
    source.addEventListener("end", async () => {
      source.close();
      showRun({ ...(await api(`/runs/${runId}`)) });
      await loadMetrics(); await loadEvals();
    });
    return () => { source.close(); clearTimeout(timer); };
  };
}
