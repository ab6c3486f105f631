"""A robot endpoint loads a deployed policy without importing torch.

Importing torch costs seconds of CPU (4 s at load 4 on two cores); when the robot paid it on its first
`load_policy`, a deployment under load outlasted the dashboard test's 5-s wait for it.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

from tests.api.robot_endpoints import exported_policy
from tests.utils.processes import REPO_ROOT

LOAD = """
import base64, hashlib, json, sys
from worker.robot.sim_robot import SimRobot
weights, config = open(sys.argv[1], "rb").read(), json.load(open(sys.argv[2]))
robot = SimRobot("bottle")
sha = robot.load_policy(base64.b64encode(weights).decode(), config, hashlib.sha256(weights).hexdigest())
print(json.dumps({"sha": sha, "action": robot.policy.act(robot.obs).tolist(), "torch": "torch" in sys.modules}))
"""


def test_robot_loads_a_policy_without_importing_torch(tmp_path: Path) -> None:
    weights, config = exported_policy(3)
    (tmp_path / "w.safetensors").write_bytes(weights)
    (tmp_path / "c.json").write_text(json.dumps(config))
    out = subprocess.run([sys.executable, "-c", LOAD, str(tmp_path / "w.safetensors"), str(tmp_path / "c.json")],
                         cwd=REPO_ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["sha"] == hashlib.sha256(weights).hexdigest() and len(got["action"]) == 8
    assert got["torch"] is False
