"""Degenerate but valid-looking hands never give a non-finite action: property-based fuzzing of retargeting.

Hands come from the hand model and are then broken on purpose: coincident joints (zero-length bones),
a whole hand collapsed to one point, collinear fingers, a palm flipped half a turn from the robot's,
extreme finite values, palm quaternions of any length, and plain random rows.
"""

from __future__ import annotations

import asyncio
import json
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from gateway.frames import Calibration, matrix_to_quat, quat_to_matrix
from gateway.hand_model import hand_rows
from gateway.joints import FINGERS, NUM_JOINTS, PALM, THUMB
from gateway.recorder import EpisodeRecorder
from gateway.retarget import UnusablePose, ee_to_palm_joint, hand_command
from gateway.robot_session import FreshFrame, RobotSession
from tests.gateway.helpers import Harness, clear_frame, hello, run

FUZZ = settings(max_examples=300, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
EXTREMES = [0.0, -0.0, 5e-324, 1e-300, 10.0, -10.0, 1e150, -1e150, 1e300, -1e300, 1.7976931348623157e308]
CHAINS = [(PALM, *ids) for ids in FINGERS.values()] + [(PALM, *THUMB)]
finite = st.floats(allow_nan=False, allow_infinity=False)


@st.composite
def broken_hands(draw: st.DrawFn) -> tuple[np.ndarray, str, np.ndarray | None]:
    """(rows (26, 8) in the OpenXR frame, what was broken, a half-turn axis for the palm or None)."""
    pos = draw(hnp.arrays(float, 3, elements=st.floats(-2.0, 2.0)))
    quat = draw(hnp.arrays(float, 4, elements=st.floats(-1.0, 1.0)))
    quat = quat / np.linalg.norm(quat) if np.linalg.norm(quat) > 1e-3 else np.array([0.0, 0.0, 0.0, 1.0])
    rows = hand_rows(pos, quat, draw(st.floats(-0.5, 1.5)), draw(st.floats(-0.5, 1.5)))
    kind = draw(st.sampled_from(["model", "coincident", "collapsed", "collinear", "flipped", "extreme",
                                 "palm_quaternion", "random"]))
    flip = None
    if kind == "coincident":  # some joints exactly at their parent joint
        for chain in draw(st.lists(st.sampled_from(CHAINS), min_size=1, max_size=5)):
            k = draw(st.integers(1, len(chain) - 1))
            rows[chain[k], :3] = rows[chain[k - 1], :3]
    elif kind == "collapsed":  # every joint at one point
        rows[:, :3] = rows[PALM, :3]
    elif kind == "collinear":  # every finger straight along one line (zero flexion, parallel fingers)
        direction = draw(hnp.arrays(float, 3, elements=st.floats(-1.0, 1.0)))
        for chain in CHAINS[:-1]:
            for k, joint in enumerate(chain[1:], start=1):
                rows[joint, :3] = rows[PALM, :3] + 0.02 * k * direction
    elif kind == "flipped":
        axis = draw(hnp.arrays(float, 3, elements=st.floats(-1.0, 1.0)))
        flip = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-3 else np.array([1.0, 0.0, 0.0])
    elif kind == "extreme":
        for _ in range(draw(st.integers(1, 8))):
            rows[draw(st.integers(0, NUM_JOINTS - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from(EXTREMES))
    elif kind == "palm_quaternion":  # a palm not flagged ORIENTATION_VALID is not checked: any finite quaternion
        rows[PALM, 3:7] = draw(st.sampled_from([np.zeros(4), np.full(4, 1e-300), np.full(4, 1e300),
                                                 np.array([0.0, 0.0, 0.0, 3.0])]))
    elif kind == "random":
        rows = draw(hnp.arrays(float, (NUM_JOINTS, 8), elements=finite))
    return rows, kind, flip


@pytest.fixture(scope="module")
def session() -> RobotSession:
    s = RobotSession("bottle", 3, "lockstep", 1, EpisodeRecorder("fuzz", "bottle"), emit=lambda _m: None)
    s.set_clutch(True)
    yield s
    asyncio.run(s.close())


def _flipped_palm(s: RobotSession, axis: np.ndarray) -> np.ndarray:
    """OpenXR-frame rows whose palm is the robot's current palm turned half a turn about `axis`."""
    ee_p, ee_q = s.env.unwrapped.robot.end_effector_pose()
    r = quat_to_matrix(np.asarray(ee_q, dtype=float))
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    flipped = r @ (np.eye(3) + 2 * k @ k)  # Rodrigues at pi
    base_rows = hand_rows(*ee_to_palm_joint(np.asarray(ee_p), matrix_to_quat(flipped)), 0.5, 0.5)
    return Calibration.default().inverse().apply(base_rows)


@FUZZ
@given(hand=broken_hands())
def test_retargeting_any_hand_gives_a_finite_bounded_action_or_an_invalid_pose(session: RobotSession,
                                                                               hand: tuple) -> None:
    rows, kind, flip = hand
    if session.done:  # the sim's step limit: a new scene (the fuzzing goes on for hundreds of steps)
        session.obs, _ = session.env.reset(seed=session.step_index)
        session.done = False
    if flip is not None:
        rows = _flipped_palm(session, flip)
    session.latest = FreshFrame(rows, np.full(NUM_JOINTS, 15), t_server_ns=0, seq=session.step_index)
    states: list[dict] = []
    session.emit = states.append
    with np.errstate(invalid="raise", divide="raise"):  # no NaN made on the way, not only none in the result
        try:
            cmd = hand_command(session.latest.base_rows())
        except UnusablePose:
            cmd = None
    asyncio.run(session.step(now_ns=None))
    robot_states = [m for m in states if m["type"] == "robot_state"]
    assert [m["code"] for m in states if m["type"] == "error"] in ([], ["invalid_pose"]), (kind, states)
    assert len(robot_states) == 1 and not session.failed, (kind, states)
    action = np.asarray(robot_states[0]["action"])
    assert action.shape == (8,) and np.isfinite(action).all() and np.abs(action).max() <= 1.0, (kind, action)
    assert np.isfinite(session.obs).all(), kind
    if cmd is not None:  # a usable palm drives the robot: no hold, finite closure and opposition
        assert robot_states[0]["hold"] is None, (kind, robot_states[0]["hold"])
        assert all(v is None or 0.0 <= v <= 1.0 for v in (cmd.closure, cmd.opposition)), kind
    else:
        assert robot_states[0]["hold"] == "invalid_pose", kind


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (1.0, 1.0, 0.0)])
def test_a_palm_flipped_half_a_turn_turns_the_robot_at_the_step_limit(session: RobotSession, axis: tuple) -> None:
    axis_v = np.asarray(axis) / np.linalg.norm(axis)
    session.retargeter.reset_reference()
    ref_rot = session.retargeter._ref[1]
    cmd = hand_command(Calibration.default().apply(_flipped_palm(session, axis_v)))
    session.retargeter.action(cmd)
    new_rot = session.retargeter._ref[1]
    turned = np.arccos(np.clip((np.trace(ref_rot.T @ new_rot) - 1) / 2, -1, 1))
    assert np.isclose(turned, session.retargeter.safety.max_step_rad, atol=1e-6)
    assert np.allclose(new_rot.T @ new_rot, np.eye(3), atol=1e-9)


def _frame(seq: int, kind: str = "good") -> dict:
    """A right hand clear of the table, broken as `kind` says."""
    f = clear_frame(seq)
    joints = f["hands"]["right"]["joints"]
    if kind == "good":
        return f
    if kind == "zero_bone":  # index proximal exactly at the index metacarpal, every documented check passes
        joints[7]["p"] = list(joints[6]["p"])
    else:  # "palm": tracked but not flagged valid, so its (zero) quaternion is not checked
        joints[PALM].update(q=[0.0, 0.0, 0.0, 0.0], flags=12)
    return f


@pytest.mark.parametrize("control", ["lockstep", "realtime"])
def test_degenerate_frames_hold_or_drive_and_the_stream_goes_on(dexlab_env, control: str) -> None:  # noqa: ANN001
    async def scenario() -> None:
        h = Harness()
        await h.feed(hello(), {"type": "start_episode", "dataset": "deg", "task": "bottle", "control": control},
                     {"type": "clutch", "engaged": True})
        seq = 0
        for kind in ["good", "zero_bone", "good", "palm", "palm", "good", "zero_bone"]:
            for _ in range(4):
                seq += 1
                raw = {**_frame(seq, kind), "t_client_ns": time.time_ns()}  # captured now: fresh on a slow machine
                await h.conn.receive(json.dumps(raw))
                await asyncio.sleep(0.05 if control == "realtime" else 0)
        end = await h.feed({"type": "end_episode"})
        states = [m for m in h.sent if m["type"] == "robot_state"]
        errors = [m for m in h.sent if m["type"] == "error"]
        assert {e["code"] for e in errors} == {"invalid_pose"}, errors
        assert all(13 <= e["seq"] <= 20 for e in errors)  # only the frames with an unusable palm
        assert all(np.isfinite(s["action"]).all() for s in states)
        holds = [s["hold"] for s in states]
        assert "invalid_pose" in holds, holds  # held on the bad palm ...
        last_bad = max(i for i, hold in enumerate(holds) if hold == "invalid_pose")
        assert None in holds[last_bad + 1:], holds  # ... and drove again after it
        assert not states[-1]["done"] and states[-1]["step"] == len(states) - 1
        assert control == "realtime" or len(states) == seq
        assert [m["type"] for m in end][-1] == "episode_saved" and end[-1]["steps"] == len(states)

    run(scenario())
