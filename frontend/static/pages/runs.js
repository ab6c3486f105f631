// Runs table: status, progress, algorithm, task, seed, best success; server-side filter, sort, paging.
import { api } from "../api.js";
import { badge, escapeHtml, every, h, pct, progress, when } from "./util.js";

const COLUMNS = [["id", "#"], ["name", "Name"], ["status", "Status"], ["progress", "Progress"],
  ["algorithm", "Algorithm"], ["task", "Task"], ["seed", "Seed"], ["best_success", "Best success"],
  ["created_at", "Created"]];

export function runsPage() {
  return (view) => {
    const state = { sort: "-id", status: "", algorithm: "", task: "", q: "", offset: 0, limit: 50 };
    const selected = new Set();
    const root = h(`<div>
      <h1>Runs</h1>
      <div class="toolbar">
        <select name="status"><option value="">any status</option>${["queued", "running", "succeeded", "failed", "cancelled"].map((s) => `<option>${s}</option>`).join("")}</select>
        <select name="algorithm"><option value="">any algorithm</option>${["bc", "sac", "bc-sac", "cl-sac", "awac", "ppo", "probe"].map((s) => `<option>${s}</option>`).join("")}</select>
        <select name="task"><option value="">any task</option><option>bottle</option><option>ball</option><option>drill</option></select>
        <input name="q" placeholder="name contains…">
        <button id="compare" disabled>Compare selected</button>
        <a href="#/new"><button class="primary">Start training</button></a>
        <span class="muted" id="count"></span>
      </div>
      <table><thead><tr><th></th>${COLUMNS.map(([k, l]) => `<th class="sortable" data-sort="${k}">${l}</th>`).join("")}</tr></thead>
      <tbody></tbody></table>
      <div class="toolbar" style="margin-top:8px"><button id="prev">‹ Prev</button><button id="next">Next ›</button></div>
    </div>`);
    view.appendChild(root);
    const tbody = root.querySelector("tbody");
    root.querySelectorAll(".toolbar select, .toolbar input").forEach((el) =>
      el.addEventListener("input", () => { state[el.name] = el.value; state.offset = 0; load(); }));
    root.querySelectorAll("th.sortable").forEach((th) => th.addEventListener("click", () => {
      const key = th.dataset.sort;
      state.sort = state.sort === `-${key}` ? key : `-${key}`;
      load();
    }));
    root.querySelector("#prev").addEventListener("click", () => { state.offset = Math.max(0, state.offset - state.limit); load(); });
    root.querySelector("#next").addEventListener("click", () => { state.offset += state.limit; load(); });
    root.querySelector("#compare").addEventListener("click", () => { location.hash = `#/compare?ids=${[...selected].join(",")}`; });

    async function load() {
      const page = await api("/runs", { query: { ...state } });
      root.querySelector("#count").textContent = `${page.count} runs`;
      root.querySelectorAll("th.sortable").forEach((th) => {
        th.classList.toggle("sorted-asc", state.sort === th.dataset.sort);
        th.classList.toggle("sorted-desc", state.sort === `-${th.dataset.sort}`);
      });
      tbody.innerHTML = page.data.map((r) => `<tr class="clickable" data-id="${r.id}">
        <td><input type="checkbox" data-select="${r.id}" ${selected.has(r.id) ? "checked" : ""}></td>
        <td>${r.id}</td><td>${escapeHtml(r.name)}</td><td>${badge(r.status)}</td><td>${progress(r.progress)}</td>
        <td>${escapeHtml(r.algorithm)}</td><td>${escapeHtml(r.task)}</td><td>${r.seed}</td><td>${pct(r.best_success)}</td>
        <td class="muted">${when(r.created_at)}</td></tr>`).join("") || `<tr><td colspan="10" class="muted">No runs match.</td></tr>`;
      root.querySelector("#prev").disabled = state.offset === 0;
      root.querySelector("#next").disabled = state.offset + state.limit >= page.count;
    }
    tbody.addEventListener("click", (e) => {
      const box = e.target.closest("[data-select]");
      if (box) {
        const id = +box.dataset.select;
        box.checked ? selected.add(id) : selected.delete(id);
        root.querySelector("#compare").disabled = selected.size < 2;
        return;
      }
      const row = e.target.closest("tr[data-id]");
      if (row) location.hash = `#/runs/${row.dataset.id}`;
    });
    return every(3000, load);
  };
}
