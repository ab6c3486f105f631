"""The served /teleop page in headless Chromium with an emulated Quest 3 (iwer, hand tracking) against a real
gateway process: a calibrated reach recorded over ws:// and wss://, a wrong token, and a dropped network."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.browser.conftest import screenshot
from tests.headsets.clients import (
    CALIBRATION_POINT,
    MOVE_HAND,
    POSE,
    REACH_END,
    REACH_START,
    click,
    enter_and_calibrate,
    open_and_connect,
    record_reach,
)
from tests.headsets.conftest import Stack, free_port
from tests.headsets.proxy import CuttableRelay


def episode(episode_id: int) -> tuple[object, dict[str, np.ndarray]]:
    from backend.db.engine import session_scope
    from backend.db.models import Episode
    from backend.store.episodes import load_episode_arrays

    with session_scope() as session:
        row = session.get(Episode, episode_id)
        session.expunge(row)
        return row, load_episode_arrays(session, [episode_id])[episode_id]


def palm_at_steps(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """The recorded right palm (base frame) of the freshest hand frame at each control step."""
    frames_t, steps_t = arrays["hand.t_server_ns"], arrays["step.t_server_ns"]
    idx = np.clip(np.searchsorted(frames_t, steps_t, side="right") - 1, 0, len(frames_t) - 1)
    return arrays["hand.right.joints"][idx, 0, :3]  # openxr26 index 0 = PALM


def test_page_records_a_reach_the_robot_follows(stack: Stack, chromium_page, make_token) -> None:  # noqa: ANN001
    page = chromium_page
    open_and_connect(page, make_token("write"), "webxr-demos")
    enter_and_calibrate(page)
    episode_id = record_reach(page, during=None if stack.cert else lambda p: screenshot(p, "teleop"))

    row, arrays = episode(episode_id)
    assert (row.status, row.label) == ("complete", "success")
    assert row.meta["joint_set"] == "webxr25" and row.meta["client_frame"] == "openxr"
    assert row.num_steps > 40 and len(arrays["hand.seq"]) > 100
    assert arrays["hand.right.present"].all() and arrays["hand.left.present"].all()
    assert arrays["hand.head_present"].all() and arrays["hand.head"].shape[1] == 7  # the viewer pose too
    assert (arrays["hand.right.flags"] == 15).all()
    assert np.diff(arrays["hand.seq"]).min() > 0

    # Calibrated at the palm, z up: the first frame (hand moved from the calibration point to the reach start)
    # has the palm as high above the base and as far from it horizontally as the hand moved.
    moved = np.subtract(REACH_START, CALIBRATION_POINT)
    palm0 = arrays["hand.right.joints"][0, 0, :3]
    assert abs(palm0[2] - moved[1]) < 0.005 and abs(np.hypot(*palm0[:2]) - np.hypot(moved[0], moved[2])) < 0.005
    assert palm0[0] > 0.2  # ahead of the base: the fingers pointed forward at calibration

    engaged = arrays["event.clutch"].astype(bool)
    # one engagement covering the 2.6-s reach and grasp (~62 steps at 24 Hz); not a share of the episode,
    # whose disengaged tail (release, label, save) grows when the machine is loaded
    assert np.count_nonzero(np.diff(engaged.astype(int))) <= 2 and engaged.sum() >= 40, engaged
    robot = arrays["observation.state"][:, 6:9]  # palm centre in the base frame
    hand = palm_at_steps(arrays)
    # The hand reached about 20 cm; the robot palm went along and ends where the hand palm is.
    assert np.linalg.norm(hand[-1] - hand[0]) > 0.15
    assert np.linalg.norm(robot[-1] - robot[0]) > 0.12
    assert np.linalg.norm(robot[0] - hand[engaged.argmax()]) > 0.05
    assert np.linalg.norm(robot[-1] - hand[-1]) < 0.03
    motion = hand[-1] - hand[0]
    progress_hand, progress_robot = hand @ motion, robot @ motion
    assert np.corrcoef(progress_hand[engaged], progress_robot[engaged])[0, 1] > 0.9
    assert page.inner_text("#s-rtt") != "–"
    assert page.input_value("#gateway") == stack.gateway_url  # wss:// derived for a page loaded over https
    assert page.errors == []


@pytest.mark.parametrize("stack", ["ws"], indirect=True)
def test_wrong_token_is_refused_and_not_retried(stack: Stack, chromium_page) -> None:  # noqa: ANN001
    page = chromium_page
    open_and_connect(page, "dxl_not-a-token", "nope")
    page.wait_for_selector("body[data-link=refused]")
    assert "unauthorized" in page.inner_text("#notice")
    time.sleep(1.5)  # no reconnect loop against a refusal
    assert page.get_attribute("body", "data-link") == "refused"
    assert page.is_disabled("#enter-xr") and page.is_disabled("#start")


@pytest.mark.parametrize("stack", ["ws"], indirect=True)
def test_dropped_network_keeps_the_recorded_part_and_reconnects(stack: Stack, chromium_page, make_token) -> None:  # noqa: ANN001
    from sqlalchemy import select

    from backend.db.engine import session_scope
    from backend.db.models import Episode

    page = chromium_page
    gateway_port = int(stack.gateway_url.rsplit(":", 1)[1].split("/")[0])
    with CuttableRelay(free_port(), gateway_port) as relay:
        open_and_connect(page, make_token("write"), "dropped", f"ws://127.0.0.1:{relay.port}/v1/teleop")
        enter_and_calibrate(page)
        page.evaluate(MOVE_HAND, ["right", REACH_START, 0.2])
        click(page, "#start")
        page.wait_for_selector("body[data-episode=recording]")
        page.evaluate(POSE, ["left", "pinch"])
        page.evaluate(MOVE_HAND, ["right", REACH_END, 1.0])
        relay.cut()
        page.wait_for_function("document.getElementById('notice').textContent.includes('aborted')")
        page.wait_for_function("document.body.dataset.link === 'open' && document.body.dataset.episode === 'idle'")
        assert relay.connections == 2
        assert "Reconnected" in page.inner_text("#notice")
        assert page.inner_text("#s-cal") == "set"

        def aborted() -> list[Episode]:
            with session_scope() as session:
                return list(session.scalars(select(Episode).where(Episode.status == "aborted")))

        from tests.utils.processes import wait_for

        wait_for(lambda: len(aborted()) == 1, timeout=20, what="the aborted episode")
        first = aborted()[0]
        assert first.num_steps > 0 and first.label == "unlabelled"
        episode_id = record_reach(page)  # the next episode records normally, with the stored calibration
    row, arrays = episode(episode_id)
    assert row.status == "complete"
    for key in ("p", "q"):
        assert np.allclose(row.meta["calibration"][key], first.meta["calibration"][key], atol=1e-9)
    assert np.linalg.norm(arrays["observation.state"][-1, 6:9] - palm_at_steps(arrays)[-1]) < 0.03


# Test-side probe: the right index fingertip as the page last read it (the tip nearest the right hand's origin).
TIP_PROBE = """(() => {
  const frame = window.XRFrame.prototype, read = frame.getJointPose;
  frame.getJointPose = function (joint, space) {
    const pose = read.call(this, joint, space);
    if (pose && joint.jointName === 'index-finger-tip') {
      const t = pose.transform.position, o = window.__xrDevice.hands.right.position;
      const d = Math.hypot(t.x - o.x, t.y - o.y, t.z - o.z);
      if (!window.__rightTip || d < 0.25) window.__rightTip = [t.x, t.y, t.z];
    }
    return pose;
  };
})();"""
# Where a panel button is (world), from the panel layout the page exports, for a viewer at its start pose.
BUTTON_AT = """async ([id]) => {
  const { PANEL, BUTTONS } = await import('/static/teleop/hud.js');
  const p = window.__xrDevice.position, b = BUTTONS.find((x) => x.id === id);
  const u = ((b.x + b.w / 2) / PANEL.pxW - 0.5) * PANEL.w, v = (0.5 - (b.y + b.h / 2) / PANEL.pxH) * PANEL.h;
  const c = Math.cos(PANEL.tilt), s = Math.sin(PANEL.tilt);
  const centre = [p.x + u, p.y - PANEL.below + v * c, p.z - PANEL.ahead - v * s];
  return { centre, normal: [0, s, c] }; }"""


def press_panel_button(page, button: str) -> None:  # noqa: ANN001
    """Touch a panel button with the right index fingertip: approach along its normal, push through, retract."""
    at = page.evaluate(BUTTON_AT, [button])
    tip = np.array(page.evaluate("window.__rightTip"))
    origin = np.array(page.evaluate("(({x, y, z}) => [x, y, z])(window.__xrDevice.hands.right.position)"))
    offset, centre, normal = tip - origin, np.array(at["centre"]), np.array(at["normal"])
    for depth, seconds in ((0.06, 0.3), (-0.005, 0.4), (0.06, 0.3)):
        page.evaluate(MOVE_HAND, ["right", (centre + depth * normal - offset).tolist(), seconds])


@pytest.mark.parametrize("stack", ["ws"], indirect=True)
def test_panel_buttons_start_end_and_label_an_episode_unless_clutched(stack: Stack, chromium_page,
                                                                      make_token) -> None:  # noqa: ANN001
    page = chromium_page
    page.add_init_script(TIP_PROBE)
    open_and_connect(page, make_token("write"), "panel")
    page.wait_for_selector("body[data-link=open]")
    page.click("#enter-xr")
    page.wait_for_selector("body[data-xr=on]")
    page.evaluate(POSE, ["right", "point"])
    page.wait_for_function("window.__rightTip !== undefined")
    press_panel_button(page, "episode")
    page.wait_for_selector("body[data-episode=recording]")
    page.evaluate(POSE, ["left", "pinch"])  # while the clutch is engaged the panel does nothing
    page.wait_for_selector("body[data-clutch=engaged]")
    press_panel_button(page, "episode")
    assert page.get_attribute("body", "data-episode") == "recording"
    page.evaluate(POSE, ["left", "default"])
    page.wait_for_selector("body[data-clutch=released]")
    press_panel_button(page, "episode")
    page.wait_for_function("document.body.dataset.saved !== ''", timeout=30_000)
    press_panel_button(page, "success")
    page.wait_for_function("document.getElementById('notice').textContent.includes('relabelled success')")
    row, _ = episode(int(page.get_attribute("body", "data-saved")))
    assert (row.status, row.label) == ("complete", "success")


@pytest.mark.parametrize("stack", ["ws"], indirect=True)
def test_a_refused_start_says_why_and_can_be_retried(stack: Stack, chromium_page, make_token) -> None:  # noqa: ANN001
    page = chromium_page
    open_and_connect(page, make_token("write"), "x" * 129)  # over the protocol's 128 characters
    page.wait_for_selector("body[data-link=open]")
    page.click("#start")
    page.wait_for_function("document.getElementById('notice').textContent.includes('invalid_message')")
    page.fill("#dataset", "retried")
    page.wait_for_selector("#start:not([disabled])")
    page.click("#start")
    page.wait_for_selector("body[data-episode=recording]")


ROBOT_SAYS = "(text) => document.getElementById('s-robot').textContent.startsWith(text)"
HANDS = "(mode) => { window.__xrDevice.primaryInputMode = mode; }"  # 'controller': both hands leave the view


@pytest.mark.parametrize("stack", ["ws"], indirect=True)
def test_lost_hands_hold_the_robot_and_the_page_says_why(stack: Stack, chromium_page, make_token) -> None:  # noqa: ANN001
    page = chromium_page
    open_and_connect(page, make_token("write"), "tracking")
    enter_and_calibrate(page)
    page.evaluate(MOVE_HAND, ["right", REACH_START, 0.2])
    click(page, "#start")
    page.wait_for_selector("body[data-episode=recording]")
    page.keyboard.down("Space")  # the page's own clutch control keeps it engaged without hands
    page.wait_for_function(ROBOT_SAYS, arg="engaged")
    page.evaluate(HANDS, "controller")
    page.wait_for_function(ROBOT_SAYS, arg="holding (tracking)")
    page.evaluate(HANDS, "hand")
    page.keyboard.up("Space")
    page.evaluate(POSE, ["left", "pinch"])
    page.wait_for_function(ROBOT_SAYS, arg="engaged")
    page.evaluate(HANDS, "controller")  # the left hand (the dead-man pinch) goes too: the clutch releases
    page.wait_for_function(ROBOT_SAYS, arg="holding (clutch)")
    page.evaluate(HANDS, "hand")
    click(page, "#end")
    page.wait_for_function("document.body.dataset.saved !== ''", timeout=30_000)
    _, arrays = episode(int(page.get_attribute("body", "data-saved")))
    lost = (arrays["hand.right.flags"] == 0).all(axis=1)  # the page sent the lost right hand untracked
    assert lost.any() and not lost[0] and not arrays["hand.left.present"].all()
    clutch, hold = arrays["event.clutch"].astype(bool), arrays["event.hold"].astype(bool)
    assert (clutch & ~hold).any() and (~clutch & hold).any() and (clutch & hold).any()  # followed, both holds
