"""Recording semantics: one transaction per episode, aborted on disconnect, nothing invalid recorded."""

from __future__ import annotations

import json
import time

import numpy as np

from tests.gateway.helpers import Harness, frame, hello, run


def _arrays(episode_id: int) -> dict[str, np.ndarray]:
    from backend.db.engine import session_scope
    from backend.store.episodes import load_episode_arrays

    with session_scope() as session:
        return load_episode_arrays(session, [episode_id])[episode_id]


def _episode(episode_id: int):  # noqa: ANN202
    from backend.db.engine import session_scope
    from backend.db.models import Episode

    with session_scope() as session:
        return session.get(Episode, episode_id)


def test_only_valid_frames_reach_the_episode(dexlab_env) -> None:  # noqa: ANN001
    async def scenario() -> dict:
        h = Harness()
        bad = frame(3)
        bad["hands"]["right"]["joints"][4]["q"] = [0.0, 0.0, 0.0, 2.0]
        await h.feed(hello(), {"type": "start_episode", "dataset": "rec", "task": "bottle", "control": "none"})
        await h.feed(frame(1), frame(2), frame(2), bad, frame(1), frame(4), "{broken", frame(6, joint_set="webxr25"))
        await h.feed({"type": "label", "label": "success", "notes": "clean"})
        saved = (await h.feed({"type": "end_episode"}))[-1]
        assert h.errors() == ["duplicate_seq", "bad_quaternion", "out_of_order", "invalid_format", "joint_count"]
        return saved

    saved = run(scenario())
    assert saved["type"] == "episode_saved" and saved["hand_frames"] == 3 and saved["steps"] == 0
    arrays = _arrays(saved["episode_id"])
    assert arrays["hand.seq"].tolist() == [1, 2, 4]
    assert arrays["hand.right.present"].all() and not arrays["hand.left.present"].any()
    assert (arrays["hand.t_server_ns"] > 0).all()
    ep = _episode(saved["episode_id"])
    assert (ep.status, ep.label, ep.meta["joint_set"]) == ("complete", "success", "openxr26")


def test_disconnect_mid_episode_keeps_it_as_aborted(dexlab_env) -> None:  # noqa: ANN001
    async def scenario() -> int:
        h = Harness()
        await h.feed(hello(), {"type": "start_episode", "dataset": "rec", "task": "bottle", "control": "none"})
        await h.feed(frame(1), frame(2))
        await h.conn.disconnected()
        return h.conn.last_episode_id

    episode_id = run(scenario())
    assert _episode(episode_id).status == "aborted"
    from backend.db.engine import session_scope
    from backend.store.episodes import select_training_episodes

    with session_scope() as session:
        assert select_training_episodes(session, "rec", labels=("unlabelled", "success")) == []


def test_label_after_end_relabels_the_saved_episode(dexlab_env) -> None:  # noqa: ANN001
    async def scenario() -> int:
        h = Harness()
        await h.feed(hello(), {"type": "start_episode", "dataset": "rec", "task": "bottle", "control": "none"})
        saved = (await h.feed(frame(1), {"type": "end_episode"}))[-1]
        replies = await h.feed({"type": "label", "label": "discard"})
        assert replies[-1] == {"type": "labelled", "episode_id": saved["episode_id"], "label": "discard"}
        return saved["episode_id"]

    assert _episode(run(scenario())).label == "discard"


def test_calibration_is_stored_per_device(tmp_path) -> None:  # noqa: ANN001
    from gateway.calibration_store import CalibrationStore

    async def scenario() -> list[dict]:
        first = Harness()
        first.conn.calibrations = CalibrationStore(tmp_path / "cal.json")
        await first.feed(hello())
        await first.feed({"type": "calibrate", "transform": {"p": [1.0, 2.0, 3.0], "q": [0.0, 0.0, 0.0, 1.0]}})
        second = Harness()
        second.conn.calibrations = first.conn.calibrations
        await second.feed(hello())
        return await second.feed({"type": "calibrate", "use_stored": True},
                                 {"type": "calibrate", "use_stored": False})

    replies = run(scenario())
    assert replies[0]["transform"]["p"] == [1.0, 2.0, 3.0]
    assert replies[1]["code"] == "invalid_message"


def test_long_episode_keeps_every_frame(dexlab_env) -> None:  # noqa: ANN001
    """Across many of the recorder's 256-row chunks (23 s at 90 Hz): no frame is lost or misaligned."""
    import msgpack

    n = 2100

    async def scenario() -> dict:
        h = Harness()
        await h.feed(msgpack.packb(hello()),
                     msgpack.packb({"type": "start_episode", "dataset": "rec", "task": "bottle", "control": "none"}))
        base = frame(0)
        t0 = time.time_ns()  # 90 Hz capture times: frames never look older than they are
        for start in range(0, n, 300):
            await h.feed(*(msgpack.packb({**base, "seq": i, "t_client_ns": t0 + i * 11_111_111})
                           for i in range(start, start + 300)))
        saved = (await h.feed(msgpack.packb({"type": "end_episode"})))[-1]
        assert h.errors() == [] and saved["hand_frames"] == n
        return saved

    arrays = _arrays(run(scenario())["episode_id"])
    assert arrays["hand.seq"].tolist() == list(range(n))
    assert np.diff(arrays["hand.t_client_ns"]).tolist() == [11_111_111] * (n - 1)
    assert arrays["hand.right.present"].all() and arrays["hand.right.joints"].shape == (n, 26, 8)


def test_recorder_stores_each_frame_as_given_whichever_hands_and_head_it_has() -> None:
    from gateway.recorder import EpisodeRecorder

    rng = np.random.default_rng(0)
    recorder, given = EpisodeRecorder(dataset="d", task="bottle"), []
    for seq, sides in enumerate([("left", "right"), ("right",), (), ("left",), ("right", "left")]):
        hands = {side: (rng.normal(size=(26, 8)), rng.integers(0, 16, 26)) for side in sides}
        for rows, _ in hands.values():
            rows[:, 3:7] /= np.linalg.norm(rows[:, 3:7], axis=1, keepdims=True)
        head = rng.normal(size=8) if seq % 2 else None
        recorder.add_frame(seq, 1000 + seq, 2000 + seq, hands, head, stale=seq == 3)
        given.append((hands, head))
    identity = np.eye(3)
    recorder.calibration = type(recorder.calibration)(identity, np.zeros(3))
    arrays = recorder.arrays()
    assert arrays["hand.seq"].tolist() == [0, 1, 2, 3, 4] and arrays["hand.stale"].tolist() == [0, 0, 0, 1, 0]
    assert arrays["hand.t_server_ns"].tolist() == [2000, 2001, 2002, 2003, 2004]
    for i, (hands, head) in enumerate(given):
        for side in ("left", "right"):
            assert arrays[f"hand.{side}.present"][i] == (side in hands)
            if side in hands:
                assert np.allclose(arrays[f"hand.{side}.joints"][i], hands[side][0], atol=1e-6)
                assert arrays[f"hand.{side}.flags"][i].tolist() == hands[side][1].tolist()
            else:
                assert not arrays[f"hand.{side}.joints"][i].any() and not arrays[f"hand.{side}.flags"][i].any()
        assert arrays["hand.head_present"][i] == (head is not None)
        if head is not None:
            assert np.allclose(arrays["hand.head"][i, :3], head[:3], atol=1e-6)


def test_stream_goes_on_while_the_last_episode_commits(dexlab_env, monkeypatch) -> None:  # noqa: ANN001
    """end_episode does not stall the reader: the next episode's frames are acked before the save ends."""
    import threading

    from gateway.recorder import EpisodeRecorder

    release = threading.Event()
    original_save = EpisodeRecorder.save

    def slow_save(self, status: str):  # noqa: ANN001, ANN202
        assert release.wait(10)
        return original_save(self, status)

    monkeypatch.setattr(EpisodeRecorder, "save", slow_save)

    async def scenario() -> tuple[list[dict], list[dict]]:
        h = Harness()
        await h.feed(hello(), {"type": "start_episode", "dataset": "rec", "task": "bottle", "control": "none"})
        await h.conn.receive(json.dumps(frame(1)))
        await h.conn.receive(json.dumps({"type": "end_episode"}))
        await h.conn.receive(json.dumps({"type": "start_episode", "dataset": "rec", "task": "bottle",
                                         "control": "none"}))
        for seq in range(2, 8):
            await h.conn.receive(json.dumps(frame(seq)))
        await h.conn.flush()
        during = [m["type"] for m in h.sent]
        release.set()
        after = await h.feed({"type": "end_episode"})
        return during, after

    during, after = run(scenario())
    assert "ack" in during[during.index("episode_started", 2):] and "episode_saved" not in during
    saved = [m for m in after if m["type"] == "episode_saved"]
    assert [m["hand_frames"] for m in saved] == [1, 6]  # both committed, in the order they ended
    assert _arrays(saved[1]["episode_id"])["hand.seq"].tolist() == list(range(2, 8))


def test_failed_save_is_reported_and_the_connection_keeps_serving(dexlab_env, monkeypatch) -> None:  # noqa: ANN001
    from gateway.recorder import EpisodeRecorder

    def broken_save(self, status: str):  # noqa: ANN001, ANN202
        raise OSError("disk full")

    monkeypatch.setattr(EpisodeRecorder, "save", broken_save)

    async def scenario() -> tuple[list[dict], list[dict]]:
        h = Harness()
        await h.feed(hello(), {"type": "start_episode", "dataset": "rec", "task": "bottle", "control": "none"})
        replies = await h.feed(frame(1), {"type": "end_episode"})
        return replies, await h.feed({"type": "ping"})

    replies, pong = run(scenario())
    assert [m["code"] for m in replies if m["type"] == "error"] == ["save_failed"]
    assert [m["type"] for m in pong] == ["pong"]
