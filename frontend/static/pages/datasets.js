// Datasets and episodes: list, filter, label or discard, export; the episode player plots state and action.
import { api, token } from "../api.js";
import { LineChart, PALETTE } from "../chart.js";
import { badge, escapeHtml, every, fmt, h, hashParams, when } from "./util.js";

export function datasetsPage() {
  return async (view) => {
    const datasetId = hashParams().get("id");
    const datasets = (await api("/datasets", { query: { limit: 500 } })).data;
    const root = h(`<div>
      <h1>Datasets</h1>
      <table><tr><th>name</th><th>task</th><th>episodes</th><th>steps</th><th>labels</th><th>export</th></tr>
      ${datasets.map((d) => `<tr class="clickable" data-id="${d.id}"><td><b>${escapeHtml(d.name)}</b></td><td>${escapeHtml(d.task || "–")}</td>
        <td>${d.episodes}</td><td>${fmt(d.steps)}</td><td>${Object.entries(d.labels).map(([l, n]) => `${badge(l)} ${n}`).join(" ")}</td>
        <td><a href="/api/v1/datasets/${d.id}/export?format=lerobot&token=${encodeURIComponent(token())}">LeRobot v3</a> ·
            <a href="/api/v1/datasets/${d.id}/export?format=robomimic&token=${encodeURIComponent(token())}">robomimic</a></td></tr>`).join("")
        || `<tr><td colspan="6" class="muted">No datasets yet: record demonstrations through the gateway.</td></tr>`}</table>
      <div id="episodes"></div></div>`);
    view.appendChild(root);
    root.querySelectorAll("tr[data-id]").forEach((tr) => tr.addEventListener("click", (e) => {
      if (!e.target.closest("a")) location.hash = `#/datasets?id=${tr.dataset.id}`;
    }));
    if (!datasetId) return null;
    const box = root.querySelector("#episodes");
    box.appendChild(h(`<div><h2>Episodes of ${escapeHtml(datasets.find((d) => d.id === +datasetId)?.name || datasetId)}</h2>
      <div class="toolbar"><select name="label"><option value="">any label</option>${["success", "failure", "unlabelled", "discard"].map((l) => `<option>${l}</option>`).join("")}</select>
      <select name="status"><option value="">any status</option><option>complete</option><option>recording</option><option>aborted</option></select></div>
      <table><thead><tr><th>#</th><th>status</th><th>label</th><th>steps</th><th>sim success</th><th>operator</th><th>recorded</th><th>notes</th><th></th></tr></thead><tbody></tbody></table></div>`));
    const filters = { label: "", status: "" };
    box.querySelectorAll("select").forEach((s) => s.addEventListener("input", () => { filters[s.name] = s.value; load(); }));
    async function load() {
      const page = await api("/episodes", { query: { dataset_id: datasetId, limit: 200, ...filters } });
      box.querySelector("tbody").innerHTML = page.data.map((e) => `<tr data-id="${e.id}"><td><a href="#/episodes/${e.id}">${e.id}</a></td>
        <td>${badge(e.status)}</td><td>${badge(e.label)}</td><td>${e.num_steps}</td><td>${e.sim_success === null ? "–" : e.sim_success ? "yes" : "no"}</td>
        <td>${escapeHtml(e.operator)}</td><td class="muted">${when(e.started_at)}</td><td>${escapeHtml(e.notes)}</td>
        <td><button data-label="success">✓ success</button> <button data-label="failure">✗ failure</button> <button class="danger" data-label="discard">discard</button></td></tr>`).join("");
    }
    box.querySelector("tbody").addEventListener("click", async (e) => {
      const button = e.target.closest("button[data-label]");
      if (!button) return;
      await api(`/episodes/${button.closest("tr").dataset.id}`, { method: "PATCH", body: { label: button.dataset.label } });
      load();
    });
    return every(5000, load);
  };
}

export function episodePage(episodeId) {
  return async (view) => {
    const [episode, steps] = await Promise.all([api(`/episodes/${episodeId}`), api(`/episodes/${episodeId}/steps`)]);
    const arr = (name) => steps.arrays[name]?.data || [];
    const t = arr("timestamp").length ? arr("timestamp") : arr("action").map((_, i) => i);
    const root = h(`<div>
      <div class="toolbar"><h1 style="margin:0">Episode #${episode.id}</h1>${badge(episode.label)} ${badge(episode.status)}
        <a href="#/datasets?id=${episode.dataset_id}">back to dataset</a></div>
      <div class="card toolbar"><button id="play">▶ Play</button><input type="range" id="scrub" min="0" max="${Math.max(0, t.length - 1)}" value="0" style="flex:1">
        <span id="at" class="muted"></span></div>
      <div class="grid" id="charts"></div></div>`);
    view.appendChild(root);
    const box = root.querySelector("#charts");
    const plot = (title, name, labels) => {
      const rows = arr(name);
      if (!rows.length) return null;
      const dims = Array.isArray(rows[0]) ? rows[0].length : 1;
      const chart = new LineChart(box, { title, xLabel: "seconds" });
      chart.setSeries(Array.from({ length: dims }, (_, d) => ({ x: t, y: rows.map((r) => (Array.isArray(r) ? r[d] : +r)),
        label: labels ? labels[d] : dims > 1 ? `${d}` : name, color: PALETTE[d % PALETTE.length], width: 1.2 })));
      return chart;
    };
    const charts = [plot("action (arm joints 0-5, closure, opposition)", "action", ["j0", "j1", "j2", "j3", "j4", "j5", "closure", "opposition"]),
      plot("observation.state", "observation.state"), plot("next.reward", "next.reward"),
      ...Object.keys(steps.arrays).filter((k) => k.startsWith("reward.")).map((k) => plot(k, k))].filter(Boolean);
    const scrub = root.querySelector("#scrub");
    const show = () => {
      const i = +scrub.value;
      charts.forEach((c) => c.setCursor(t[i]));
      root.querySelector("#at").textContent = `step ${i} / ${t.length} · t = ${fmt(t[i])} s`;
    };
    scrub.addEventListener("input", show);
    let timer = null;
    root.querySelector("#play").addEventListener("click", (e) => {
      if (timer) { clearInterval(timer); timer = null; e.target.textContent = "▶ Play"; return; }
      e.target.textContent = "❚❚ Pause";
      timer = setInterval(() => { scrub.value = (+scrub.value + 1) % t.length; show(); }, 50);
    });
    show();
    return () => clearInterval(timer);
  };
}
