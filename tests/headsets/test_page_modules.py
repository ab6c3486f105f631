"""The page's own modules in Chromium against the Python side: the msgpack codec (frontend/static/teleop/msgpack.js)
against Python's msgpack, the palm calibration and its inverse (hands.js) against the gateway's transform."""

from __future__ import annotations

import msgpack

ENCODE = """async () => {
  const { encode, asFloat } = await import('/static/teleop/msgpack.js');
  const frame = { type: 'hand_frame', seq: 70000, t_client_ns: 1718000000123456789n,
    hands: { right: { joints: [{ p: new Float64Array([0, 1.5, -0.25]), q: new Float64Array([0, 0, 0, 1]),
                                 r: asFloat(0), flags: 15 }] } },
    neg: [-1, -33, -200, -40000, -3000000000], big: [200, 70000, 5000000000], ok: true, none: null,
    text: 'é'.repeat(40) };
  return Array.from(encode(frame)); }"""
DECODE = """async (bytes) => {
  const { decode } = await import('/static/teleop/msgpack.js');
  const v = decode(new Uint8Array(bytes));
  return { ...v, t_server_ns: String(v.t_server_ns), kind: typeof v.t_server_ns }; }"""


def test_page_codec_matches_python_msgpack(page_for) -> None:  # noqa: ANN001
    page = page_for("read")
    page.goto("/teleop")
    got = msgpack.unpackb(bytes(page.evaluate(ENCODE)))
    joint = got["hands"]["right"]["joints"][0]
    assert joint == {"p": [0.0, 1.5, -0.25], "q": [0.0, 0.0, 0.0, 1.0], "r": 0.0, "flags": 15}
    assert all(type(v) is float for v in [*joint["p"], *joint["q"], joint["r"]])  # floats stay floats
    assert type(joint["flags"]) is int and got["t_client_ns"] == 1718000000123456789 and got["seq"] == 70000
    assert got["neg"] == [-1, -33, -200, -40000, -3000000000] and got["big"] == [200, 70000, 5000000000]
    assert got["ok"] is True and got["none"] is None and got["text"] == "é" * 40

    server = {"type": "pong", "t_client_ns": None, "t_server_ns": 1718000000987654321, "x": [1.25, -7, "s" * 300],
              "m": {"k": False}}
    back = page.evaluate(DECODE, list(msgpack.packb(server, use_bin_type=True)))
    assert back["t_server_ns"] == "1718000000987654321" and back["kind"] == "bigint"  # beyond 2^53: exact
    assert back["x"] == [1.25, -7, "s" * 300] and back["m"] == {"k": False} and back["t_client_ns"] is None


CALIBRATE = """async ([joints, point]) => {
  const { baseToWorld, calibrationFromPalm, palmCentre } = await import('/static/teleop/hands.js');
  const hand = joints.map((p) => ({ p: new Float64Array(p) }));
  const cal = calibrationFromPalm(hand), c = { p: Array.from(cal.p), q: Array.from(cal.q) };
  return { cal: c, palm: palmCentre(hand), back: baseToWorld(c, point) }; }"""


def test_page_calibration_and_its_inverse_agree_with_the_gateway(page_for) -> None:  # noqa: ANN001
    """The page's palm calibration, applied by the gateway's own code, puts the palm at the base origin with the
    fingers along +x; the page's inverse (the robot marker) takes a base point back to the same world point."""
    import numpy as np

    from gateway.frames import Calibration

    rng = np.random.default_rng(3)
    joints = rng.normal(0, 0.05, (25, 3)) + [0.2, 1.1, -0.4]  # webxr25 positions: wrist 0, middle proximal 11
    page = page_for("read")
    page.goto("/teleop")
    point = [0.4, -0.1, 0.3]
    out = page.evaluate(CALIBRATE, [joints.tolist(), point])
    cal = Calibration.from_pose(out["cal"]["p"], out["cal"]["q"])
    to_base = lambda p: cal.rotation @ np.asarray(p) + cal.translation  # noqa: E731
    assert np.allclose(to_base(out["palm"]), 0, atol=1e-9)
    fingers = to_base(joints[11]) - to_base(joints[0])
    assert fingers[0] > 0 and abs(fingers[1]) < 1e-9  # forward and level in the base frame
    assert np.allclose(to_base(out["back"]), point, atol=1e-9)
