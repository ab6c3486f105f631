"""Run a check script in the loaders venv (the real lerobot and robomimic) and read the JSON it prints."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
from pathlib import Path
from typing import Any

HERE = Path(__file__).parent
REQUIREMENTS = HERE / "loaders-requirements.txt"
LOADERS_VENV = Path(os.environ.get("DEXLAB_LOADERS_VENV") or Path.home() / ".cache" / "dexlab" /
                    f"loaders-{hashlib.sha256(REQUIREMENTS.read_bytes()).hexdigest()[:12]}")
"""Where scripts/ensure-test-tools.sh builds the venv (the same path: named by the requirements' hash)."""


def run_check(script: str, *args: str | Path, timeout: float = 240) -> dict[str, Any]:
    """`script` (a file beside this one) run by the loaders' Python on `args`; returns its JSON report."""
    assert (LOADERS_VENV / ".complete").exists(), (f"{LOADERS_VENV} is missing: run `bash scripts/ensure-test-tools.sh`"
                                                  " (it builds the venv with the real dataset loaders)")
    env = {"PATH": os.environ.get("PATH", ""), "HOME": os.environ.get("HOME", "/tmp"), "HF_HUB_OFFLINE": "1",
           "HF_DATASETS_OFFLINE": "1", "HF_HOME": str(Path(args[0]).parent / "hf-home"),
           "CUDA_VISIBLE_DEVICES": "", "PYTHONWARNINGS": "ignore"}
    done = subprocess.run([str(LOADERS_VENV / "bin" / "python"), str(HERE / script), *map(str, args)], env=env,
                          timeout=timeout, capture_output=True, text=True)
    assert done.returncode == 0, f"{script} failed:\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}"
    return json.loads(done.stdout.strip().splitlines()[-1])
