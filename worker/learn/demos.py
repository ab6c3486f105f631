"""Expert demonstrations as flat transition arrays (numpy only)."""

import hashlib
from dataclasses import dataclass

import numpy as np

OBS_DIM = 20
ACT_DIM = 8


@dataclass(frozen=True)
class Demonstrations:
    """Transitions of all expert episodes, concatenated in episode order."""

    obs: np.ndarray
    """(N, 20) float32 states."""
    actions: np.ndarray
    """(N, 8) float32 expert actions."""
    rewards: np.ndarray
    """(N,) float32 rewards."""
    next_obs: np.ndarray
    """(N, 20) float32 following states (the state itself at an episode's last step)."""
    terminals: np.ndarray
    """(N,) bool: the episode ended at this step (done flag)."""
    n_episodes: int
    """Number of episodes the transitions came from."""

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    @classmethod
    def from_episode_arrays(cls, episodes: list[dict[str, np.ndarray]]) -> "Demonstrations":
        """Build from per-episode arrays named as in episode storage.

        Each dict holds ``observation.state`` (T,20), ``action`` (T,8), ``next.reward`` (T,) and
        ``next.done`` (T,). next_obs[t] is state[t+1]; the last step uses its own state, with the
        terminal flag equal to its done flag.
        """
        if not episodes:
            raise ValueError("No demonstration episodes given")
        parts: dict[str, list[np.ndarray]] = {k: [] for k in ("obs", "act", "rew", "next", "term")}
        for i, ep in enumerate(episodes):
            missing = {"observation.state", "action", "next.reward", "next.done"} - set(ep)
            if missing:
                raise ValueError(f"Episode {i} lacks arrays {sorted(missing)}")
            obs = np.asarray(ep["observation.state"], dtype=np.float32)
            act = np.asarray(ep["action"], dtype=np.float32)
            rew = np.asarray(ep["next.reward"], dtype=np.float32).reshape(-1)
            done = np.asarray(ep["next.done"], dtype=bool).reshape(-1)
            t = obs.shape[0]
            if (
                obs.shape != (t, OBS_DIM)
                or act.shape != (t, ACT_DIM)
                or rew.shape != (t,)
                or done.shape != (t,)
            ):
                raise ValueError(
                    f"Episode {i} has inconsistent shapes: state {obs.shape}, action {act.shape}, "
                    f"reward {rew.shape}, done {done.shape}; expected (T,{OBS_DIM}), (T,{ACT_DIM}), (T,)"
                )
            if t == 0:
                continue
            nxt = np.concatenate([obs[1:], obs[-1:]], axis=0)
            term = np.zeros(t, dtype=bool)
            term[-1] = done[-1]
            for key, arr in zip(parts, (obs, act, rew, nxt, term), strict=True):
                parts[key].append(arr)
        if not parts["obs"]:
            raise ValueError("All demonstration episodes are empty")
        return cls(
            obs=np.concatenate(parts["obs"]),
            actions=np.concatenate(parts["act"]),
            rewards=np.concatenate(parts["rew"]),
            next_obs=np.concatenate(parts["next"]),
            terminals=np.concatenate(parts["term"]),
            n_episodes=len(parts["obs"]),
        )

    def digest(self) -> str:
        """The first 16 hex digits of a sha256 over every array: two datasets with the same name but another
        digest are different recordings (a fresh machine's gateway records them anew, docs/results.md D22)."""
        h = hashlib.sha256()
        for array in (self.obs, self.actions, self.rewards, self.next_obs, self.terminals):
            h.update(np.ascontiguousarray(array).tobytes())
        return h.hexdigest()[:16]

    def returns_to_go(self, gamma: float, reward_scale: float = 1.0) -> np.ndarray:
        """(N,) discounted return each transition's episode earned from that step on, rewards times
        ``reward_scale``. An episode ends at a terminal step or where next_obs is not the following obs."""
        rewards = self.rewards.astype(np.float64) * reward_scale
        ends = self.terminals.copy()
        ends[:-1] |= np.any(self.next_obs[:-1] != self.obs[1:], axis=1)
        out = np.zeros(len(self), dtype=np.float64)
        running = 0.0
        for t in range(len(self) - 1, -1, -1):
            running = rewards[t] + (0.0 if ends[t] else gamma * running)
            out[t] = running
        return out.astype(np.float32)

    def normalisation(self) -> tuple[np.ndarray, np.ndarray]:
        """Mean and std of the demonstration states (std floored at 1e-2)."""
        return self.obs.mean(axis=0), np.maximum(self.obs.std(axis=0), 1e-2)
