"""Hyper-parameters for every learning algorithm, importable without torch.

The REST API validates job specs with :func:`resolve_config`; the worker resolves the same dict again
before training. Each algorithm has one dataclass; the ``paper`` preset follows Table II and Section IV
of the paper (gamma 0.98, lr 7.3e-4, batch 512, 2 x 256 networks, replay 3e5, tau 0.005, alpha 1),
the ``fast`` preset is sized for a 2-core CPU.
"""

import dataclasses
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal

ALGORITHMS = ("bc", "sac", "bc-sac", "cl-sac", "awac", "ppo")
PRESETS = ("paper", "fast")


@dataclass
class CommonConfig:
    """Fields shared by every algorithm."""

    total_env_steps: int = 30_000
    """Training budget in environment steps (BC: gradient updates, it never steps the env)."""
    eval_every: int = 5_000
    """Run a deterministic evaluation every this many steps (0 = only at the end)."""
    eval_episodes: int = 20
    """Episodes per evaluation, each seeded from the run seed."""
    checkpoint_every: int = 10_000
    """Write a resumable checkpoint every this many steps (0 = never)."""
    keep_checkpoints: int = 2
    """How many of the newest checkpoints to keep on disk."""
    log_every: int = 1_000
    """Flush training metrics at least every this many steps (and every log_interval_s seconds)."""
    log_interval_s: float = 5.0
    """Flush training metrics at least this often in wall-clock seconds."""
    convergence_threshold: float = 0.8
    """Success rate theta for the convergence helper (reached and held for 3 evaluations)."""
    hidden_sizes: tuple[int, ...] = (256, 256)
    """Hidden layer widths of every network (Table II: 2 x 256)."""
    gamma: float = 0.98
    """Discount factor."""
    lr: float = 7.3e-4
    """Adam learning rate for all networks."""
    batch_size: int = 256
    """Mini-batch size of each gradient update."""
    reward_scale: float = 1.0
    """Multiply env rewards by this before learning (logged returns stay unscaled)."""
    obs_norm: Literal["none", "demos"] = "none"
    """Observation normalisation: none, or fixed mean/std of the demonstration states."""
    torch_threads: int = 1
    """torch.set_num_threads for the learner (0 = torch's default); 2 helps only on an idle 2-core box."""


@dataclass
class BCConfig(CommonConfig):
    """Phase 1 of Algorithm 1: MSE of the policy's tanh mean action on the expert actions."""

    total_env_steps: int = 0
    """BC never steps the environment; its budget is bc_updates."""
    bc_updates: int = 3_000
    """Gradient updates of behaviour cloning."""
    bc_lr: float = 1e-3
    """Adam learning rate of behaviour cloning."""
    bc_weight_decay: float = 0.0
    """Adam weight decay of behaviour cloning."""
    eval_every: int = 1_000
    """Evaluate every this many BC updates (0 = only at the end)."""
    checkpoint_every: int = 1_000
    """Checkpoint every this many BC updates (0 = never)."""
    log_every: int = 200
    """Flush BC metrics at least every this many updates."""


@dataclass
class SACConfig(CommonConfig):
    """Soft actor-critic with twin critics and auto-tuned temperature."""

    buffer_size: int = 300_000
    """Replay capacity (Table II: 3e5)."""
    tau: float = 0.005
    """Polyak coefficient of the target critics."""
    learning_starts: int = 1_000
    """Env steps collected before the first update (random actions unless the actor is BC-initialised)."""
    updates_per_step: int = 1
    """Gradient updates per env step (update-to-data ratio)."""
    alpha: float = 1.0
    """Entropy temperature: the initial value when autotune, else the fixed value."""
    autotune: bool = True
    """Learn alpha towards target_entropy (SB3 'auto' starting at alpha)."""
    target_entropy: float | None = None
    """Target entropy for autotune (None = -action_dim)."""
    log_std_min: float = -20.0
    """Lower clamp of the actor's log standard deviation."""
    log_std_max: float = 2.0
    """Upper clamp of the actor's log standard deviation."""
    backup_entropy: bool = True
    """Subtract alpha * log pi(a'|s') in the TD target (eq. 9). False (RLPD) keeps the entropy bonus out
    of Q, so a temperature that rises during fine-tuning does not shift every value estimate."""
    critic_layer_norm: bool = False
    """LayerNorm on the critics' hidden layers (RLPD, IBRL): bounds Q's extrapolation off the data. Only
    with rewards scaled to |Q| of ~1e2 (reward_scale): a normalised critic cannot reach |Q| ~ 5e4."""
    collisions_end_training_episodes: bool = True
    """Whether a collision ends a training episode, as it ends an evaluation one (True = the task's
    default). False: training episodes run on through a collision, charged -Z2 at every step it lasts.
    Measured on the drill's dip: it stays (docs/results.md, D17), so True in every preset; task revision 3
    holds the terminal events instead."""
    num_critics: int = 2
    """Q-networks in the ensemble; the TD target and the actor both take their minimum (2 = clipped double
    Q, the paper). More critics (SAC-N, EDAC) make the minimum pessimistic where they disagree, i.e. off
    the data, which is where the actor's ascent on Q leads it first. Measured on the drill's dip: it
    stays (docs/results.md, D17), so 2 in every preset."""
    policy_delay: int = 1
    """Update the actor (and alpha) once every this many critic updates (TD3-style delay)."""
    actor_grad_clip: float = 0.0
    """Clip the actor's gradient norm to this (0 = off)."""


@dataclass
class BCSACConfig(SACConfig):
    """SAC whose actor starts from BC, with the anti-forgetting remedies used by CL-SAC too."""

    bc_updates: int = 3_000
    """Behaviour-cloning updates before RL (Phase 1)."""
    bc_lr: float = 1e-3
    """Adam learning rate of the BC phase."""
    bc_weight_decay: float = 0.0
    """Adam weight decay of the BC phase."""
    init_log_std: float = -1.0
    """After BC, the actor's log-std is reset to this constant so exploration does not wipe BC."""
    demo_ratio: float = 0.25
    """Fraction of every SAC batch drawn from the never-evicted demonstration buffer."""
    critic_warmup_updates: int = 2_000
    """Critic-only updates after BC before the actor and alpha start to move."""
    critic_burst_updates: int = 0
    """Extra critic-only updates, all at once when the critic warm-up ends, on the demos and the replay
    collected so far (0 = none). One update per env step with Polyak tau 0.005 propagates value slowly:
    when the actor starts, Q at the demo actions is a fraction of what the demos earned (task revision 2:
    ~7 of ~18; revision 3: ~20 of ~100) and climbs for another ~10k steps, so without the burst the actor
    first climbs a short-horizon critic (docs/results.md, D17)."""
    actor_lr: float | None = None
    """Adam learning rate of the actor in Phase 2 (None = lr). Adam's first steps move every weight by
    ~lr whatever the gradient, so 7.3e-4 right after BC shifts the cloned policy (demo MSE 0.001 -> 0.03
    within two updates on BottleGrasp); fine-tuning wants a smaller one."""
    actor_lr_decay: bool = False
    """Decay the actor's learning rate linearly to 0 over the run's env steps, so the final policy (the
    one evaluated and deployed) settles instead of still taking full-size steps on a noisy dQ/da."""
    actor_lr_warmup_updates: int = 0
    """Ramp the actor's learning rate linearly from 0 over this many updates after the critic warmup (0 =
    off): the critic then sees the policy's first moves before the actor can exploit its errors there."""
    q_weight_warmup_updates: int = 0
    """Ramp the weight of the SAC term (lambda of eq. 10) linearly from 0 to 1 over this many actor
    updates (0 = off, lambda = 1 throughout). The anchors and the Q-term balance within a few hundred
    updates at any learning rate, so a smaller rate does not soften the first move; a smaller lambda
    does: the policy then leaves BC only as far as the critic, trained on its latest data, supports."""
    bc_reg_weight: float = 0.0
    """Weight of a TD3+BC-style MSE to the demo actions in the actor loss (0 = off, as in the paper)."""
    prior_reg_weight: float = 0.0
    """Weight of an MSE between the actor's mean action and the frozen BC policy's on every batch state
    (replay too, not only the demos): the demo anchor alone leaves the policy free on the states the
    demos never reach, where the collapse happens (demo MSE stays ~0.004 while success falls to 0)."""
    prior_shift_weight: float = 0.0
    """Weight of the squared batch-mean shift of the actor's mean action from the frozen BC policy's,
    summed over action dimensions (0 = off). The MSE anchor weighs a shift that every state shares no
    more than one that differs per state, but the arm's actions are joint increments, so a shared shift
    adds up over an episode: a base-yaw shift of -0.015 on every state halves a BC policy's success on the
    ball, and the dipping ball runs shift it that much. This term pins the shared part only; per-state
    corrections stay under the MSE anchors. Off in every preset: at 10 or 50 it removes ball seed 42's
    dip, but the bottle and the drill improve on BC by shared shifts too, and at 50 bottle seed 215 ended at
    84 % instead of 100 % (docs/results.md, D19)."""
    prior_ema_tau: float = 0.0
    """After each actor update, move the frozen prior toward the actor by this Polyak fraction (0 = the BC
    policy stays the prior). A small value turns the anchor into a trust region around the recent policy,
    so a weak BC start does not cap how far fine-tuning can go."""
    export_ema_tau: float = 0.0
    """Polyak fraction, per actor update, of a running average of the actor's weights that starts at the BC
    policy; the average is what is evaluated and exported (0 = the actor itself). One actor's closed-loop
    success swings by 30-60 points between evaluations 2,000 steps apart (ball seed 97: 95, 40, 50 %), so
    the last snapshot is a draw from that swing; an average over the last ~1/tau updates is not."""
    anchor_q_filter: bool = False
    """Apply the two anchors (bc_reg_weight, prior_reg_weight) only on the states where the critic values
    the anchor's action (the demo's, the BC policy's) above the actor's own (the Q-filter of Nair et al.
    2018). Measured harmful here, so off in every preset: right after BC the critic ranks the actor's own
    action above the demo's on ~70 % of demo states and above BC's on ~84 % of states, the anchors fall
    away and the policy collapses (drill seeds 42 / 97: 40 -> 0 %, 50 -> 5 %; docs/results.md D12)."""
    demo_return_floor: bool = False
    """Raise the critic's TD target on demonstration transitions to the discounted return the demo earned
    from there on (Cal-QL's Monte-Carlo floor, with the demonstrator as the reference policy). Right after
    BC the critic is far below those returns and ranks the actor's action above the demo's on ~70 % of
    demo states (D12); the floor states from the first update that the demo's action is worth at least
    what it earned, so the Q-term cannot pull the policy off a grasp the demos show."""
    expert_batch_size: int = 256
    """Expert pairs per batch of the auxiliary actor terms (InfoNCE, BC regulariser), without replacement."""
    q_norm: Literal["mean_abs", "none"] = "mean_abs"
    """With an auxiliary term, divide the SAC actor term by mean|Q| (TD3+BC): it matters at |Q| ~ 5e4."""
    warmup_offset_std: float = 0.0
    """Std of a constant action offset added over a window of each training episode collected while the
    critic warms up (from the first step to the actor's first update; needs critic_warmup_updates > 0),
    redrawn per episode (0 = off, as in the paper). The cloned policy's per-step noise never shows the critic
    what a shift that many steps share does (D21). Measured harmful, so off in every preset: at std 0.03 over
    20 steps the warm-up episodes succeed half as often and the ball's five seeds ended 13 points lower on
    average (82 -> 69 %, docs/results.md, D23)."""
    warmup_offset_steps: int = 0
    """Length of that window in steps, from a uniformly drawn start (0 = the whole episode)."""


@dataclass
class CLSACConfig(BCSACConfig):
    """The paper's method: BC+SAC plus a contrastive projection head on the actor loss (eqs. 10-11)."""

    cl_weight: float = 0.5
    """xi4, the weight of the InfoNCE term in the actor loss."""
    cl_temperature: float = 0.1
    """tau_CL, temperature of the cosine-similarity InfoNCE."""
    cl_hidden_sizes: tuple[int, ...] = (256, 256)
    """Hidden widths of the projection head g(s, a)."""
    cl_dim: int = 128
    """Output size of the projection head."""
    cl_same_state_negatives: int = 0
    """Extra negatives g(s_j, a_E_k) per expert state (0 = the paper's batch negatives only)."""
    cl_detach_std: bool = False
    """Let L_CL's gradient reach the policy's mean but not its standard deviation (False = the paper:
    both). A noisy sample embeds further from the expert's, so the paper's form also lowers the noise:
    every CL-SAC run ended at log-std -5.1 to -5.6 against BC+SAC's -3.1 to -3.7 (docs/results.md, D13)."""
    cl_actor_negatives: bool = True
    """Let L_CL's gradient reach the actor through its embeddings where they serve as other rows'
    negatives (True = the paper). False detaches the actor's action there, so the term pulls each action
    toward its own expert action and never pushes it away from the expert actions of other states (the
    head still learns from every negative); docs/results.md, D20. False in the `fast` preset."""


@dataclass
class AWACConfig(CommonConfig):
    """Advantage-weighted actor-critic (CORL-style exp weights) on the shared squashed-Gaussian actor."""

    buffer_size: int = 300_000
    """Replay capacity."""
    tau: float = 0.005
    """Polyak coefficient of the target critics."""
    learning_starts: int = 1_000
    """Env steps collected before online updates start."""
    updates_per_step: int = 1
    """Gradient updates per env step."""
    bc_updates: int = 0
    """Behaviour-cloning updates of the actor's mean before the offline phase (0 = off, the paper's AWAC
    learns its actor by weighted likelihood alone). The likelihood fit of 15 demos stays ~10x less precise
    than BC's (demo-action MSE 0.017 against 0.0014 on the ball) and that imprecision is a failed grasp."""
    bc_lr: float = 1e-3
    """Adam learning rate of that BC phase."""
    bc_weight_decay: float = 0.0
    """Adam weight decay of that BC phase."""
    init_log_std: float = -1.0
    """After BC (bc_updates > 0), the actor's log-std is reset to this constant."""
    actor_lr: float | None = None
    """Adam learning rate of the actor (None = lr); a BC-initialised actor wants a small one, as in BC+SAC."""
    offline_updates: int = 3_000
    """Actor+critic updates on the demonstrations alone before going online."""
    awac_lambda: float = 1.0
    """Temperature of the advantage weights exp(A / lambda). With normalize_adv, A is a fraction of |Q|
    (a few hundredths), so lambda must be of that order for the weights to differ (fast: 0.02)."""
    actor_loss: Literal["likelihood", "mse"] = "likelihood"
    """The weighted regression of the actor: -w log pi(a|s) (the paper's AWAC), or w * ||tanh mean(s) - a||^2,
    the likelihood of a fixed-variance policy (AWR's form): with all weights 1 it is exactly BC, so the
    actor keeps BC's precision, where the learned-variance likelihood over 15 demos did not."""
    exp_adv_max: float = 100.0
    """Clamp of the advantage weights."""
    normalize_adv: bool = True
    """Divide advantages by mean|Q| before weighting, so lambda is scale-free under the +1000 reward."""
    demo_ratio: float = 0.25
    """Fraction of every online batch drawn from the demonstration buffer."""
    critic_layer_norm: bool = False
    """LayerNorm on the critics' hidden layers, as for SAC (needs rewards scaled to |Q| of ~1e2)."""
    log_std_min: float = -6.0
    """Lower clamp of the actor's log standard deviation."""
    log_std_max: float = 0.0
    """Upper clamp of the actor's log standard deviation."""
    export_ema_tau: float = 0.0
    """Polyak fraction, per actor update, of a running average of the actor's weights that starts where
    the actor starts (after BC when bc_updates > 0); the average is what is evaluated and exported (0 = the
    actor itself), as for BC+SAC (D14)."""


@dataclass
class PPOConfig(CommonConfig):
    """Clipped PPO with GAE on a Gaussian policy (mean clipped to the action box)."""

    lr: float = 3e-4
    """Adam learning rate of policy and value networks."""
    batch_size: int = 128
    """Minibatch size of each PPO gradient step."""
    n_steps: int = 2_048
    """Env steps per rollout."""
    n_epochs: int = 10
    """Passes over each rollout."""
    gae_lambda: float = 0.95
    """GAE lambda."""
    clip_range: float = 0.2
    """PPO ratio clip."""
    ent_coef: float = 0.0
    """Entropy bonus weight."""
    vf_coef: float = 0.5
    """Value loss weight."""
    max_grad_norm: float = 0.5
    """Gradient norm clip."""
    target_kl: float | None = None
    """Stop an update's epochs early when approx-KL exceeds 1.5 x this (None = never)."""
    log_std_init: float = -0.5
    """Initial state-independent log standard deviation."""


CONFIG_CLASSES: dict[str, type[CommonConfig]] = {
    "bc": BCConfig,
    "sac": SACConfig,
    "bc-sac": BCSACConfig,
    "cl-sac": CLSACConfig,
    "awac": AWACConfig,
    "ppo": PPOConfig,
}

_PAPER = {
    "gamma": 0.98,
    "lr": 7.3e-4,
    "batch_size": 512,
    "hidden_sizes": (256, 256),
    "buffer_size": 300_000,
    "tau": 0.005,
    "alpha": 1.0,
    "total_env_steps": 300_000,
    "eval_every": 10_000,
    "eval_episodes": 50,
    "checkpoint_every": 20_000,
    "expert_batch_size": 512,
    "bc_updates": 10_000,
    "critic_warmup_updates": 5_000,
    "offline_updates": 10_000,
}
_FAST = {
    "batch_size": 256,
    "total_env_steps": 30_000,
    "eval_every": 5_000,
    "eval_episodes": 20,
    # Rewards / 100 (finetune.md Stage A): |Q| ~ 1e2 instead of 5e4, so a LayerNorm critic can fit it
    # and fixed-size terms (InfoNCE, BC regulariser, entropy) keep a meaning beside Q.
    "reward_scale": 0.01,
}
_FAST_SAC_FAMILY = {
    # RLPD-style critics: LayerNorm bounds Q's extrapolation off the data; no entropy in the backup.
    "critic_layer_norm": True,
    "backup_entropy": False,
}
_FAST_FINETUNE = {
    # BC+SAC / CL-SAC fine-tuning, each measured on BottleGrasp with 15 demos (docs/results.md, method):
    # - 15,000 steps: the actor starts at step 3,000 and most runs peak by 6-10k, but the slow ones
    #   were still climbing at 10k (drill seed 42: 78 % at 10k, 82 % at 15k; ball seed 215: 40 -> 82 %);
    #   CL-SAC then takes 10-12 min on the drill and 14 on the ball (two critic updates per step, D25), two
    #   runs on the two cores;
    "total_env_steps": 15_000,
    "eval_every": 2_000,
    # - a fixed, small temperature: auto-alpha toward -|A| = -8 cannot be met by a BC-precise actor
    #   (log-std -3 has entropy ~ -13) and raises alpha ~lr per update until noise wipes the grasp;
    "autotune": False,
    "alpha": 0.001,
    # - the cloned policy explores with log-std -3 (raw -1 makes stochastic rollouts fail), its noise
    #   never above log-std -1.5, and the actor moves slowly (Adam's first steps at 7.3e-4 shift BC);
    "init_log_std": -3.0,
    "log_std_max": -1.5,
    "actor_lr": 3e-5,
    "policy_delay": 2,
    # - half of every batch from the demonstrations (RLPD symmetric sampling), and a TD3+BC anchor on
    #   the demo actions: without it the actor drifts off the demos within ~1k updates (0.6 -> 0.0).
    "demo_ratio": 0.5,
    "bc_reg_weight": 10.0,
    # - and an anchor to the frozen BC policy on every batch state: the demo anchor alone leaves the
    #   states the demos never reach free, and there the policy drifted into the table (seed 215).
    #   Both at 10, not 2.5: at 2.5 the first few hundred actor updates still moved the policy 3-4x its
    #   BC error and success dipped to 0 (bottle seed 42: 25 -> 0 %, ball: 30 -> 0 %); at 10 the bottle
    #   keeps its start (25 -> 70 %) and the ball ends higher (78 vs 74 %).
    "prior_reg_weight": 10.0,
    # - and lambda (the SAC term's weight) ramped from 0 over the first 2,000 actor updates: even at 10 the
    #   first ~300 updates shifted one joint's increments by -0.04 on every state (a bias that adds up over
    #   an episode) and the ball dipped 30 -> 0 %; with the ramp it went 30 -> 85 %, and no run dipped.
    "q_weight_warmup_updates": 2_000,
    # - and the policy evaluated and exported is a running average of the actor (~the last 500 actor
    #   updates): one actor's success swings by tens of points between evaluations 2k steps apart, and
    #   on 10 runs trained identically with and without it the average ended +2.4 points ahead (-14..+12, D14).
    "export_ema_tau": 0.002,
    # - and 10,000 critic-only updates on the BC replay and the demos before the actor's first: one update
    #   per env step leaves Q at the demo actions at a fifth of what the demos earned when the actor starts
    #   (task revision 3: ~20 against ~100); with the burst it starts at ~70-80, and the ball's seed 215
    #   falls later (60 % at 6k instead of 30 %), though it still falls (D17).
    "critic_burst_updates": 10_000,
}
# Two critic updates per env step, the actor's rate unchanged (policy delay 4: one actor update per two env
# steps, as before) and the actor's start at step 3,000 as before (4,000 warm-up updates): on the ball the
# actor follows a critic whose action slope is at chance when it starts (D21); with twice the critic updates
# CL-SAC's five ball seeds ended at 80-98 % (mean 87 %) against 74-92 % (82 %) on one recording, and no
# evaluation after the actor's start fell more than 10 points below BC's (D25). BC+SAC likewise: on the same
# recording its ball seed 215 no longer falls 70 -> 10 % (worst drop 10 points over 15 runs, D26). On the
# other recording of the same placements the ball's seeds 42 / 215 still fall 25-55 points (D27).
_FAST_CRITIC2: dict[str, Any] = {"updates_per_step": 2, "policy_delay": 4, "critic_warmup_updates": 4_000}
_FAST_BY_ALGO: dict[str, dict[str, Any]] = {
    "sac": {**_FAST_SAC_FAMILY, "alpha": 0.01},
    "bc-sac": {**_FAST_SAC_FAMILY, **_FAST_FINETUNE, **_FAST_CRITIC2},
    # same-state negatives make the InfoNCE term action-sensitive (the paper's form is state-only), and
    # its gradient stops at the policy's mean: on the sampled action it also drove the exploration noise
    # down to log-std -5.1..-5.6 (BC+SAC: -3.1..-3.7); detached, -3.8 (ball seed 215: 16 -> 40 %, D13).
    # The actor's embeddings are not other rows' negatives: as negatives they pushed every action away from
    # the expert actions of the other states in the batch (60 % of the pull per state); without the push the
    # ball's finals rose by 10 points on average over five seeds (72 -> 82 %), bottle and drill unchanged (D20)
    "cl-sac": {**_FAST_SAC_FAMILY, **_FAST_FINETUNE, **_FAST_CRITIC2, "cl_same_state_negatives": 8,
               "cl_detach_std": True, "cl_actor_negatives": False},
    # AWAC: with advantages divided by mean|Q| (normalize_adv), lambda 1 leaves every weight at ~1.02, so
    # the actor clones its own failed replay as much as the demos (10-24 % on the bottle); lambda 0.02
    # makes the weights tell good actions from bad (44 %), and its noise is capped as for BC+SAC. Its
    # learned-variance likelihood never reached BC's precision (ball: demo MSE 0.017, 0 %), so the actor
    # starts from BC as in BC+SAC and regresses its mean action with the advantage weights (ball 0 -> 100 %).
    # Its evaluated and exported policy is the running average of the actor from its BC start, as BC+SAC's
    # (D14): plain AWAC's late evaluations swing (ball seed 42: 90 % at 15k, 72 % over the final 50 episodes,
    # under BC's 74 %); paired on one recording the average ends the ball's five seeds at a mean of 80 % against
    # 77 %, every one at or above BC (docs/results.md, AWAC).
    "awac": {"demo_ratio": 0.5, "critic_layer_norm": True, "awac_lambda": 0.02, "log_std_max": -1.5,
             "bc_updates": 3_000, "init_log_std": -3.0, "actor_lr": 3e-5, "actor_loss": "mse",
             "export_ema_tau": 0.002},
}
PRESET_VALUES: dict[str, dict[str, Any]] = {"paper": _PAPER, "fast": _FAST}
"""Values every algorithm with the field takes under the preset."""
PRESET_ALGO_VALUES: dict[str, dict[str, dict[str, Any]]] = {"paper": {}, "fast": _FAST_BY_ALGO}
"""Values one algorithm takes under the preset, on top of PRESET_VALUES."""

_POSITIVE = {
    "batch_size",
    "hidden_sizes",
    "eval_episodes",
    "buffer_size",
    "n_steps",
    "n_epochs",
    "cl_dim",
    "expert_batch_size",
    "cl_hidden_sizes",
    "updates_per_step",
    "num_critics",
    "policy_delay",
    "keep_checkpoints",
    "lr",
    "actor_lr",
    "bc_lr",
    "cl_temperature",
    "awac_lambda",
    "log_interval_s",
}
_UNIT_INTERVAL = {"gamma", "tau", "export_ema_tau", "demo_ratio", "gae_lambda", "convergence_threshold", "clip_range"}


def _type_ok(value: Any, annotation: Any) -> bool:
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return value in typing.get_args(annotation)
    if origin in (types.UnionType, typing.Union):
        return any(_type_ok(value, arg) for arg in typing.get_args(annotation))
    if origin is tuple:
        (item, _) = typing.get_args(annotation)
        return isinstance(value, list | tuple) and all(_type_ok(v, item) for v in value)
    if annotation is type(None):
        return value is None
    if annotation is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, annotation)


def _check_value(name: str, value: Any) -> str | None:
    if value is None or isinstance(value, bool | str):
        return None
    values = value if isinstance(value, list | tuple) else [value]
    if name in _POSITIVE and any(v <= 0 for v in values):
        return f"{name} must be > 0, got {value!r}"
    if name in _UNIT_INTERVAL and not all(0.0 <= v <= 1.0 for v in values):
        return f"{name} must be in [0, 1], got {value!r}"
    if any(v < 0 for v in values) and not name.startswith(("log_std", "init_log_std", "target_entropy")):
        return f"{name} must be >= 0, got {value!r}"
    return None


def resolve_config(algo: str, preset: str = "fast", overrides: dict | None = None) -> dict:
    """Return the full JSON-able config of ``algo`` under ``preset`` with ``overrides`` applied.

    Raises:
        ValueError: unknown algorithm, preset or field, or a value of the wrong type or range; the
            message lists the valid names.
    """
    if algo not in CONFIG_CLASSES:
        raise ValueError(f"Unknown algorithm {algo!r}. Available: {', '.join(ALGORITHMS)}")
    if preset not in PRESETS:
        raise ValueError(f"Unknown preset {preset!r}. Available: {', '.join(PRESETS)}")
    cls = CONFIG_CLASSES[algo]
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    values: dict[str, Any] = {f.name: getattr(cls(), f.name) for f in dataclasses.fields(cls)}
    values.update({k: v for k, v in PRESET_VALUES[preset].items() if k in values})
    values.update(PRESET_ALGO_VALUES[preset].get(algo, {}))
    overrides = dict(overrides or {})
    overrides.pop("algorithm", None)
    overrides.pop("preset", None)
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise ValueError(
            f"Unknown config field(s) {', '.join(map(repr, unknown))} for algorithm {algo!r}. "
            f"Valid fields: {', '.join(names)}"
        )
    for name, value in overrides.items():
        if not _type_ok(value, hints[name]):
            raise ValueError(f"Config field {name!r} expects {_type_name(hints[name])}, got {value!r}")
        values[name] = value
    for name, value in values.items():
        problem = _check_value(name, value)
        if problem:
            raise ValueError(f"Invalid config: {problem}")
    out = {name: list(v) if isinstance(v, tuple) else v for name, v in values.items()}
    for name in names:
        if hints[name] is float and isinstance(out[name], int):
            out[name] = float(out[name])
    return {"algorithm": algo, "preset": preset, **out}


def _type_name(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    if origin is Literal:
        return "one of " + ", ".join(map(repr, typing.get_args(annotation)))
    if origin in (types.UnionType, typing.Union):
        return " or ".join(_type_name(a) for a in typing.get_args(annotation))
    if origin is tuple:
        return f"a list of {_type_name(typing.get_args(annotation)[0])}"
    return "null" if annotation is type(None) else annotation.__name__


def config_object(config: dict) -> CommonConfig:
    """Build the dataclass for an already resolved config dict."""
    cls = CONFIG_CLASSES[config["algorithm"]]
    kwargs = {f.name: config[f.name] for f in dataclasses.fields(cls)}
    for f in dataclasses.fields(cls):
        if isinstance(kwargs[f.name], list):
            kwargs[f.name] = tuple(kwargs[f.name])
    return cls(**kwargs)


__all__ = ["ALGORITHMS", "PRESETS", "CONFIG_CLASSES", "resolve_config", "config_object"]
