// Robots: register an endpoint, deploy a policy, run evaluation episodes, roll back; live status and success rate.
import { api } from "../api.js";
import { badge, escapeHtml, every, h, pct, showFieldErrors, when } from "./util.js";

export function robotsPage() {
  return async (view) => {
    const policies = (await api("/policies", { query: { limit: 200 } })).data;
    const field = (label, name, input) => `<label>${label}</label><div>${input}<div class="field-error" data-error-for="${name}"></div></div>`;
    const root = h(`<div>
      <h1>Robots</h1>
      <div id="robots"></div>
      <form class="card" id="register" novalidate><h2 style="margin-top:0">Register a robot endpoint</h2><div class="form">
        ${field("Name", "name", `<input name="name" placeholder="arm-1">`)}
        ${field("URL", "url", `<input name="url" placeholder="ws://robot-host:8766/v1/robot" size="40">`)}
        ${field("Token", "token", `<input name="token" type="password" autocomplete="off">`)}
        ${field("Task", "task", `<select name="task"><option value="">(any)</option><option>bottle</option><option>ball</option><option>drill</option></select>`)}
        <span></span><div><button class="primary">Register</button> <span class="error" data-error-for="_form"></span></div></div></form>
    </div>`);
    view.appendChild(root);
    const form = root.querySelector("#register");
    form.addEventListener("submit", async (e) => {
      e.preventDefault();
      const v = Object.fromEntries(new FormData(form));
      if (!v.task) delete v.task;
      try { await api("/robots", { method: "POST", body: v }); form.reset(); showFieldErrors(form, { fields: [] }); load(); }
      catch (err) { showFieldErrors(form, err); }
    });
    const box = root.querySelector("#robots");
    const policyOptions = policies.map((p) => `<option value="${p.id}">#${p.id} ${escapeHtml(p.name || p.algorithm)} (${escapeHtml(p.algorithm)}/${escapeHtml(p.task)}, ${p.sha256.slice(0, 8)})</option>`).join("");
    const rendered = new Map();

    async function load() {
      const robots = (await api("/robots", { query: { limit: 200 } })).data;
      if (!robots.length) { box.innerHTML = `<p class="muted">No robots registered yet.</p>`; return; }
      box.querySelector("p.muted")?.remove();
      for (const robot of robots) {
        let card = rendered.get(robot.id);
        if (!card) {
          card = h(`<div class="card" data-robot="${robot.id}"><div class="toolbar"><h2 style="margin:0">${escapeHtml(robot.name)}</h2>
            <span class="muted">${escapeHtml(robot.url)}</span><span data-status></span><button data-health>Check health</button><span data-health-out class="muted"></span></div>
            <div class="stats" data-current></div>
            <div class="toolbar" style="margin-top:10px"><select data-policy>${policyOptions || "<option disabled>no policies yet</option>"}</select>
              <label>eval episodes <input type="number" data-episodes value="10" min="0" max="1000" style="width:70px"></label>
              <button class="primary" data-deploy>Deploy</button><button data-evaluate>Run episodes</button><button data-rollback>Roll back</button><span class="error" data-error></span></div>
            <table data-history></table></div>`);
          box.appendChild(card);
          rendered.set(robot.id, card);
          card.querySelector("[data-deploy]").addEventListener("click", () => act(card, `/robots/${robot.id}/deployments`,
            { policy_id: +card.querySelector("[data-policy]").value, eval_episodes: +card.querySelector("[data-episodes]").value }));
          card.querySelector("[data-rollback]").addEventListener("click", () => act(card, `/robots/${robot.id}/rollback`));
          card.querySelector("[data-evaluate]").addEventListener("click", () => {
            const id = card.dataset.current;
            if (!id) { card.querySelector("[data-error]").textContent = "Nothing deployed."; return; }
            act(card, `/deployments/${id}/episodes`, { n: Math.max(1, +card.querySelector("[data-episodes]").value) });
          });
          card.querySelector("[data-health]").addEventListener("click", async () => {
            const out = await api(`/robots/${robot.id}/health`);
            card.querySelector("[data-health-out]").textContent = out.ok ? `ok: ${JSON.stringify(out.detail)}` : out.error;
            load();
          });
        }
        card.querySelector("[data-status]").innerHTML = badge(robot.status);
        const c = robot.current;
        card.dataset.current = c ? c.id : "";
        card.querySelector("[data-current]").innerHTML = c ? [["Deployed policy", `#${c.policy_id}`], ["Deployment", `#${c.id} ${badge(c.status)}`],
          ["Eval episodes", c.episodes], ["Success rate", pct(c.success_rate)], ["Since", when(c.created_at)]]
          .map(([k, v]) => `<div class="stat"><span>${k}</span><b>${v}</b></div>`).join("") : `<span class="muted">Nothing deployed.</span>`;
        const history = (await api(`/robots/${robot.id}/deployments`, { query: { limit: 5 } })).data;
        card.querySelector("[data-history]").innerHTML = `<tr><th>deployment</th><th>policy</th><th>status</th><th>episodes</th><th>success</th><th>error</th><th>updated</th></tr>` +
          history.map((d) => `<tr data-deployment="${d.id}"><td>#${d.id}</td><td>#${d.policy_id}</td><td>${badge(d.status)}</td><td>${d.episodes}</td>
            <td>${pct(d.success_rate)}</td><td class="error">${escapeHtml(d.error || "")}</td><td class="muted">${when(d.updated_at)}</td></tr>`).join("");
      }
    }
    async function act(card, path, body) {
      card.querySelector("[data-error]").textContent = "";
      try { await api(path, { method: "POST", body }); } catch (err) { card.querySelector("[data-error]").textContent = err.message; }
      load();
    }
    return every(2000, load);
  };
}
