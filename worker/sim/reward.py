"""Eqs. 4-7 of the paper: distance, smoothness, event-driven and hand-pose terms (Table I defaults)."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from worker.sim.events import Events


@dataclass(frozen=True)
class RewardConfig:
    """Weights of eq. 4 and constants of eqs. 5-6 (the paper's Table I)."""

    xi1: float = 1000.0
    """Weight of the smoothness term r_smooth."""
    xi2: float = 1.0
    """Weight of the event-driven term r_succ."""
    xi3: float = 1.0
    """Weight of the hand-pose term r_pose."""
    z1: float = 1000.0
    """Success bonus."""
    z2: float = 100.0
    """Collision penalty."""
    z3: float = 60.0
    """Penalty for hand-object contact without completing the task."""
    z4: float = 7.0
    """Pose slope when cos(psi) <= lambda_th."""
    z5: float = 80.0
    """Pose slope when cos(psi) > lambda_th."""
    lambda_th: float = 0.75
    """Geometric-reasoning threshold on cos(psi)."""
    hold_terminal_events: bool = True
    """Charge a success or collision that ends the episode as held for several steps (task revisions 3-4,
    docs/sim.md); False charges it once, as revision 2 did."""
    held_steps: int | None = 50
    """Steps a held event is charged for, whatever step it came at (revision 4): the terminal reward then
    depends on the state alone, as the 20-d state does not carry t. None charges the steps the episode had
    left, T - t + 1 (revision 3), so the same success paid up to 4x more early than late."""

    def __post_init__(self) -> None:
        if self.held_steps is not None and self.held_steps < 1:
            raise ValueError(f"held_steps must be a positive number of steps or None, not {self.held_steps}.")

    @classmethod
    def from_options(cls, options: dict[str, float] | RewardConfig | None) -> RewardConfig:
        if options is None or isinstance(options, RewardConfig):
            return options or cls()
        valid = {f.name for f in fields(cls)}
        unknown = set(options) - valid
        if unknown:
            raise ValueError(f"Unknown reward parameter(s) {sorted(unknown)}. Available: {sorted(valid)}")
        return cls(**options)


def cos_psi(n_hand: np.ndarray, hand_centre: np.ndarray, object_centre: np.ndarray) -> float:
    """Eq. 7: alignment of the palm normal with the direction from the hand to the object."""
    n_hand, d = np.asarray(n_hand, dtype=float), np.asarray(object_centre, float) - np.asarray(hand_centre, float)
    denom = np.linalg.norm(n_hand) * np.linalg.norm(d)
    return float(np.dot(n_hand, d) / denom) if denom > 1e-9 else 1.0


def event_reward(events: Events, cfg: RewardConfig, steps_held: int = 1) -> float:
    """Eq. 5, one value per step with priority success > collision > contact.

    ``steps_held``: the steps a success or a collision is charged for. One that ends the episode holds (the
    object stays lifted, the arm stays stopped), so the env charges Z1 or -Z2 for each step it is held
    (``RewardConfig.held_steps``, docs/sim.md)."""
    if events.success:
        return cfg.z1 * steps_held
    if events.collision:
        return -cfg.z2 * steps_held
    if events.contact:
        return -cfg.z3
    return 0.0


def pose_reward(cos: float, cfg: RewardConfig) -> float:
    """Eq. 6."""
    slope = cfg.z4 if cos <= cfg.lambda_th else cfg.z5
    return slope * (cos - cfg.lambda_th)


def reward_terms(
    dist_sq: float, prev_dist_sq: float, events: Events, cos: float, cfg: RewardConfig, steps_held: int = 1
) -> dict[str, float]:
    """Eq. 4 split into its weighted terms; ``reward/total`` is their sum."""
    terms = {
        "reward/dist": -dist_sq,
        "reward/smooth": cfg.xi1 * (prev_dist_sq - dist_sq),
        "reward/succ": cfg.xi2 * event_reward(events, cfg, steps_held),
        "reward/pose": cfg.xi3 * pose_reward(cos, cfg),
    }
    terms["reward/total"] = sum(terms.values())
    return terms
