// Headset: a short-lived link (and QR code) that opens the WebXR teleop page on a Quest or Vision Pro.
import { api } from "../api.js";
import { escapeHtml, h, when } from "./util.js";

export function headsetPage() {
  return async (view) => {
    const local = ["localhost", "127.0.0.1", "[::1]"].includes(location.hostname);
    const root = h(`<div>
      <h1>Record from a headset</h1>
      <div class="card"><p>The teleop page streams both hands from the headset's browser (WebXR hand tracking) to the
        gateway. Open it on the headset with a link below (its token is write-scope and expires), or go to
        <a href="/teleop">/teleop</a> and paste a token. WebXR needs https: see <code>docs/headsets.md</code>.</p>
      <form class="form" id="link-form">
        <label for="base_url">address the headset uses</label>
        <input id="base_url" name="base_url" value="${escapeHtml(location.origin)}" required>
        <label for="ttl">valid for</label>
        <select id="ttl" name="ttl"><option value="30">30 minutes</option><option value="120" selected>2 hours</option>
          <option value="480">8 hours</option></select>
        <span></span><div><button class="primary" type="submit">Create link</button>
          <p class="field-error" data-error-for="_form"></p></div>
      </form>
      ${local ? `<p class="error">This dashboard is open at ${escapeHtml(location.hostname)}: a headset cannot reach that.
        Enter this computer's LAN address above (and start dexlab with DEXLAB_API_HOST=0.0.0.0).</p>` : ""}</div>
      <div id="link-out"></div></div>`);
    view.appendChild(root);
    root.querySelector("#link-form").addEventListener("submit", async (e) => {
      e.preventDefault();
      const form = e.target;
      try {
        const link = await api("/teleop/links", { method: "POST",
          body: { base_url: form.base_url.value.trim(), ttl_minutes: +form.ttl.value } });
        const out = root.querySelector("#link-out");
        out.innerHTML = "";
        out.appendChild(h(`<div class="card split"><div id="qr" aria-label="QR code of the teleop link">${link.qr_svg}</div>
          <div><p>Scan with the headset, or copy the link (valid until ${escapeHtml(when(link.expires_at))}):</p>
          <div class="toolbar"><input id="teleop-link" readonly style="flex:1" value="${escapeHtml(link.url)}">
          <button type="button" id="copy-link">Copy</button></div></div></div>`));
        out.querySelector("#copy-link").addEventListener("click", () => {
          const input = out.querySelector("#teleop-link");
          input.select();
          navigator.clipboard?.writeText(input.value).catch(() => document.execCommand("copy"));
        });
        form.querySelector("[data-error-for=_form]").textContent = "";
      } catch (err) {
        form.querySelector("[data-error-for=_form]").textContent = err.message;
      }
    });
    return null;
  };
}
