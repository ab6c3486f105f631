"""The emulated headset clients, shared by the headset tests and benchmarks/headset_clients.py: headless
Chromium with iwer's Quest 3 (hands) for the WebXR page, and the Unity package's core built with Mono."""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[2]
IWER_JS = Path(__file__).parent / "js" / "node_modules" / "iwer" / "build" / "iwer.js"
CORE = REPO_ROOT / "clients" / "unity" / "Runtime" / "Core"
DRIVER = Path(__file__).parent / "csharp" / "Driver.cs"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]

# Animate an emulated hand's origin (XR world, metres) to `to` over `seconds`; resolves when there.
MOVE_HAND = """async ([side, to, seconds]) => {
  const hand = window.__xrDevice.hands[side];
  const from = [hand.position.x, hand.position.y, hand.position.z];
  const t0 = performance.now();
  await new Promise((done) => { const id = setInterval(() => {
    const u = Math.min(1, (performance.now() - t0) / (1000 * seconds));
    hand.position.set(...from.map((v, k) => v + u * (to[k] - v)));
    if (u >= 1) { clearInterval(id); done(); } }, 10); }); }"""
POSE = "([side, pose]) => { window.__xrDevice.hands[side].poseId = pose; }"

CALIBRATION_POINT = [0.1, 1.0, -0.45]  # where the right hand marks the robot base (world)
# Base frame -> world for a hand held as iwer holds it (fingers along -z): x_base = -z, y_base = -x, z_base = y.
REACH_START = [CALIBRATION_POINT[0] + 0.10, CALIBRATION_POINT[1] + 0.20, CALIBRATION_POINT[2] - 0.30]
REACH_END = [REACH_START[0] - 0.15, REACH_START[1] + 0.08, REACH_START[2] - 0.15]


@contextmanager
def emulated_quest_page(base_url: str, secure: bool) -> Iterator[object]:
    """A headless Chromium page with an emulated Meta Quest 3 (iwer, hands as the input mode) installed before
    any page script runs; `page.goto('/teleop')` opens the served page. `page.errors` collects page errors."""
    from playwright.sync_api import sync_playwright

    assert IWER_JS.is_file(), "iwer is missing: run scripts/ensure-test-tools.sh"
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)
        # Chromium is given no CA here: it accepts the self-signed test certificate for the page and the socket.
        context = browser.new_context(base_url=base_url, ignore_https_errors=secure,
                                      viewport={"width": 1200, "height": 900})
        context.add_init_script(path=str(IWER_JS))
        context.add_init_script("""
          window.__xrDevice = new IWER.XRDevice(IWER.metaQuest3);
          window.__xrDevice.primaryInputMode = 'hand';
          window.__xrDevice.installRuntime({ forceInstall: true });""")
        page = context.new_page()
        page.set_default_timeout(20_000)
        page.errors = []
        page.on("pageerror", lambda exc: page.errors.append(str(exc)))
        try:
            yield page
        finally:
            context.close()
            browser.close()


def click(page, selector: str) -> None:  # noqa: ANN001
    """Press a page control. In a session iwer's runtime overlay covers the page, so dispatch the click."""
    page.dispatch_event(selector, "click")


def open_and_connect(page, token: str, dataset: str, gateway: str | None = None) -> None:  # noqa: ANN001
    page.goto("/teleop" + (f"?gateway={gateway}" if gateway else ""))
    page.fill("#token", token)
    page.fill("#dataset", dataset)
    page.select_option("#task", "bottle")
    page.click("#connect")


def enter_and_calibrate(page) -> None:  # noqa: ANN001
    page.wait_for_selector("body[data-link=open]")
    page.click("#enter-xr")  # a real click: the user gesture requestSession needs
    page.wait_for_selector("body[data-xr=on]")
    page.evaluate(MOVE_HAND, ["right", CALIBRATION_POINT, 0.2])
    page.wait_for_timeout(150)  # a few frames at rest: the page calibrates from the latest frame it read
    click(page, "#calibrate")
    click(page, "#calibrate-confirm")
    page.wait_for_function("document.getElementById('s-cal').textContent === 'set'")


def record_reach(page, hold_s: float = 0.6, during: Callable[[object], None] | None = None) -> int:  # noqa: ANN001
    """Start, engage the clutch (left pinch), reach and close the right hand, label success; the episode id.

    `during(page)` runs at the end of the reach, before the episode ends (e.g. a screenshot)."""
    previous = page.get_attribute("body", "data-saved") or ""
    page.evaluate(MOVE_HAND, ["right", REACH_START, 0.2])
    click(page, "#start")
    page.wait_for_selector("body[data-episode=recording]")
    page.evaluate(POSE, ["left", "pinch"])
    page.wait_for_selector("body[data-clutch=engaged]")
    page.evaluate(MOVE_HAND, ["right", REACH_END, 2.0])
    page.evaluate(POSE, ["right", "pinch"])
    page.wait_for_timeout(hold_s * 1000)
    if during is not None:
        during(page)
    page.evaluate(POSE, ["left", "default"])
    page.evaluate(POSE, ["right", "default"])
    click(page, "#label-success")
    page.wait_for_function(f"!['', '{previous}'].includes(document.body.dataset.saved)", timeout=30_000)
    return int(page.get_attribute("body", "data-saved"))


def build_driver(out_dir: Path) -> Path:
    """Driver.exe from the core's sources and the console driver (C# 7.2, what Debian's mcs accepts)."""
    assert shutil.which("mcs") and shutil.which("mono"), "Mono is missing: run scripts/ensure-test-tools.sh"
    out = out_dir / "Driver.exe"
    sources = sorted(str(p) for p in CORE.glob("*.cs"))
    build = subprocess.run(["mcs", "-langversion:7.2", "-warnaserror+", f"-out:{out}", "-r:System.dll", *sources,
                            str(DRIVER)], capture_output=True, text=True)
    assert build.returncode == 0, build.stdout + build.stderr
    return out


def reach_path(rate_hz: float = 60.0) -> tuple[dict, np.ndarray, np.ndarray]:
    """(script for the driver, base-frame rows of every frame (n, 26, 8) in openxr26, closure of every frame).

    The palm goes from the robot's start pose 23 cm forward, left and up in 2 s, then the hand closes in 0.7 s;
    the driver gets it in the xrhands joint set and Unity frame, behind the simulated headset's calibration.
    """
    from gateway.frames import unity_to_openxr
    from gateway.hand_model import hand_rows
    from gateway.headset import SIM_CALIBRATION
    from gateway.joints import from_openxr26
    from gateway.retarget import ee_to_palm_joint

    start, end = np.array([0.30, -0.10, 0.20]), np.array([0.45, 0.05, 0.28])
    quat = np.array([-0.7071, 0.0, 0.0, 0.7071])  # the robot's palm at reset, fingers forward
    n_move, n_close = int(2.0 * rate_hz), int(0.7 * rate_hz)
    base, closures, wire = [], [], []
    for k in range(n_move + n_close):
        u = min(1.0, k / n_move)
        closure = 0.8 * max(0.0, (k - n_move) / n_close)
        pos, q = ee_to_palm_joint(start + u * (end - start), quat)
        rows = hand_rows(pos, q, closure, 0.4)
        unity = unity_to_openxr(SIM_CALIBRATION.inverse().apply(rows))  # the same swap both ways
        base.append(rows)
        closures.append(closure)
        wire.append(from_openxr26("xrhands", unity).tolist())
    script = {"rate_hz": rate_hz, "calibration": SIM_CALIBRATION.as_pose(), "frames": wire}
    return script, np.array(base), np.array(closures)
