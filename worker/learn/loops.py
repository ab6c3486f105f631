"""Trainers: each advances one step at a time (an env step with its updates, or one BC update).

The runner owns logging, evaluation, checkpoints and cancellation; a trainer owns the environment, the
buffers and the agent. Observations enter buffers already normalised; rewards enter scaled.
Anti-forgetting remedies for BC+SAC and CL-SAC (and AWAC): the demonstrations live in their own buffer
that is never evicted and supply ``demo_ratio`` of every batch; the BC-initialised actor (with a reset,
small log-std) collects the first ``learning_starts`` steps instead of uniform noise; and the first
``critic_warmup_updates`` updates train only the critics so the actor is not pulled by an uncalibrated Q.
"""

from collections.abc import Callable

import numpy as np
import torch

from worker.learn.bc import BC, pretrain
from worker.learn.buffers import Batch, ReplayBuffer, concat
from worker.learn.config import CommonConfig
from worker.learn.demos import Demonstrations
from worker.learn.exploration import EpisodeOffset
from worker.learn.rng import isolated_rng

StopFn = Callable[[], bool]
DIAGNOSTIC_SEED = 7_919
"""Seed of the diagnostics' own RNG stream (offset by the update count, so batches vary over a run)."""
DIAGNOSTIC_BATCH = 256
"""Demonstration transitions the collapse diagnostics are computed on at every metrics flush."""


class Normaliser:
    """Fixed observation normalisation (identity when mean/std are None)."""

    def __init__(self, mean: np.ndarray | None = None, std: np.ndarray | None = None):
        self.mean = None if mean is None else np.asarray(mean, dtype=np.float32)
        self.std = None if std is None else np.asarray(std, dtype=np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        return obs if self.mean is None else (obs - self.mean) / self.std

    def pair(self) -> tuple[np.ndarray, np.ndarray] | None:
        return None if self.mean is None else (self.mean, self.std)


def demo_buffer(
    demos: Demonstrations, norm: Normaliser, reward_scale: float, device: torch.device, gamma: float
) -> ReplayBuffer:
    """The demonstrations as a replay buffer, each transition's floor its scaled return-to-go."""
    buf = ReplayBuffer(len(demos), demos.obs.shape[1], demos.actions.shape[1], device)
    buf.extend(
        norm(demos.obs),
        demos.actions,
        demos.rewards * reward_scale,
        norm(demos.next_obs),
        demos.terminals.astype(np.float32),
        demos.returns_to_go(gamma, reward_scale),
    )
    return buf


class _EnvStepper:
    """One environment with episode bookkeeping (returns, reward terms, events)."""

    def __init__(self, env, rng: np.random.Generator, norm: Normaliser):
        self.env, self.rng, self.norm = env, rng, norm
        self.finished: list[dict[str, float]] = []
        self.obs = self._reset()

    def _reset(self) -> np.ndarray:
        obs, _ = self.env.reset(seed=int(self.rng.integers(2**31 - 1)))
        self.episode = {"return": 0.0, "length": 0, "success": 0.0, "collision": 0.0, "contact": 0.0}
        return self.norm(obs)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, bool, bool]:
        """(obs, next_obs, reward, terminated, truncated); resets at episode end (obs then is the new one)."""
        obs = self.obs
        raw_next, reward, terminated, truncated, info = self.env.step(action)
        next_obs = self.norm(raw_next)
        ep = self.episode
        ep["return"] += float(reward)
        ep["length"] += 1
        ep["success"] = max(ep["success"], float(bool(info.get("success", info.get("is_success", False)))))
        ep["collision"] = max(ep["collision"], float(bool(info.get("collision", False))))
        ep["contact"] = max(ep["contact"], float(bool(info.get("contact", False))))
        for key, value in info.items():
            if key.startswith("reward/"):
                ep[key] = ep.get(key, 0.0) + float(value)
        if terminated or truncated:
            self.finished.append(ep)
            self.obs = self._reset()
        else:
            self.obs = next_obs
        return obs, next_obs, float(reward), bool(terminated), bool(truncated)

    def episode_metrics(self) -> dict[str, float]:
        if not self.finished:
            return {}
        eps, self.finished = self.finished, []
        out = {
            "charts/episodic_return": float(np.mean([e["return"] for e in eps])),
            "charts/episodic_length": float(np.mean([e["length"] for e in eps])),
            "charts/success_rate": float(np.mean([e["success"] for e in eps])),
            "charts/collision_rate": float(np.mean([e["collision"] for e in eps])),
            "charts/contact_rate": float(np.mean([e["contact"] for e in eps])),
            "charts/episodes": float(len(eps)),
        }
        for key in {k for e in eps for k in e if k.startswith("reward/")}:
            out[key] = float(np.mean([e.get(key, 0.0) for e in eps]))
        return out

    def close(self) -> None:
        self.env.close()


def _floats(metrics: dict[str, torch.Tensor]) -> dict[str, float]:
    return {k: float(v) for k, v in metrics.items()}


class OffPolicyTrainer:
    """SAC, BC+SAC, CL-SAC and AWAC: one env step, then ``updates_per_step`` gradient updates."""

    def __init__(
        self,
        algo: str,
        cfg: CommonConfig,
        agent,
        env,
        rng: np.random.Generator,
        norm: Normaliser,
        demos: ReplayBuffer | None,
        device: torch.device,
        offset: EpisodeOffset | None = None,
    ):
        self.algo, self.cfg, self.agent, self.device, self.demos = algo, cfg, agent, device, demos
        self.offset = offset
        obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
        self.replay = ReplayBuffer(
            min(cfg.buffer_size, max(cfg.total_env_steps, 1)), obs_dim, act_dim, device
        )
        self.stepper = _EnvStepper(env, rng, norm)
        self.rng, self.act_dim = rng, act_dim
        self.total_steps = cfg.total_env_steps
        self.updates = 0
        self.warmup_left = getattr(cfg, "critic_warmup_updates", 0)
        self.policy_driven = algo != "sac"  # BC-initialised or offline-trained actors collect from step 0
        self.n_demo = round(getattr(cfg, "demo_ratio", 0.0) * cfg.batch_size) if demos is not None else 0
        self.last: dict[str, torch.Tensor] = {}
        self.pretrain_metrics: dict[str, float] = {}

    def pretrain(self, should_stop: StopFn) -> None:
        """Phase 1: BC for BC+SAC / CL-SAC (and AWAC with bc_updates), then AWAC's offline updates on the demos."""
        cfg = self.cfg
        if self.algo in ("bc-sac", "cl-sac") or (self.algo == "awac" and cfg.bc_updates):
            loss = pretrain(
                self.agent.actor,
                self.demos,
                cfg.bc_updates,
                cfg.bc_lr,
                cfg.batch_size,
                cfg.bc_weight_decay,
                should_stop,
            )
            self.agent.actor.reset_log_std(cfg.init_log_std)
            self.pretrain_metrics = {"losses/bc_loss": loss}
        if self.algo in ("bc-sac", "cl-sac"):
            self.agent.freeze_prior()
        elif self.algo == "awac":
            self.agent.start_average()
            for i in range(cfg.offline_updates):
                self.last = self.agent.update(self.demos.sample(cfg.batch_size))
                if i % 100 == 0 and should_stop():
                    break
            self.pretrain_metrics = {**self.pretrain_metrics, **_floats(self.last)}

    def step(self, step: int) -> None:
        cfg = self.cfg
        obs = self.stepper.obs
        if step < cfg.learning_starts and not self.policy_driven:
            action = self.rng.uniform(-1.0, 1.0, self.act_dim).astype(np.float32)
        else:
            action = self.agent.act(torch.as_tensor(obs, device=self.device).unsqueeze(0))[0].cpu().numpy()
        if self.offset is not None and self.warmup_left > 0:
            episode_step = self.stepper.episode["length"]
            if episode_step == 0:
                self.offset.new_episode()
            action = self.offset.apply(action, episode_step)
        obs, next_obs, reward, terminated, truncated = self.stepper.step(action)
        self.replay.add(obs, action, reward * cfg.reward_scale, next_obs, terminated)
        if getattr(cfg, "actor_lr_decay", False) or getattr(cfg, "actor_lr_warmup_updates", 0):
            self.agent.set_actor_lr_fraction(self._actor_lr_fraction(step))
        if step + 1 >= cfg.learning_starts:
            for _ in range(cfg.updates_per_step):
                self._update()

    def _actor_lr_fraction(self, step: int) -> float:
        """The actor's learning rate now, as a fraction of actor_lr: warmup ramp times linear decay."""
        fraction = 1.0 - step / self.total_steps if getattr(self.cfg, "actor_lr_decay", False) else 1.0
        ramp = getattr(self.cfg, "actor_lr_warmup_updates", 0)
        if ramp:
            since_warmup = self.updates - (getattr(self.cfg, "critic_warmup_updates", 0) - self.warmup_left)
            fraction *= min(1.0, since_warmup / ramp)
        return fraction

    def _batch(self) -> Batch:
        """A training batch: replay, with ``demo_ratio`` of it from the demonstrations."""
        batch = self.replay.sample(self.cfg.batch_size - self.n_demo)
        return concat(batch, self.demos.sample(self.n_demo)) if self.n_demo else batch

    def _update(self) -> None:
        batch = self._batch()
        expert = (
            self.demos.sample_unique(self.cfg.expert_batch_size) if self.agent.needs_expert_batch else None
        )
        warming = self.warmup_left > 0
        # merged: with policy_delay the actor's metrics are those of its latest update
        self.last = {**self.last, **self.agent.update(batch, expert, update_actor=not warming)}
        self.warmup_left -= int(warming)
        self.updates += 1
        if warming and self.warmup_left == 0:
            self._critic_burst()

    def _critic_burst(self) -> None:
        """``critic_burst_updates`` critic-only updates on the data so far, before the actor's first."""
        metrics: dict[str, torch.Tensor] = {}
        for _ in range(getattr(self.cfg, "critic_burst_updates", 0)):
            metrics = self.agent.update(self._batch(), None, update_actor=False)
        self.last = {**self.last, **metrics}

    def metrics(self) -> dict[str, float]:
        """Training metrics and the collapse diagnostics; never moves the training RNG (see `isolated_rng`)."""
        out = {**self.pretrain_metrics, **_floats(self.last), **self.stepper.episode_metrics()}
        self.pretrain_metrics = {}
        if self.demos is not None:
            with torch.no_grad(), isolated_rng(self.device, DIAGNOSTIC_SEED + self.updates):
                out["diag/demo_mse"] = float(
                    (self.agent.actor.deterministic(self.demos.obs) - self.demos.actions).pow(2).mean()
                )
                if hasattr(self.agent, "diagnostics"):
                    out.update(self.agent.diagnostics(self.demos.sample_unique(DIAGNOSTIC_BATCH)))
        return out

    def policy_layers(self) -> tuple[list, str]:
        return getattr(self.agent, "exported_actor", self.agent.actor).mean_layers(), "tanh"

    def state_dict(self) -> dict:
        return {
            "agent": self.agent.state_dict(),
            "replay": self.replay.state_tensors(),
            "updates": self.updates,
            "warmup_left": self.warmup_left,
            **({"offset": self.offset.state_dict()} if self.offset is not None else {}),
        }

    def load_state_dict(self, state: dict) -> None:
        self.agent.load_state_dict(state["agent"])
        self.replay.load_state_tensors(state["replay"])
        self.updates, self.warmup_left = int(state["updates"]), int(state["warmup_left"])
        if self.offset is not None and "offset" in state:
            self.offset.load_state_dict(state["offset"])

    def close(self) -> None:
        self.stepper.close()


class OnPolicyTrainer:
    """PPO: collect ``n_steps`` transitions, then update."""

    def __init__(
        self,
        cfg: CommonConfig,
        agent,
        env,
        rng: np.random.Generator,
        norm: Normaliser,
        device: torch.device,
        should_stop: StopFn,
    ):
        self.cfg, self.agent, self.device, self.should_stop = cfg, agent, device, should_stop
        self.stepper = _EnvStepper(env, rng, norm)
        self.total_steps = cfg.total_env_steps
        self.updates = 0
        self.last: dict[str, torch.Tensor] = {}
        self.demos = None

    def pretrain(self, should_stop: StopFn) -> None:
        """PPO has no pretraining phase."""

    def step(self, step: int) -> None:
        obs_t = torch.as_tensor(self.stepper.obs, device=self.device).unsqueeze(0)
        action, log_prob, value = self.agent.policy_step(obs_t)
        env_action = action[0].clamp(-1.0, 1.0).cpu().numpy()
        _, next_obs, reward, terminated, truncated = self.stepper.step(env_action)
        next_t = torch.as_tensor(next_obs, device=self.device).unsqueeze(0)
        self.agent.store(
            obs_t[0],
            action[0],
            log_prob[0],
            value[0],
            reward * self.cfg.reward_scale,
            terminated,
            truncated,
            next_t,
        )
        if self.agent.full():
            current = torch.as_tensor(self.stepper.obs, device=self.device).unsqueeze(0)
            self.last = self.agent.update(current, self.should_stop)
            self.updates += 1

    def metrics(self) -> dict[str, float]:
        return {**_floats(self.last), **self.stepper.episode_metrics()}

    def policy_layers(self) -> tuple[list, str]:
        return self.agent.actor.mean_layers(), "clip"

    def state_dict(self) -> dict:
        return {"agent": self.agent.state_dict(), "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.agent.load_state_dict(state["agent"])
        self.updates = int(state["updates"])

    def close(self) -> None:
        self.stepper.close()


class BCTrainer:
    """Behaviour cloning alone: one step is one gradient update on the demonstrations."""

    def __init__(self, cfg: CommonConfig, agent: BC, demos: ReplayBuffer):
        self.cfg, self.agent, self.demos = cfg, agent, demos
        self.total_steps = cfg.bc_updates
        self.updates = 0
        self.last: dict[str, torch.Tensor] = {}

    def pretrain(self, should_stop: StopFn) -> None:
        """BC is its own single phase."""

    def step(self, step: int) -> None:
        self.last = self.agent.update(self.demos, self.cfg.batch_size)
        self.updates += 1

    def metrics(self) -> dict[str, float]:
        out = _floats(self.last)
        if "losses/bc_loss" in out:
            out["diag/demo_mse"] = out["losses/bc_loss"]
        return out

    def policy_layers(self) -> tuple[list, str]:
        return self.agent.actor.mean_layers(), "tanh"

    def state_dict(self) -> dict:
        return {"agent": self.agent.state_dict(), "updates": self.updates}

    def load_state_dict(self, state: dict) -> None:
        self.agent.load_state_dict(state["agent"])
        self.updates = int(state["updates"])

    def close(self) -> None:
        """No environment to close."""
