// dexlab teleop page: stream WebXR hands (webxr25, msgpack) to the gateway, with clutch, episodes and calibration.
import { baseToWorld, calibrationFromPalm, PinchDetector, readHand, UNTRACKED } from "./hands.js";
import { Hud } from "./hud.js";
import { GatewayLink, nowNs } from "./link.js";

const $ = (id) => document.getElementById(id);
const store = {
  get: (k) => localStorage.getItem(`dexlab.teleop.${k}`),
  set: (k, v) => localStorage.setItem(`dexlab.teleop.${k}`, v),
  drop: (k) => localStorage.removeItem(`dexlab.teleop.${k}`),
};

// --- state ------------------------------------------------------------------------------------------------
const ui = {
  link: null,
  episode: null,        // {started: ms} while an episode runs
  starting: false,
  lastSaved: null,      // the episode_saved just received (labels now relabel it)
  robot: null,          // latest robot_state
  calibration: null,    // {p, q} in use (world -> base)
  calibrating: false,
  interrupted: false,   // the link dropped during an episode (the gateway saved it as aborted)
  clutchWanted: false,
  clutchSent: false,
  seq: 0,
  sentTimes: [],
  xr: null,             // {session, space, hud, gl, layer}
  lastRight: null,      // latest right-hand joints (for calibration)
};

function deviceId() {
  let id = store.get("device");
  if (!id) { id = `webxr-${crypto.getRandomValues(new Uint32Array(2)).join("")}`.slice(0, 32); store.set("device", id); }
  return id;
}

function notice(text, kind = "") { const n = $("notice"); n.textContent = text; n.className = kind || "muted"; }

// --- setup form -------------------------------------------------------------------------------------------
function initForm() {
  const params = new URLSearchParams(location.hash.slice(1));
  if (params.get("token")) { // a link from the dashboard: keep the token, drop it from the address bar
    store.set("token", params.get("token"));
    history.replaceState(null, "", location.pathname + location.search);
  }
  const query = new URLSearchParams(location.search);
  const port = document.querySelector('meta[name="dexlab-gateway-port"]').content;
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  $("token").value = store.get("token") || localStorage.getItem("dexlab.token") || "";
  $("task").value = query.get("task") || store.get("task") || "bottle";
  $("dataset").value = query.get("dataset") || store.get("dataset") || "";
  $("gateway").value = query.get("gateway") || `${scheme}//${location.hostname}:${port}/v1/teleop`;
  loadDatasets();
}

async function loadDatasets() {
  const token = $("token").value.trim();
  if (!token) return;
  try {
    const r = await fetch("/api/v1/datasets?limit=200", { headers: { Authorization: `Bearer ${token}` } });
    if (!r.ok) return;
    $("datasets").innerHTML = (await r.json()).data.map((d) => `<option value="${d.name.replace(/"/g, "&quot;")}">`).join("");
  } catch { /* the list is a convenience only */ }
}

// --- gateway ----------------------------------------------------------------------------------------------
function connect(event) {
  event.preventDefault();
  if (ui.link) ui.link.close();
  const token = $("token").value.trim();
  store.set("token", token); store.set("task", $("task").value); store.set("dataset", $("dataset").value.trim());
  const link = new GatewayLink($("gateway").value.trim(), {
    device: deviceId(), joint_set: "webxr25", frame: "openxr", rate_hz: 60, token });
  ui.link = link;
  link.on("state", (state) => { if (link === ui.link) onLinkState(state); })
    .on("dropped", ({ wasOpen }) => {
      if (ui.episode && wasOpen) {
        ui.interrupted = true;
        notice("Connection lost during the episode: the gateway keeps what was recorded as an aborted episode " +
               "(in the dashboard, never used for training). Reconnecting…", "warn");
      }
      ui.episode = null; ui.starting = false; ui.clutchSent = false;
    })
    .on("welcome", () => {
      if (ui.calibration) link.send({ type: "calibrate", use_stored: true });
      if (link.sessions > 1) {
        notice(ui.interrupted ? "Reconnected. The interrupted episode was saved as aborted; start a new one." : "Reconnected.",
               ui.interrupted ? "warn" : "");
      }
      ui.interrupted = false;
    })
    .on("calibrated", (m) => { ui.calibration = m.transform; store.set("calibration", JSON.stringify(m.transform)); })
    .on("episode_started", (m) => {
      ui.episode = { started: performance.now() };
      ui.starting = false; ui.lastSaved = null; ui.clutchSent = false; ui.robot = null;
      notice(`Episode started (${m.task}, seed ${m.seed}). Pinch with your left hand to move the robot.`);
    })
    .on("robot_state", (m) => { ui.robot = m; })
    .on("episode_saved", (m) => {
      ui.lastSaved = m;
      notice(`Episode #${m.episode_id} saved: ${m.steps} steps, ${m.hand_frames} hand frames, ${m.status}, ${m.label}.`);
    })
    .on("labelled", (m) => { if (ui.lastSaved) ui.lastSaved.label = m.label; notice(`Episode #${m.episode_id} relabelled ${m.label}.`); })
    .on("error", onGatewayError);
  link.open();
}

function onLinkState({ state, detail }) {
  const el = $("s-link");
  el.textContent = state; el.className = state;
  if (state === "refused") notice(`The gateway refused this page: ${detail}. Check the token (write scope) and connect again.`, "error");
  else if (state === "reconnecting" && !ui.interrupted) notice(detail, "warn");
  $("disconnect").disabled = state === "closed" || state === "refused";
}

function onGatewayError(m) {
  ui.starting = false; // a start_episode is answered with episode_started or an error
  if (m.code === "no_calibration") {
    ui.calibration = null; store.drop("calibration");
    notice("The gateway has no stored calibration for this headset: calibrate again.", "warn");
  } else if (m.code === "episode_active" || m.code === "no_episode") {
    notice(`${m.code}: ${m.message}`, "warn");
  } else if (!["unauthorized", "hello_required", "unsupported_version"].includes(m.code)) {
    notice(`gateway error ${m.code}: ${m.message}`, "warn");
  }
}

const isOpen = () => ui.link && ui.link.state === "open";

// --- episode controls -------------------------------------------------------------------------------------
function startEpisode() {
  if (!isOpen() || ui.episode || ui.starting) return;
  ui.starting = true;
  ui.link.send({ type: "start_episode", dataset: $("dataset").value.trim(), task: $("task").value, notes: "webxr" });
}

function endEpisode(label) {
  if (!isOpen()) return;
  if (ui.episode) {
    if (label) ui.link.send({ type: "label", label });
    ui.link.send({ type: "end_episode" });
    ui.episode = null; ui.clutchSent = false;
    notice("Saving the episode…");
  } else if (label && ui.lastSaved) {
    ui.link.send({ type: "label", label });
  }
}

function startCalibration() {
  if (ui.episode) return;
  ui.calibrating = true;
  notice("Calibration: hold your right palm flat where the robot base is, fingers pointing the way the robot faces, " +
         "then pinch with your left hand (or press Confirm).");
}

function confirmCalibration() {
  if (!ui.calibrating || !isOpen()) return;
  if (!ui.lastRight) { notice("No right hand in view: hold it up and confirm again.", "warn"); return; }
  try {
    ui.link.send({ type: "calibrate", transform: calibrationFromPalm(ui.lastRight) });
    ui.calibrating = false;
    notice("Calibration sent: the robot base is where your palm was.");
  } catch (err) { notice(err.message, "warn"); }
}

function setClutch(engaged) { ui.clutchWanted = engaged; $("clutch").classList.toggle("engaged", engaged); }

function syncClutch() {
  if (ui.episode && ui.clutchWanted !== ui.clutchSent && ui.link.send({ type: "clutch", engaged: ui.clutchWanted })) {
    ui.clutchSent = ui.clutchWanted;
  }
}

// --- XR session -------------------------------------------------------------------------------------------
async function enterXR() {
  if (!navigator.xr) { notice("This browser has no WebXR: open the page in the headset's browser.", "error"); return; }
  const mode = (await navigator.xr.isSessionSupported("immersive-ar")) ? "immersive-ar" : "immersive-vr";
  const session = await navigator.xr.requestSession(mode, {
    requiredFeatures: ["hand-tracking"], optionalFeatures: ["local-floor", "dom-overlay"],
    domOverlay: { root: document.body } });
  const canvas = $("xr-canvas");
  const gl = canvas.getContext("webgl2", { xrCompatible: true, alpha: true }) || canvas.getContext("webgl", { xrCompatible: true });
  await gl.makeXRCompatible?.();
  const layer = new XRWebGLLayer(session, gl);
  session.updateRenderState({ baseLayer: layer });
  let space;
  try { space = await session.requestReferenceSpace("local-floor"); } catch { space = await session.requestReferenceSpace("local"); }
  const hud = new Hud(gl);
  ui.xr = { session, space, hud, gl, layer, mode, left: new PinchDetector(), drawn: 0 };
  space.addEventListener?.("reset", () => notice("The headset re-centred its world: calibrate again.", "warn"));
  session.addEventListener("end", () => { ui.xr = null; setClutch(false); syncClutch(); $("enter-xr").textContent = "Enter headset"; });
  $("enter-xr").textContent = "Exit headset";
  session.requestAnimationFrame(onXRFrame);
}

function onXRFrame(time, frame) {
  const xr = ui.xr;
  if (!xr || frame.session !== xr.session) return;
  xr.session.requestAnimationFrame(onXRFrame);
  const viewer = frame.getViewerPose(xr.space);
  const hands = {};
  for (const source of xr.session.inputSources) {
    if (!source.hand || (source.handedness !== "left" && source.handedness !== "right")) continue;
    const read = readHand(frame, source.hand, xr.space);
    if (read) hands[source.handedness] = { joints: read.joints };
  }
  ui.lastRight = hands.right ? hands.right.joints : null;
  const wasPinched = xr.left.closed;
  const leftPinch = xr.left.update(hands.left ? hands.left.joints : null);
  if (leftPinch && !wasPinched && ui.calibrating) confirmCalibration();
  else if (!ui.calibrating && leftPinch !== ui.clutchWanted && !xr.domClutch) setClutch(leftPinch);
  if (viewer && !xr.hud.model) xr.hud.placeInFront(viewer.transform);
  // The panel sits inside the reach: its buttons are dead while the clutch is engaged (the hand drives the robot).
  const pressed = ui.clutchWanted ? null : xr.hud.press(hands.right ? hands.right.joints[9].p : null);
  if (pressed === "episode") (ui.episode ? endEpisode(null) : startEpisode());
  else if (pressed) endEpisode(pressed);
  syncClutch();
  if (ui.episode) {
    // A lost right hand goes out untracked rather than left out: the robot holds at once, not after the heartbeat.
    const msg = { type: "hand_frame", seq: ++ui.seq, t_client_ns: nowNs(time),
      hands: hands.right ? hands : { ...hands, right: { joints: UNTRACKED } } };
    if (viewer) {
      const { position: p, orientation: q } = viewer.transform;
      msg.head = { p: new Float64Array([p.x, p.y, p.z]), q: new Float64Array([q.x, q.y, q.z, q.w]) };
    }
    if (ui.link.send(msg)) ui.sentTimes.push(time);
  }
  render(xr, frame, viewer, time);
}

function render(xr, frame, viewer, time) {
  const gl = xr.gl;
  gl.bindFramebuffer(gl.FRAMEBUFFER, xr.layer.framebuffer);
  if (xr.mode === "immersive-ar") gl.clearColor(0, 0, 0, 0); else gl.clearColor(0.08, 0.09, 0.12, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  if (!viewer) return;
  if (time - xr.drawn > 100) { // the panel texture is redrawn at 10 Hz
    xr.drawn = time;
    const s = status(), live = isOpen() && !ui.clutchWanted;
    xr.hud.draw([`link: ${s.link}   rtt ${s.rtt} ms   ${s.rate} fps`, `episode: ${s.episode}`, `robot: ${s.robot}`,
      `clutch: ${ui.clutchWanted ? "ENGAGED" : "released (pinch left)"}`, `calibration: ${s.cal}`, $("notice").textContent.slice(0, 44)],
    { episode: ui.episode ? "End" : "Start", success: "Success", failure: "Failure" },
    { episode: live, success: live && !!(ui.episode || ui.lastSaved), failure: live && !!(ui.episode || ui.lastSaved) });
  }
  xr.hud.marker = robotMarker();
  xr.hud.render(viewer.views, xr.layer);
}

/** Where the robot's palm is, in the headset world (through the inverse calibration). */
function robotMarker() {
  if (!ui.robot || !ui.calibration) return null;
  const p = baseToWorld(ui.calibration, ui.robot.ee.p);
  const hold = ui.robot.hold;
  return { p, color: ui.robot.events.success ? [0.2, 0.9, 0.3, 0.9] : hold ? [0.9, 0.6, 0.1, 0.9] : [0.2, 0.6, 1.0, 0.9] };
}

// --- status -----------------------------------------------------------------------------------------------
function status() {
  const now = performance.now();
  while (ui.sentTimes.length && ui.sentTimes[0] < now - 1000) ui.sentTimes.shift();
  const r = ui.robot;
  const robot = !ui.episode || !r ? "–" : [r.hold ? `holding (${r.hold})` : "engaged", r.events.contact ? "contact" : "",
    r.events.success ? "SUCCESS" : "", r.done ? "done" : ""].filter(Boolean).join(", ");
  const episode = ui.episode ? `recording ${((now - ui.episode.started) / 1000).toFixed(1)} s, step ${r ? r.step : 0}`
    : ui.lastSaved ? `#${ui.lastSaved.episode_id} ${ui.lastSaved.status} (${ui.lastSaved.label})` : ui.starting ? "starting…" : "–";
  return { link: ui.link ? ui.link.state : "offline", rtt: ui.link && ui.link.rttMs !== null ? ui.link.rttMs.toFixed(1) : "–",
    rate: !ui.xr ? "–" : `${ui.sentTimes.length}${ui.link?.skipped ? ` (${ui.link.skipped} skipped)` : ""}`,
    episode, robot,
    cal: ui.calibrating ? "waiting for confirm" : ui.calibration ? "set" : "default (world origin = base)" };
}

function refresh() {
  const s = status();
  $("s-rtt").textContent = s.rtt; $("s-rate").textContent = s.rate; $("s-episode").textContent = s.episode;
  $("s-robot").textContent = s.robot; $("s-cal").textContent = s.cal;
  const open = isOpen();
  $("enter-xr").disabled = !open && !ui.xr;
  $("start").disabled = !open || !!ui.episode || ui.starting;
  $("end").disabled = !open || !ui.episode;
  for (const l of ["success", "failure", "discard"]) $(`label-${l}`).disabled = !open || !(ui.episode || ui.lastSaved);
  $("clutch").disabled = !open || !ui.episode;
  $("calibrate").disabled = !open || !!ui.episode;
  $("calibrate-confirm").disabled = !ui.calibrating || !open;
  const body = document.body.dataset;
  body.link = ui.link ? ui.link.state : "offline";
  body.episode = ui.episode ? "recording" : "idle";
  body.saved = ui.lastSaved ? String(ui.lastSaved.episode_id) : "";
  body.xr = ui.xr ? "on" : "off";
  body.clutch = ui.clutchSent ? "engaged" : "released";
}

// --- wiring -----------------------------------------------------------------------------------------------
function domClutch(engaged) { if (ui.xr) ui.xr.domClutch = engaged; setClutch(engaged); syncClutch(); }

initForm();
const saved = store.get("calibration");
if (saved) ui.calibration = JSON.parse(saved);
$("setup").addEventListener("submit", connect);
$("token").addEventListener("change", loadDatasets);
$("disconnect").addEventListener("click", () => { ui.link?.close(); ui.episode = null; });
$("enter-xr").addEventListener("click", () => (ui.xr ? ui.xr.session.end() : enterXR().catch((e) => notice(`Could not enter the headset: ${e.message}`, "error"))));
$("start").addEventListener("click", startEpisode);
$("end").addEventListener("click", () => endEpisode(null));
for (const l of ["success", "failure", "discard"]) $(`label-${l}`).addEventListener("click", () => endEpisode(l));
$("calibrate").addEventListener("click", startCalibration);
$("calibrate-confirm").addEventListener("click", confirmCalibration);
$("clutch").addEventListener("pointerdown", () => domClutch(true));
for (const e of ["pointerup", "pointerleave"]) $("clutch").addEventListener(e, () => domClutch(false));
window.addEventListener("keydown", (e) => { if (e.code === "Space" && e.target.tagName !== "INPUT" && !e.repeat) { e.preventDefault(); domClutch(true); } });
window.addEventListener("keyup", (e) => { if (e.code === "Space" && e.target.tagName !== "INPUT") domClutch(false); });
setInterval(refresh, 100);
refresh();
