// Small DOM helpers shared by the pages.
import { escapeHtml, fmt } from "../chart.js";

export { escapeHtml, fmt };

export function h(html) {
  const t = document.createElement("template");
  t.innerHTML = html.trim();
  return t.content.firstElementChild;
}

export const badge = (s) => `<span class="badge ${escapeHtml(s)}">${escapeHtml(s)}</span>`;
export const pct = (v) => (v === null || v === undefined ? "–" : `${(100 * v).toFixed(0)}%`);
export const progress = (p) => `<span class="progress"><i style="width:${(100 * p).toFixed(1)}%"></i></span> ${(100 * p).toFixed(0)}%`;
export const when = (iso) => (iso ? new Date(iso).toLocaleString() : "–");

/** Call `fn` now and every `ms` while the page is shown; returns a stop function. */
export function every(ms, fn) {
  let stopped = false, timer = null;
  const tick = async () => {
    try { await fn(); } catch (err) { console.warn(err); }
    if (!stopped) timer = setTimeout(tick, ms);
  };
  tick();
  return () => { stopped = true; clearTimeout(timer); };
}

/** Show 422 field messages next to inputs named after the field (loc [..., name]). */
export function showFieldErrors(form, err) {
  form.querySelectorAll(".field-error").forEach((e) => (e.textContent = ""));
  form.querySelectorAll(".invalid").forEach((e) => e.classList.remove("invalid"));
  let shown = false;
  for (const f of err.fields || []) {
    const name = f.loc.filter((p) => typeof p === "string" && p !== "body")[0];
    const box = name && form.querySelector(`[data-error-for="${name}"]`);
    if (box) {
      box.textContent = f.message;
      form.querySelector(`[name="${name}"]`)?.classList.add("invalid");
      shown = true;
    }
  }
  const general = form.querySelector("[data-error-for=_form]");
  if (general) general.textContent = shown ? "" : err.message;
}

/** Query parameters after `?` in the location hash. */
export function hashParams() {
  return new URLSearchParams(location.hash.split("?")[1] || "");
}
