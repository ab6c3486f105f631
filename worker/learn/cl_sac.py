"""CL-SAC, the paper's method (Algorithm 1, Phase 2): BC+SAC plus a contrastive projection head.

The actor minimises  lambda * E[alpha log pi - min Q] + xi4 * L_CL  (eq. 10), where L_CL is the InfoNCE
of eq. (11) over a batch of expert pairs: for expert state s_j the positive pair is
(g(s_j, a_j^E), g(s_j, a_j^pi)) with a_j^pi ~ pi(.|s_j) reparameterised, and the other batch entries'
actor embeddings are the negatives (SimCLR form, cosine similarity / tau_CL).

Eq. (11) as printed puts only the diagonal pairs in the denominator; that reading is degenerate (it is
minimised by making all positive similarities equal, not high), so we use the SimCLR form the paper
cites: the denominator runs over sim(h_E(j), h_A(k)) for all k.

Positives share their state, so a head that reads only the state already tells the positive from the
batch negatives: the paper's loss then reaches ~0 without constraining the action. On BottleGrasp
(15 scripted demos, 1500 steps) the paper's form kept accuracy ~1 while the demo-action MSE rose from
0.003 after BC to ~0.9. ``cl_same_state_negatives = M`` adds M negatives g(s_j, a_E_k) (another expert
action at the same state) per row, which only an action-sensitive head can reject (MSE ~0.3 with M = 8,
<= 0.007 with M = 8 and xi4 = 5); 0, the default, keeps the paper's form.

Q-normalisation: the +1000 success reward drives |Q| to ~5e4, beside which xi4 * L_CL (~ln B) is noise.
With ``q_norm="mean_abs"`` the SAC term is divided by mean|Q(s, a_pi)| (detached, as in TD3+BC), which
leaves the SAC gradient's direction and the critic untouched and keeps xi4 meaningful. The head g is
trained jointly with the actor (one backward, one Adam over both) and is not part of the exported policy.
"""

import torch
import torch.nn.functional as F

from worker.learn.buffers import Batch
from worker.learn.config import CLSACConfig
from worker.learn.nets import ProjectionHead, adam
from worker.learn.rng import isolated_rng
from worker.learn.sac import SAC

HEAD_SEED_OFFSET = 7_919
"""The projection head initialises from torch seed (run seed + this), apart from the training stream."""


def info_nce(
    anchors: torch.Tensor,
    positives: torch.Tensor,
    temperature: float,
    extra_negatives: torch.Tensor | None = None,
    batch_negatives: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """InfoNCE with cosine similarity: row j's positive is positives[j], the other rows are negatives.

    ``extra_negatives`` (M, B, d) adds M more negatives per row (row j sees extra_negatives[:, j]).
    ``batch_negatives`` (B, d), if given, stands in for ``positives`` off the diagonal: row j's negatives
    are batch_negatives[k], k != j (the same embeddings, computed without the gradient to the actor).
    Returns the loss (mean over rows) and the top-1 accuracy of picking the positive.
    """
    anchors, positives = F.normalize(anchors, dim=-1), F.normalize(positives, dim=-1)
    if batch_negatives is None:
        logits = anchors @ positives.T / temperature
    else:
        logits = anchors @ F.normalize(batch_negatives, dim=-1).T
        logits = (logits + torch.diag((anchors * positives).sum(-1) - logits.diagonal())) / temperature
    if extra_negatives is not None:
        extra = torch.einsum("bd,mbd->bm", anchors, F.normalize(extra_negatives, dim=-1)) / temperature
        logits = torch.cat([logits, extra], dim=1)
    labels = torch.arange(logits.shape[0], device=logits.device)
    loss = F.cross_entropy(logits, labels)
    accuracy = (logits.argmax(dim=1) == labels).float().mean()
    return loss, accuracy


class CLSAC(SAC):
    """SAC whose actor loss carries xi4 * InfoNCE(g(s_E, a_E), g(s_E, a_pi))."""

    def __init__(self, cfg: CLSACConfig, obs_dim: int, act_dim: int, device: torch.device):
        super().__init__(cfg, obs_dim, act_dim, device)
        self.needs_expert_batch = True
        # The head draws its initial weights from a stream of its own, so that the BC phase and the
        # critic warmup of a seed consume exactly the draws they do in BC+SAC: the two start their actor
        # updates from the same BC policy and the same replay, and the ablation compares the term alone.
        with isolated_rng(device, torch.initial_seed() + HEAD_SEED_OFFSET):
            self.head = ProjectionHead(obs_dim, act_dim, cfg.cl_hidden_sizes, cfg.cl_dim).to(device)
        # joint training: one optimiser over actor and head, both driven by the same backward pass
        # (the head at lr, the actor at actor_lr: the head starts from scratch, the actor from BC)
        self.actor_opt = adam(
            [
                {"params": list(self.actor.parameters()), "lr": self.actor_lr},
                {"params": list(self.head.parameters()), "lr": cfg.lr},
            ],
            cfg.lr,
        )

    def auxiliary_loss(self, expert: Batch | None) -> tuple[torch.Tensor | None, dict[str, torch.Tensor]]:
        """xi4 * L_CL (eq. 11) on an expert batch, plus the optional BC regulariser of BC+SAC."""
        if expert is None:
            raise ValueError("CL-SAC needs an expert batch for its contrastive term")
        aux, metrics = super().auxiliary_loss(expert)
        expert_pi = self._contrastive_sample(expert.obs)
        cl_loss, accuracy = info_nce(
            self.head(expert.obs, expert.actions),
            self.head(expert.obs, expert_pi),
            self.cfg.cl_temperature,
            self._same_state_negatives(expert),
            None if self.cfg.cl_actor_negatives else self.head(expert.obs, expert_pi.detach()),
        )
        metrics.update({"losses/cl_loss": cl_loss.detach(), "diag/cl_accuracy": accuracy})
        term = self.cfg.cl_weight * cl_loss
        return (term if aux is None else aux + term), metrics

    def _contrastive_sample(self, obs: torch.Tensor) -> torch.Tensor:
        """a ~ pi(.|s_E), reparameterised so L_CL's gradient reaches the actor; with ``cl_detach_std`` it
        reaches the mean only, so the term cannot lower the exploration noise."""
        if not self.cfg.cl_detach_std:
            return self.actor.sample(obs)[0]
        mean, log_std = self.actor(obs)
        return torch.tanh(mean + log_std.detach().exp() * torch.randn_like(mean))

    @torch.no_grad()
    def diagnostics(self, demos: Batch) -> dict[str, float]:
        """SAC's diagnostics plus the shortcut test: InfoNCE accuracy with random policy actions.

        If the head picks the positive as often with uniform random actions as with the policy's, it
        tells pairs apart by the state alone and the term does not constrain the action.
        """
        out = super().diagnostics(demos)
        anchors = self.head(demos.obs, demos.actions)
        for name, actions in (
            ("policy", self.actor.sample(demos.obs)[0]),
            ("random", torch.rand_like(demos.actions) * 2 - 1),
        ):
            _, accuracy = info_nce(anchors, self.head(demos.obs, actions), self.cfg.cl_temperature)
            out[f"diag/cl_accuracy_{name}_actions"] = float(accuracy)
        return out

    def _same_state_negatives(self, expert: Batch) -> torch.Tensor | None:
        """g(s_j, a_E_k) for M random other expert actions k: negatives the state alone cannot reject."""
        m, n = self.cfg.cl_same_state_negatives, expert.obs.shape[0]
        if m == 0 or n < 2:
            return None
        shifts = torch.randint(1, n, (m, 1), device=expert.obs.device)
        idx = (torch.arange(n, device=expert.obs.device) + shifts) % n  # (M, B), never the row itself
        obs = expert.obs.expand(m, *expert.obs.shape)
        return self.head(obs, expert.actions[idx])

    def _stateful(self) -> list[str]:
        return [*super()._stateful(), "head"]
