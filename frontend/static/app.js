// dexlab dashboard: hash router, token prompt, and the pages.
import { clearToken, setToken, token } from "./api.js";
import { runsPage } from "./pages/runs.js";
import { runPage } from "./pages/run.js";
import { newRunPage } from "./pages/new_run.js";
import { comparePage } from "./pages/compare.js";
import { datasetsPage, episodePage } from "./pages/datasets.js";
import { robotsPage } from "./pages/robots.js";
import { headsetPage } from "./pages/headset.js";

const routes = [
  [/^#\/runs\/(\d+)$/, (m) => runPage(+m[1]), "runs"],
  [/^#\/new$/, () => newRunPage(), "new"],
  [/^#\/compare(\?.*)?$/, () => comparePage(), "compare"],
  [/^#\/datasets(\?.*)?$/, () => datasetsPage(), "datasets"],
  [/^#\/episodes\/(\d+)$/, (m) => episodePage(+m[1]), "datasets"],
  [/^#\/robots$/, () => robotsPage(), "robots"],
  [/^#\/headset$/, () => headsetPage(), "headset"],
  [/^.*$/, () => runsPage(), "runs"],
];

let cleanup = null;

async function render() {
  if (cleanup) { cleanup(); cleanup = null; }
  if (!token()) { askToken(); return; }
  const view = document.getElementById("view");
  view.innerHTML = "";
  for (const [re, page, nav] of routes) {
    const m = location.hash.match(re);
    if (!m) continue;
    document.querySelectorAll("[data-nav]").forEach((a) => a.classList.toggle("active", a.dataset.nav === nav));
    try {
      cleanup = (await page(m)(view)) || null;
    } catch (err) {
      view.innerHTML = `<p class="error">${err.message}</p>`;
    }
    return;
  }
}

function askToken(message = "") {
  const dialog = document.getElementById("token-dialog");
  document.getElementById("token-error").textContent = message;
  if (!dialog.open) dialog.showModal();
}

document.getElementById("token-form").addEventListener("submit", () => {
  setToken(document.getElementById("token-input").value);
  render();
});
document.getElementById("logout").addEventListener("click", () => { clearToken(); askToken(); });
window.addEventListener("dexlab:unauthorized", () => askToken("That token was refused; paste a valid one."));
window.addEventListener("hashchange", render);
render();
