"""The `probe` job: exercises queue, progress, heartbeat, cancellation and recovery without training."""

from __future__ import annotations

import time

from backend.db.models import Run
from worker.jobs.progress import ProgressChannel


def run_probe(run: Run, channel: ProgressChannel) -> dict[str, float]:
    """Count `config.steps` steps of `config.step_seconds` each, reporting progress and a metric."""
    steps = int(run.config.get("steps", 10))
    step_seconds = float(run.config.get("step_seconds", 0.1))
    start = run.current_step if run.attempts > 1 else 0
    for step in range(start, steps):
        channel.check_cancelled()
        time.sleep(step_seconds)
        channel.log_metrics(step, {"probe/step": float(step)})
        channel.report(step + 1, steps, f"probe step {step + 1}/{steps}")
    return {"steps": float(steps)}
