// Start-training form: job spec with server-side validation messages next to each field.
import { api } from "../api.js";
import { escapeHtml, h, showFieldErrors } from "./util.js";

const ALGORITHMS = ["cl-sac", "bc-sac", "sac", "bc", "awac", "ppo"];

export function newRunPage() {
  return async (view) => {
    const datasets = (await api("/datasets", { query: { limit: 500 } })).data;
    const field = (label, name, input) => `<label for="f-${name}">${label}</label><div>${input}<div class="field-error" data-error-for="${name}"></div></div>`;
    const form = h(`<form class="card" novalidate>
      <h1>Start training</h1>
      <div class="form">
        ${field("Kind", "kind", `<select id="f-kind" name="kind"><option value="train">train</option><option value="probe">probe (pipeline check, no learning)</option></select>`)}
        ${field("Algorithm", "algorithm", `<select id="f-algorithm" name="algorithm">${ALGORITHMS.map((a) => `<option>${a}</option>`).join("")}</select>`)}
        ${field("Task", "task", `<select id="f-task" name="task"><option>bottle</option><option>ball</option><option>drill</option></select>`)}
        ${field("Dataset", "dataset", `<select id="f-dataset" name="dataset"><option value="">(none)</option>${datasets.map((d) => `<option>${escapeHtml(d.name)}</option>`).join("")}</select>`)}
        ${field("Seeds", "seeds", `<input id="f-seeds" name="seeds" value="0" placeholder="0, 1, 2">`)}
        ${field("Preset", "preset", `<select id="f-preset" name="preset"><option>fast</option><option>paper</option></select>`)}
        ${field("Budget (steps)", "budget_steps", `<input id="f-budget" name="budget_steps" type="number" placeholder="preset default">`)}
        ${field("Overrides (JSON)", "overrides", `<textarea id="f-overrides" name="overrides" rows="4">{}</textarea>`)}
        ${field("Name", "name", `<input id="f-name" name="name" placeholder="optional">`)}
        <span></span><div><button class="primary" type="submit">Start</button> <span class="error" data-error-for="_form"></span></div>
      </div></form>`);
    view.appendChild(form);
    form.addEventListener("submit", async (e) => {
      e.preventDefault();
      const v = Object.fromEntries(new FormData(form));
      const local = [];
      const seeds = v.seeds.split(/[\s,]+/).filter(Boolean).map(Number);
      if (!seeds.length || seeds.some((s) => !Number.isInteger(s) || s < 0)) local.push({ loc: ["body", "seeds"], message: "Seeds must be non-negative integers, e.g. 0, 1, 2." });
      let overrides = {};
      try { overrides = JSON.parse(v.overrides || "{}"); } catch { local.push({ loc: ["body", "overrides"], message: "Overrides must be a JSON object." }); }
      if (local.length) return showFieldErrors(form, { fields: local, message: "" });
      const spec = { kind: v.kind, algorithm: v.kind === "probe" ? "probe" : v.algorithm, task: v.task, seeds, preset: v.preset, overrides };
      if (v.dataset) spec.dataset = v.dataset;
      if (v.budget_steps) spec.budget_steps = +v.budget_steps;
      if (v.name) spec.name = v.name;
      try {
        const created = await api("/runs", { method: "POST", body: spec });
        location.hash = created.count === 1 ? `#/runs/${created.data[0].id}` : `#/compare?ids=${created.data.map((r) => r.id).join(",")}`;
      } catch (err) {
        showFieldErrors(form, err);
      }
    });
  };
}
