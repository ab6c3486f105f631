"""The simulated robot: one sim env, stepped at the control rate from the latest command, or by a policy."""

from __future__ import annotations

import base64
import hashlib
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from gateway.protocol import HEARTBEAT_TIMEOUT_S


class NoPolicy(Exception):
    """`run_episodes` before a successful `load_policy`."""


class SimRobot:
    """State and commands of one simulated arm-hand (not thread-safe: the server serialises access)."""

    def __init__(self, task: str) -> None:
        import worker.sim
        from worker.sim.env import CONTROL_HZ

        self.task, self.control_hz = task, float(CONTROL_HZ)
        self.env = worker.sim.make_env(task)
        self.obs, _ = self.env.reset(seed=0)
        self.step_index, self.done, self.episode_return = 0, False, 0.0
        self.command: tuple[np.ndarray, float] | None = None
        self.policy: Any = None
        self.policy_sha: str | None = None

    def reset(self, seed: int | None) -> dict[str, Any]:
        self.obs, _ = self.env.reset(seed=seed)
        self.step_index, self.done, self.episode_return, self.command = 0, False, 0.0, None
        return self.state(np.zeros(8, dtype=np.float32), 0.0, {}, None)

    def set_command(self, action: list[float]) -> None:
        a = np.asarray(action, dtype=np.float32)
        if not np.isfinite(a).all():
            raise ValueError("action holds NaN or inf")
        self.command = (np.clip(a, -1.0, 1.0), time.monotonic())

    def tick(self) -> dict[str, Any]:
        """One control step from the latest command; holds (zero arm increments) when it is older than 0.5 s."""
        hold = None
        if self.command is None or time.monotonic() - self.command[1] > HEARTBEAT_TIMEOUT_S:
            hold = "heartbeat"
            hand = self.command[0][6:] if self.command is not None else np.array([-1.0, -1.0])
            action = np.concatenate([np.zeros(6), hand]).astype(np.float32)
        else:
            action = self.command[0]
        self.obs, reward, terminated, truncated, info = self.env.step(action)
        self.step_index += 1
        self.episode_return += float(reward)
        self.done = bool(terminated or truncated)
        return self.state(action, float(reward), info, hold)

    def state(self, action: np.ndarray, reward: float, info: dict[str, Any], hold: str | None) -> dict[str, Any]:
        env = self.env.unwrapped
        arm_q, hand = env.robot.joint_positions()
        ee_p, ee_q = env.robot.end_effector_pose()
        obj_p, obj_q = env.object_pose()
        return {"type": "robot_state", "step": self.step_index, "t_server_ns": time.time_ns(),
                "obs": [float(x) for x in self.obs], "arm_q": arm_q.tolist(), "hand": hand.tolist(),
                "ee": {"p": [float(x) for x in ee_p], "q": [float(x) for x in ee_q]},
                "object": {"p": [float(x) for x in obj_p], "q": [float(x) for x in obj_q]},
                "action": [float(x) for x in action], "reward": reward,
                "reward_terms": {k[7:]: float(v) for k, v in info.items() if k.startswith("reward/")},
                "events": {k: bool(info.get(k, False)) for k in ("success", "collision", "contact")},
                "hold": hold, "done": self.done}

    def load_policy(self, weights_b64: str, config: dict[str, Any], sha256: str) -> str:
        """Check the weights' sha256, then load them (safetensors + JSON: nothing is unpickled)."""
        try:
            weights = base64.b64decode(weights_b64, validate=True)
        except ValueError as exc:
            raise ValueError(f"weights_b64 is not valid base64 ({exc})") from None
        digest = hashlib.sha256(weights).hexdigest()
        if digest != sha256:
            raise PermissionError(f"sha256 mismatch: weights hash to {digest}")
        from worker.learn.policy import LoadedPolicy

        policy = LoadedPolicy.from_bytes(weights, config)
        action = np.asarray(policy.act(self.obs))
        if action.shape != (8,):
            raise ValueError(f"policy returns actions of shape {action.shape}, expected (8,)")
        self.policy, self.policy_sha = policy, digest
        return digest

    def run_episodes(self, n: int, seed: int, report: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
        """Evaluate the loaded policy for `n` episodes (seeds seed..seed+n-1), as fast as the sim runs."""
        if self.policy is None:
            raise NoPolicy("no policy loaded; send load_policy first")
        results = []
        for i in range(n):
            obs, _ = self.env.reset(seed=seed + i)
            ret, steps, info, done = 0.0, 0, {}, False
            while not done:
                obs, reward, terminated, truncated, info = self.env.step(np.asarray(self.policy.act(obs), np.float32))
                ret, steps, done = ret + float(reward), steps + 1, bool(terminated or truncated)
            result = {"type": "episode_result", "index": i, "seed": seed + i, "success": bool(info.get("success")),
                      "collision": bool(info.get("collision")), "return": ret, "steps": steps}
            results.append(result)
            report(result)
        self.obs, _ = self.env.reset(seed=seed)
        self.step_index, self.done = 0, False
        return {"type": "run_summary", "n": n, "seed": seed, "policy_sha256": self.policy_sha,
                "successes": sum(r["success"] for r in results),
                "success_rate": sum(r["success"] for r in results) / n,
                "mean_return": float(np.mean([r["return"] for r in results])),
                "mean_steps": float(np.mean([r["steps"] for r in results]))}

    def close(self) -> None:
        self.env.close()
