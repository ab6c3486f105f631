"""Message handlers, one per client message type, dispatched by one dict lookup (`HANDLERS`)."""

from __future__ import annotations

import asyncio
import logging
import random
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np

from backend.db.base import utcnow
from gateway.connection import BACKLOG_AGE_S, Connection, Episode
from gateway.errors import CLOSE_POLICY, CLOSE_UNSUPPORTED, ProtocolError
from gateway.frames import Calibration
from gateway.hand_frames import HandFrameData
from gateway.joints import ORIENTATION_VALID, POSITION_VALID, rows_to_openxr26
from gateway.protocol import (
    ACK_EVERY,
    HEARTBEAT_TIMEOUT_S,
    MAX_FRAME_AGE_S,
    MAX_MESSAGE_BYTES,
    MAX_POSITION_M,
    PROTOCOL_VERSION,
    QUAT_NORM_TOLERANCE,
    Calibrate,
    Clutch,
    EndEpisode,
    Hello,
    Label,
    Ping,
    StartEpisode,
)
from gateway.recorder import EpisodeRecorder, run_in_saver
from gateway.robot_session import FreshFrame, RobotSession

CONTROL_HAND = "right"
log = logging.getLogger(__name__)


async def handle_hello(conn: Connection, msg: Hello) -> None:
    if conn.hello is not None:
        raise ProtocolError("already_hello", "hello was already sent on this connection")
    if msg.protocol.split(".")[0] != PROTOCOL_VERSION.split(".")[0]:
        raise ProtocolError("unsupported_version", f"protocol {msg.protocol!r} not supported; "
                            f"this server speaks {PROTOCOL_VERSION}", close_code=CLOSE_UNSUPPORTED)
    token = conn.header_token or msg.token
    operator = await conn.authenticate(token)
    if operator is None:
        raise ProtocolError("unauthorized", "missing or invalid token (write scope required)",
                            close_code=CLOSE_POLICY)
    conn.hello, conn.token, conn.operator = msg, token, operator
    conn.emit({"type": "welcome", "protocol": PROTOCOL_VERSION, "session_id": conn.session_id,
               "server_time_ns": conn.clock(),
               "limits": {"max_message_bytes": MAX_MESSAGE_BYTES, "ack_every": ACK_EVERY,
                          "heartbeat_timeout_s": HEARTBEAT_TIMEOUT_S, "max_frame_age_s": MAX_FRAME_AGE_S,
                          "max_position_m": MAX_POSITION_M, "quat_norm_tolerance": QUAT_NORM_TOLERANCE}})


async def handle_calibrate(conn: Connection, msg: Calibrate) -> None:
    if conn.episode is not None:
        raise ProtocolError("episode_active", "calibrate between episodes, not during one")
    device = conn.hello.device
    if msg.transform is not None:
        _check_pose(np.array([*msg.transform.p, *msg.transform.q]), None)
        conn.calibration = Calibration.from_pose(msg.transform.p, msg.transform.q)
        if conn.calibrations is not None:
            await asyncio.to_thread(conn.calibrations.store, device, conn.calibration)
    elif msg.use_stored:
        stored = None if conn.calibrations is None else await asyncio.to_thread(conn.calibrations.load, device)
        if stored is None:
            raise ProtocolError("no_calibration", f"no stored calibration for device {device!r}")
        conn.calibration = stored
    else:
        raise ProtocolError("invalid_message", "calibrate needs a transform or use_stored: true")
    conn.emit({"type": "calibrated", "transform": conn.calibration.as_pose()})


async def handle_start_episode(conn: Connection, msg: StartEpisode) -> None:
    if conn.episode is not None:
        raise ProtocolError("episode_active", "end the current episode first")
    if await conn.authenticate(conn.token) is None:  # revoked or expired since hello: no new episodes
        raise ProtocolError("unauthorized", "token no longer valid", close_code=CLOSE_POLICY)
    seed = msg.seed if msg.seed is not None else random.randrange(2**31)
    hello = conn.hello
    recorder = EpisodeRecorder(dataset=msg.dataset, task=msg.task, notes=msg.notes, operator=conn.operator,
                               started_at=utcnow(), frame=hello.frame, calibration=conn.calibration,
                               meta={"session_id": conn.session_id, "device": hello.device,
                                     "joint_set": hello.joint_set, "client_frame": hello.frame,
                                     "hand_frame": "robot_base", "rate_hz": hello.rate_hz,
                                     "calibration": conn.calibration.as_pose(), "control": msg.control,
                                     "seed": seed})
    robot = None
    if msg.control != "none":
        try:
            robot = await asyncio.to_thread(RobotSession, msg.task, seed, msg.control, msg.frames_per_step,
                                            recorder, conn.emit)
        except ValueError as exc:
            raise ProtocolError("invalid_task", str(exc)) from None
        robot.set_clutch(conn.clutch)
        recorder.meta["control_hz"] = robot.control_hz
    conn.episode = Episode(recorder, robot)
    conn.emit({"type": "episode_started", "dataset": msg.dataset, "task": msg.task, "seed": seed,
               "control": msg.control, "control_hz": robot.control_hz if robot else 0.0})
    if robot is not None:
        robot.start()


_QUAT_NORM2_RANGE = ((1.0 - QUAT_NORM_TOLERANCE) ** 2, (1.0 + QUAT_NORM_TOLERANCE) ** 2)
# squared rows @ _SUMS = per row (|p|^2 + r^2, |q|^2, -|q|^2), each at most its _BOUNDS entry when plainly valid;
# the other weights are a negligible 1e-300 of the column's sign, never 0: inf * 0 would be NaN with a warning
_SUMS = np.full((8, 3), 1e-300) * [1.0, 1.0, -1.0]
_SUMS[[0, 1, 2, 7], 0], _SUMS[3:7, 1], _SUMS[3:7, 2] = 1.0, 1.0, -1.0
_BOUNDS = np.array([MAX_POSITION_M**2, _QUAT_NORM2_RANGE[1], -_QUAT_NORM2_RANGE[0]])
_all, _le = np.logical_and.reduce, np.less_equal  # without ndarray.all's Python-level wrapper


def _poses_plainly_valid(rows: np.ndarray) -> bool:
    """True when every (n, 8) row passes `_check_pose` whatever its flags (one product, one comparison).

    |p|^2 + r^2 <= MAX_POSITION_M^2 implies every coordinate and the radius within the bound. NaN fails
    every comparison and inf the bounds: any doubt goes to the exact check. An inf times one of the product's
    zeros is NaN, which numpy 2.4's matmul reports as an invalid value: expected here, so not warned.
    """
    with np.errstate(invalid="ignore"):
        return bool(_all(_le((rows * rows) @ _SUMS, _BOUNDS), axis=None))


def _check_pose(rows: np.ndarray, seq: int | None, flags: np.ndarray | None = None) -> None:
    """NaN/inf anywhere (the radius too), quaternions more than 1% off unit length, positions beyond MAX_POSITION_M.

    Quaternion checks apply to rows whose flags have ORIENTATION_VALID, position checks to POSITION_VALID;
    the flags are only looked at when some row fails (the common all-valid frame costs a few array ops).
    """
    if not np.isfinite(rows).all():
        raise ProtocolError("non_finite", "NaN or infinite value in a pose", seq=seq)
    rows = rows.reshape(-1, rows.shape[-1])
    quats = rows[:, 3:7]
    bad_q = np.abs(np.sqrt(np.einsum("ij,ij->i", quats, quats)) - 1.0) > QUAT_NORM_TOLERANCE
    if bad_q.any() and (flags is None or (bad_q & ((flags & ORIENTATION_VALID) != 0)).any()):
        raise ProtocolError("bad_quaternion", "a quaternion is more than 1% off unit length", seq=seq)
    bad_p = np.abs(rows[:, :3]).max(axis=1) > MAX_POSITION_M
    if bad_p.any() and (flags is None or (bad_p & ((flags & POSITION_VALID) != 0)).any()):
        raise ProtocolError("out_of_range", f"a position is more than {MAX_POSITION_M} m from the origin", seq=seq)


async def handle_hand_frame(conn: Connection, msg: HandFrameData) -> None:
    """Record a validated frame (codec.decode built its arrays); ack every ACK_EVERY accepted frames."""
    seq = msg.seq
    if seq == conn.last_seq:
        raise ProtocolError("duplicate_seq", f"frame {seq} was already received; ignored", seq=seq)
    if seq < conn.last_seq:
        raise ProtocolError("out_of_order", f"frame {seq} arrived after {conn.last_seq}; ignored", seq=seq)
    hello, t_server = conn.hello, conn.clock()
    joint_set = hello.joint_set
    hands = {side: rows_to_openxr26(joint_set, rows, flags, seq) for side, (rows, flags) in msg.hands.items()}
    if len(msg.rows) and not _poses_plainly_valid(msg.rows):  # every client row, before any remapping
        _check_pose(msg.rows, seq, msg.flags)
    head = msg.head
    if head is not None and not _poses_plainly_valid(head[None]):
        _check_pose(head[None], seq)
    age = conn.sync.age_s(msg.t_client_ns, t_server)
    stale = age > MAX_FRAME_AGE_S
    conn.flow.saw(age, t_server)
    conn.behind = age > BACKLOG_AGE_S
    conn.last_seq = seq
    episode = conn.episode
    if episode is not None:
        episode.recorder.add_frame(seq, msg.t_client_ns, t_server, hands, head, stale)
    conn.unacked += 1
    if conn.unacked >= ACK_EVERY:
        conn.unacked = 0
        conn.emit({"type": "ack", "last_seq": seq, "t_server_ns": t_server, "age_ms": round(age * 1e3, 1)})
    if episode is not None and episode.robot is not None:
        control = hands.get(CONTROL_HAND)
        fresh = (None if stale or control is None
                 else FreshFrame(*control, t_server, hello.frame, conn.calibration, seq))
        await episode.robot.offer(fresh)


async def handle_clutch(conn: Connection, msg: Clutch) -> None:
    conn.clutch = msg.engaged
    if conn.episode is not None and conn.episode.robot is not None:
        conn.episode.robot.set_clutch(msg.engaged)


async def handle_label(conn: Connection, msg: Label) -> None:
    if conn.episode is not None:
        conn.episode.recorder.label = msg.label
        if msg.notes:
            conn.episode.recorder.notes = "\n".join(filter(None, [conn.episode.recorder.notes, msg.notes]))
        return
    await conn.settled()  # the episode just ended is committed first
    if conn.last_episode_id is None:
        raise ProtocolError("no_episode", "no episode to label")
    await asyncio.to_thread(_relabel, conn.last_episode_id, msg.label, msg.notes)
    conn.emit({"type": "labelled", "episode_id": conn.last_episode_id, "label": msg.label})


def _relabel(episode_id: int, label: str, notes: str) -> None:
    from backend.db.engine import session_scope
    from backend.db.models import Episode as EpisodeRow

    with session_scope() as session:
        row = session.get(EpisodeRow, episode_id)
        row.label = label
        if notes:
            row.notes = "\n".join(filter(None, [row.notes, notes]))


async def handle_end_episode(conn: Connection, msg: EndEpisode) -> None:
    if conn.episode is None:
        raise ProtocolError("no_episode", "no episode in progress")
    await finish_episode(conn, status="complete")


async def finish_episode(conn: Connection, status: str) -> None:
    """Stop the robot and hand the episode (complete, or aborted on disconnect) to the saver.

    The commit runs behind the stream: the connection goes on reading frames (the next episode's, say)
    and `episode_saved` follows once the episode is committed, in one transaction.
    """
    episode, conn.episode = conn.episode, None
    if episode.robot is not None:
        await episode.robot.close()
    conn.saving = asyncio.ensure_future(_save(conn, episode.recorder, status))


async def _save(conn: Connection, recorder: EpisodeRecorder, status: str) -> None:
    try:
        episode_id, steps, frames = await run_in_saver(recorder.save, status)
    except Exception:  # noqa: BLE001 - reported to the client and logged, never lost silently
        log.exception("episode of session %s (%d frames) could not be saved", conn.session_id, recorder.num_frames)
        conn.emit({"type": "error", "code": "save_failed", "seq": None,
                   "message": "the episode could not be saved; see the gateway log"})
        return
    conn.last_episode_id = episode_id
    conn.emit({"type": "episode_saved", "episode_id": episode_id, "steps": steps, "hand_frames": frames,
               "status": status, "label": recorder.label})


async def handle_ping(conn: Connection, msg: Ping) -> None:
    conn.emit({"type": "pong", "t_client_ns": msg.t_client_ns, "t_server_ns": conn.clock()})


HANDLERS: dict[str, Callable[[Connection, Any], Awaitable[None]]] = {
    "hello": handle_hello, "calibrate": handle_calibrate, "start_episode": handle_start_episode,
    "hand_frame": handle_hand_frame, "clutch": handle_clutch, "label": handle_label,
    "end_episode": handle_end_episode, "ping": handle_ping,
}
