"""run_training: one training job end to end (resume, train, evaluate, checkpoint, export).

Steps are environment steps (BC: gradient updates). Metrics are flushed at most once per step, so the
steps given to ``hooks.log_metrics`` strictly increase within a run; a resumed run starts after its
checkpoint's step and never re-logs earlier steps. Cancellation is polled every 0.2 s (and inside BC
pretraining, PPO updates and evaluations), so a run stops within a second or two of ``should_stop``.
On cancel the run writes a final checkpoint, so resuming continues exactly where it stopped; hooks
are asked right after every checkpoint, so a stop requested there takes effect at that step.
"""

import json
import pathlib
import time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import torch
from safetensors.torch import load as load_tensors

from worker.learn import checkpoint
from worker.learn.config import config_object, resolve_config
from worker.learn.demos import Demonstrations
from worker.learn.evaluation import EVAL_SEED_OFFSET, convergence, evaluate
from worker.learn.exploration import EpisodeOffset
from worker.learn.loops import BCTrainer, Normaliser, OffPolicyTrainer, OnPolicyTrainer, demo_buffer
from worker.learn.policy import LoadedPolicy, export_policy, sha256

OFFSET_SEED = 104_729
"""Added to the run seed for the warm-up offsets' own RNG stream (see `EpisodeOffset`)."""


class TrainingHooks(Protocol):
    def log_metrics(self, step: int, metrics: dict[str, float]) -> None: ...

    def progress(self, done_steps: int, total_steps: int) -> None: ...

    def should_stop(self) -> bool: ...

    def on_checkpoint(self, step: int, path: pathlib.Path) -> None: ...


@dataclass
class TrainingResult:
    status: str
    """"succeeded" or "cancelled"."""
    step: int
    policy_tensors: dict[str, torch.Tensor]
    policy_config: dict
    policy_bytes: bytes
    evaluation: dict | None
    evaluations: list[dict] = field(default_factory=list)
    convergence: dict | None = None


class _Stopper:
    """Polls hooks.should_stop at most every ``interval`` seconds; once True it stays True."""

    def __init__(self, hooks: TrainingHooks, interval: float = 0.2):
        self.hooks, self.interval, self.next_poll, self.stopped = hooks, interval, 0.0, False

    def __call__(self) -> bool:
        if not self.stopped and time.monotonic() >= self.next_poll:
            self.poll()
        return self.stopped

    def poll(self) -> bool:
        """Ask the hooks now, regardless of the interval."""
        self.stopped = self.stopped or bool(self.hooks.should_stop())
        self.next_poll = time.monotonic() + self.interval
        return self.stopped


def pick_device(device: str) -> torch.device:
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def _default_env_factory(task: str):
    import worker.sim

    return lambda seed: worker.sim.make_env(task)


def _build(
    algo: str,
    cfg,
    env_factory,
    seed: int,
    rng,
    norm: Normaliser,
    demos: Demonstrations | None,
    device: torch.device,
    stop: _Stopper,
):
    from worker.learn.demos import ACT_DIM, OBS_DIM
    from worker.sim.env import EPISODE_STEPS

    needs_demos = algo in ("bc", "bc-sac", "cl-sac", "awac")
    if needs_demos and (demos is None or len(demos) == 0):
        raise ValueError(f"Algorithm {algo!r} needs demonstrations")
    demos_buf = (
        demo_buffer(demos, norm, cfg.reward_scale, device, cfg.gamma) if demos is not None and needs_demos else None
    )
    if algo == "bc":
        from worker.learn.bc import BC

        return BCTrainer(cfg, BC.from_config(cfg, OBS_DIM, ACT_DIM, device), demos_buf)
    env = env_factory(seed)
    if not getattr(cfg, "collisions_end_training_episodes", True):
        if not hasattr(env.unwrapped, "terminate_on_collision"):
            raise ValueError("collisions_end_training_episodes=false needs an env with terminate_on_collision")
        env.unwrapped.terminate_on_collision = False
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    if algo == "ppo":
        from worker.learn.ppo import PPO

        return OnPolicyTrainer(cfg, PPO(cfg, obs_dim, act_dim, device), env, rng, norm, device, stop)
    if algo == "awac":
        from worker.learn.awac import AWAC as Agent
    elif algo == "cl-sac":
        from worker.learn.cl_sac import CLSAC as Agent
    else:
        from worker.learn.sac import SAC as Agent
    offset_std = getattr(cfg, "warmup_offset_std", 0.0)
    offset = (
        EpisodeOffset(offset_std, cfg.warmup_offset_steps, EPISODE_STEPS, act_dim, seed + OFFSET_SEED)
        if offset_std
        else None
    )
    return OffPolicyTrainer(
        algo, cfg, Agent(cfg, obs_dim, act_dim, device), env, rng, norm, demos_buf, device, offset
    )


def run_training(
    *,
    algo: str,
    task: str,
    config: dict,
    seed: int,
    demos: Demonstrations | None,
    hooks: TrainingHooks,
    checkpoint_dir: pathlib.Path,
    device: str = "auto",
    env_factory=None,
) -> TrainingResult:
    """Train ``algo`` on ``task``; resumes from the newest complete checkpoint in ``checkpoint_dir``.

    ``config`` is a (possibly partial) config dict: it is resolved again against its ``preset``.
    """
    cfg_dict = resolve_config(algo, config.get("preset", "fast"), config)
    cfg = config_object(cfg_dict)
    dev = pick_device(device)
    if cfg.torch_threads > 0 and dev.type == "cpu":
        torch.set_num_threads(cfg.torch_threads)
    env_factory = env_factory or _default_env_factory(task)
    checkpoint_dir = pathlib.Path(checkpoint_dir)
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if cfg.obs_norm == "demos" and demos is None:
        raise ValueError("obs_norm='demos' needs demonstrations")
    norm = Normaliser(*demos.normalisation()) if cfg.obs_norm == "demos" else Normaliser()
    stop = _Stopper(hooks)
    trainer = _build(algo, cfg, env_factory, seed, rng, norm, demos, dev, stop)
    session = _Session(
        algo, task, cfg_dict, cfg, seed, trainer, hooks, checkpoint_dir, env_factory, norm, stop, rng,
        fingerprint=training_fingerprint(task, seed, cfg_dict, demos),
    )
    try:
        return session.run()
    finally:
        trainer.close()


def training_fingerprint(task: str, seed: int, cfg_dict: dict, demos: Demonstrations | None) -> dict[str, object]:
    """What a checkpoint must match, besides its algorithm, to be resumed: task, seed, resolved config and
    demonstrations.

    Checkpoints live under the run's id, and a fresh database numbers its runs from 1 again, so a stale data
    directory can hold another training's checkpoints under this run's id."""
    config = json.dumps(cfg_dict, sort_keys=True, default=list)
    return {"task": task, "seed": seed, "config": sha256(config.encode())[:16],
            "demos": demos.digest() if demos is not None else None}


class _Session:
    """The step loop with logging, evaluation, checkpoints and cancellation around a trainer."""

    def __init__(
        self, algo, task, cfg_dict, cfg, seed, trainer, hooks, checkpoint_dir, env_factory, norm, stop, rng,
        fingerprint: dict[str, object],
    ):
        self.algo, self.task, self.cfg_dict, self.cfg, self.seed = algo, task, cfg_dict, cfg, seed
        self.trainer, self.hooks, self.dir, self.env_factory = trainer, hooks, checkpoint_dir, env_factory
        self.norm, self.stop, self.rng = norm, stop, rng
        self.step, self.evals, self.wall_offset, self.last_logged = 0, [], 0.0, -1
        self.last_eval: dict | None = None
        self.last_checkpoint = 0
        self.fingerprint = fingerprint

    def run(self) -> TrainingResult:
        cfg, trainer = self.cfg, self.trainer
        self.t0 = time.monotonic()
        if not self._resume():
            trainer.pretrain(self.stop)
            self.t_flush, self.step_flush, self.updates_flush = time.monotonic(), 0, trainer.updates
        total = trainer.total_steps
        self.hooks.progress(self.step, total)
        while self.step < total and not self.stop():
            trainer.step(self.step)
            self.step += 1
            evaluated = bool(cfg.eval_every) and self.step % cfg.eval_every == 0
            extra = self._evaluate() if evaluated else {}
            now = time.monotonic()
            if (
                evaluated
                or self.step - self.step_flush >= cfg.log_every
                or now - self.t_flush >= cfg.log_interval_s
            ):
                self._flush(extra, total)
            if cfg.checkpoint_every and self.step % cfg.checkpoint_every == 0:
                self._checkpoint()
                self.stop.poll()
        cancelled = self.stop() and self.step < total
        if not cancelled and (self.last_eval is None or self.evals[-1]["step"] != self.step):
            extra = self._evaluate()
            self._flush(extra, total)
        elif self.last_logged < self.step:
            self._flush({}, total)
        if cancelled and self.step > self.last_checkpoint:
            self._checkpoint()
        return self._result("cancelled" if cancelled else "succeeded")

    def _wall(self) -> float:
        return self.wall_offset + time.monotonic() - self.t0

    def _flush(self, extra: dict[str, float], total: int) -> None:
        now = time.monotonic()
        dt = max(now - self.t_flush, 1e-9)
        metrics = {**self.trainer.metrics(), **extra}
        metrics["perf/env_steps_per_s" if self.algo != "bc" else "perf/steps_per_s"] = (
            self.step - self.step_flush
        ) / dt
        metrics["perf/updates_per_s"] = (self.trainer.updates - self.updates_flush) / dt
        self.hooks.log_metrics(self.step, metrics)
        self.hooks.progress(self.step, total)
        self.t_flush, self.step_flush, self.updates_flush, self.last_logged = (
            now,
            self.step,
            self.trainer.updates,
            self.step,
        )

    def _policy(self) -> tuple[bytes, dict]:
        layers, output = self.trainer.policy_layers()
        return export_policy(
            layers,
            algorithm=self.algo,
            output=output,
            normalisation=self.norm.pair(),
            extra={"task": self.task, "seed": self.seed, "step": self.step, "config": self.cfg_dict},
        )

    def _evaluate(self) -> dict[str, float]:
        """Evaluate the exported policy itself (what the robot will run) on fixed seeds."""
        t = time.monotonic()
        policy = LoadedPolicy.from_bytes(*self._policy())
        summary = evaluate(
            policy.act,
            self.env_factory,
            self.cfg.eval_episodes,
            seed=self.seed + EVAL_SEED_OFFSET,
            should_stop=self.stop,
        )
        self.t_flush += time.monotonic() - t  # keep evaluation time out of the training throughput
        if summary.n_episodes == 0:
            return {}
        self.last_eval = summary.to_dict()
        self.evals.append(
            {
                "step": self.step,
                "wall_s": self._wall(),
                "success_rate": summary.success_rate,
                "mean_reward": summary.mean_reward,
            }
        )
        return {
            "eval/success_rate": summary.success_rate,
            "eval/mean_reward": summary.mean_reward,
            "eval/std_reward": summary.std_reward,
            "eval/collision_rate": summary.collision_rate,
            "eval/contact_rate": summary.contact_rate,
            "eval/dropped_rate": summary.dropped_rate,
        }

    def _checkpoint(self) -> None:
        state = {
            "trainer": self.trainer.state_dict(),
            "step": self.step,
            "evals": self.evals,
            "last_eval": self.last_eval,
            "wall_s": self._wall(),
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": self.rng.bit_generator.state,
            "algorithm": self.algo,
            "fingerprint": self.fingerprint,
        }
        if torch.cuda.is_available():
            state["cuda_rng"] = torch.cuda.get_rng_state_all()
        path = checkpoint.save(self.dir, self.step, state, keep=self.cfg.keep_checkpoints)
        self.last_checkpoint = self.step
        self.hooks.on_checkpoint(self.step, path)

    def _resume(self) -> bool:
        latest = checkpoint.load_latest(self.dir)
        if latest is None:
            return False
        step, state = latest
        if state["algorithm"] != self.algo:
            raise ValueError(f"Checkpoint in {self.dir} is for {state['algorithm']!r}, not {self.algo!r}")
        theirs = state.get("fingerprint")  # None: written before checkpoints carried one
        if theirs is not None and theirs != self.fingerprint:
            differ = ", ".join(f"{k} {theirs.get(k)!r} there, {v!r} here"
                               for k, v in self.fingerprint.items() if theirs.get(k) != v)
            raise ValueError(f"Checkpoint in {self.dir} belongs to another training ({differ}), left there by "
                             "another database's run of the same id: move the directory away to train this "
                             "run from the start (nothing was overwritten)")
        self.trainer.load_state_dict(state["trainer"])
        self.step, self.evals, self.last_eval = step, list(state["evals"]), state["last_eval"]
        self.wall_offset, self.last_logged, self.last_checkpoint = float(state["wall_s"]), step, step
        torch.set_rng_state(state["torch_rng"])
        self.rng.bit_generator.state = state["numpy_rng"]
        if "cuda_rng" in state and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state["cuda_rng"])
        self.t_flush, self.step_flush, self.updates_flush = time.monotonic(), step, self.trainer.updates
        return True

    def _result(self, status: str) -> TrainingResult:
        weights, config = self._policy()
        conv = convergence(self.evals, self.cfg.convergence_threshold)
        return TrainingResult(
            status=status,
            step=self.step,
            policy_tensors=load_tensors(weights),
            policy_config=config,
            policy_bytes=weights,
            evaluation=self.last_eval,
            evaluations=list(self.evals),
            convergence=conv,
        )


__all__ = ["TrainingHooks", "TrainingResult", "run_training", "pick_device"]
