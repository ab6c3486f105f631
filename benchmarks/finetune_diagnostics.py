"""Fine-tuning diagnostics (docs/results.md, method section): what makes BC -> SAC collapse, measured.

Runs without the database or Celery, on scripted-expert demonstrations (the same expert the simulated
headset streams), so every figure of the method section can be rerun on any machine:

    python benchmarks/finetune_diagnostics.py reward-audit --task bottle          # D0: returns by reward term
    python benchmarks/finetune_diagnostics.py escape --task drill \\
        --policy collides=benchmarks/results/finetune/d17-policies/drill-collides-early.safetensors  # D17
    python benchmarks/finetune_diagnostics.py bc-stability --task bottle --seeds 0,1,2   # D5
    python benchmarks/finetune_diagnostics.py shortcut --task bottle              # D7: InfoNCE shortcut
    python benchmarks/finetune_diagnostics.py bias --task ball --seeds 42,215,97 \\
        --offset a2=-0.03 --offset a0=-0.015,a2=-0.03                              # D19: a shift every state shares
    python benchmarks/finetune_diagnostics.py push --task ball --seed 42           # D20: InfoNCE's push on the actor
    python benchmarks/finetune_diagnostics.py slope --task ball --seed 42          # D21: the critic's action slope
    python benchmarks/finetune_diagnostics.py slope --task ball --seed 42 --offset-std 0.03 --offset-steps 20  # D23
    python benchmarks/finetune_diagnostics.py drop-noise                         # D23: the no-collapse bar's noise
    python benchmarks/finetune_diagnostics.py failures --task ball --seed 42 --policy-id cl-sac=12  # how episodes fail
    python benchmarks/finetune_diagnostics.py run --algo cl-sac --seed 42 --steps 10000 \\
        --set '{"bc_reg_weight": 0}' --out benchmarks/results/finetune/cl-sac-nobc-42.jsonl

``run`` trains with the ``fast`` preset plus ``--set`` overrides and writes every logged metric (the
``diag/`` collapse diagnostics included) as JSON lines, one per flush, evaluations included.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import re
import sys
import tempfile
import time

import numpy as np
import torch

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from worker.jobs.expert_dataset import rollout_expert  # noqa: E402
from worker.learn.bc import pretrain  # noqa: E402
from worker.learn.config import config_object, resolve_config  # noqa: E402
from worker.learn.demos import Demonstrations  # noqa: E402
from worker.learn.exploration import EpisodeOffset  # noqa: E402
from worker.learn.loops import Normaliser, demo_buffer  # noqa: E402
from worker.learn.nets import SquashedGaussianActor  # noqa: E402

EVAL_SEED = 1_000_000
"""Evaluation episodes reset from this seed on, as the runner's evaluations of a run with seed 0."""
TERMS = ("dist", "smooth", "succ", "pose")


def expert_episodes(task: str, n: int) -> list[tuple[int, dict[str, np.ndarray]]]:
    """(reset seed, storage arrays) of the first ``n`` successful scripted-expert episodes from seed 0 on."""
    episodes, seed = [], 0
    while len(episodes) < n:
        arrays, ok = rollout_expert(task, seed)
        if ok:
            episodes.append((seed, arrays))
        seed += 1
    return episodes


def expert_demos(task: str, n: int) -> Demonstrations:
    """The first ``n`` successful scripted-expert episodes from seed 0 on, as demonstrations."""
    return Demonstrations.from_episode_arrays([arrays for _, arrays in expert_episodes(task, n)])


def cloned_actor(demos: Demonstrations, updates: int, seed: int) -> SquashedGaussianActor:
    """The BC phase of BC+SAC / CL-SAC under the fast preset."""
    torch.manual_seed(seed)
    cfg = config_object(resolve_config("bc", "fast"))
    actor = SquashedGaussianActor(20, 8, cfg.hidden_sizes)
    buf = demo_buffer(demos, Normaliser(), 1.0, torch.device("cpu"), cfg.gamma)
    pretrain(actor, buf, updates, cfg.bc_lr, cfg.batch_size)
    return actor


def rollouts(env, policy, episodes: int) -> dict[str, float]:
    """Mean return, return per reward term, success / collision / contact rates and length."""
    rows = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + ep)
        row = dict.fromkeys(("return", *TERMS, "success", "collision", "contact", "length"), 0.0)
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            done = terminated or truncated
            row["return"] += reward
            row["length"] += 1
            for term in TERMS:
                row[term] += info[f"reward/{term}"]
            for event in ("success", "collision", "contact"):
                row[event] = max(row[event], float(info[event]))
        rows.append(row)
    return {k: round(float(np.mean([r[k] for r in rows])), 3) for k in rows[0]}


def noisy(policy, rng: np.random.Generator, sigma: float):
    """``policy`` with the Gaussian exploration noise of a BC-initialised actor (log-std -3)."""
    return lambda obs: np.clip(policy(obs) + rng.normal(0.0, sigma, 8), -1, 1).astype(np.float32)


def deterministic(actor: SquashedGaussianActor, rng: np.random.Generator, sigma: float = 0.0):
    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return actor.deterministic(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0))[0].numpy()

    return noisy(act, rng, sigma) if sigma else act


def reward_audit(args: argparse.Namespace) -> None:
    """D0: does the reward make avoiding the object pay more than trying? (no training beyond BC)"""
    import worker.sim

    demos = expert_demos(args.task, args.demos)
    actor = cloned_actor(demos, args.bc_updates, args.seed)
    env, rng = worker.sim.make_env(args.task), np.random.default_rng(args.seed)
    print(json.dumps({"policy": "expert demos", "return": float(demos.rewards.sum() / demos.n_episodes)}))
    print(json.dumps({"policy": "zero action", **rollouts(env, lambda o: np.zeros(8, np.float32), args.episodes)}))
    for sigma in (0.0, 0.02, 0.05, 0.1, 0.2):
        print(json.dumps({"policy": f"BC + N(0, {sigma}^2)", **rollouts(env, deterministic(actor, rng, sigma),
                                                                         args.episodes)}), flush=True)
    uniform = rollouts(env, lambda o: rng.uniform(-1, 1, 8).astype(np.float32), args.episodes)
    print(json.dumps({"policy": "uniform random", **uniform}))


DIVE = np.array([0, 1, 1, 0, 0, 0, 0, 0], dtype=np.float32)
"""Shoulder and elbow down at full speed: the arm meets the table within ~20 steps."""


def episode_values(env, policy, episodes: int, gamma: float, reset=lambda: None) -> dict[str, float]:
    """Return per episode, undiscounted and discounted at ``gamma``, in the learner's units (rewards / 100)."""
    rows = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + ep)
        reset()
        rewards, done = [], False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            rewards.append(0.01 * reward)
            done = terminated or truncated
        rows.append({"return": sum(rewards), "discounted": sum(gamma**t * r for t, r in enumerate(rewards)),
                     "success": float(info["success"]), "collision": float(info["collision"]),
                     "length": len(rewards)})
    return {k: round(float(np.mean([r[k] for r in rows])), 2) for k in rows[0]}


def load_policy(path: pathlib.Path):
    """An exported policy: ``path`` (safetensors) with its JSON config beside it."""
    from worker.learn.policy import LoadedPolicy

    return LoadedPolicy.from_bytes(path.read_bytes(), json.loads(path.with_suffix(".json").read_text()))


def escape(args: argparse.Namespace) -> None:
    """D17: what an episode ended by a collision pays, against the BC start and the expert, per reading."""
    import worker.sim
    from worker.sim.expert import ScriptedExpert

    gamma = config_object(resolve_config("cl-sac", "fast")).gamma
    demos = expert_demos(args.task, args.demos)
    actor = cloned_actor(demos, args.bc_updates, args.seed)
    for held in (False, True):
        env, rng = worker.sim.make_env(args.task, reward={"hold_terminal_events": held}), np.random.default_rng(0)
        expert = ScriptedExpert(env)
        policies = {"expert": (expert.act, expert.reset), "BC": (deterministic(actor, rng), lambda: None),
                    "BC + N(0, 0.05^2)": (deterministic(actor, rng, 0.05), lambda: None),
                    "dive into the table": (lambda obs: DIVE, lambda: None)}
        for spec in args.policy:
            name, path = spec.split("=", 1)
            loaded = load_policy(pathlib.Path(path))
            policies[name] = (loaded.act, lambda: None)
            policies[f"{name} + N(0, 0.05^2)"] = (noisy(loaded.act, rng, 0.05), lambda: None)
        for name, (policy, reset) in policies.items():
            values = episode_values(env, policy, args.episodes, gamma, reset)
            print(json.dumps({"held": held, "policy": name, **values}), flush=True)
        env.close()


def bc_stability(args: argparse.Namespace) -> None:
    """D5: closed-loop success of BC checkpoints over seeds (train MSE keeps falling)."""
    import worker.sim

    demos = expert_demos(args.task, args.demos)
    env = worker.sim.make_env(args.task)
    checkpoints = sorted(int(c) for c in args.checkpoints.split(","))
    for seed in (int(s) for s in args.seeds.split(",")):
        torch.manual_seed(seed)
        cfg = config_object(resolve_config("bc", "fast"))
        actor = SquashedGaussianActor(20, 8, cfg.hidden_sizes)
        buf, done = demo_buffer(demos, Normaliser(), 1.0, torch.device("cpu"), cfg.gamma), 0
        for upto in checkpoints:
            pretrain(actor, buf, upto - done, cfg.bc_lr, cfg.batch_size)
            done = upto
            with torch.no_grad():
                mse = float((actor.deterministic(buf.obs) - buf.actions).pow(2).mean())
            result = rollouts(env, deterministic(actor, np.random.default_rng(0)), args.episodes)
            print(json.dumps({"seed": seed, "bc_updates": upto, "train_mse": round(mse, 5),
                              "success": result["success"], "collision": result["collision"]}), flush=True)


def shortcut(args: argparse.Namespace) -> None:
    """D7: after joint training, does the projection head tell policy from random actions?"""
    from worker.learn.cl_sac import CLSAC

    demos = expert_demos(args.task, args.demos)
    buf = demo_buffer(demos, Normaliser(), 0.01, torch.device("cpu"), 0.98)
    for negatives in (0, 8):
        torch.manual_seed(args.seed)
        cfg = config_object(resolve_config("cl-sac", "fast", {"cl_same_state_negatives": negatives}))
        agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
        pretrain(agent.actor, buf, args.bc_updates, cfg.bc_lr, cfg.batch_size)
        agent.actor.reset_log_std(cfg.init_log_std)
        for _ in range(args.updates):
            agent.update(buf.sample(cfg.batch_size), buf.sample_unique(cfg.expert_batch_size))
        diag = agent.diagnostics(buf.sample_unique(cfg.expert_batch_size))
        keys = ("diag/cl_accuracy_policy_actions", "diag/cl_accuracy_random_actions")
        print(json.dumps({"same_state_negatives": negatives, "updates": args.updates,
                          **{k.split("/")[1]: round(diag[k], 3) for k in keys}}), flush=True)


def parse_offset(spec: str) -> np.ndarray:
    """``"a0=-0.015,a2=-0.03"`` as an 8-d action offset (dimensions not named stay 0)."""
    offset = np.zeros(8, dtype=np.float32)
    for part in spec.split(","):
        name, value = part.split("=")
        if not re.fullmatch(r"a[0-7]", name.strip()):
            raise SystemExit(f"offset dimension {name!r}: expected a0 ... a7")
        offset[int(name.strip()[1])] = float(value)
    return offset


def offset_policy(policy, offset: np.ndarray):
    """``policy`` with ``offset`` added to every action (clipped to [-1, 1])."""
    return lambda obs: np.clip(policy(obs) + offset, -1, 1).astype(np.float32)


def bias(args: argparse.Namespace) -> None:
    """D19: how much a constant action shift on every state (what ``shift/a*`` logs) costs the BC policy."""
    import worker.sim

    demos = expert_demos(args.task, args.demos)
    env = worker.sim.make_env(args.task)
    offsets = {"none": np.zeros(8, dtype=np.float32), **{spec: parse_offset(spec) for spec in args.offset}}
    for seed in (int(s) for s in args.seeds.split(",")):
        actor = cloned_actor(demos, args.bc_updates, seed)
        for sigma in sorted({0.0, args.noise}):
            for name, offset in offsets.items():
                policy = offset_policy(deterministic(actor, np.random.default_rng(seed), sigma), offset)
                result = rollouts(env, policy, args.episodes)
                print(json.dumps({"seed": seed, "noise": sigma, "offset": name, "success": result["success"],
                                  "contact": result["contact"], "collision": result["collision"],
                                  "length": result["length"], "return": result["return"]}), flush=True)


def push(args: argparse.Namespace) -> None:
    """D20: InfoNCE's gradient on the actor's actions, split into the pull toward each row's own expert action
    and the push away from the other rows' (the actor's embeddings as their negatives), after BC and
    ``--updates`` joint updates of actor and head with lambda ~ 0 (anchors and InfoNCE only)."""
    from worker.learn.cl_sac import CLSAC, info_nce

    demos = expert_demos(args.task, args.demos)
    buf = demo_buffer(demos, Normaliser(), 0.01, torch.device("cpu"), 0.98)
    torch.manual_seed(args.seed)
    cfg = config_object(resolve_config("cl-sac", "fast", {"q_weight_warmup_updates": 10**9}))
    agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
    pretrain(agent.actor, buf, args.bc_updates, cfg.bc_lr, cfg.batch_size)
    agent.actor.reset_log_std(cfg.init_log_std)
    agent.freeze_prior()
    for _ in range(args.updates * cfg.policy_delay):
        agent.update(buf.sample(cfg.batch_size), buf.sample_unique(cfg.expert_batch_size))
    pulls, pushes = [], []
    for _ in range(args.batches):
        expert = buf.sample_unique(cfg.expert_batch_size)
        actions = agent._contrastive_sample(expert.obs).detach().requires_grad_(True)
        anchors, extra = agent.head(expert.obs, expert.actions), agent._same_state_negatives(expert)
        grads = []
        for negatives in (None, agent.head(expert.obs, actions.detach())):
            loss, _ = info_nce(anchors, agent.head(expert.obs, actions), cfg.cl_temperature, extra, negatives)
            grads.append(torch.autograd.grad(cfg.cl_weight * loss, actions)[0])
        pulls.append(grads[1])
        pushes.append(grads[0] - grads[1])
    pull, push_ = torch.stack(pulls), torch.stack(pushes)  # (batches, B, 8); the loss is a batch mean
    with torch.no_grad():  # the shared shift the updates left (shift/a* of a run)
        states = buf.sample_unique(4 * cfg.expert_batch_size).obs
        shift = (agent.actor.deterministic(states) - agent.prior.deterministic(states)).mean(0)
    print(json.dumps({
        "task": args.task, "seed": args.seed, "updates": args.updates,
        "pull_per_state": round(float(pull.norm(dim=-1).mean()), 5),
        "push_per_state": round(float(push_.norm(dim=-1).mean()), 5),
        "pull_shared": round(float(pull.sum(1).norm(dim=-1).mean()), 4),
        "push_shared": round(float(push_.sum(1).norm(dim=-1).mean()), 4),
        "push_moves_actions": [round(float(v), 4) for v in -push_.sum(1).mean(0)],
        "policy_shift": [round(float(v), 4) for v in shift],
    }), flush=True)


def slope(args: argparse.Namespace) -> None:
    """D21: the critic's action gradient on the demo states before the actor's first update, against the
    across-state correlation of the demos' actions with their returns. BC, ``--rollout-steps`` of the noisy
    BC policy into a replay buffer, then ``--critic-updates`` critic-only updates on 50/50 replay and demo
    batches (the preset's warm-up and burst), as a BC+SAC run does before its actor moves."""
    import worker.sim
    from worker.learn.buffers import ReplayBuffer, concat
    from worker.learn.sac import SAC
    from worker.sim.env import EPISODE_STEPS

    episodes = expert_episodes(args.task, args.demos)
    demos = Demonstrations.from_episode_arrays([arrays for _, arrays in episodes])
    cfg = config_object(resolve_config("bc-sac", "fast"))
    buf = demo_buffer(demos, Normaliser(), cfg.reward_scale, torch.device("cpu"), cfg.gamma)
    torch.manual_seed(args.seed)
    agent = SAC(cfg, 20, 8, torch.device("cpu"))
    pretrain(agent.actor, buf, args.bc_updates, cfg.bc_lr, cfg.batch_size)
    agent.actor.reset_log_std(cfg.init_log_std)
    agent.freeze_prior()
    replay, env = ReplayBuffer(args.rollout_steps, 20, 8), worker.sim.make_env(args.task)
    offset = EpisodeOffset(args.offset_std, args.offset_steps, EPISODE_STEPS, 8, args.seed)
    obs, _ = env.reset(seed=args.seed)
    offset.new_episode()
    t = 0
    for _ in range(args.rollout_steps):
        with torch.no_grad():
            action = agent.act(torch.as_tensor(obs).unsqueeze(0))[0].numpy()
        action = offset.apply(action, t) if args.offset_std else action
        next_obs, reward, terminated, truncated, _ = env.step(action)
        replay.add(obs, action, reward * cfg.reward_scale, next_obs, terminated)
        t += 1
        if terminated or truncated:
            obs, t = env.reset()[0], 0
            offset.new_episode()
        else:
            obs = next_obs
    half = cfg.batch_size // 2
    for _ in range(args.critic_updates):
        agent.update(concat(replay.sample(half), buf.sample(half)), None, update_actor=False)
    states, expert_actions, returns = buf.obs[: len(buf)], buf.actions[: len(buf)], buf.floors[: len(buf)]
    actions = agent.actor.deterministic(states).detach().requires_grad_(True)
    q = agent.critic(states, actions).min(0).values
    grad = torch.autograd.grad(q.sum() / q.abs().mean().detach(), actions)[0]  # the actor's Q term (q_norm)
    centred = expert_actions - expert_actions.mean(0)
    across = (centred * (returns - returns.mean()).unsqueeze(1)).mean(0) / centred.pow(2).mean(0)
    print(json.dumps({
        "task": args.task, "seed": args.seed, "critic_updates": args.critic_updates,
        "offset_std": args.offset_std, "offset_steps": args.offset_steps,
        "q_slope_shared": [round(float(v), 3) for v in grad.mean(0)],
        "q_slope_negative_share": [round(float(v), 2) for v in (grad < 0).float().mean(0)],
        "return_vs_action_across_states": [round(float(v), 3) for v in across],
        **_true_slope(env, episodes, agent, cfg, args.fd_steps, args.fd_delta),
    }), flush=True)


def _true_slope(env, episodes: list, agent, cfg, steps: list[int], delta: float) -> dict:  # noqa: ANN001
    """The BC policy's action-value slope by finite differences, at demo states: replay a demonstration to
    step t, take the BC action +/- ``delta`` on one dimension, follow the deterministic BC actor to the end
    (the simulation is deterministic), and compare the scaled discounted returns; the critic's slope at the
    same states beside it (both in units of the scaled return, not normalised)."""
    def value(seed: int, prefix: np.ndarray, offset: np.ndarray) -> float:
        obs, _ = env.reset(seed=seed)
        for action in prefix:
            obs = env.step(action)[0]
        total, discount, done, first = 0.0, 1.0, False, True
        while not done:
            with torch.no_grad():
                action = agent.prior.deterministic(torch.as_tensor(obs).unsqueeze(0))[0].numpy()
            action = np.clip(action + offset, -1, 1) if first else action
            obs, reward, terminated, truncated, _ = env.step(action.astype(np.float32))
            total, discount, first = total + discount * reward * cfg.reward_scale, discount * cfg.gamma, False
            done = terminated or truncated
        return total

    true, critic = [], []
    for seed, arrays in episodes:
        for t in (t for t in steps if t < len(arrays["action"])):
            state = torch.as_tensor(arrays["observation.state"][t]).unsqueeze(0)
            row = []
            for j in range(8):
                step = np.zeros(8, dtype=np.float32)
                step[j] = delta
                row.append((value(seed, arrays["action"][:t], step) - value(seed, arrays["action"][:t], -step))
                           / (2 * delta))
            true.append(row)
            action = agent.prior.deterministic(state).detach().requires_grad_(True)
            q = agent.critic(state, action).min(0).values
            critic.append(torch.autograd.grad(q.sum(), action)[0][0].numpy())
    true_a, critic_a = np.asarray(true), np.asarray(critic)
    return {"fd_states": len(true), "fd_true_slope_mean": [round(float(v), 3) for v in true_a.mean(0)],
            "fd_critic_slope_mean": [round(float(v), 3) for v in critic_a.mean(0)],
            "fd_sign_agreement": [round(float(v), 2) for v in (np.sign(true_a) == np.sign(critic_a)).mean(0)]}


def drop_noise(args: argparse.Namespace) -> None:
    """D23: how often a policy that never changes shows a drop of more than ``--threshold`` below its start, when
    the start and each of ``--evaluations`` later evaluations are ``n``-episode binomial draws of one success rate."""
    rng = np.random.default_rng(args.seed)
    for n in args.n:
        for rate in args.rates:
            start = rng.binomial(n, rate, args.trials) / n
            later = rng.binomial(n, rate, (args.trials, args.evaluations)) / n
            dropped = (start[:, None] - later > args.threshold + 1e-9).any(1)
            print(json.dumps({"episodes": n, "success_rate": rate, "evaluations": args.evaluations,
                              "threshold": args.threshold, "share_with_a_drop": round(float(dropped.mean()), 3)}))


class _JsonlHooks:
    def __init__(self, out: pathlib.Path):
        out.parent.mkdir(parents=True, exist_ok=True)
        self.file = out.open("w")

    def log_metrics(self, step: int, metrics: dict[str, float]) -> None:
        self.file.write(json.dumps({"step": step, **metrics}) + "\n")
        self.file.flush()
        if "eval/success_rate" in metrics:
            print(json.dumps({"step": step, "eval_success": metrics["eval/success_rate"],
                              "demo_mse": round(metrics.get("diag/demo_mse", float("nan")), 5)}), flush=True)

    def progress(self, done: int, total: int) -> None: ...

    def should_stop(self) -> bool:
        return False

    def on_checkpoint(self, step: int, path: pathlib.Path) -> None: ...


def episode_anatomy(env, policy, seed: int) -> dict[str, float | str]:
    """One evaluation episode: its outcome, where the object stood, and how far the grasp got."""
    from worker.sim.events import read_contacts

    base = env.unwrapped
    obs, _ = env.reset(seed=seed)
    start, _ = base.object_pose()
    row = {"seed": seed, "x": round(float(start[0]), 3), "y": round(float(start[1]), 3), "first_touch": -1,
           "max_lift": 0.0, "max_parts": 0, "parts_at_max_lift": 0, "closure_end": 0.0}
    done, t, closures = False, 0, []
    while not done:
        action = policy(obs)
        obs, _, terminated, truncated, info = env.step(action)
        done, t = terminated or truncated, t + 1
        closures.append(float(action[6]))
        pos, _ = base.object_pose()
        parts = len(read_contacts(base.client, base.robot, base.task.body, base.table).hand_groups)
        if parts and row["first_touch"] < 0:
            row["first_touch"] = t
        if info["lift"] > row["max_lift"]:
            row["max_lift"], row["parts_at_max_lift"] = round(info["lift"], 4), parts
        row["max_parts"] = max(row["max_parts"], parts)
    outcome = "success" if info["success"] else "collision" if info["collision"] else \
        "contact timeout" if info["contact"] else "no contact"
    row.update(outcome=outcome, length=t, closure_end=round(float(np.mean(closures[-10:])), 3),
               pushed=round(float(np.linalg.norm(pos[:2] - start[:2])), 3))
    return row


def failures(args: argparse.Namespace) -> None:
    """How a policy's evaluation episodes fail: outcome per placement, first touch, lift, hand parts touching.

    Policies: the BC start (scripted demos, ``--seed``), ``--policy NAME=PATH`` files and ``--policy-id NAME=ID``
    rows of the database (a run's exported policy). One JSON line per episode, then one summary per policy.
    """
    import worker.sim

    policies = {}
    if not args.no_bc:
        actor = cloned_actor(expert_demos(args.task, args.demos), args.bc_updates, args.seed)
        policies["BC"] = deterministic(actor, np.random.default_rng(args.seed))
    for spec in args.policy:
        name, path = spec.split("=", 1)
        policies[name] = load_policy(pathlib.Path(path)).act
    for spec in args.policy_id:
        name, policy_id = spec.split("=", 1)
        policies[name] = stored_policy(int(policy_id)).act
    env = worker.sim.make_env(args.task)
    for name, policy in policies.items():
        rows = [episode_anatomy(env, policy, EVAL_SEED + args.eval_seed + ep) for ep in range(args.episodes)]
        for row in rows:
            print(json.dumps({"policy": name, **row}), flush=True)
        summary = {"policy": name, "episodes": len(rows)}
        for outcome in ("success", "collision", "contact timeout", "no contact"):
            group = [r for r in rows if r["outcome"] == outcome]
            summary[outcome] = {"n": len(group), **({k: round(float(np.mean([r[k] for r in group])), 3) for k in
                                                    ("x", "y", "first_touch", "max_lift", "max_parts", "length",
                                                     "closure_end", "pushed")} if group else {})}
        print(json.dumps({"summary": summary}), flush=True)
    env.close()


def stored_policy(policy_id: int):
    """A policy row of the configured database (``DEXLAB_DATABASE_URL``), loaded for acting."""
    from backend.db.engine import get_sessionmaker
    from backend.db.models import Policy
    from worker.jobs.artifacts import read_policy
    from worker.learn.policy import LoadedPolicy

    with get_sessionmaker()() as session:
        policy = session.get(Policy, policy_id)
        if policy is None:
            raise SystemExit(f"policy {policy_id} does not exist")
        return LoadedPolicy.from_bytes(*read_policy(policy))


def run(args: argparse.Namespace) -> None:
    """One training run outside Celery, every metric to ``--out`` as JSON lines."""
    from worker.learn.runner import run_training

    demos = expert_demos(args.task, args.demos)
    config = {"preset": "fast", "checkpoint_every": 0, "total_env_steps": args.steps, "eval_every": args.eval_every,
              "eval_episodes": args.eval_episodes, **json.loads(args.set)}
    start = time.monotonic()
    result = run_training(algo=args.algo, task=args.task, config=config, seed=args.seed, demos=demos,
                          hooks=_JsonlHooks(pathlib.Path(args.out)), checkpoint_dir=pathlib.Path(tempfile.mkdtemp()),
                          device="cpu")
    wall = time.monotonic() - start
    final = {}
    if args.final_episodes:
        import worker.sim
        from worker.learn.evaluation import evaluate
        from worker.learn.policy import LoadedPolicy

        policy = LoadedPolicy.from_bytes(result.policy_bytes, result.policy_config)
        final = evaluate(policy.act, lambda seed: worker.sim.make_env(args.task), args.final_episodes,
                         seed=args.seed + EVAL_SEED).to_dict()
    line = {"algo": args.algo, "task": args.task, "seed": args.seed, "wall_s": round(wall), "set": json.loads(args.set),
            "evaluations": [(e["step"], e["success_rate"]) for e in result.evaluations], "final": final}
    with pathlib.Path(args.out).open("a") as out:
        out.write(json.dumps({"summary": line}) + "\n")
    print(json.dumps(line))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("reward-audit", "escape", "bc-stability", "shortcut", "bias", "push", "slope", "drop-noise",
                 "failures", "run"):
        p = sub.add_parser(name)
        p.add_argument("--task", default="bottle")
        p.add_argument("--demos", type=int, default=15)
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--episodes", type=int, default=20)
        p.add_argument("--bc-updates", type=int, default=3000)
    sub.choices["bc-stability"].add_argument("--seeds", default="0,1,2")
    sub.choices["bc-stability"].add_argument("--checkpoints", default="500,1000,2000,3000")
    sub.choices["shortcut"].add_argument("--updates", type=int, default=1000)
    sub.choices["bias"].add_argument("--seeds", default="42,215,97")
    sub.choices["push"].add_argument("--updates", type=int, default=1000, help="actor updates before measuring")
    sub.choices["push"].add_argument("--batches", type=int, default=20, help="expert batches to average over")
    sub.choices["slope"].add_argument("--rollout-steps", type=int, default=3000, help="noisy BC steps into replay")
    sub.choices["slope"].add_argument("--critic-updates", type=int, default=12_000, help="warm-up plus burst")
    sub.choices["slope"].add_argument("--fd-steps", type=lambda text: [int(x) for x in text.split(",")],
                                      default=[10, 30, 50], help="demo steps t where the true slope is measured")
    sub.choices["slope"].add_argument("--fd-delta", type=float, default=0.02, help="finite-difference step")
    sub.choices["slope"].add_argument("--offset-std", type=float, default=0.0,
                                      help="std of a per-episode action offset in the rollouts (D23; 0 = off)")
    sub.choices["slope"].add_argument("--offset-steps", type=int, default=0,
                                      help="steps the offset lasts from a random start (0 = the whole episode)")
    sub.choices["bias"].add_argument("--offset", action="append", default=[],
                                     help="a constant action offset, e.g. a0=-0.015,a2=-0.03 (repeatable)")
    sub.choices["bias"].add_argument("--noise", type=float, default=0.05,
                                     help="exploration noise of the training episodes (log-std -3)")
    p = sub.choices["drop-noise"]
    p.add_argument("--n", type=lambda text: [int(x) for x in text.split(",")], default=[20, 50],
                   help="episodes per evaluation")
    p.add_argument("--rates", type=lambda text: [float(x) for x in text.split(",")],
                   default=[0.5, 0.6, 0.7, 0.8, 0.9, 0.95], help="the unchanging policy's success rates")
    p.add_argument("--evaluations", type=int, default=7, help="evaluations after the actor starts (fast: 4k ... 15k)")
    p.add_argument("--threshold", type=float, default=0.10, help="the bar: a drop of more than this fails")
    p.add_argument("--trials", type=int, default=200_000)
    sub.choices["escape"].add_argument("--policy", action="append", default=[],
                                       help="NAME=PATH of an exported policy (.safetensors, its .json beside)")
    p = sub.choices["failures"]
    p.add_argument("--policy", action="append", default=[], help="NAME=PATH of an exported policy (.safetensors)")
    p.add_argument("--policy-id", action="append", default=[], help="NAME=ID of a policy row in the database")
    p.add_argument("--eval-seed", type=int, default=0, help="the run's seed: its evaluations reset from 1e6 + seed")
    p.add_argument("--no-bc", action="store_true", help="skip the BC start")
    p = sub.choices["run"]
    p.add_argument("--algo", default="cl-sac")
    p.add_argument("--steps", type=int, default=10_000)
    p.add_argument("--eval-every", type=int, default=2_000)
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--set", default="{}", help="JSON config overrides on top of the fast preset")
    p.add_argument("--final-episodes", type=int, default=50, help="a final evaluation of the exported policy")
    p.add_argument("--out", required=True)
    args = parser.parse_args()
    commands = {"reward-audit": reward_audit, "escape": escape, "bc-stability": bc_stability, "shortcut": shortcut,
                "bias": bias, "push": push, "slope": slope, "drop-noise": drop_noise, "failures": failures,
                "run": run}
    commands[args.command](args)


if __name__ == "__main__":
    main()
