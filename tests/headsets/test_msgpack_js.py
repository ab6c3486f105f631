"""The page's own msgpack codec (frontend/static/teleop/msgpack.js) against Python's msgpack, in Chromium."""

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
