"""The Unity package's protocol core (clients/unity/Runtime/Core, no UnityEngine) compiled with Mono's mcs and run
as a process against a real gateway: a scripted right-hand reach in the xrhands joint set and Unity frame."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests.headsets.clients import CORE, build_driver, reach_path
from tests.headsets.conftest import Stack


@pytest.fixture(scope="module")
def driver_exe(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_driver(tmp_path_factory.mktemp("csharp"))


def test_core_uses_no_unityengine() -> None:
    for source in CORE.glob("*.cs"):
        assert "UnityEngine" not in source.read_text().replace("No UnityEngine here", ""), source.name


def run_driver(exe: Path, gateway: Stack, token: str, script: dict, tmp_path: Path, *extra: str) -> tuple[int, dict]:
    path = tmp_path / "path.json"
    path.write_text(json.dumps(script))
    proc = subprocess.run(["mono", str(exe), "--url", gateway.gateway_url, "--token", token, "--dataset", "unity-demos",
                           "--path", str(path), *extra], capture_output=True, text=True, timeout=120)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    assert lines, proc.stdout + proc.stderr + gateway.log("gateway")
    return proc.returncode, json.loads(lines[-1])


def stored(episode_id: int) -> tuple[object, dict[str, np.ndarray]]:
    from tests.headsets.test_webxr_page import episode

    return episode(episode_id)


@pytest.mark.parametrize("encoding", ["msgpack", "json"])
def test_mono_client_records_a_reach_the_robot_follows(driver_exe: Path, gateway: Stack, make_token, tmp_path: Path,
                                                      encoding: str) -> None:  # noqa: ANN001
    script, base, closures = reach_path()
    code, summary = run_driver(driver_exe, gateway, make_token("write"), script, tmp_path, "--encoding", encoding)
    assert code == 0, (summary, gateway.log("gateway"))
    assert (summary["status"], summary["label"]) == ("complete", "success")
    assert summary["hand_frames"] >= 0.9 * len(base) and summary["robot_states"] > 20 and summary["acks"] > 10
    assert summary["rtt_ms"] > 0

    row, arrays = stored(summary["episode_id"])
    assert row.meta["joint_set"] == "xrhands" and row.meta["client_frame"] == "unity"
    assert row.meta["device"] == "mono-driver" and len(arrays["hand.seq"]) == summary["hand_frames"]
    assert 0 < summary["last_acked_seq"] <= arrays["hand.seq"].max()  # acks name frames the gateway holds
    # Every recorded hand (converted from Unity frame + XR Hands order, through the calibration) is one of the
    # scripted base-frame hands, joint for joint.
    recorded = arrays["hand.right.joints"][:, :, :3]
    gaps = np.abs(recorded[:, None] - base[None, :, :, :3]).max(axis=(2, 3)).min(axis=1)
    assert gaps.max() < 1e-5
    # The robot palm follows the hand palm to the end of the reach, and the hand closes with it.
    robot = arrays["observation.state"][:, 6:9]
    assert np.linalg.norm(robot[-1] - robot[0]) > 0.15
    assert np.linalg.norm(robot[-1] - base[-1, 0, :3]) < 0.03
    closure = arrays["action"][:, 6]
    assert closure[-1] - closure[:10].mean() > 0.8


def test_mono_client_reconnects_after_a_drop(driver_exe: Path, gateway: Stack, make_token, tmp_path: Path) -> None:  # noqa: ANN001
    from sqlalchemy import select

    from backend.db.engine import session_scope
    from backend.db.models import Episode

    script, _, _ = reach_path()
    code, summary = run_driver(driver_exe, gateway, make_token("write"), script, tmp_path, "--drop-after", "60")
    assert code == 0, summary
    assert summary["interrupted"] and summary["sessions"] == 2 and summary["status"] == "complete"
    assert any("aborted" in notice for notice in summary["notices"])
    with session_scope() as session:
        episodes = list(session.scalars(select(Episode).order_by(Episode.id)))
    assert [e.status for e in episodes] == ["aborted", "complete"]
    assert episodes[0].num_steps > 0


def test_calibration_at_the_palm_puts_the_base_there(driver_exe: Path, tmp_path: Path) -> None:
    from gateway.frames import Calibration, unity_to_openxr

    script, _, _ = reach_path()
    path = tmp_path / "path.json"
    path.write_text(json.dumps(script))
    out = subprocess.run(["mono", str(driver_exe), "--path", str(path), "--print-calibration", "1"],
                         capture_output=True, text=True, timeout=60)
    pose = json.loads(out.stdout)
    rows = np.array(script["frames"][0])[[1, 0, *range(2, 26)]]  # xrhands (wrist, palm, ..) -> openxr26 (palm, ..)
    base = Calibration.from_pose(pose["p"], pose["q"]).apply(unity_to_openxr(rows))
    assert np.allclose(base[0, :3], 0.0, atol=1e-9)  # openxr26 PALM at the base origin
    fingers = base[12, :3] - base[1, :3]  # wrist -> middle proximal: forward (+x), level
    assert fingers[0] > 0.05 and abs(fingers[1]) < 1e-9


def test_mono_client_sends_a_lost_right_hand_untracked_and_the_robot_holds(driver_exe: Path, gateway: Stack,
                                                                            make_token, tmp_path: Path) -> None:  # noqa: ANN001
    script, _, _ = reach_path()
    code, summary = run_driver(driver_exe, gateway, make_token("write"), script, tmp_path, "--lose-right", "40:90")
    assert code == 0, summary
    _, arrays = stored(summary["episode_id"])
    lost = (arrays["hand.right.flags"] == 0).all(axis=1)
    assert 40 <= lost.sum() <= 50 and not lost[:30].any()
    clutch, hold = arrays["event.clutch"].astype(bool), arrays["event.hold"].astype(bool)
    assert (clutch & hold).sum() >= 15  # engaged, yet held for the ~0.8 s without a tracked hand
    assert (clutch & ~hold)[-10:].all()  # and following again afterwards


def test_mono_client_with_a_wrong_token_is_refused(driver_exe: Path, gateway: Stack, tmp_path: Path) -> None:
    script, _, _ = reach_path()
    code, summary = run_driver(driver_exe, gateway, "dxl_wrong", script, tmp_path)
    assert code == 3 and summary["refused"].startswith("unauthorized")
